"""Shared fixtures: where ../shared is, and the example demonstrations in it."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SHARED = Path(os.environ.get("TASKKB_SHARED", ROOT.parent / "shared"))


def require_shared(sub: str = "") -> Path:
    """The path under ../shared; under CI a missing ../shared is a failure, elsewhere a skip."""
    path = SHARED / sub
    if not path.exists():
        if os.environ.get("CI") == "true":
            pytest.fail(f"{path} is missing: CI must provide ../shared")
        pytest.skip(f"{path} is missing")
    return path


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
