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


@pytest.fixture(scope="module")
def remote_sparql_server(oxigraph_server) -> Iterator[Live]:
    """The same over the remote backend: a server whose store is a real ``oxigraph serve``."""
    live = start_server(settings(store=oxigraph_server.url, sparql_timeout=5.0, sparql_max_rows=1000))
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
