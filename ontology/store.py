"""The knowledge store: one interface, three backends (``ontology/backends``).

- ``oxigraph``: pyoxigraph on disk (RocksDB) under the data directory; persistent, transactional.
- ``memory``: pyoxigraph in memory, for tests and throwaway runs.
- ``remote``: a SPARQL 1.1 endpoint (Query, Update, Graph Store protocols).

Each demonstration lives in its own named graph and each task's skill library in another, so
replacing or deleting one is one graph operation. ``put_graphs`` replaces several graphs in one
transaction: after a crash the store holds the old state or the new, never half.

Parameters are bound (``bindings``), never pasted into query text.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field

from rdflib import Graph
from rdflib.term import Identifier, Node


class StoreError(RuntimeError):
    """The store could not answer (unreachable, timed out, refused)."""


class QuerySyntaxError(ValueError):
    """A malformed SPARQL query or update; the message is the parser's."""


@dataclass
class QueryResult:
    """A SPARQL result: ``kind`` is select | ask | graph."""

    kind: str
    vars: list[str] = field(default_factory=list)
    rows: list[dict[str, Node]] = field(default_factory=list)  # rdflib terms; unbound vars absent
    boolean: bool | None = None
    graph: Graph | None = None

    def values(self, var: str) -> list[Node]:
        return [r[var] for r in self.rows if var in r]


class Store(ABC):
    """What the rest of taskkb needs from a quad store."""

    @abstractmethod
    def query(
        self,
        sparql: str,
        bindings: Mapping[str, Identifier] | None = None,
        *,
        default_graph: Iterable[str] | None = None,
        named_graphs: Iterable[str] | None = None,
        union_default_graph: bool = False,
    ) -> QueryResult: ...

    @abstractmethod
    def update(self, sparql: str) -> None: ...

    @abstractmethod
    def put_graphs(self, graphs: Mapping[str, Graph], delete: Iterable[str] = ()) -> None:
        """Replace the named graphs in ``graphs`` and drop those in ``delete``, atomically."""

    @abstractmethod
    def get_graph(self, graph: str) -> Graph: ...

    @abstractmethod
    def graphs(self) -> list[str]: ...

    @abstractmethod
    def dump(self, fmt: str = "trig") -> bytes:
        """The whole dataset as TriG or N-Quads."""

    def put_graph(self, graph: str, data: Graph) -> None:
        self.put_graphs({graph: data})

    def delete_graph(self, graph: str) -> None:
        self.put_graphs({}, delete=[graph])

    def has_graph(self, graph: str) -> bool:
        return graph in set(self.graphs())

    def ping(self) -> bool:
        try:
            self.query("ASK { }")
            return True
        except Exception:  # noqa: BLE001 - health check: any failure means unreachable
            return False

    def close(self) -> None:  # noqa: B027 - optional hook
        pass


def replace_graphs_update(graphs: Mapping[str, Graph], delete: Iterable[str] = ()) -> str:
    """One SPARQL Update that drops ``delete`` and replaces each graph of ``graphs`` ("" if nothing to do).

    One request, so one transaction on Oxigraph (embedded and server), Fuseki, GraphDB and Neptune.
    Graph IRIs are checked (they are pasted as ``<iri>``); the data goes in as N-Triples.
    """
    from ontology.bindings import iri

    parts = [f"DROP SILENT GRAPH {iri(g)}" for g in dict.fromkeys([*delete, *graphs])]
    for g, data in graphs.items():
        if len(data):
            try:
                nt = data.serialize(format="nt", encoding="utf-8").decode("utf-8")
            except Exception as exc:  # noqa: BLE001 - rdflib raises a bare Exception for bad IRIs
                raise ValueError(f"graph {g}: {exc}") from exc
            parts.append(f"INSERT DATA {{ GRAPH {iri(g)} {{\n{nt}\n}} }}")
    return " ;\n".join(parts)


def open_store(spec: str | None, data_dir: str | None = None, *, read_only: bool = False) -> Store:
    """``memory``, a directory (oxigraph on disk), or an ``http(s)://`` SPARQL endpoint URL.

    With ``spec`` None: oxigraph under ``<data_dir>/store`` (or memory without a data dir). A URL may
    be a server's base URL or its query endpoint; update and Graph Store URLs are derived from it and
    can be overridden with ``TASKKB_STORE_UPDATE`` / ``TASKKB_STORE_GSP``
    (``ontology.backends.remote.endpoints``). ``read_only`` opens an on-disk store without taking
    the write lock (a CLI reading while the server runs).
    """
    if spec and spec.startswith(("http://", "https://")):
        from ontology.backends.remote import RemoteStore

        return RemoteStore.from_url(spec)
    from ontology.backends.oxigraph import OxigraphStore

    if spec == "memory" or (spec is None and data_dir is None):
        return OxigraphStore(None)
    import os

    path = spec or os.path.join(data_dir or ".", "store")
    return OxigraphStore(path, read_only=read_only)
