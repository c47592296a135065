"""Fixtures of the ingest tests: stores, array stores and demonstrations as bytes."""

from __future__ import annotations

from pathlib import Path

import pytest


@pytest.fixture
def store():
    from ontology.store import open_store

    s = open_store("memory")
    yield s
    s.close()


@pytest.fixture
def arrays(tmp_path: Path):
    from ontology.arrays import ArrayStore

    return ArrayStore(str(tmp_path / "arrays"))


@pytest.fixture
def ingestor(store, arrays):
    from ingest.pipeline import Ingestor

    return Ingestor(store, arrays)
