"""Fixtures of the app tests: real servers (``live_server``) over fresh stores."""

from __future__ import annotations

from collections.abc import Iterator

import pytest
from live_server import Live, settings, start_server


@pytest.fixture(scope="module")
def sparql_server() -> Iterator[Live]:
    """An empty in-memory server with a token, for the protocol tests."""
    live = start_server(settings(sparql_timeout=5.0, sparql_max_rows=1000))
    yield live
    live.stop()


@pytest.fixture(scope="module", params=["memory", "disk", "remote", "virtuoso"])
def protocol_server(request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory) -> Iterator[Live]:
    """The same over each backend: in memory, on disk, a real ``oxigraph serve`` (the remote store) and a
    real Virtuoso (``virtuoso+http://``, emptied first)."""
    def virtuoso() -> str:
        from ontology.backends.profiles import open_remote
        from ontology.backends.virtuoso import DEFAULT_GRAPH

        spec = request.getfixturevalue("virtuoso_server").store_url
        s = open_remote(spec)
        for g in [*s.graphs(), DEFAULT_GRAPH]:
            s.update(f"DROP SILENT GRAPH <{g}>")
        return spec

    store = {"memory": lambda: "memory", "disk": lambda: str(tmp_path_factory.mktemp("store") / "store"),
             "remote": lambda: request.getfixturevalue("oxigraph_server").url, "virtuoso": virtuoso}[request.param]()
    live = start_server(settings(store=store, sparql_timeout=5.0, sparql_max_rows=1000))
    yield live
    live.stop()


@pytest.fixture(scope="module")
def lack_server(examples_dir) -> Iterator[Live]:
    """A server that learned the LACK task from the example truth files, uploaded over HTTP with wait=true."""
    live = start_server(settings())
    with live.client() as c:
        for path in sorted(examples_dir.glob("*.truth.json")):
            r = c.post("/demonstrations", params={"wait": "true"}, content=path.read_bytes(),
                       headers={**live.auth, "content-type": "application/json"})
            assert r.status_code == 201, r.text
    yield live
    live.stop()


@pytest.fixture(scope="module")
def bundled_server() -> Iterator[Live]:
    """``make serve`` in miniature: a server that wrote its TBox graph and loaded the bundled demonstrations."""
    live = start_server(settings(load_bundled=True))
    yield live
    live.stop()
