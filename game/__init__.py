"""The Tarn demo game: the cube-mapping tutorial's level, its command line and its systems."""
