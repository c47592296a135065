"""The store backends under test: memory, oxigraph on disk (reopened), and a real ``oxigraph serve``
process as the remote SPARQL endpoint (started and stopped here)."""

from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path

import pytest
from oxiserver import OxigraphServer

from ontology.backends.oxigraph import OxigraphStore
from ontology.backends.remote import RemoteStore
from ontology.store import Store


@dataclass
class Backend:
    name: str
    store: Store
    reopen: Callable[[], Store]  # a fresh handle on the same data (disk: close and reopen)


@pytest.fixture(params=["memory", "oxigraph", "remote"])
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
    else:
        server: OxigraphServer = request.getfixturevalue("oxigraph_server")
        s = RemoteStore.from_url(server.url)
        s.update("DROP ALL")
        b = Backend(kind, s, lambda: RemoteStore.from_url(server.url))
    yield b
    b.store.close()


@pytest.fixture
def store(backend: Backend) -> Store:
    return backend.store
