"""Where ../shared is. A module of its own (not conftest) so that test files can import it by a
name no other conftest.py shadows."""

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
