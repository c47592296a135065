"""Fixtures of the ingest tests: stores, array stores and demonstrations as bytes."""

from __future__ import annotations

import copy
import json
from pathlib import Path

import pytest

import ingest
from ingest.formats import parse_file

BUNDLED = Path(ingest.__file__).resolve().parent / "bundled"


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


@pytest.fixture(scope="session")
def truth_files(example_pairs) -> list[Path]:
    """segments/1 inputs: the example truth files and the bundled LACK truth files, if any."""
    return [t for _, t in example_pairs] + sorted(BUNDLED.glob("*.truth.json"))


@pytest.fixture(scope="session")
def tracks_files(example_pairs) -> list[Path]:
    return [t for t, _ in example_pairs] + sorted(BUNDLED.glob("*.tracks.json"))


@pytest.fixture(scope="session")
def truth_doc(example_pairs) -> dict:
    return json.loads(example_pairs[0][1].read_bytes())


@pytest.fixture
def segments_doc(truth_doc) -> dict:
    """A fresh, mutable copy of one example truth document."""
    return copy.deepcopy(truth_doc)


def load(path: Path):
    return parse_file(str(path))
