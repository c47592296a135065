"""Where a write's step 4 runs: the task learner, in the writer's process or in a process of its own.

Learning a task (:func:`ingest.pipeline.rebuild_task`: the skill library, the task model, the staged
primitive arrays and the task graph's triples) is Python work that grows with the task's
demonstrations, even with the running sums of :class:`~ingest.taskgraph.statistics.TaskStatistics`.
In the web process it holds the interpreter lock against the requests (issue 14: ``py-spy --gil``
during ``bench/bench_soak.py`` found the writer thread in the learn for most of its share of the lock).
:class:`LearnerProcess` runs the same :class:`TaskLearner` in a child process instead, so the writer
thread waits for it on a pipe with the lock released.

The learner keeps what a task's learns share: each demonstration's version (as the writer last sent
it), the task's statistics and the triples it last returned. So a write sends only the new versions
and the task's index ((demo id, content hash) of each demonstration); the learner answers
:class:`Missing` for a version it does not hold (a new or restarted learner, a task it forgot), and
the writer sends those (the stored ones as their segments JSON: the learner rebuilds them, reading
their paths from the array store itself). The triples come back as a delta against the ones the
writer holds, when the writer holds the learner's last answer (``base``), else whole. Every path gives
the result of a learn from scratch (``tests/ingest/test_learner.py``).
"""

from __future__ import annotations

import dataclasses
import gc
import itertools
import multiprocessing
import os
import threading
import uuid
from collections.abc import Callable, Mapping
from concurrent.futures import Future, ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from dataclasses import KW_ONLY, dataclass, field
from typing import Any

from ingest.lru import Lru
from ingest.rdf import TaskTriples, TriplesDelta
from ingest.taskgraph.statistics import TaskStatistics
from ontology.arrays import ArrayStore
from ontology.processes import called_now, writer_helper_start

__all__ = ["LearnRequest", "Learned", "LearnerProcess", "Missing", "TaskLearner"]

#: ``rebuild(arrays, task, demos, *, tol, min_support, min_node_support, excluded, statistics, staged)``
#: -> a ``TaskUpdate`` (:func:`ingest.pipeline.rebuild_task`; given, not imported: the pipeline uses this module).
Rebuild = Callable[..., Any]
#: ``load(arrays, demo_id, digest, segments_json, tol)`` -> a ``DemoVersion`` (:func:`ingest.pipeline.stored_demo_version`).
Load = Callable[..., Any]


@dataclass
class LearnRequest:
    """One task to learn, as the writer asks for it.

    Attributes
    ----------
    task : str
        The task.
    index : list of (str, str)
        (demo id, content hash) of every demonstration the task has once the write commits, in id order.
    versions : dict of str to DemoVersion
        The versions the learner may not hold (the batch's new ones; those it answered missing).
    stored : dict of str to (str, str)
        Demo id -> (content hash, segments JSON) as stored, of those it answered missing and the
        writer does not hold: the learner rebuilds their versions (``load``).
    excluded : frozenset of str
        The demo ids set aside (see :func:`ingest.pipeline.learn_task`).
    settings : dict
        ``tol``, ``min_support`` and ``min_node_support`` of the learn.
    base : str or None
        The token of the learner's answer whose triples the writer holds for the task (its last
        commit); None: the writer holds none, the triples come back whole.
    fresh : bool
        Learn from scratch: the task's statistics are dropped first (``Ingestor.recompute_task``).
    """

    task: str
    index: list[tuple[str, str]]
    _: KW_ONLY
    versions: dict[str, Any] = field(default_factory=dict)
    stored: dict[str, tuple[str, str]] = field(default_factory=dict)
    excluded: frozenset[str] = frozenset()
    settings: dict[str, float] = field(default_factory=dict)
    base: str | None = None
    fresh: bool = False


@dataclass
class Missing:
    """The learner's answer when it holds no version of these demo ids (in the request's order)."""

    ids: list[str]


@dataclass
class Learned:
    """The learner's answer: the task's update (``ingest.pipeline.TaskUpdate``) and a token for it.

    Attributes
    ----------
    update : TaskUpdate
        With its triples whole, or None in its ``triples`` when ``delta`` is given; ``demos`` empty
        (the writer has the index).
    delta : TriplesDelta or None
        The triples against those of the request's ``base``.
    token : str
        Names this answer: the next request's ``base`` once the writer committed it.
    """

    update: Any
    delta: TriplesDelta | None
    token: str

    def resolve(self, held: TaskTriples | None, index: list[tuple[str, str]]) -> Any:
        """The update with its triples whole: ``held`` (the base's triples) with the delta applied.

        Parameters
        ----------
        held : TaskTriples or None
            The triples of the request's ``base`` (needed when a delta came).
        index : list of (str, str)
            The request's index: the update's ``demos``.

        Returns
        -------
        TaskUpdate
            A copy of :attr:`update`.
        """
        triples = self.update.triples
        if self.delta is not None:
            if held is None:
                raise ValueError("a delta came for triples the writer does not hold")
            triples = held.apply(self.delta)
        return dataclasses.replace(self.update, triples=triples, demos=dict(index))


@dataclass
class _TaskState:
    versions: dict[str, Any] = field(default_factory=dict)  # demo id -> DemoVersion
    statistics: TaskStatistics = field(default_factory=TaskStatistics)
    token: str | None = None  # of the last answer
    triples: TaskTriples | None = None  # the last answer's, kept only when the writer asks for deltas


class TaskLearner:
    """Learns tasks for one writer, keeping each task's versions, statistics and last triples.

    Parameters
    ----------
    rebuild : callable
        :func:`ingest.pipeline.rebuild_task`.
    load : callable
        :func:`ingest.pipeline.stored_demo_version`.
    arrays : ArrayStore
        Where the primitive arrays are staged (the writer promotes them after its commit), and the
        stored demonstrations' paths are read.
    cache_tasks : int, optional
        Tasks kept; the least recently learned is forgotten first (its next learn answers
        :class:`Missing` and starts its statistics over: the same result, more work).
    deltas : bool, optional
        Keep each task's last triples and answer a request whose ``base`` names them with a delta
        (what crosses a process boundary); False: the triples always come whole (in-process, free).

    Examples
    --------
    >>> import tempfile
    >>> def rebuild(arrays, task, demos, **kw): return f"{task}: {len(demos)}"
    >>> def load(arrays, demo_id, digest, text, **kw): return _Version(digest)
    >>> learner = TaskLearner(rebuild, load, ArrayStore(tempfile.mkdtemp()))
    >>> learner.learn(LearnRequest("t", [("d1", "h1")]))
    Missing(ids=['d1'])
    >>> learner.learn(LearnRequest("t", [("d1", "h1")], versions={"d1": _Version("h1")})).update
    't: 1'
    >>> learner.learn(LearnRequest("t", [("d1", "h1"), ("d2", "h2")], stored={"d2": ("h2", "{...}")})).update
    't: 2'
    """

    def __init__(self, rebuild: Rebuild, load: Load, arrays: ArrayStore, cache_tasks: int = 64,
                 deltas: bool = False):
        self.rebuild = rebuild
        self.load = load
        self.deltas = deltas
        self.arrays = arrays
        self.cache_tasks = max(1, cache_tasks)
        self._tasks: Lru = Lru(self.cache_tasks)  # task -> _TaskState
        self.learns = 0  #: learns answered in the learner process (``_learn_in_child``)
        self._tokens = (f"{uuid.uuid4().hex}-{n}" for n in itertools.count())  # never another learner's

    @property
    def tasks(self) -> int:
        """How many tasks are kept."""
        return len(self._tasks)

    def submit(self, req: LearnRequest) -> Future[Missing | Learned]:
        """:meth:`learn`, done now (the same call as :meth:`LearnerProcess.submit`).

        Returns
        -------
        Future
            Done: the answer, or what the learn raised.
        """
        return called_now(self.learn, req)

    def learn(self, req: LearnRequest) -> Missing | Learned:
        """Learn ``req.task`` from the versions of ``req.index``.

        Parameters
        ----------
        req : LearnRequest
            The request.

        Returns
        -------
        Missing or Learned
            Missing: the ids of ``req.index`` whose version (at that hash) is neither held nor given;
            nothing changed. Learned: the update, with a delta when ``req.base`` is the last answer's token.

        Notes
        -----
        O(m) dictionary look-ups for m demonstrations, plus the learn (:func:`ingest.pipeline.learn_task`).
        """
        state = self._tasks.get(req.task) or _TaskState()
        self._tasks[req.task] = state  # the least recently learned task goes past the bound
        if req.fresh:
            state.statistics = TaskStatistics()
        demos: dict[str, Any] = {}
        missing = []
        for did, digest in req.index:
            v = req.versions.get(did) or state.versions.get(did)
            if (v is None or v.hash != digest) and req.stored.get(did, ("",))[0] == digest:
                v = self.load(self.arrays, did, digest, req.stored[did][1],
                              **{k: x for k, x in req.settings.items() if k == "tol"})
            if v is None or v.hash != digest:
                missing.append(did)
            else:
                demos[did] = v
        if missing:
            return Missing(missing)
        if not demos:
            del self._tasks[req.task]  # the task goes away
        update = self.rebuild(self.arrays, req.task, list(demos.values()), excluded=req.excluded,
                              statistics=state.statistics, staged=True, **req.settings)
        state.versions = demos  # only once learned: a failed learn leaves the state as it was
        delta = None
        if self.deltas and isinstance(getattr(update, "triples", None), TaskTriples):
            if req.base is not None and req.base == state.token and state.triples is not None:
                delta = update.triples.delta(state.triples)
            state.triples = update.triples
        state.token = next(self._tokens)
        if delta is not None:
            update = dataclasses.replace(update, triples=None, demos={})
        return Learned(update, delta, state.token)



@dataclass(frozen=True)
class _Version:
    """A stand-in demonstration version for the examples: only the hash is looked at here."""

    hash: str


# -- the learner process -----------------------------------------------------------------------

_CHILD: TaskLearner | None = None


def _start_child(parent: int, nice: int, rebuild: Rebuild, load: Load, arrays_root: str, cache_tasks: int) -> None:
    """What the learner process runs first: the helper set-up, its name, the writer's niceness."""
    global _CHILD
    writer_helper_start(parent, nice, "taskkb-learner")
    _CHILD = TaskLearner(rebuild, load, ArrayStore(arrays_root), cache_tasks, deltas=True)


#: Every this many learns the learner process collects its garbage cycles in full (between them the
#: collector does not walk what it holds: ``gc.freeze``).
FULL_COLLECTION_EVERY = 64


def _learn_in_child(req: LearnRequest) -> Missing | Learned:
    assert _CHILD is not None, "the learner process was not started by _start_child"
    reply = _CHILD.learn(req)
    # What the learner holds is long-lived and, unpickled, many young containers: left to the cyclic
    # collector, its passes over them made each learn slower as the task grew. Frozen,
    # the collector walks only what each learn allocates; the periodic full pass bounds what a
    # frozen garbage cycle can keep.
    _CHILD.learns += 1
    if _CHILD.learns % FULL_COLLECTION_EVERY == 0:
        gc.unfreeze()
        gc.collect()
    gc.freeze()
    return reply


def _ready() -> bool:
    return _CHILD is not None


class LearnerProcess:
    """A :class:`TaskLearner` in a child process (``spawn``ed, at the writer's niceness, named
    ``taskkb-learner``), with the same :meth:`learn`.

    Parameters
    ----------
    rebuild, load : callable
        :func:`ingest.pipeline.rebuild_task`, :func:`ingest.pipeline.stored_demo_version` (module-level
        functions: they are sent by name).
    arrays : ArrayStore
        The writer's array store; the child opens its own on the same directory.
    cache_tasks : int, optional
        See :class:`TaskLearner`.
    nice : int, optional
        The child's scheduling niceness (:func:`ontology.processes.lower_thread_priority`).

    Notes
    -----
    A child that dies is replaced at the next :meth:`submit`, which the new child answers
    :class:`Missing` for every demonstration (the writer sends them again). Thread-safe (the
    ingestor calls it under its write lock anyway).
    """

    def __init__(self, rebuild: Rebuild, load: Load, arrays: ArrayStore, cache_tasks: int = 64, nice: int = 0):
        self._args = (os.getpid(), nice, rebuild, load, str(arrays.root), cache_tasks)
        self._lock = threading.Lock()
        self._pool: ProcessPoolExecutor | None = None
        self.restarts = 0  #: children replaced after they died
        self._pool = self._new_pool()

    def _new_pool(self) -> ProcessPoolExecutor:
        # spawn, not fork: the parent holds store handles and threads a fork would copy
        pool = ProcessPoolExecutor(1, mp_context=multiprocessing.get_context("spawn"),
                                   initializer=_start_child, initargs=self._args)
        pool.submit(_ready)  # the process starts and imports now, not at the first write
        return pool

    @property
    def pid(self) -> int | None:
        """The child's process id, once it runs."""
        procs: Mapping[int, Any] = getattr(self._pool, "_processes", None) or {}
        return next(iter(procs), None)

    def submit(self, req: LearnRequest) -> Future[Missing | Learned]:
        """:meth:`TaskLearner.learn` in the child, started: the caller does other work meanwhile.

        Returns
        -------
        Future
            Its answer, or what the learn raised in the child; ``BrokenProcessPool`` when the child
            died (the next call starts a new one).
        """
        with self._lock:
            if self._pool is None:
                raise RuntimeError("the learner process was closed")
            try:
                return self._pool.submit(_learn_in_child, req)
            except BrokenProcessPool:  # the child died since the last learn
                self._pool.shutdown(wait=False, cancel_futures=True)
                self._pool = self._new_pool()
                self.restarts += 1
                return self._pool.submit(_learn_in_child, req)

    def close(self) -> None:
        """End the child."""
        with self._lock:
            if self._pool is not None:
                self._pool.shutdown(wait=True, cancel_futures=True)
                self._pool = None
