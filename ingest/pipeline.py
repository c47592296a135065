"""Ingest or delete demonstrations end to end, as named steps (paper sections III.B and III.C).

One batch of uploads goes through these steps, each a function of its own:

1. validate: ``ingest.formats.parse_bytes`` (upload bytes -> ``Tracks`` | ``Segments``);
2. parse: :func:`ingest.prepare.prepare` (re-exported here) segments tracks (``ingest.parser.segmentation``) and cuts each occurrence's
   wrist path in its object's frame -> :class:`Prepared` (CPU-heavy: runs in a worker process);
3. semantic facts: :func:`plan_batch` applies the items in order against the stored records
   (unchanged, conflict or new content) and derives each new content's occurrences, pairs and
   resampled paths (:func:`new_demo_version`, :func:`demo_facts`);
4. learn task: :func:`learn_task` recomputes the skill library and task model of each affected task
   from every demonstration of the task (:func:`rebuild_task`);
5. write arrays: :func:`write_demo_arrays` (the raw paths) and :func:`write_primitive_arrays` (the
   representative trajectories), before the RDF that references them;
6. write graphs: the batch's demonstration graphs (:func:`new_demo_ntriples`, stamped with the commit's
   time as ``prov:generatedAtTime``: when each was ingested) and task graphs
   (:func:`task_graph_writes`) in ONE ``store.put_graphs``, so the store holds the old state or the
   new one, never half; only once that has committed are the cache updated and the arrays no graph
   references any more dropped (:func:`drop_replaced_demo_arrays`, :func:`drop_stale_primitive_arrays`).

:class:`Ingestor` is the single writer and keeps only what needs state: the store, the array store,
the in-process cache and the lock. ``Ingestor.ingest_prepared`` / ``ingest`` are batches of one;
``delete`` and ``recompute_task`` run steps 4 to 6. The worker coalesces the jobs that are ready
into one batch, so n demonstrations cost O(n^2 / batch size) task recomputes, not O(n^2).

Idempotent: a demonstration whose content hash is already in the store is not written again, which
is what makes re-running a job after a crash harmless. Everything needed to recompute a task lives
in the store: each demonstration graph keeps its segments (``tkb:segmentsJson``) and the array store
its occurrences' raw wrist paths (``demo/<id>/<content hash>/<occurrence>``); the in-process cache of
each demonstration's facts (keyed by content hash) only saves reading and re-deriving them.
"""

from __future__ import annotations

import dataclasses
import functools
import json
import logging
import threading
from collections.abc import Collection, Iterable, Mapping
from concurrent.futures import Future, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, field
from datetime import UTC, datetime
from typing import Any, TypedDict

import numpy as np
from rdflib import Graph, URIRef

from ingest.formats import Segments, Tracks
from ingest.jobs import Conflict
from ingest.learner import Learned, LearnerProcess, LearnRequest, Missing, TaskLearner
from ingest.lru import Lru
from ingest.prepare import Prepared, prepare
from ingest.rdf import (
    TaskTriples,
    demo_array_key,
    demo_array_prefix,
    demo_ntriples,
    demo_version_array_prefix,
    graph_of_triples,
    primitive_array_key,
    task_array_prefix,
    task_iri,
    task_name,
    task_triple_parts,
)
from ingest.semantic.occurrences import extract_occurrences
from ingest.semantic.pairs import DEFAULT_TOL, find_pairs
from ingest.semantic.skill_library import DemoFacts, SkillLibrary, skill_library
from ingest.semantic.trajectories import N_SAMPLES, resample
from ingest.taskgraph.model import DEFAULT_MIN_NODE_SUPPORT
from ingest.taskgraph.statistics import TaskStatistics
from ingest.taskgraph.variants import learn_variants
from ontology.arrays import ArrayStore
from ontology.ntriples import NTriples
from ontology.store import GraphPatch, Store
from ontology.vocab import demo_graph, task_graph
from queries import loader

log = logging.getLogger("taskkb.ingest")

#: An occurrence's raw wrist path: (t (n,) seconds, xyz (n, 3) metres, NaN where lost).
RawPath = tuple[np.ndarray, np.ndarray]


@dataclass
class IngestResult:
    """What writing one demonstration did.

    Attributes
    ----------
    demo_id : str
        The demonstration's id.
    task : str
        Its task.
    created : bool
        False when the identical demonstration was already in the store (nothing written).
    """

    demo_id: str
    task: str
    created: bool


class DemoRecord(TypedDict):
    """What the store says about one demonstration: content hash, task name, source format."""

    hash: str
    task: str
    format: str


@dataclass(frozen=True)
class DemoVersion:
    """One content of a demonstration, as a task recompute needs it (what the cache holds).

    Attributes
    ----------
    hash : str
        The content hash.
    segments : Segments
        The demonstration's segments.
    facts : DemoFacts
        Its occurrences, pairs and resampled paths (:func:`demo_facts`).
    """

    hash: str
    segments: Segments
    facts: DemoFacts


@dataclass(frozen=True)
class NewDemo:
    """A demonstration a batch writes: the prepared upload and the version derived from it."""

    prepared: Prepared
    version: DemoVersion

    @property
    def demo_id(self) -> str:
        """The demonstration's id."""
        return self.prepared.demo_id


@dataclass
class BatchPlan:
    """What a batch means once its items are applied in order (see :func:`plan_batch`).

    Attributes
    ----------
    outcomes : list of IngestResult or Exception
        One per item, in item order: its result, or the error (a :class:`ingest.jobs.Conflict`, or
        what deriving its facts raised) that keeps it from being written.
    written : dict of str to NewDemo
        Demo id -> the last new content the batch gives it, in first-written order.
    tasks : set of str
        The tasks to recompute: those of the written items, and the old task of a demonstration a
        replace moved to another task.
    """

    outcomes: list[IngestResult | Exception] = field(default_factory=list)
    written: dict[str, NewDemo] = field(default_factory=dict)
    tasks: set[str] = field(default_factory=set)

    def versions_of(self, task: str) -> list[DemoVersion]:
        """The new versions the batch writes into ``task``, in ``written`` order."""
        return [w.version for w in self.written.values() if w.prepared.task == task]


@dataclass
class TaskUpdate:
    """A task's recomputed state (see :func:`rebuild_task`).

    Attributes
    ----------
    task : str
        The task name.
    triples : TaskTriples or None
        Its new task graph's triples (:func:`ingest.rdf.task_triple_parts`); None when no
        demonstration is left (the graph is dropped).
    array_keys : set of str
        The primitive array keys the new graph references (every other key of the task is stale).
    demos : dict of str to str
        Demo id -> content hash of every demonstration the task has once the write commits.
    excluded : list of str
        The demo ids the new task model lists as set aside (its ``excluded``).
    token : str
        The learner's name for these triples (:class:`ingest.learner.Learned`): the next learn's base.
    """

    task: str
    triples: TaskTriples | None
    array_keys: set[str]
    demos: dict[str, str] = dataclasses.field(default_factory=dict, compare=False)
    excluded: list[str] = dataclasses.field(default_factory=list, compare=False)
    token: str = dataclasses.field(default="", compare=False)

    @functools.cached_property
    def graph(self) -> Graph | None:
        """The new task graph as an rdflib Graph (None: dropped), built once when asked for."""
        return None if self.triples is None else graph_of_triples(self.triples.all())


# -- step 3: semantic facts --------------------------------------------------------------------

def demo_facts(segments: Segments, raw: Mapping[str, RawPath], tol: float = DEFAULT_TOL) -> DemoFacts:
    """One demonstration's occurrences, cooperative pairs and resampled paths.

    Parameters
    ----------
    segments : Segments
        The demonstration.
    raw : mapping of str to (ndarray, ndarray)
        Occurrence id -> raw wrist path ``(t, xyz)``; occurrences with fewer than two tracked
        frames get no resampled path.
    tol : float, optional
        Time tolerance (s) of the pairing rule (``ingest.semantic.pairs.find_pairs``).

    Returns
    -------
    DemoFacts
        What the demonstration contributes to its task's skill library.

    Notes
    -----
    O(segments log segments + total path length).
    """
    occs = extract_occurrences(segments)
    paths = {}
    for oid, (t, xyz) in raw.items():
        r = resample(t, xyz, N_SAMPLES)
        if r is not None:
            paths[oid] = r
    return DemoFacts(segments.demo_id, segments.task, occs, find_pairs(occs, tol=tol),
                     segments.object_catalogue(), paths)


def new_demo_version(p: Prepared, tol: float = DEFAULT_TOL) -> DemoVersion:
    """The :class:`DemoVersion` of a prepared upload (its facts from its own trajectories).

    Parameters
    ----------
    p : Prepared
        The upload.
    tol : float, optional
        Pairing tolerance, see :func:`demo_facts`.

    Returns
    -------
    DemoVersion
        Its hash, segments and facts.
    """
    raw = {oid: (tr.t, tr.xyz) for oid, tr in p.trajectories.items()}
    return DemoVersion(p.content_hash, p.segments, demo_facts(p.segments, raw, tol))


def read_demo_paths(arrays: ArrayStore, demo_id: str, digest: str) -> dict[str, RawPath]:
    """The raw wrist paths :func:`write_demo_arrays` stored for one content of a demonstration.

    Parameters
    ----------
    arrays : ArrayStore
        The array store.
    demo_id, digest : str
        The demonstration and its content hash.

    Returns
    -------
    dict of str to (ndarray, ndarray)
        Occurrence id -> ``(t, xyz)``; empty for a ``segments/1`` demonstration.
    """
    raw = {}
    for key in arrays.keys(demo_version_array_prefix(demo_id, digest)):
        arr, meta = arrays.get(key)
        raw[str(meta.get("occurrence", key.rsplit("/", 1)[1]))] = (arr[:, 0], arr[:, 1:4])
    return raw


def stored_demo_version(arrays: ArrayStore, demo_id: str, digest: str, segments_json: str,
                        tol: float = DEFAULT_TOL) -> DemoVersion:
    """Rebuild a stored demonstration's :class:`DemoVersion` from its segments JSON and its arrays.

    Parameters
    ----------
    arrays : ArrayStore
        The array store holding the demonstration's raw paths.
    demo_id, digest : str
        The demonstration and its content hash (as the store records them).
    segments_json : str
        Its ``tkb:segmentsJson``.
    tol : float, optional
        Pairing tolerance, see :func:`demo_facts`.

    Returns
    -------
    DemoVersion
        The same version :func:`new_demo_version` gave when it was written.
    """
    segs = Segments.model_validate_json(segments_json)
    return DemoVersion(digest, segs, demo_facts(segs, read_demo_paths(arrays, demo_id, digest), tol))


def plan_batch(items: Iterable[tuple[Prepared, bool]], stored: Mapping[str, DemoRecord | None],
               tol: float = DEFAULT_TOL) -> BatchPlan:
    """Apply a batch's items in order to the stored records, deriving the facts of the new content.

    Each item means what it would mean alone after the items before it: content identical to what
    its demo id holds -> ``created`` False; other content under a taken id -> a
    :class:`ingest.jobs.Conflict` unless its replace flag is set; an item whose facts cannot be
    derived gets the exception in its slot (the other items go on). Writes nothing.

    Parameters
    ----------
    items : iterable of (Prepared, bool)
        The uploads, each with its replace flag.
    stored : mapping of str to DemoRecord or None
        Demo id -> the store's record (None: unknown), for every demo id of the items. Not modified.
    tol : float, optional
        Pairing tolerance, see :func:`demo_facts`.

    Returns
    -------
    BatchPlan
        The outcome of each item, the new content to write and the tasks to recompute.

    Notes
    -----
    O(b) for b items, plus :func:`demo_facts` of each new content.
    """
    plan = BatchPlan()
    current = dict(stored)  # demo id -> its record once the items so far apply
    for p, replace in items:
        did = p.demo_id
        cur = current.get(did)
        if cur is not None and cur["hash"] == p.content_hash and not p.reparse:
            plan.outcomes.append(IngestResult(did, p.task, created=False))
            continue
        if cur is not None and not replace:
            plan.outcomes.append(Conflict(did, cur["hash"], p.content_hash))
            continue
        try:
            version = new_demo_version(p, tol)
        except Exception as exc:  # noqa: BLE001 - this item fails, the batch goes on
            plan.outcomes.append(exc)
            continue
        if cur is not None:
            plan.tasks.add(cur["task"])  # a replace may move the demonstration to another task
        current[did] = {"hash": p.content_hash, "task": p.task, "format": p.source_format}
        plan.written[did] = NewDemo(p, version)
        plan.tasks.add(p.task)
        plan.outcomes.append(IngestResult(did, p.task, created=True))
    return plan


# -- step 4: learn task ------------------------------------------------------------------------

def learn_task(task: str, demos: Collection[DemoVersion], *, tol: float = DEFAULT_TOL,
               min_support: float = 1.0, min_node_support: float = DEFAULT_MIN_NODE_SUPPORT,
               excluded: Collection[str] = (), statistics: TaskStatistics | None = None,
               ) -> tuple[SkillLibrary, dict[str, Any]]:
    """Learn a task's skill library and task model from all of its demonstrations.

    Parameters
    ----------
    task : str
        The task name.
    demos : collection of DemoVersion
        Every demonstration of the task (non-empty; any order: they are taken in id order).
    tol : float, optional
        The pairing tolerance the facts were derived with; the task model reuses them only when it
        is the default one (``learn`` pairs with the default).
    min_support : float, optional
        Fraction of the demonstrations a precedence must hold in (``ingest.taskgraph.model.learn``).
    min_node_support : float, optional
        Nodes in fewer than this fraction of a variant's demonstrations are reported, not planned.
    excluded : collection of str, optional
        Demo ids set aside (``PATCH /demonstrations/{id}``): left out of the skill library and the
        model, and listed in the model's ``excluded``; ignored when it would leave nothing.
    statistics : TaskStatistics, optional
        The task's statistics from its earlier learns (incremental learning, the same result);
        None: learn from scratch.

    Returns
    -------
    tuple of (SkillLibrary, dict)
        The skill library, and the task model as JSON (``ingest.taskgraph.variants.learn_variants``:
        the primary variant's ``TaskModel.to_json()`` with every variant listed).

    Raises
    ------
    ValueError
        ``demos`` is empty.

    Notes
    -----
    O(n log n) in the task's occurrences, plus the task-graph learning.
    """
    ordered = sorted(demos, key=lambda v: v.segments.demo_id)
    kept = [v for v in ordered if v.segments.demo_id not in excluded]
    set_aside = sorted(v.segments.demo_id for v in ordered if v.segments.demo_id in excluded) if kept else []
    ordered = kept or ordered
    library = skill_library(task, [v.facts for v in ordered],
                            statistics=statistics.library() if statistics is not None else None)
    facts = [(v.facts.occurrences, v.facts.pairs) for v in ordered] if tol == DEFAULT_TOL else None
    model = learn_variants([v.segments for v in ordered], min_support=min_support, facts=facts,
                           min_node_support=min_node_support,
                           statistics=statistics if facts is not None else None)
    model["excluded"] = set_aside
    return library, model


def rebuild_task(arrays: ArrayStore, task: str, demos: Collection[DemoVersion], *, tol: float = DEFAULT_TOL,
                 min_support: float = 1.0, min_node_support: float = DEFAULT_MIN_NODE_SUPPORT,
                 excluded: Collection[str] = (), statistics: TaskStatistics | None = None,
                 staged: bool = False) -> TaskUpdate:
    """Learn a task (:func:`learn_task`), write its primitive arrays and build its new graph.

    Parameters
    ----------
    arrays : ArrayStore
        Where the primitives' representative trajectories go.
    task : str
        The task name.
    demos : collection of DemoVersion
        Every demonstration the task has once the write commits; empty: the task goes away.
    tol, min_support, min_node_support : float, optional
        See :func:`learn_task`.
    excluded : collection of str, optional
        Demo ids set aside, see :func:`learn_task`.
    statistics : TaskStatistics, optional
        See :func:`learn_task`.
    staged : bool, optional
        Stage the primitive arrays (see :func:`write_primitive_arrays`) for the caller to promote
        after its store commit.

    Returns
    -------
    TaskUpdate
        The task graph to write (None: drop it) and the primitive array keys it references.
    """
    if not demos:
        return TaskUpdate(task, None, set())
    library, model = learn_task(task, demos, tol=tol, min_support=min_support, min_node_support=min_node_support,
                                excluded=excluded, statistics=statistics)
    keys = write_primitive_arrays(arrays, library, staged=staged)
    return TaskUpdate(task, task_triple_parts(library, model), keys,
                      {v.segments.demo_id: v.hash for v in demos}, list(model["excluded"]))


# -- step 5: write arrays ----------------------------------------------------------------------

def _demo_array_items(p: Prepared) -> list[tuple[str, np.ndarray, dict[str, Any]]]:
    return [(demo_array_key(p.demo_id, p.content_hash, oid), tr.as_array(),
             {"demo_id": p.demo_id, "occurrence": oid, "hand": tr.hand, "frame": tr.object,
              "keypoint": "wrist", "layout": "frames x (t, x, y, z)", "rate": p.rate})
            for oid, tr in p.trajectories.items()]


def write_demo_arrays(arrays: ArrayStore, *prepared: Prepared) -> list[str]:
    """Put prepared demonstrations' raw wrist paths in the array store, under their content hashes.

    Each demonstration's paths are one group (:meth:`ontology.arrays.ArrayStore.put_group`): one
    durable file per demonstration, not one per occurrence. A replace writes beside the old
    content's arrays (see :func:`drop_replaced_demo_arrays`).

    Parameters
    ----------
    arrays : ArrayStore
        The array store.
    *prepared : Prepared
        The demonstrations (``segments/1`` ones have no paths and write nothing).

    Returns
    -------
    list of str
        The keys written (one per occurrence with a trajectory).

    Notes
    -----
    O(total frames), one fsync per demonstration with paths plus one per directory.
    """
    groups = [(demo_version_array_prefix(p.demo_id, p.content_hash), items)
              for p in prepared if (items := _demo_array_items(p))]
    arrays.put_groups(groups)
    return [key for _, items in groups for key, _, _ in items]


def write_primitive_arrays(arrays: ArrayStore, library: SkillLibrary, staged: bool = False) -> set[str]:
    """Put each primitive's representative trajectory (mean and std path) in the array store.

    Parameters
    ----------
    arrays : ArrayStore
        The array store.
    library : SkillLibrary
        The task's skill library.
    staged : bool, optional
        Stage the task's group (``ArrayStore.put_group(staged=True)``): reads see the old values
        until the writer promotes it after its store commit, or discards it when the commit fails.

    Returns
    -------
    set of str
        The keys written (primitives without a representative trajectory have none).
    """
    items = [(primitive_array_key(library.task, p.name), np.stack([p.mean_path, p.std_path]),
              {"primitive": p.name, "task": library.task, "samples": N_SAMPLES, "occurrences": p.paths,
               "layout": "[mean, std] x samples x (x, y, z)", "frame": p.object})
             for p in library.primitives.values() if p.mean_path is not None and p.std_path is not None]
    # one file for the task's primitives; unchanged: not rewritten. The stale ones stay until the
    # store commit (drop_stale_primitive_arrays), so a failed commit leaves no reference dangling.
    new = {key for key, _, _ in items}
    stale = [(key, *arrays.get(key)) for key in arrays.keys(task_array_prefix(library.task)) if key not in new]
    arrays.put_group(task_array_prefix(library.task), items + stale, staged=staged)
    return new


def drop_replaced_demo_arrays(arrays: ArrayStore, demo_id: str, digest: str) -> None:
    """Delete a demonstration's arrays of every content but ``digest`` (after the store commit).

    Parameters
    ----------
    arrays : ArrayStore
        The array store.
    demo_id : str
        The demonstration.
    digest : str
        The content hash the store now holds for it.
    """
    current = demo_version_array_prefix(demo_id, digest)
    versions = {key.rsplit("/", 1)[0] for key in arrays.keys(demo_array_prefix(demo_id))}
    for prefix in sorted(versions - {current}):
        arrays.delete_prefix(prefix)  # a whole content: its group file at once


def drop_stale_primitive_arrays(arrays: ArrayStore, task: str, keep: Collection[str]) -> None:
    """Delete a task's primitive arrays that its graph no longer references (after the store commit).

    Parameters
    ----------
    arrays : ArrayStore
        The array store.
    task : str
        The task.
    keep : collection of str
        The keys the task graph references (:attr:`TaskUpdate.array_keys`).
    """
    arrays.delete_many([key for key in arrays.keys(task_array_prefix(task)) if key not in keep])


# -- step 6: write graphs ----------------------------------------------------------------------

def new_demo_ntriples(new: NewDemo, written_at: datetime | None = None) -> NTriples:
    """The named graph of a demonstration a batch writes, as the N-Triples text the store is sent
    (``ingest.rdf.demo_ntriples``).

    Parameters
    ----------
    new : NewDemo
        The prepared upload and its version (occurrences, pairs).
    written_at : datetime, optional
        The commit's time, recorded as the demonstration's ``prov:generatedAtTime`` (when ingested).

    Returns
    -------
    NTriples
        Its demonstration graph, referencing the array keys :func:`write_demo_arrays` writes.
    """
    p, facts = new.prepared, new.version.facts
    return demo_ntriples(p.segments, p.source_format, p.content_hash, facts.occurrences, facts.pairs,
                         p.trajectories, p.rate, written_at=written_at)


def new_demo_graph(new: NewDemo, written_at: datetime | None = None) -> Graph:
    """:func:`new_demo_ntriples` as an rdflib ``Graph`` (to read it in Python); the same parameters."""
    return new_demo_ntriples(new, written_at).graph()


def task_graph_writes(updates: Iterable[TaskUpdate]) -> tuple[dict[str, Graph], list[str]]:
    """The task graphs to put and those to delete, for ``Store.put_graphs``.

    Parameters
    ----------
    updates : iterable of TaskUpdate
        The recomputed tasks.

    Returns
    -------
    tuple of (dict of str to Graph, list of str)
        Task graph IRI -> new graph, in ``updates`` order; the IRIs of the tasks left without
        demonstrations.
    """
    graphs: dict[str, Graph] = {}
    delete: list[str] = []
    for u in updates:
        if u.graph is None:
            delete.append(task_graph(u.task))  # a replace or delete took the task's last demonstration
        else:
            graphs[task_graph(u.task)] = u.graph
    return graphs, delete


_ONE_BY_ONE_UP_TO = 16  # demonstrations read with a query each up to this many, else with one query for all

#: Demonstration versions the writer keeps in memory (the least recently used beyond are read from the store again).
DEFAULT_CACHE_DEMOS = 2000
#: Tasks whose last-written graph, statistics and demo index the writer keeps (others are read again).
DEFAULT_CACHE_TASKS = 64


@dataclass
class _Asked:
    """A learn started (:meth:`Ingestor._ask`): the request, its answer to come, the triples it is based on."""

    request: LearnRequest
    answer: Future[Missing | Learned]
    held: tuple[str, TaskTriples] | None


def _record(row: Mapping[str, Any]) -> DemoRecord:
    return {"hash": str(row["hash"]), "task": task_name(str(row["t"])), "format": str(row["format"])}


class Ingestor:
    """The single writer of demonstrations into the store and the array store.

    Parameters
    ----------
    store : Store
        The RDF store (named graphs).
    arrays : ArrayStore
        The array store beside it.
    tol : float, optional
        Pairing tolerance (s), see :func:`demo_facts`.
    min_support : float, optional
        Precedence support of the task model, see :func:`learn_task`.
    min_node_support : float, optional
        Rare-node threshold of the task model, see :func:`learn_task`.
    cache_demos, cache_tasks : int, optional
        Bounds of the in-process caches (settings ``writer_cache_demos``, ``writer_cache_tasks``): the
        demonstration versions kept, and the tasks whose last-written graph, learning statistics,
        demo index and set-aside list are kept. The least recently used go first and are read from
        the store again when needed: the results do not depend on the bounds, only the reads do.
        With a learner process (:meth:`use_learner_process`) the versions are kept there, for the
        ``cache_tasks`` tasks it learned last, and not here.

    Notes
    -----
    Thread-safe: every write holds one lock. Keeps an in-process cache of each demonstration's
    :class:`DemoVersion`, filled only with what the store holds (a failed write leaves it unchanged).
    """

    def __init__(self, store: Store, arrays: ArrayStore, *, tol: float = DEFAULT_TOL, min_support: float = 1.0,
                 min_node_support: float = DEFAULT_MIN_NODE_SUPPORT, cache_demos: int = DEFAULT_CACHE_DEMOS,
                 cache_tasks: int = DEFAULT_CACHE_TASKS):
        self.store = store
        self.arrays = arrays
        self.tol = tol
        self.min_support = min_support
        self.min_node_support = min_node_support
        self._cache: dict[str, DemoVersion] = Lru(cache_demos)  # demo id -> the version last read or written
        # task -> the triples of its graph as this writer last committed them, and the learner's token
        # for them: the next write of the task sends only what changed (a patch) instead of the whole graph
        self._written: dict[str, tuple[str, TaskTriples]] = Lru(cache_tasks)
        # step 4, with what the task's learns keep between writes (incremental learning, same result)
        self.cache_tasks = cache_tasks
        self.learner: TaskLearner | LearnerProcess = self._learner_here()
        # What this writer knows the store holds without asking it, valid while the store's handle
        # counts no write since this writer's last commit (an exclusive store: every write of the
        # store goes through that handle): task -> {demo id: hash}, task -> its model's excluded.
        self._known_at: int | None = None
        self._index: dict[str, dict[str, str]] = Lru(cache_tasks)
        self._aside: dict[str, set[str]] = Lru(cache_tasks)
        self._start: tuple[int, bool] = (0, False)
        self._lock = threading.RLock()

    def _begin(self) -> None:
        """At the start of each write (under the lock): the store's write count and whether this
        writer's knowledge of it holds, for :meth:`_commit`."""
        self._start = (self.store.writes, self._own_state())

    def _own_state(self) -> bool:
        """Whether the store holds exactly what this writer committed last (no other write since):
        then its task graphs, demo index and set-aside lists are known here and not read. Forgets
        them otherwise."""
        if self.store.exclusive and self._known_at is not None and self.store.writes == self._known_at:
            return True
        self._known_at = None
        self._index.clear()
        self._aside.clear()
        return False

    # -- reads of the store ----------------------------------------------------------------

    def record(self, demo_id: str) -> DemoRecord | None:
        """The store's record of a demonstration.

        Parameters
        ----------
        demo_id : str
            The demonstration.

        Returns
        -------
        DemoRecord or None
            ``{"hash", "task", "format"}``, or None when it is not in the store.

        Notes
        -----
        Asks the demonstration's own graph only (``dataset``), where the writer puts its record: the
        same answer in time independent of how many demonstrations the store holds (over the union,
        the store scanned every demonstration: 5-12 ms at 300).
        """
        rows = loader.run(self.store, "demo_record", demo_id=demo_id, dataset=[demo_graph(demo_id)]).rows
        return _record(rows[0]) if rows else None

    def records(self, demo_ids: Collection[str]) -> dict[str, DemoRecord | None]:
        """:meth:`record` of several demonstrations: one query for all of them past a few.

        Parameters
        ----------
        demo_ids : collection of str
            The demonstrations.

        Returns
        -------
        dict of str to DemoRecord or None
            Every id of ``demo_ids`` -> its record (None: not stored).
        """
        if len(demo_ids) <= _ONE_BY_ONE_UP_TO:
            return {did: self.record(did) for did in demo_ids}
        out: dict[str, DemoRecord | None] = dict.fromkeys(demo_ids)
        for r in loader.run(self.store, "demo_records").rows:
            did = str(r["demo_id"])
            if did in out:
                out[did] = _record(r)
        return out

    def _stored_index(self, task: str, exclude: Collection[str] = ()) -> list[tuple[str, str]]:
        """(demo id, content hash) of every stored demonstration of ``task`` but ``exclude``, in id order.

        Known here while no other writer wrote the store; else one cheap query (one row). O(n log n)."""
        if self._own_state() and task in self._index:
            rows = sorted(self._index[task].items())
        else:
            index = loader.run(self.store, "task_demo_index", t=task_iri(task)).rows
            lines = str(index[0]["index"]).split("\n") if index and "index" in index[0] else []
            rows = sorted(tuple(line.split(" ", 1)) for line in lines if line)  # (demo id, hash)
        return [(did, digest) for did, digest in rows if did not in exclude]

    def _stored_segments(self, task: str, ids: Collection[str]) -> dict[str, tuple[str, str]]:
        """The stored (content hash, segments JSON) of the demonstrations ``ids`` of ``task``: what a
        learner rebuilds their versions from (:func:`stored_demo_version`). O(m) rows: one per-demo
        query each for a few, one task query for many (a new learner)."""
        segments: dict[str, tuple[str, str]] = {}
        if len(ids) > _ONE_BY_ONE_UP_TO:
            for r in loader.run(self.store, "task_segments", t=task_iri(task)).rows:
                if (did := str(r["demo_id"])) in ids:
                    segments[did] = (str(r["hash"]), str(r["segments"]))
        else:
            for did in ids:
                for r in loader.run(self.store, "demo_segments", demo_id=did).rows:
                    segments[did] = (str(r["hash"]), str(r["segments"]))
        return segments

    # -- the steps that need the store -------------------------------------------------------

    def excluded(self, task: str) -> set[str]:
        """The demonstrations of ``task`` set aside (the stored task model's ``excluded``).

        Parameters
        ----------
        task : str
            The task.

        Returns
        -------
        set of str
            Demo ids; empty for an unknown task.
        """
        if self._own_state() and task in self._aside:
            return set(self._aside[task])
        rows = loader.run(self.store, "task_model", task=task).rows
        return set(json.loads(str(rows[0]["model"])).get("excluded", [])) if rows else set()

    def use_learner_process(self, nice: int = 0) -> None:
        """Learn in a child process from now on (:class:`ingest.learner.LearnerProcess`), at niceness
        ``nice``: the learn does not hold this process's interpreter lock. The results are the same."""
        self.close_learner()
        with self._lock:
            self.learner = LearnerProcess(rebuild_task, stored_demo_version, self.arrays, self.cache_tasks, nice)
            self._cache.clear()  # the learner process keeps the versions it is sent

    def close_learner(self) -> None:
        """End a learner process, if one runs (this process learns again)."""
        with self._lock:
            if isinstance(self.learner, LearnerProcess):
                self.learner.close()
                self.learner = self._learner_here()

    def _learner_here(self) -> TaskLearner:
        return TaskLearner(rebuild_task, stored_demo_version, self.arrays, self.cache_tasks)

    def _rebuild_task(self, task: str, exclude: Collection[str] = (), added: Collection[DemoVersion] = (),
                      excluded: Collection[str] | None = None, fresh: bool = False) -> TaskUpdate:
        """Steps 4 and 5 for one task, by the learner: its stored demonstrations but ``exclude``, plus
        ``added``; those set aside (``excluded``, by default as stored) stay out of the model."""
        return self._learned(self._ask(task, exclude, added, excluded, fresh))

    def _ask(self, task: str, exclude: Collection[str] = (), added: Collection[DemoVersion] = (),
             excluded: Collection[str] | None = None, fresh: bool = False) -> _Asked:
        """Start :meth:`_rebuild_task` in the learner; :meth:`_learned` takes its answer."""
        new = {v.segments.demo_id: v for v in added}
        index = sorted([*self._stored_index(task, exclude=exclude), *((did, v.hash) for did, v in new.items())])
        held = self._written.get(task)
        req = LearnRequest(task, index, versions=new,
                           excluded=frozenset(self.excluded(task) if excluded is None else excluded),
                           settings={"tol": self.tol, "min_support": self.min_support,
                                     "min_node_support": self.min_node_support},
                           base=None if held is None else held[0], fresh=fresh)
        return _Asked(req, self.learner.submit(req), held)

    def _learned(self, asked: _Asked) -> TaskUpdate:
        """The update :meth:`_ask` started, once the learner answers; the versions it lacks are sent."""
        req = asked.request
        try:
            reply = asked.answer.result()
        except BrokenProcessPool:  # the learner process died: a new one, which holds nothing
            log.warning("the learner process died; learning %r in a new one", req.task)
            reply = Missing([did for did, _ in req.index])
        if isinstance(reply, Missing):  # a learner that does not hold them (new, restarted, forgot)
            lacks = set(reply.ids)
            want = {did: digest for did, digest in req.index if did in lacks}
            cached = {did: c for did, digest in want.items() if (c := self._cache.get(did)) is not None
                      and c.hash == digest}
            # the others as stored: the learner rebuilds them (in its process, when it has one)
            stored = self._stored_segments(req.task, want.keys() - cached.keys())
            req = dataclasses.replace(req, versions={**req.versions, **cached}, stored=stored, fresh=False)
            reply = self.learner.submit(req).result()
            if isinstance(reply, Missing):  # gone or replaced between the two reads (another writer of a shared store)
                gone = set(reply.ids)
                req = dataclasses.replace(req, index=[r for r in req.index if r[0] not in gone])
                reply = self.learner.submit(req).result()
            if isinstance(reply, Missing):
                raise RuntimeError(f"the learner lacks {reply.ids[:3]} of task {req.task!r} though they were sent")
        held = asked.held
        update = reply.resolve(None if held is None else held[1], req.index)
        update.token = reply.token
        return update

    def set_excluded(self, demo_id: str, excluded: bool) -> DemoRecord | None:
        """Set a demonstration aside (or restore it) and recompute its task.

        Parameters
        ----------
        demo_id : str
            The demonstration.
        excluded : bool
            True: leave it out of its task's skill library and model; False: take it back.

        Returns
        -------
        DemoRecord or None
            Its record; None when it is not in the store (nothing changed).

        Raises
        ------
        ValueError
            Setting aside the last demonstration of its task that is not set aside (nothing changed).
        ontology.store.StoreError
            The store write failed (nothing changed).
        """
        with self._lock:
            self._begin()
            rec = self.record(demo_id)
            if rec is None:
                return None
            aside = self.excluded(rec["task"])
            aside = aside | {demo_id} if excluded else aside - {demo_id}
            ids = {str(r["demo_id"]) for r in loader.run(self.store, "task_demos", t=task_iri(rec["task"])).rows}
            if excluded and ids <= aside:
                raise ValueError(f"{demo_id!r} is the last demonstration of task {rec['task']!r} not set aside; "
                                 "restore another one first")
            self._commit([self._rebuild_task(rec["task"], excluded=aside)])
            return rec

    def _commit(self, updates: list[TaskUpdate], written: Collection[NewDemo] = (),
                deleted: Collection[str] = ()) -> None:
        """Step 6: ONE ``store.put_graphs``, then (only once it has committed) the cache and the arrays.

        Puts the graphs of ``written`` (each stamped with this commit's time, ``prov:generatedAtTime``)
        and the task graphs of ``updates``, deletes the graphs of the
        ``deleted`` demo ids and of the tasks left empty. A store failure raises before anything else
        changes: the cache and the arrays are as they were (the primitive arrays :func:`rebuild_task`
        staged are discarded; once the commit holds, they are promoted).
        """
        now = datetime.now(UTC)  # one time for the whole transaction: when these were ingested
        writes, known = self._start
        try:
            graphs: dict[str, Graph | NTriples] = {demo_graph(w.demo_id): new_demo_ntriples(w, now) for w in written}
            patches = {task_graph(u.task): self._patch(u) for u in updates if self._patchable(u)}
            task_graphs, empty_tasks = task_graph_writes(u for u in updates if task_graph(u.task) not in patches)
            graphs.update(task_graphs)
            wrote = bool(graphs or deleted or empty_tasks
                         or any(len(p.removed) or len(p.added) for p in patches.values()))
            self.store.put_graphs(graphs, delete=[*(demo_graph(did) for did in deleted), *empty_tasks],
                                  **({"patches": patches} if patches else {}))  # only patch_aware stores get them
        except BaseException:
            self._known_at = None  # a failed update may still have been applied: ask the store again
            for u in updates:  # the primitives' arrays stay as the graphs still describe them
                self.arrays.discard_group(task_array_prefix(u.task))
            raise
        for u in updates:
            if u.triples is None:
                self._written.pop(u.task, None)
            else:
                self._written[u.task] = (u.token, u.triples)
        if self.store.exclusive and self.store.writes == writes + wrote:
            # no other write since this operation read the store: what it wrote is what the store
            # holds for these tasks (and for the others, if they were known when it began)
            if not known:
                self._index.clear()
                self._aside.clear()
            self._known_at = self.store.writes
            for u in updates:
                self._index[u.task] = dict(u.demos)
                self._aside[u.task] = set(u.excluded)
        for w in written:
            if not isinstance(self.learner, LearnerProcess):  # which holds them itself: not twice in memory
                self._cache[w.demo_id] = w.version
            drop_replaced_demo_arrays(self.arrays, w.demo_id, w.version.hash)
        for did in deleted:
            self._cache.pop(did, None)
            self.arrays.delete_prefix(demo_array_prefix(did))
        for u in updates:
            self.arrays.promote_group(task_array_prefix(u.task))  # staged by rebuild_task
            drop_stale_primitive_arrays(self.arrays, u.task, u.array_keys)

    def _patchable(self, u: TaskUpdate) -> bool:
        """Whether a task graph can be written as a patch: the store takes patches, this writer
        wrote the graph last and the store still holds as many triples as it wrote (a graph
        dropped or edited behind the writer's back is rewritten whole)."""
        old = self._written.get(u.task)
        if u.triples is None or old is None or not self.store.patch_aware:
            return False
        if self._own_state():
            return True  # nothing but this writer's commits since it wrote ``old``
        rows = loader.run(self.store, "graph_size", g=URIRef(task_graph(u.task))).rows
        return bool(rows) and int(rows[0]["n"]) == len(old[1])

    def _patch(self, u: TaskUpdate) -> GraphPatch:
        """The triples of the task graph that go and those that come, against the last write."""
        old, new = self._written[u.task][1], u.triples
        assert new is not None
        removed, added = new.diff(old)  # only the link families that changed are expanded
        return GraphPatch(graph_of_triples(removed), graph_of_triples(added))

    # -- writes -----------------------------------------------------------------------------

    def ingest(self, doc: Tracks | Segments, replace: bool = False) -> IngestResult:
        """Prepare and write one demonstration (see :meth:`ingest_prepared`).

        Parameters
        ----------
        doc : Tracks or Segments
            A validated demonstration.
        replace : bool, optional
            Overwrite other content stored under its id.

        Returns
        -------
        IngestResult
            What was written.

        Raises
        ------
        ingest.jobs.Conflict
            Other content is stored under its id and ``replace`` is false.
        """
        return self.ingest_prepared(prepare(doc), replace=replace)

    def ingest_prepared(self, p: Prepared, replace: bool = False) -> IngestResult:
        """Write one prepared demonstration and recompute its task: a batch of one.

        Parameters
        ----------
        p : Prepared
            The demonstration.
        replace : bool, optional
            Overwrite other content stored under its id.

        Returns
        -------
        IngestResult
            ``created`` False when the same content was already stored (nothing written).

        Raises
        ------
        ingest.jobs.Conflict
            Other content is stored under its id and ``replace`` is false.
        Exception
            What deriving its facts or the store write raised.
        """
        (out,) = self.ingest_batch([(p, replace)])
        if isinstance(out, Exception):
            raise out
        return out

    def ingest_batch(self, items: list[tuple[Prepared, bool]]) -> list[IngestResult | Exception]:
        """Write several prepared demonstrations (each with its ``replace`` flag) in ONE store transaction.

        Each item means what it would mean alone, applied in order (:func:`plan_batch`). Then the
        arrays of the demonstrations written, one recomputed task per affected task (the tasks of
        the items, and the old task of a demonstration a replace moved), and ONE ``store.put_graphs``
        with every demo graph and task graph, so the store holds all of the batch or none of it.

        Parameters
        ----------
        items : list of (Prepared, bool)
            The demonstrations, each with its replace flag.

        Returns
        -------
        list of IngestResult or Exception
            One per item, in order: its result, or the error that kept it from being written (a
            :class:`ingest.jobs.Conflict`, a failure to derive its facts); the other items are written.

        Raises
        ------
        ontology.store.StoreError
            The store write failed: nothing of the batch is in the store, the cache is unchanged.

        Notes
        -----
        O(b + sum over affected tasks of their demonstrations) for b items, instead of O(b * n)
        one by one.
        """
        with self._lock:
            self._begin()
            plan = plan_batch(items, self.records({p.demo_id for p, _ in items}), self.tol)
            if plan.written:
                asked = [self._ask(task, exclude=plan.written.keys(), added=plan.versions_of(task))
                         for task in sorted(plan.tasks)]
                try:  # while a learner process learns: the arrays, before the RDF that references them
                    write_demo_arrays(self.arrays, *(w.prepared for w in plan.written.values()))
                    updates = [self._learned(a) for a in asked]
                except BaseException:
                    for a in asked:  # what the learns staged goes with them
                        wait([a.answer])
                        self.arrays.discard_group(task_array_prefix(a.request.task))
                    raise
                self._commit(updates, written=plan.written.values())
            return plan.outcomes

    def delete(self, demo_id: str) -> bool:
        """Remove a demonstration's graph and arrays and recompute its task.

        Parameters
        ----------
        demo_id : str
            The demonstration.

        Returns
        -------
        bool
            False when it is not in the store (nothing changed).

        Raises
        ------
        ontology.store.StoreError
            The store write failed (nothing changed).
        """
        with self._lock:
            self._begin()
            old = self.record(demo_id)
            if old is None:
                return False
            self._commit([self._rebuild_task(old["task"], exclude={demo_id})], deleted=[demo_id])
            return True

    def recompute_task(self, task: str) -> None:
        """Rebuild a task's graph and primitive arrays from its demonstrations in the store.

        Parameters
        ----------
        task : str
            The task; its graph is dropped when it has no demonstrations.

        Raises
        ------
        ontology.store.StoreError
            The store write failed (the old graph stays).
        """
        with self._lock:
            self._begin()
            self._written.pop(task, None)  # a recompute learns from scratch and rewrites the whole graph
            self._commit([self._rebuild_task(task, fresh=True)])
