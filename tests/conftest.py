"""Shared fixtures: where ../shared is, and the example demonstrations in it."""

from __future__ import annotations

from pathlib import Path

import pytest
from shared_data import ROOT, SHARED, require_shared  # noqa: F401 - re-exported for conftest users


@pytest.fixture(scope="session")
def shared_dir() -> Path:
    return require_shared()


@pytest.fixture(scope="session")
def examples_dir() -> Path:
    return require_shared("examples")


@pytest.fixture(scope="session")
def example_pairs(examples_dir: Path) -> list[tuple[Path, Path]]:
    """(tracks, truth) file pairs of ../shared/examples."""
    tracks = sorted(examples_dir.glob("*.tracks.json"))
    return [(t, t.with_name(t.name.replace(".tracks.json", ".truth.json"))) for t in tracks]
