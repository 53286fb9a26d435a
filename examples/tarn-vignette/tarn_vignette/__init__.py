"""A Tarn plugin: the ``vignette`` render pass (see :mod:`tarn_vignette.vignette`)."""
