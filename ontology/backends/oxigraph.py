"""pyoxigraph backend: on disk (RocksDB) when given a path, in memory otherwise.

Every call into pyoxigraph goes through :func:`translated`, the one place its exceptions become the
store interface's (``QuerySyntaxError``, ``StoreError``).
"""

from __future__ import annotations

import os
import threading
import time
from collections.abc import Iterable, Iterator, Mapping
from contextlib import contextmanager

import pyoxigraph as ox
from rdflib import Graph

from ontology.arrays import write_atomic
from ontology.backends.table_sums import DEFAULT_SAMPLE_BYTES, check_and_record, mark_clean
from ontology.bindings import bind_values
from ontology.ntriples import NTriples
from ontology.settings import DataDir
from ontology.store import (
    REPAIR_HINT,
    GraphPatch,
    QuerySyntaxError,
    ResultStream,
    Store,
    StoreError,
    replace_graphs_update,
)
from ontology.terms import graph_of, to_ox


@contextmanager
def translated(what: str | None = None) -> Iterator[None]:
    """pyoxigraph's exceptions as the store interface's, for every call into pyoxigraph.

    ``SyntaxError`` and ``ValueError`` (a malformed query, update, IRI or base IRI) become
    :class:`QuerySyntaxError`; ``OSError`` (RocksDB, I/O) and ``RuntimeError`` (evaluation, a
    closed or locked store) become :class:`StoreError`, prefixed with ``what`` when given. The
    interface's own errors pass through unchanged.
    """
    try:
        yield
    except (QuerySyntaxError, StoreError):
        raise
    except (SyntaxError, ValueError) as exc:
        raise QuerySyntaxError(str(exc)) from exc
    except (OSError, RuntimeError) as exc:
        raise StoreError(f"{what}: {exc}" if what else str(exc)) from exc


def _dataset(default_graph: Iterable[str] | None, named_graphs: Iterable[str] | None,
             union_default_graph: bool) -> dict[str, object]:
    """pyoxigraph's dataset arguments for the interface's (Protocol) dataset rule."""
    if default_graph is not None or named_graphs is not None:
        return {"default_graph": [ox.NamedNode(g) for g in default_graph or []],
                "named_graphs": [ox.NamedNode(g) for g in named_graphs or []]}
    if union_default_graph:
        return {"use_default_graph_as_union": True}
    return {}


#: The files of a memory store's checkpoint directory (:meth:`OxigraphStore.checkpoint`): its quads, its named graphs.
DUMP_NAME, GRAPHS_NAME = "memory-store.nq", "memory-store.graphs"

#: Quads :meth:`OxigraphStore.verify` reads back at start-up.
VERIFY_SAMPLE = 20_000

#: Bytes of update text an on-disk store takes before it flushes its memtables (about 3x as much memory).
DEFAULT_FLUSH_BYTES = 8 * 2**20


class OxigraphStore(Store):
    """The embedded store: pyoxigraph on disk at ``path``, or in memory for None."""

    default_graph_aware = True
    graph_aware = True
    transaction_aware = True  # one SPARQL update is one transaction in Oxigraph
    patch_aware = True  # DELETE DATA + INSERT DATA in the same update

    def __init__(self, path: str | None, read_only: bool = False, check: bool = False,
                 flush_bytes: int = DEFAULT_FLUSH_BYTES, check_sample_bytes: int = DEFAULT_SAMPLE_BYTES):
        self.path = path
        self.read_only = read_only
        self.flush_bytes = flush_bytes
        self._unflushed = 0  # update text written since the last flush (a proxy of the memtables' size)
        # checkpoints for other processes: RocksDB's (on disk) or an N-Quads dump (in memory)
        self.snapshot_aware = not read_only
        self.exclusive = not read_only  # RocksDB: one writing process; in memory: this one
        self._reopening = False  # read-only only until a recovery reopens it for writing
        self.writes = 0
        self._write_lock = threading.RLock()  # this handle's writes, one at a time (see put_graphs)
        #: table files found damaged before the store was opened (``check``; see :meth:`verify`)
        self._checked = bool(check and path and not read_only)  # a clean close is then recorded (mark_clean)
        self.damaged = check_and_record(path, check_sample_bytes) if self._checked else []  # type: ignore[arg-type]
        try:
            self._open(path, read_only)
        except StoreError as exc:
            if "Corruption" not in str(exc):
                raise
            found = "; ".join(self.damaged) + "; " if self.damaged else ""
            raise StoreError(f"{exc} (the store's files are damaged: {found}{REPAIR_HINT.format(path=path)})") from exc

    def _open(self, path: str | None, read_only: bool) -> None:
        with translated(f"cannot open the store at {path}"):
            if path and read_only:
                self._s = ox.Store.read_only(path)
            else:
                self._s = ox.Store(path) if path else ox.Store()

    def stream(self, sparql, bindings=None, *, default_graph=None, named_graphs=None, union_default_graph=False,
               base_iri=None) -> ResultStream:
        """See :meth:`Store.stream`; bindings are pyoxigraph substitutions where it can, VALUES otherwise."""
        subs = {ox.Variable(k): to_ox(v) for k, v in (bindings or {}).items()}
        with translated():
            kw = _dataset(default_graph, named_graphs, union_default_graph)
            if base_iri:
                kw["base_iri"] = base_iri
            try:
                res = self._s.query(sparql, substitutions=subs or None, **kw)
            except RuntimeError as exc:
                # pyoxigraph substitutes only projected variables; bind the others by VALUES injection.
                if not subs or "projection" not in str(exc):
                    raise
                res = self._s.query(bind_values(sparql, bindings), **kw)
        return ResultStream(res, translated, query=sparql)

    def update(self, sparql: str, *, base_iri: str | None = None) -> None:
        """See :meth:`Store.update`: one transaction."""
        self._writable()
        try:
            with self._write_lock, translated():
                self._s.update(sparql, base_iri=base_iri)
        finally:  # counted even when it failed: a failed update may still have been applied
            self.writes += 1
        self._written(len(sparql))

    def _written(self, size: int) -> None:
        """Flush the memtables to disk once ``flush_bytes`` of writes went into them: pyoxigraph opens
        RocksDB with 128 MiB memtables for each of its 12 column families and no total bound, so an
        unflushed store grows by about 3 bytes per byte of update text for up to gigabytes."""
        if not self.path or self.flush_bytes <= 0:
            return
        self._unflushed += size
        if self._unflushed >= self.flush_bytes:
            self._unflushed = 0
            with translated("cannot flush the store"):
                self._s.flush()

    def _writable(self) -> None:
        if self._reopening:
            raise StoreError("the store is being reopened after a storage fault (read-only file system): retry")
        if self.read_only:
            raise StoreError(f"the store at {self.path} is open read-only")

    def put_graphs(self, graphs: Mapping[str, Graph | NTriples], delete: Iterable[str] = (),
                   patches: Mapping[str, GraphPatch] | None = None) -> None:
        """See :meth:`Store.put_graphs`: one SPARQL update, so all graphs change or none. A graph the
        store does not hold yet (a new demonstration's) is not dropped first: an update with no
        ``DROP`` costs Oxigraph less (see :func:`ontology.store.replace_graphs_update`);
        the check and the update hold this handle's write lock, so no write of it comes between."""
        delete = list(delete)
        with self._write_lock:
            absent = {g for g in [*graphs, *delete] if not self._holds(g)}
            text = replace_graphs_update(graphs, delete, patches, absent=absent)
            if text:
                self.update(text)

    def _holds(self, graph: str) -> bool:
        """Whether the store has the named graph ``graph`` (True for an IRI pyoxigraph refuses: the
        update then reports it)."""
        try:
            node = ox.NamedNode(graph)
        except ValueError:
            return True
        with translated():
            return self._s.contains_named_graph(node)

    def get_graph(self, graph: str | None) -> Graph:
        """See :meth:`Store.get_graph`."""
        with translated():
            name = ox.DefaultGraph() if graph is None else ox.NamedNode(graph)
            return graph_of(q.triple for q in self._s.quads_for_pattern(None, None, None, name))

    def create_graph(self, graph: str) -> None:
        """See :meth:`Store.create_graph`: the empty graph is kept."""
        self._writable()
        try:
            with self._write_lock, translated():
                self._s.add_graph(ox.NamedNode(graph))
        finally:
            self.writes += 1
        self._written(len(graph))

    def checkpoint(self, path: str) -> str:
        """See :meth:`Store.checkpoint`. On disk: a RocksDB checkpoint at ``path`` (hard links to the
        immutable table files, so milliseconds and little space on the same file system). In memory: a
        directory ``path`` with an N-Quads dump of the store (:data:`DUMP_NAME`; O(store size) time
        and disk, streamed to the file, so the server's memory does not grow with it) and the list of
        its named graphs (the empty ones have no quad to dump), which :func:`ontology.store.open_store`
        loads into a memory store of the opening process."""
        if not self.snapshot_aware:
            raise NotImplementedError("a store opened read-only writes no checkpoints")
        with translated("cannot write a store checkpoint"):
            if self.path:
                self._s.backup(path)
                return path
            os.makedirs(path)
            names = "".join(f"{g.value}\n" for g in self._s.named_graphs() if isinstance(g, ox.NamedNode))
            write_atomic(os.path.join(path, GRAPHS_NAME), names.encode(), sync=False)
            self._s.dump(os.path.join(path, DUMP_NAME), format=ox.RdfFormat.N_QUADS)
            return path

    @classmethod
    def from_dump(cls, path: str, read_only: bool = False) -> OxigraphStore:
        """A memory store holding the checkpoint directory ``path`` of a memory store (:meth:`checkpoint`);
        ``read_only`` refuses writes. O(dump size) time, the store's size in memory."""
        store = cls(None)
        with translated(f"cannot load the store checkpoint {path}"):
            store._s.bulk_load(path=os.path.join(path, DUMP_NAME), format=ox.RdfFormat.N_QUADS)
            with open(os.path.join(path, GRAPHS_NAME), encoding="utf-8") as f:
                for line in f:
                    if line.strip():
                        store._s.add_graph(ox.NamedNode(line.strip()))
        if read_only:
            store.read_only, store.snapshot_aware, store.exclusive = True, False, False
        return store

    def graphs(self) -> list[str]:
        """See :meth:`Store.graphs`."""
        with translated():
            return sorted(g.value for g in self._s.named_graphs() if isinstance(g, ox.NamedNode))

    def dump(self, fmt: str = "trig") -> bytes:
        """See :meth:`Store.dump`."""
        if fmt not in ("trig", "nquads"):
            raise ValueError(f"unknown dump format {fmt!r}: trig or nquads")
        rdf_format = {"trig": ox.RdfFormat.TRIG, "nquads": ox.RdfFormat.N_QUADS}[fmt]
        with translated():
            return self._s.dump(format=rdf_format)

    def recover(self) -> None:
        """See :meth:`Store.recover`: RocksDB stops writing after an I/O error (a full disk) until it is
        reopened, so an on-disk store is reopened. A lookup still holding the old handle keeps its
        lock for a moment: tried for up to 10 s, then the store stays open read-only (queries answer,
        writes fail as a storage fault and the next recovery tries again)."""
        if not self.path or (self.read_only and not self._reopening):
            return
        if (reason := DataDir(self.path).write_probe(2**20)) is not None:  # reopening would fail: keep the handle
            raise StoreError(f"not reopened: {reason}")
        with translated(f"cannot reopen the store at {self.path}"):
            if hasattr(self, "_s"):
                del self._s  # the last reference here: RocksDB closes once no query holds it
            deadline = time.monotonic() + 10
            while True:
                try:
                    self._s = ox.Store(self.path)
                    self.read_only = self._reopening = False
                    break
                except OSError:
                    if time.monotonic() > deadline:
                        self._s = ox.Store.read_only(self.path)
                        self.read_only = self._reopening = True
                        raise
                    time.sleep(0.2)
            self.writes += 1

    def verify(self, sample: int = VERIFY_SAMPLE) -> list[str]:
        """See :meth:`Store.verify`: the table files found changed at opening (those read back by
        :func:`ontology.backends.table_sums.check_and_record`: new, changed, a sample, or all after an
        unclean shutdown), then the first ``sample`` quads
        read and decoded (blocks of files not recorded yet)."""
        found = [f"{d}: {REPAIR_HINT.format(path=self.path)}" for d in self.damaged]
        try:  # evaluated in Oxigraph: the index blocks of the sample read, its terms' strings decoded
            with translated():
                list(self._s.query("SELECT (COUNT(*) AS ?n) (SUM(STRLEN(STR(?s)) + STRLEN(STR(?o))) AS ?l) WHERE {"
                                   f" {{ SELECT * WHERE {{ GRAPH ?g {{ ?s ?p ?o }} }} LIMIT {int(sample)} }} }}"))
        except StoreError as exc:
            found.append(f"reading the store failed ({exc}): {REPAIR_HINT.format(path=self.path)}")
        return found

    def close(self) -> None:
        """Flush an on-disk store and release it; a checked store records the clean shutdown (its next
        start's check then reads only what changed, :func:`ontology.backends.table_sums.mark_clean`)."""
        if not hasattr(self, "_s"):
            return
        flushed = False
        try:
            if self.path and not self.read_only:
                with translated():
                    self._s.flush()
            flushed = True
        finally:  # released even when the flush fails (a read-only disk): what was committed is in RocksDB's log
            del self._s
        if flushed and self._checked and not self._reopening:
            mark_clean(self.path)  # type: ignore[arg-type]
