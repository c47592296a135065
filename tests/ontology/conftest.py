"""The store backends under test: memory, oxigraph on disk (reopened), a real ``oxigraph serve`` as
the remote SPARQL endpoint (generic, and with the ``oxigraph+http://`` profile) and a real Virtuoso
(``virtuoso+http://``, credentials over HTTP Digest)."""

from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path

import pytest
from oxiserver import OxigraphServer

from ontology.backends.oxigraph import OxigraphStore
from ontology.backends.profiles import open_remote
from ontology.backends.remote import RemoteStore
from ontology.store import Store


@dataclass
class Backend:
    name: str
    store: Store
    reopen: Callable[[], Store]  # a fresh handle on the same data (disk: close and reopen)


@pytest.fixture(params=["memory", "oxigraph", "remote", "oxigraph-server", "virtuoso"])
def backend(request: pytest.FixtureRequest, tmp_path: Path) -> Iterator[Backend]:
    kind = request.param
    if kind == "memory":
        s: Store = OxigraphStore(None)
        b = Backend(kind, s, lambda: s)
    elif kind == "oxigraph":
        path = str(tmp_path / "store")
        holder: dict[str, Store] = {"s": OxigraphStore(path)}

        def reopen() -> Store:
            holder["s"].close()
            holder["s"] = OxigraphStore(path)
            b.store = holder["s"]
            return holder["s"]

        b = Backend(kind, holder["s"], reopen)
    elif kind == "remote":
        server: OxigraphServer = request.getfixturevalue("oxigraph_server")
        s = RemoteStore.from_url(server.url)
        s.update("DROP ALL")
        b = Backend(kind, s, lambda: RemoteStore.from_url(server.url))
    elif kind == "oxigraph-server":
        server = request.getfixturevalue("oxigraph_server")
        s = open_remote(f"oxigraph+{server.url}")
        s.update("DROP ALL")
        b = Backend(kind, s, lambda: open_remote(f"oxigraph+{server.url}"))
    else:
        virt = request.getfixturevalue("virtuoso_server")
        s = open_remote(virt.store_url)
        wipe_virtuoso(s)
        b = Backend(kind, s, lambda: open_remote(virt.store_url))
    yield b
    b.store.close()


def wipe_virtuoso(s: Store) -> None:
    """Every data graph dropped (Virtuoso's own graphs stay)."""
    from ontology.backends.virtuoso import DEFAULT_GRAPH

    for g in [*s.graphs(), DEFAULT_GRAPH]:
        s.update(f"DROP SILENT GRAPH <{g}>")


@pytest.fixture
def store(backend: Backend) -> Store:
    return backend.store
