"""Shared fixtures: the example demonstrations in ``tests/data``, a real ``oxigraph serve`` and a real Virtuoso."""

from __future__ import annotations

import copy
import json
from collections.abc import Iterator
from pathlib import Path

import pytest
from oxiserver import OxigraphServer
from pgserver import PostgresServer
from testdata import BUNDLED, EXAMPLES, SOMA
from virtuososerver import VirtuosoServer


@pytest.fixture(scope="session")
def examples_dir() -> Path:
    return EXAMPLES


@pytest.fixture(scope="session")
def soma_dir() -> Path:
    return SOMA


@pytest.fixture(scope="session")
def example_pairs(examples_dir: Path) -> list[tuple[Path, Path]]:
    """(tracks, truth) file pairs of tests/data/examples."""
    tracks = sorted(examples_dir.glob("*.tracks.json"))
    return [(t, t.with_name(t.name.replace(".tracks.json", ".truth.json"))) for t in tracks]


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


@pytest.fixture(scope="session")
def oxigraph_server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[OxigraphServer]:
    """A real ``oxigraph serve`` process, the remote SPARQL store of the tests."""
    server = OxigraphServer(tmp_path_factory.mktemp("oxigraph-serve"))
    server.start()
    yield server
    server.stop()


@pytest.fixture(scope="session")
def virtuoso_server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[VirtuosoServer]:
    """A real ``virtuoso-t`` (Debian's virtuoso-opensource), its own database in a temp dir."""
    server = VirtuosoServer(tmp_path_factory.mktemp("virtuoso"))
    server.start()
    yield server
    server.stop()


@pytest.fixture(scope="session")
def postgres_server() -> Iterator[PostgresServer]:
    """A real PostgreSQL cluster (initdb / pg_ctl as the postgres user) on a free loopback port."""
    server = PostgresServer()
    server.start()
    yield server
    server.stop()
