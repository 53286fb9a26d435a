"""The built-in passes, registered through the ``tarn.render_passes`` entry points."""
