"""The knowledge store: one interface, three backends (``ontology/backends``).

- ``oxigraph``: pyoxigraph on disk (RocksDB) under the data directory; persistent, transactional.
- ``memory``: pyoxigraph in memory, for tests and throwaway runs.
- ``remote``: a SPARQL 1.1 endpoint (Query, Update, Graph Store protocols), with a profile per
  server (``oxigraph+http://``, ``fuseki+http://``, ``virtuoso+http://``, ``sparql+http://``).

Each demonstration lives in its own named graph and each task's skill library in another, so
replacing or deleting one is one graph operation. ``put_graphs`` replaces several graphs in one
transaction: after a crash the store holds the old state or the new, never half.

The design follows rdflib's ``Store`` plugins: a backend states what it can do in capability flags
(``default_graph_aware``, ``graph_aware``, ``transaction_aware``) and implements a small set of
methods, the rest is derived here. Everything the SPARQL Protocol and the Graph Store Protocol need
is in the interface (``stream`` a query with a dataset and a base IRI, ``update`` with a base IRI,
the default graph, ``create_graph``, ``merge_graph``), so no route or service touches a backend.

Parameters are bound (``bindings``), never pasted into query text.
"""

from __future__ import annotations

import errno
import os
from abc import ABC, abstractmethod
from collections.abc import Callable, Collection, Hashable, Iterable, Mapping
from contextlib import AbstractContextManager
from dataclasses import dataclass, field
from types import TracebackType
from typing import TYPE_CHECKING, TypeVar, cast

import pyoxigraph as ox
from rdflib import BNode, Graph
from rdflib.term import Identifier, Node

from ontology.ntriples import NTriples
from ontology.sparql_text import iri, projection_order
from ontology.terms import OxTerm, from_ox, graph_of

if TYPE_CHECKING:
    from ontology.settings import Settings


_T = TypeVar("_T")


#: What to do about a damaged on-disk store (pyoxigraph 0.5 offers no repair; :meth:`Store.verify`).
REPAIR_HINT = ("stop the server and restore {path} from a backup copied while it was stopped (or move it aside "
               "and upload the demonstrations again); the damaged files are not repaired")


class StoreError(RuntimeError):
    """The store could not answer (unreachable, timed out, refused)."""


_FAULT_ERRNOS = {errno.ENOSPC: "the disk is full", errno.EDQUOT: "the disk quota is used up",
                 errno.EROFS: "the data directory is read-only"}
_FAULT_WORDS = {"no space left": "the disk is full", "disk is full": "the disk is full",
                "quota exceeded": "the disk quota is used up", "read-only file system": "the data directory is read-only",
                "readonly database": "the data directory is read-only",
                # SQLite's word for a write the kernel refused (EROFS, EIO): the errno is not passed on
                "disk i/o error": "the data directory cannot be written (disk I/O error)"}


def storage_fault(exc: BaseException | None) -> str | None:
    """Why writing failed if ``exc`` (or an error that caused it) is the disk's fault: full, over quota,
    read-only; None for any other error. What the server answers with 507 and retries, never a job failure.

    >>> storage_fault(OSError(28, "No space left on device"))
    'the disk is full'
    >>> storage_fault(StoreError("IO error: While appending to file: /x/000012.log: No space left on device"))
    'the disk is full'
    >>> storage_fault(OSError(30, "Read-only file system"))
    'the data directory is read-only'
    >>> import sqlite3
    >>> storage_fault(sqlite3.OperationalError("attempt to write a readonly database"))
    'the data directory is read-only'
    >>> storage_fault(sqlite3.OperationalError("disk I/O error"))
    'the data directory cannot be written (disk I/O error)'
    >>> storage_fault(ValueError("segments[2].motion")) is None
    True
    """
    seen: set[int] = set()
    while exc is not None and id(exc) not in seen:
        seen.add(id(exc))
        if isinstance(exc, OSError) and exc.errno in _FAULT_ERRNOS:
            return _FAULT_ERRNOS[exc.errno]
        text = str(exc).lower()
        for words, reason in _FAULT_WORDS.items():
            if words in text:
                return reason
        exc = exc.__cause__ or exc.__context__
    return None


class QuerySyntaxError(ValueError):
    """A malformed SPARQL query or update; the message is the parser's."""


@dataclass
class GraphPatch:
    """The change of one named graph: the triples to remove and those to add (no blank nodes).

    Written as ``DELETE DATA`` + ``INSERT DATA``, so a large graph that changes a little is not
    rewritten (see :meth:`Store.put_graphs`).
    """

    removed: Graph
    added: Graph


@dataclass
class QueryResult:
    """A SPARQL result: ``kind`` is select | ask | graph."""

    kind: str
    vars: list[str] = field(default_factory=list)
    rows: list[dict[str, Node]] = field(default_factory=list)  # rdflib terms; unbound vars absent
    boolean: bool | None = None
    graph: Graph | None = None

    def values(self, var: str) -> list[Node]:
        """The values ``var`` takes, in row order (rows that leave it unbound skipped)."""
        return [r[var] for r in self.rows if var in r]


Row = tuple[OxTerm | None, ...]


class ResultStream:
    """A query result read lazily, in pyoxigraph terms: what :meth:`Store.stream` returns.

    ``kind`` is select | ask | graph. A SELECT yields one tuple per solution (the terms of
    ``variables`` in order, None where unbound; ``SELECT *`` in the order the variables appear in
    ``query``); CONSTRUCT/DESCRIBE yield ``pyoxigraph.Triple``; ASK
    has ``boolean`` and yields nothing. The consumer decides how far to read (the SPARQL endpoint
    checks its deadline and row cap between items).

    Use it as a context manager on the thread that made it: pyoxigraph's results must be dropped
    on their own thread, and :meth:`close` (run on leaving the ``with``) drops them. No other
    reference to the native result is handed out, so frames kept alive by an exception's traceback
    do not keep it either. Errors while reading are translated by the backend's ``errors``.
    """

    def __init__(self, native: object, errors: Callable[[], AbstractContextManager[None]],
                 on_close: Callable[[], None] | None = None, query: str | None = None):
        self._native: object | None = native
        self._errors = errors
        self._on_close = on_close
        self.variables: list[str] = []
        self.boolean: bool | None = None
        self._order: list[int] | None = None  # row permutation into ``variables`` order
        if isinstance(native, ox.QueryBoolean):
            self.kind = "ask"
            self.boolean = bool(native)
        elif isinstance(native, ox.QuerySolutions):
            self.kind = "select"
            names = [v.value for v in native.variables]
            # SELECT * in the order of appearance, whatever order the backend reports
            self.variables = projection_order(query, names) if query else names
            self._order = [names.index(v) for v in self.variables]
            if self._order == list(range(len(names))):
                self._order = None
        else:
            self.kind = "graph"

    def __iter__(self) -> ResultStream:
        return self

    def __next__(self) -> Row | ox.Triple:
        if self._native is None or self.kind == "ask":
            raise StopIteration
        try:
            item = next(self._native)  # type: ignore[call-overload]
        except StopIteration:
            raise
        except Exception:
            with self._errors():  # translate (only on the error path: this is the per-row loop)
                raise
        if self.kind == "select":
            row = tuple(item)
            return row if self._order is None else tuple(row[i] for i in self._order)
        return item.triple if isinstance(item, ox.Quad) else item

    def collect(self) -> QueryResult:
        """The whole result in rdflib terms (reads to the end)."""
        if self.kind == "ask":
            return QueryResult("ask", boolean=self.boolean)
        if self.kind == "select":
            names = self.variables
            rows = [{n: from_ox(t) for n, t in zip(names, row, strict=True) if t is not None} for row in self]
            return QueryResult("select", vars=list(names), rows=rows)  # type: ignore[arg-type]
        return QueryResult("graph", graph=graph_of(self))  # type: ignore[arg-type]

    def close(self) -> None:
        """Drop the native result (and close the response it reads from); idempotent."""
        self._native = None
        if self._on_close is not None:
            on_close, self._on_close = self._on_close, None
            on_close()

    def __enter__(self) -> ResultStream:
        return self

    def __exit__(self, typ: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None) -> None:
        self.close()


class Store(ABC):
    """What the rest of taskkb needs from a quad store.

    Capability flags (class attributes, as rdflib's ``Store``), so callers ask instead of testing
    the backend's type:

    - ``default_graph_aware``: the store has a default graph of its own, apart from its named graphs,
      that ``get_graph(None)`` / ``put_graph(None, ...)`` read and write (the Graph Store Protocol's
      ``?default``).
    - ``graph_aware``: empty named graphs exist: after ``create_graph(g)``, ``graphs()`` lists ``g``
      (rdflib's ``graph_aware``; SPARQL 1.1 Update lets a store forget empty graphs).
    - ``transaction_aware``: one ``update`` call, so one ``put_graphs``, is applied all or nothing.
    - ``patch_aware``: ``put_graphs`` takes ``patches`` (``DELETE DATA`` / ``INSERT DATA`` of the
      triples that changed) in the same update as its replacements.

    A backend implements ``stream``, ``update``, ``put_graphs``, ``get_graph``, ``graphs`` and
    ``dump``; everything else has a default here, in terms of those.
    """

    default_graph_aware: bool = True
    graph_aware: bool = False
    transaction_aware: bool = False
    #: :meth:`checkpoint` works: another process can read a consistent copy (the SPARQL worker processes).
    snapshot_aware: bool = False
    #: Other processes may use this store at the same time through a copy of this handle (pickled: a
    #: remote server's URLs and credentials), reading and writing the same data (the SPARQL workers).
    shared: bool = False
    #: Writes through this handle so far: a checkpoint taken at the same count is current.
    writes: int = 0
    patch_aware: bool = False
    #: This handle's writes are every write there is (an embedded store: no other process opens it),
    #: so ``writes`` alone says when a memoised lookup is stale.
    exclusive: bool = False
    #: A write counter every writing process shares (the job queue's ``version``; set by whoever opens
    #: the queue beside the store): with it, lookups are memoised across processes on a remote store.
    version_source: Callable[[], Hashable] | None = None

    def version(self) -> Hashable | None:
        """What changes whenever the store's content may have (this handle's writes, and the shared
        counter of :attr:`version_source`); None when nothing says so (a remote store without a shared
        counter, a read-only handle beside a writer): then nothing is memoised."""
        if self.version_source is not None:
            return (self.writes, self.version_source())
        return self.writes if self.exclusive else None

    def memo(self, key: Hashable, compute: Callable[[], _T]) -> _T:
        """``compute()``, kept under ``key`` until :meth:`version` changes (a per-store lookup such as
        the task names, asked by every lookup over all tasks). The version is read before computing,
        so an answer computed during a write is kept under the older version and not reused."""
        version = self.version()
        if version is None:
            return compute()
        memos: dict[Hashable, tuple[Hashable, object]] = self.__dict__.setdefault("_memos", {})
        hit = memos.get(key)
        if hit is not None and hit[0] == version:
            return cast(_T, hit[1])
        value = compute()
        if len(memos) > 256:  # a handful of keys in practice: never let it grow with requests
            memos.clear()
        memos[key] = (version, value)
        return value

    @abstractmethod
    def stream(
        self,
        sparql: str,
        bindings: Mapping[str, Identifier] | None = None,
        *,
        default_graph: Iterable[str] | None = None,
        named_graphs: Iterable[str] | None = None,
        union_default_graph: bool = False,
        base_iri: str | None = None,
    ) -> ResultStream:
        """Evaluate a query and return its result unread (see :class:`ResultStream`).

        The dataset follows the SPARQL Protocol: with ``default_graph`` or ``named_graphs`` it is
        exactly those graphs (a side not given is empty); without either, the store's default graph
        (the union of every graph with ``union_default_graph``) and every named graph. ``base_iri``
        resolves the query's relative IRIs. Raises QuerySyntaxError or StoreError.
        """

    def query(
        self,
        sparql: str,
        bindings: Mapping[str, Identifier] | None = None,
        *,
        default_graph: Iterable[str] | None = None,
        named_graphs: Iterable[str] | None = None,
        union_default_graph: bool = False,
        base_iri: str | None = None,
    ) -> QueryResult:
        """The whole result of a query in rdflib terms (the arguments are those of :meth:`stream`)."""
        with self.stream(sparql, bindings, default_graph=default_graph, named_graphs=named_graphs,
                         union_default_graph=union_default_graph, base_iri=base_iri) as res:
            return res.collect()

    @abstractmethod
    def update(self, sparql: str, *, base_iri: str | None = None) -> None:
        """Apply a SPARQL Update (``base_iri`` resolves its relative IRIs); QuerySyntaxError or StoreError."""

    @abstractmethod
    def put_graphs(self, graphs: Mapping[str, Graph | NTriples], delete: Iterable[str] = (),
                   patches: Mapping[str, GraphPatch] | None = None) -> None:
        """Replace the named graphs in ``graphs``, drop those in ``delete`` and apply ``patches``
        (graph IRI -> :class:`GraphPatch`; only on a ``patch_aware`` store), atomically. A graph
        may come as N-Triples text (:class:`ontology.ntriples.NTriples`) instead of a ``Graph``."""

    @abstractmethod
    def get_graph(self, graph: str | None) -> Graph:
        """The triples of a named graph (empty if there is none), or of the default graph for None."""

    @abstractmethod
    def graphs(self) -> list[str]:
        """The IRIs of the named graphs, sorted."""

    @abstractmethod
    def dump(self, fmt: str = "trig") -> bytes:
        """The whole dataset as TriG or N-Quads."""

    def put_graph(self, graph: str | None, data: Graph) -> None:
        """Replace one named graph (None: the default graph) with ``data``, in one update."""
        if graph is None:
            self.update(graph_update(None, data, replace=True))
        else:
            self.put_graphs({graph: data})

    def merge_graph(self, graph: str | None, data: Graph) -> None:
        """Add ``data`` to a named graph (None: the default graph), creating it if needed; one update.

        Blank nodes of ``data`` are new nodes (the Graph Store Protocol's POST): they never merge with
        the graph's own.
        """
        text = graph_update(graph, data, replace=False)
        if text:
            self.update(text)

    def create_graph(self, graph: str) -> None:
        """Make an empty named graph if there is none (kept only by ``graph_aware`` stores)."""
        self.update(f"CREATE SILENT GRAPH {iri(graph)}")

    def delete_graph(self, graph: str | None) -> None:
        """Drop a named graph (missing: no error), or empty the default graph for None."""
        if graph is None:
            self.update("CLEAR SILENT DEFAULT")
        else:
            self.put_graphs({}, delete=[graph])

    def has_graph(self, graph: str) -> bool:
        """Whether the named graph exists."""
        return graph in set(self.graphs())

    def ping(self) -> bool:
        """Whether the store answers a trivial query."""
        try:
            self.query("ASK { }")
            return True
        except Exception:  # noqa: BLE001 - health check: any failure means unreachable
            return False

    def checkpoint(self, path: str) -> str:
        """Write a consistent copy of the store, named after ``path`` (new), that another process can
        open with :func:`open_store` (read-only, or writable without touching this store); only when
        ``snapshot_aware``. Returns the path written (``path``, or ``path`` with a suffix: a file)."""
        raise NotImplementedError(f"{type(self).__name__} cannot write checkpoints")

    def verify(self) -> list[str]:
        """Start-up check: what is damaged in the store's own files, each with what to do (empty:
        nothing found). A store without such a check answers []."""
        return []

    def recover(self) -> None:  # noqa: B027 - optional hook
        """Make writes possible again after a storage fault was cleared (space freed, remounted
        writable); a store that needs nothing does nothing. Raises StoreError if it cannot yet."""

    def close(self) -> None:  # noqa: B027 - optional hook
        """Release the store (flush an on-disk one)."""


def as_graph(data: Graph | NTriples) -> Graph:
    """``data`` as an rdflib ``Graph`` (N-Triples text parsed; a ``Graph`` as it is), for a backend
    that needs the triples themselves.

    >>> len(as_graph(NTriples("<https://ex.org/s> <https://ex.org/p> <https://ex.org/o> .", 1)))
    1
    """
    return data.graph() if isinstance(data, NTriples) else data


def _ntriples(graph: str | None, data: Graph | NTriples) -> str:
    if isinstance(data, NTriples):  # written as N-Triples already (ontology.ntriples: IRIs checked there)
        return data.text
    try:
        return data.serialize(format="nt", encoding="utf-8").decode("utf-8")
    except Exception as exc:  # noqa: BLE001 - rdflib raises a bare Exception for bad IRIs
        raise ValueError(f"graph {graph or 'default'}: {exc}") from exc


def _insert_data(graph: str | None, nt: str) -> str:
    if graph is None:
        return f"INSERT DATA {{\n{nt}\n}}"
    return f"INSERT DATA {{ GRAPH {iri(graph)} {{\n{nt}\n}} }}"


def replace_graphs_update(graphs: Mapping[str, Graph | NTriples], delete: Iterable[str] = (),
                          patches: Mapping[str, GraphPatch] | None = None, absent: Collection[str] = ()) -> str:
    """One SPARQL Update that drops ``delete``, replaces each graph of ``graphs`` and applies each
    patch of ``patches`` ("" if nothing to do).

    One request, so one transaction on Oxigraph (embedded and server), Fuseki, GraphDB and Neptune.
    Graph IRIs are checked (they are pasted as ``<iri>``); the data goes in as N-Triples. A patch
    is ``DELETE DATA`` of its removed triples then ``INSERT DATA`` of its added ones (ValueError for
    a blank node, which ``DELETE DATA`` cannot name, or a graph both replaced and patched).
    The graphs of ``absent`` are known to hold nothing (the caller checked, and no write can come
    between): they are not dropped first (on Oxigraph's embedded store an update with a ``DROP``,
    even of a missing graph, costs more CPU than the same ``INSERT DATA`` / ``DELETE DATA`` without it).

    >>> from rdflib import URIRef
    >>> g = Graph(); _ = g.add((URIRef("https://ex.org/s"), URIRef("https://ex.org/p"), URIRef("https://ex.org/o")))
    >>> replace_graphs_update({"https://ex.org/g": g}).startswith("DROP SILENT GRAPH <https://ex.org/g>")
    True
    >>> replace_graphs_update({"https://ex.org/g": g}, absent={"https://ex.org/g"}).startswith("INSERT DATA")
    True
    """
    patches = patches or {}
    if set(patches) & (set(graphs) | set(delete)):
        raise ValueError("a graph is either replaced, dropped or patched, not two of these")
    parts = [f"DROP SILENT GRAPH {iri(g)}" for g in dict.fromkeys([*delete, *graphs]) if iri(g) and g not in absent]
    for g, patch in patches.items():
        if any(isinstance(t, BNode) for triple in patch.removed for t in triple):
            raise ValueError(f"graph {g}: a patch cannot remove blank nodes")
        if len(patch.removed):
            parts.append(f"DELETE DATA {{ GRAPH {iri(g)} {{\n{_ntriples(g, patch.removed)}\n}} }}")
        if len(patch.added):
            parts.append(_insert_data(g, _ntriples(g, patch.added)))
    for g, data in graphs.items():
        if len(data):
            parts.append(_insert_data(g, _ntriples(g, data)))
    return " ;\n".join(parts)


def graph_update(graph: str | None, data: Graph, *, replace: bool) -> str:
    """One SPARQL Update that replaces (``replace``) or adds to one graph; None is the default graph.

    "" when there is nothing to do (adding nothing). Adding to a missing named graph creates it.
    """
    parts = []
    if replace:
        parts.append("CLEAR SILENT DEFAULT" if graph is None else f"DROP SILENT GRAPH {iri(graph)}")
    if len(data):
        parts.append(_insert_data(graph, _ntriples(graph, data)))
    elif graph is not None:
        iri(graph)
    return " ;\n".join(parts)


def open_store(spec: str | None, data_dir: str | None = None, *, read_only: bool = False,
               settings: Settings | None = None, check: bool = False) -> Store:
    """``memory``, a directory (oxigraph on disk), or a SPARQL server: ``oxigraph+http://``,
    ``fuseki+http://host:3030/ds``, ``virtuoso+http://``, ``sparql+http://`` (profiles,
    ``ontology.backends.profiles``) or a plain ``http(s)://`` URL. A remote store is probed
    (``RemoteStore.probe``, unless ``settings.store_probe`` is off): a wrong endpoint fails here, clearly.

    A memory store's checkpoint directory (:meth:`Store.checkpoint`) is loaded into a memory store.
    With ``spec`` None: oxigraph under ``<data_dir>/store`` (or memory without a data dir). A URL may
    be a server's base URL or its query endpoint; update and Graph Store URLs are derived from it and
    can be overridden by ``settings.store_update`` / ``settings.store_gsp``, with
    ``settings.store_timeout`` seconds per request (``ontology.backends.remote``); an on-disk store
    flushes its memory every ``settings.store_flush_mb`` MiB written; without ``settings``, a
    ``Settings()`` read from the environment (``TASKKB_STORE_*``). ``read_only``
    opens an on-disk store without taking the write lock (a CLI reading while the server runs).
    ``check`` (a serving or ingesting process) reads the table files of an on-disk store back
    against their recorded checksums before opening it: new and changed ones, a rotating sample of
    ``settings.store_check_sample_mb`` of the others, all of them after an unclean shutdown
    (``ontology.backends.table_sums``; see :meth:`Store.verify`), unless ``settings.store_check`` is off.
    """
    from ontology.backends.profiles import is_remote

    if is_remote(spec):
        from ontology.backends.profiles import open_remote
        from ontology.settings import Settings

        settings = settings or Settings()
        remote = open_remote(spec, settings)  # type: ignore[arg-type]
        if settings.store_probe:
            remote.probe(write=not read_only)
        return remote
    from ontology.backends.oxigraph import DUMP_NAME, OxigraphStore

    if spec == "memory" or (spec is None and data_dir is None):
        return OxigraphStore(None)
    if spec is not None and os.path.isfile(os.path.join(spec, DUMP_NAME)):  # a memory store's checkpoint
        return OxigraphStore.from_dump(spec, read_only=read_only)
    from ontology.settings import DataDir, Settings

    path = spec or DataDir(data_dir or ".").store
    chosen = settings or Settings()
    flush_mb = 0.0 if read_only else chosen.store_flush_mb
    return OxigraphStore(path, read_only=read_only, check=check and chosen.store_check, flush_bytes=int(flush_mb * 2**20),
                         check_sample_bytes=int(chosen.store_check_sample_mb * 2**20))
