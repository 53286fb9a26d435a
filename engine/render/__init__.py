"""Rendering: the frame context, the pass contract, the ordered pipeline, targets."""
