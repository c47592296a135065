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


@pytest.fixture
def variant(truth_doc):
    """A factory of segments/1 demonstrations: the example truth under another id (and task), its
    times scaled by ``stretch`` (so its content, and content hash, differ)."""
    import copy

    from ingest.formats import Segments

    def make(demo_id: str, stretch: float = 1.0, task: str | None = None) -> Segments:
        d = copy.deepcopy(truth_doc)
        d["demo_id"] = demo_id
        if task is not None:
            d["task"] = task
        for s in d["segments"]:
            s["start"], s["end"] = round(s["start"] * stretch, 4), round(s["end"] * stretch, 4)
        return Segments.model_validate(d)

    return make
