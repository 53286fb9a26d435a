"""Fixtures shared by every suite: a fresh headless GL context and a fresh world."""

from __future__ import annotations

import shutil
from collections.abc import Iterator
from pathlib import Path

import moderngl
import pytest

from engine.headless import create_headless_context
from engine.world import World

REPO = Path(__file__).resolve().parent.parent
ASSETS = REPO / "assets"
SHADERS = REPO / "shaders"
FIXTURES = REPO / "tests" / "fixtures"


@pytest.fixture
def ctx() -> Iterator[moderngl.Context]:
    """A new EGL context per test; no skip: a missing GL is a failure."""
    context = create_headless_context()
    yield context
    context.release()


@pytest.fixture
def world() -> Iterator[World]:
    w = World()
    yield w
    w.delete()


@pytest.fixture
def shader_copy(tmp_path: Path) -> Path:
    """A private copy of ``shaders/`` a test may edit."""
    target = tmp_path / "shaders"
    shutil.copytree(SHADERS, target)
    return target
