"""tarn-collector: an example game built only on Tarn's documented API."""
