"""Ingest or delete demonstrations end to end (paper sections III.B and III.C).

``prepare`` (CPU-heavy, runs in a worker process): validate, segment tracks (``ingest.parser.segmentation``),
extract the per-occurrence wrist paths in object frames. ``Ingestor.ingest_batch`` (the single
writer): put the raw paths in the array store, recompute the skill library and task model of each
affected task from every demonstration of the task, and write the batch's demonstration graphs and
the task graphs in ONE ``store.put_graphs`` call, so the store holds the old state or the new one,
never half. ``ingest_prepared`` / ``ingest`` are batches of one; the worker coalesces the jobs that
are ready into one batch, so n demonstrations cost O(n^2 / batch size) task recomputes, not O(n^2).

Idempotent: a demonstration whose content hash is already in the store is not written again, which
is what makes re-running a job after a crash harmless. Everything needed to recompute a task lives
in the store: each demonstration graph keeps its segments (``tkb:segmentsJson``) and the array store
its occurrences' raw wrist paths (``demo/<id>/<content hash>/<occurrence>``); the in-process cache of each
demonstration's facts (keyed by content hash) only saves reading and re-deriving them.
"""

from __future__ import annotations

import threading
from collections.abc import Collection
from dataclasses import dataclass, field

import numpy as np

from ingest.formats import DEFAULT_MAX_BYTES, Segments, Tracks, content_hash, parse_bytes
from ingest.jobs import Conflict
from ingest.rdf import (
    demo_array_key,
    demo_arrays,
    demo_triples,
    demo_version_arrays,
    primitive_array_key,
    task_arrays,
    task_iri,
    task_name,
    task_triples,
)
from ingest.semantic.occurrences import extract_occurrences
from ingest.semantic.pairs import DEFAULT_TOL, find_pairs
from ingest.semantic.skill_library import DemoFacts, SkillLibrary, skill_library
from ingest.semantic.trajectories import N_SAMPLES, RawTrajectory, occurrence_trajectories, resample
from ingest.taskgraph.model import learn
from ontology.arrays import ArrayStore
from ontology.store import Store
from ontology.vocab import demo_graph, task_graph
from queries import loader


@dataclass
class IngestResult:
    demo_id: str
    task: str
    created: bool  # False when the identical demonstration was already in the store


@dataclass
class Prepared:
    """A validated demonstration ready to be written (picklable: crosses the process pool)."""

    segments: Segments
    source_format: str
    content_hash: str
    trajectories: dict[str, RawTrajectory] = field(default_factory=dict)
    rate: float | None = None

    @property
    def demo_id(self) -> str:
        return self.segments.demo_id

    @property
    def task(self) -> str:
        return self.segments.task


def prepare(doc: Tracks | Segments) -> Prepared:
    """Segments (segmented from tracks if need be) and raw occurrence trajectories. O(frames)."""
    digest = content_hash(doc)
    if isinstance(doc, Segments):
        return Prepared(doc, "segments/1", digest)
    from ingest.parser.segmentation import segment  # the parser's step: only tracks need it

    segs = segment(doc)
    return Prepared(segs, "tracks/1", digest, occurrence_trajectories(doc, extract_occurrences(segs)), doc.fps)


def prepare_bytes(payload: bytes, filename: str = "", max_bytes: int = DEFAULT_MAX_BYTES) -> Prepared:
    """``prepare`` of raw upload bytes (the process-pool entry point)."""
    return prepare(parse_bytes(payload, filename=filename, max_bytes=max_bytes))


def demo_facts(segments: Segments, raw: dict[str, tuple[np.ndarray, np.ndarray]], tol: float = DEFAULT_TOL) -> DemoFacts:
    """One demonstration's occurrences, pairs and resampled paths (``raw``: occurrence id -> (t, xyz))."""
    occs = extract_occurrences(segments)
    paths = {}
    for oid, (t, xyz) in raw.items():
        r = resample(t, xyz, N_SAMPLES)
        if r is not None:
            paths[oid] = r
    return DemoFacts(segments.demo_id, segments.task, occs, find_pairs(occs, tol=tol),
                     segments.object_catalogue(), paths)


_FEW = 16  # cache misses read one by one up to this many, else with one task query


@dataclass
class _Cached:
    hash: str
    segments: Segments
    facts: DemoFacts


class Ingestor:
    """The single writer of demonstrations into the store and array store."""

    def __init__(self, store: Store, arrays: ArrayStore, *, tol: float = DEFAULT_TOL, min_support: float = 1.0):
        self.store = store
        self.arrays = arrays
        self.tol = tol
        self.min_support = min_support
        self._cache: dict[str, _Cached] = {}
        self._lock = threading.RLock()

    # -- reads of the store ----------------------------------------------------------------

    def record(self, demo_id: str) -> dict[str, str] | None:
        """``{"hash", "task", "format"}`` of a stored demonstration, or None."""
        rows = loader.run(self.store, "demo_record", demo_id=demo_id).rows
        if not rows:
            return None
        r = rows[0]
        return {"hash": str(r["hash"]), "task": task_name(str(r["t"])), "format": str(r["format"])}

    def _records(self, demo_ids: Collection[str]) -> dict[str, dict[str, str] | None]:
        """:meth:`record` of several demonstrations: one query for all of them past a few."""
        if len(demo_ids) <= _FEW:
            return {did: self.record(did) for did in demo_ids}
        out: dict[str, dict[str, str] | None] = dict.fromkeys(demo_ids)
        for r in loader.run(self.store, "demo_records").rows:
            did = str(r["demo_id"])
            if did in out:
                out[did] = {"hash": str(r["hash"]), "task": task_name(str(r["t"])), "format": str(r["format"])}
        return out

    def _task_facts(self, task: str, exclude: Collection[str] = ()) -> list[_Cached]:
        """The cached facts of every stored demonstration of ``task`` but ``exclude``, in id order.

        One cheap query for (demo id, hash); segments JSON and arrays are read only for demonstrations
        missing from the in-process cache (or cached under another hash). O(n) rows plus O(m) reads
        for m misses: one per-demo query each for a few, one task query for many (a new process)."""
        rows = [(str(r["demo_id"]), str(r["hash"])) for r in loader.run(self.store, "task_demos", t=task_iri(task)).rows]
        rows = [(did, digest) for did, digest in rows if did not in exclude]
        missing = [did for did, digest in rows if (c := self._cache.get(did)) is None or c.hash != digest]
        if missing:
            segments: dict[str, tuple[str, str]] = {}
            if len(missing) > _FEW:
                for r in loader.run(self.store, "task_segments", t=task_iri(task)).rows:
                    segments[str(r["demo_id"])] = (str(r["hash"]), str(r["segments"]))
            else:
                for did in missing:
                    for r in loader.run(self.store, "demo_segments", demo_id=did).rows:
                        segments[did] = (str(r["hash"]), str(r["segments"]))
            for did in missing:
                if did not in segments:
                    continue  # deleted between the two reads (only the writer deletes: not in practice)
                digest, text = segments[did]
                segs = Segments.model_validate_json(text)
                raw = {}
                for key in self.arrays.keys(demo_version_arrays(did, digest)):
                    arr, meta = self.arrays.get(key)
                    raw[str(meta.get("occurrence", key.rsplit("/", 1)[1]))] = (arr[:, 0], arr[:, 1:4])
                self._cache[did] = _Cached(digest, segs, demo_facts(segs, raw, self.tol))
        return [c for did, digest in rows if (c := self._cache.get(did)) is not None and c.hash == digest]

    # -- building ---------------------------------------------------------------------------

    def _library(self, task: str, demos: list[_Cached]) -> tuple[SkillLibrary, dict]:
        demos = sorted(demos, key=lambda c: c.segments.demo_id)
        lib = skill_library(task, [c.facts for c in demos])
        # learn pairs occurrences with the default tolerance: reuse ours only when it is the same
        facts = [(c.facts.occurrences, c.facts.pairs) for c in demos] if self.tol == DEFAULT_TOL else None
        model = learn([c.segments for c in demos], min_support=self.min_support, facts=facts).to_json()
        return lib, model

    def _task_arrays(self, lib: SkillLibrary) -> set[str]:
        keys = set()
        for p in lib.primitives.values():
            if p.mean_path is not None and p.std_path is not None:
                key = primitive_array_key(lib.task, p.name)
                self.arrays.put(key, np.stack([p.mean_path, p.std_path]),
                                {"primitive": p.name, "task": lib.task, "samples": N_SAMPLES, "occurrences": p.paths,
                                 "layout": "[mean, std] x samples x (x, y, z)", "frame": p.object})
                keys.add(key)
        return keys

    def _drop_stale(self, task: str, keep: set[str]) -> None:
        for key in self.arrays.keys(task_arrays(task)):
            if key not in keep:
                self.arrays.delete_prefix(key)  # component-wise: this key only

    # -- writes -----------------------------------------------------------------------------

    def ingest(self, doc: Tracks | Segments, replace: bool = False) -> IngestResult:
        """Validate-and-write one demonstration (see :meth:`ingest_batch`)."""
        return self.ingest_prepared(prepare(doc), replace=replace)

    def ingest_prepared(self, p: Prepared, replace: bool = False) -> IngestResult:
        """Write one prepared demonstration and recompute its task: a batch of one.

        Same content already stored -> nothing written, ``created`` False. Same id with different
        content -> :class:`ingest.jobs.Conflict` unless ``replace``.
        """
        (out,) = self.ingest_batch([(p, replace)])
        if isinstance(out, Exception):
            raise out
        return out

    def ingest_batch(self, items: list[tuple[Prepared, bool]]) -> list[IngestResult | Exception]:
        """Write several prepared demonstrations (each with its ``replace`` flag) in ONE store transaction.

        Each item means what it would mean alone, applied in order: content identical to what the
        demo id holds (in the store, or after an earlier item of the batch) -> ``created`` False;
        other content under a taken id -> a :class:`ingest.jobs.Conflict` in that item's slot unless
        replace (the other items are written). Then the arrays of the demonstrations written, and ONE
        ``store.put_graphs`` with every demo graph and one recomputed task graph per affected task
        (the tasks of the items, and the old task of a demonstration a replace moved), so the store
        holds all of the batch or none of it. A store failure raises (nothing of the batch in the
        store, the cache unchanged). O(b + sum over affected tasks of their demonstrations) for b
        items, instead of O(b * n) one by one.
        """
        with self._lock:
            out: list[IngestResult | Exception] = []
            # demo id -> its record once the items so far apply (first: the store's)
            now = self._records({p.demo_id for p, _ in items})
            written: dict[str, tuple[Prepared, _Cached]] = {}  # demo id -> its last new content
            touched: set[str] = set()
            for p, replace in items:
                did = p.demo_id
                cur = now[did]
                if cur is not None and cur["hash"] == p.content_hash:
                    out.append(IngestResult(did, p.task, created=False))
                    continue
                if cur is not None and not replace:
                    out.append(Conflict(did, cur["hash"], p.content_hash))
                    continue
                try:
                    raw = {oid: (tr.t, tr.xyz) for oid, tr in p.trajectories.items()}
                    mine = _Cached(p.content_hash, p.segments, demo_facts(p.segments, raw, self.tol))
                except Exception as exc:  # noqa: BLE001 - this item fails, the batch goes on
                    out.append(exc)
                    continue
                if cur is not None:
                    touched.add(cur["task"])  # a replace may move the demonstration to another task
                now[did] = {"hash": p.content_hash, "task": p.task, "format": p.source_format}
                written[did] = (p, mine)
                touched.add(p.task)
                out.append(IngestResult(did, p.task, created=True))
            if not written:
                return out
            for did, (p, _) in written.items():  # arrays before the RDF that references them
                for oid, tr in p.trajectories.items():
                    self.arrays.put(demo_array_key(did, p.content_hash, oid), tr.as_array(),
                                    {"demo_id": did, "occurrence": oid, "hand": tr.hand, "frame": tr.object,
                                     "keypoint": "wrist", "layout": "frames x (t, x, y, z)", "rate": p.rate})
            graphs = {
                demo_graph(did): demo_triples(p.segments, p.source_format, p.content_hash, mine.facts.occurrences,
                                              mine.facts.pairs, p.trajectories, p.rate)
                for did, (p, mine) in written.items()
            }
            delete: list[str] = []
            keep: dict[str, set[str]] = {}
            for task in sorted(touched):
                demos = self._task_facts(task, exclude=written.keys())
                demos += [mine for p, mine in written.values() if p.task == task]
                keep[task] = set()
                if demos:
                    lib, model = self._library(task, demos)
                    keep[task] = self._task_arrays(lib)
                    graphs[task_graph(task)] = task_triples(lib, model)
                else:  # a replace moved the task's last demonstration away
                    delete.append(task_graph(task))
            self.store.put_graphs(graphs, delete=delete)
            for did, (p, mine) in written.items():
                self._cache[did] = mine
                current = demo_version_arrays(did, p.content_hash)
                for key in self.arrays.keys(demo_arrays(did)):  # the replaced content's arrays
                    if not key.startswith(current + "/"):
                        self.arrays.delete(key)
            for task, k in keep.items():
                self._drop_stale(task, k)
            return out

    def delete(self, demo_id: str) -> bool:
        """Remove a demonstration's graph and arrays and recompute its task; False if unknown."""
        with self._lock:
            old = self.record(demo_id)
            if old is None:
                return False
            task = old["task"]
            rest = self._task_facts(task, exclude={demo_id})
            keep: set[str] = set()
            if rest:
                lib, model = self._library(task, rest)
                keep = self._task_arrays(lib)
                self.store.put_graphs({task_graph(task): task_triples(lib, model)}, delete=[demo_graph(demo_id)])
            else:
                self.store.put_graphs({}, delete=[demo_graph(demo_id), task_graph(task)])
            self._cache.pop(demo_id, None)
            self.arrays.delete_prefix(demo_arrays(demo_id))
            self._drop_stale(task, keep)
            return True

    def recompute_task(self, task: str) -> None:
        """Rebuild a task's graph from its demonstrations in the store (drop it when there are none)."""
        with self._lock:
            demos = self._task_facts(task)
            if not demos:
                self.store.put_graphs({}, delete=[task_graph(task)])
                self._drop_stale(task, set())
                return
            lib, model = self._library(task, demos)
            keep = self._task_arrays(lib)
            self.store.put_graphs({task_graph(task): task_triples(lib, model)})
            self._drop_stale(task, keep)
