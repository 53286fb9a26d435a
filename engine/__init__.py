"""Tarn: a small ECS game engine with pluggable render passes."""

__version__ = "0.1.0"
