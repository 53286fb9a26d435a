"""Resource loading: finding files, decoding images, building meshes, compiling GLSL."""
