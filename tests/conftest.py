"""Shared fixtures. ``import fem_cell`` first: it sets threads, caches and logging before numba/DOLFINx load."""

from __future__ import annotations

from pathlib import Path

import pytest

import fem_cell  # noqa: F401

REPO = Path(__file__).resolve().parent.parent
SCENES = REPO / "demos" / "scenes"


@pytest.fixture
def scenes_dir() -> Path:
    return SCENES


@pytest.fixture
def write_scene(tmp_path):
    """Write a scene file from text and return its path."""

    def _write(text: str, name: str = "scene.toml") -> Path:
        p = tmp_path / name
        p.write_text(text)
        return p

    return _write
