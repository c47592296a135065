"""Step 4 in a learner process (ingest.learner) leaves the store exactly as learning in the writer's
process does, through uploads, replaces, set-asides, deletes, recomputes and a killed learner; the
writer's process then runs no learn at all; the learner's protocol (missing versions, deltas,
forgotten tasks) changes nothing it should not."""

from __future__ import annotations

import os
import signal
import time
from pathlib import Path

import pytest
from rdflib import Graph, URIRef
from testdata import load

import ingest.pipeline as pipeline
from app.services.tasks import task_model
from ingest.jobs import JobQueue
from ingest.learner import Learned, LearnerProcess, LearnRequest, Missing, TaskLearner
from ingest.pipeline import Ingestor
from ingest.worker import WorkerPool
from ontology.arrays import ArrayStore
from ontology.store import open_store
from ontology.vocab import task_graph

GENERATED = URIRef("http://www.w3.org/ns/prov#generatedAtTime")


def _same_graphs(a, b) -> None:
    """Both stores hold the same graphs with the same triples, but for when each was ingested."""
    assert sorted(a.graphs()) == sorted(b.graphs())
    for g in a.graphs():
        x, y = Graph(), Graph()
        for src, dst in ((a.get_graph(g), x), (b.get_graph(g), y)):
            for t in src:
                if t[1] != GENERATED:
                    dst.add(t)
        assert len(x) == len(y) and x.isomorphic(y), g


def _kill(pid: int | None) -> None:
    assert pid is not None
    os.kill(pid, signal.SIGKILL)
    deadline = time.monotonic() + 10
    while time.monotonic() < deadline:
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            return
        time.sleep(0.05)


def test_a_learner_process_writes_what_a_learn_in_process_writes(tmp_path: Path, truth_files) -> None:
    docs = [load(p) for p in truth_files[:4]]
    here = Ingestor(open_store("memory"), ArrayStore(tmp_path / "here"))
    there = Ingestor(open_store("memory"), ArrayStore(tmp_path / "there"))
    there.use_learner_process()
    learner = there.learner
    assert isinstance(learner, LearnerProcess)
    a, b = "task_a", "task_b"
    steps = [
        lambda ing: ing.ingest_batch([(pipeline.prepare(d.model_copy(update={"task": (a, b)[k % 2]})), False)
                                      for k, d in enumerate(docs)]),
        lambda ing: ing.ingest(docs[1].model_copy(update={"task": a}), replace=True),  # moves b -> a
        lambda ing: ing.set_excluded(docs[0].demo_id, True),
        lambda ing: ing.delete(docs[2].demo_id),
        lambda ing: ing.recompute_task(a),
        "kill",  # the learner process dies: the next write starts a new one and sends it every version
        lambda ing: ing.ingest(docs[2].model_copy(update={"task": b})),
        lambda ing: ing.set_excluded(docs[0].demo_id, False),
        lambda ing: ing.delete(docs[3].demo_id),  # task b is left with one demonstration
        "restart",  # a new writer and learner on the same store: the stored versions go as segments JSON
        lambda ing: ing.ingest(docs[3].model_copy(update={"task": a})),
    ]
    try:
        for k, step in enumerate(steps):
            if step == "kill":
                _kill(learner.pid)
                continue
            if step == "restart":
                there.close_learner()
                there = Ingestor(there.store, there.arrays)
                there.use_learner_process()
                continue
            assert step(here) == step(there), k
            _same_graphs(here.store, there.store)
            for t in (a, b):
                assert task_model(here.store, t) == task_model(there.store, t), (k, t)
            assert sorted(here.arrays.keys()) == sorted(there.arrays.keys()), k
        assert learner.restarts == 1
        assert task_graph(a) in there.store.graphs()
    finally:
        there.close_learner()
    assert not isinstance(there.learner, LearnerProcess)


def test_with_a_learner_process_this_process_learns_nothing(tmp_path: Path, truth_files, monkeypatch) -> None:
    """The point of the process: the learn's Python work is not done under this process's
    interpreter lock. A learn here is made to fail; the uploads through the learner process do not."""
    def no_learning_here(*args, **kwargs):
        raise AssertionError("learned in the writer's process")

    monkeypatch.setattr(pipeline, "learn_variants", no_learning_here)
    docs = [load(p) for p in truth_files[:2]]
    local = Ingestor(open_store("memory"), ArrayStore(tmp_path / "local"))
    with pytest.raises(AssertionError, match="writer's process"):
        local.ingest(docs[0])
    ing = Ingestor(open_store("memory"), ArrayStore(tmp_path / "arrays"))
    ing.use_learner_process()
    try:
        assert all(ing.ingest(d).created for d in docs)
        assert ing.delete(docs[0].demo_id)
        assert task_model(ing.store, docs[1].task) is not None
    finally:
        ing.close_learner()


def _rebuild(arrays, task, demos, **kwargs):
    if any(v.hash == "bad" for v in demos):
        raise ValueError("cannot learn this")
    return sorted(v.hash for v in demos)


class _V:
    def __init__(self, digest: str):
        self.hash = digest


def test_the_learner_asks_for_what_it_lacks_and_changes_nothing_then(tmp_path: Path) -> None:
    learner = TaskLearner(_rebuild, lambda arrays, did, digest, text, **kw: _V(digest), ArrayStore(tmp_path), cache_tasks=2)
    one = {"d1": _V("h1")}
    assert isinstance(learner.learn(LearnRequest("t", [("d1", "h1")], versions=one)), Learned)
    # held now: only the new one is sent; another hash of a held id is missing, not taken
    two = learner.learn(LearnRequest("t", [("d1", "h1"), ("d2", "h2")], versions={"d2": _V("h2")}))
    assert isinstance(two, Learned) and two.update == ["h1", "h2"]
    assert learner.learn(LearnRequest("t", [("d1", "h9"), ("d2", "h2")])) == Missing(["d1"])
    # a learn that fails keeps the versions it had
    with pytest.raises(ValueError):
        learner.learn(LearnRequest("t", [("d1", "h1"), ("d3", "bad")], versions={"d3": _V("bad")}))
    assert learner.learn(LearnRequest("t", [("d1", "h1"), ("d2", "h2")])).update == ["h1", "h2"]
    # a third task pushes out the least recently learned: it asks again
    for task in ("u", "v"):
        learner.learn(LearnRequest(task, [("x", "hx")], versions={"x": _V("hx")}))
    assert learner.tasks == 2
    assert learner.learn(LearnRequest("t", [("d1", "h1")])) == Missing(["d1"])


def test_the_worker_pool_starts_and_ends_its_learner_process(tmp_path: Path) -> None:
    ing = Ingestor(open_store("memory"), ArrayStore(tmp_path / "arrays"))
    pool = WorkerPool(JobQueue(str(tmp_path / "jobs.sqlite")), ing, processes=1).start()
    try:
        assert isinstance(ing.learner, LearnerProcess)
        learner = ing.learner
        deadline = time.monotonic() + 60
        while learner.pid is None and time.monotonic() < deadline:
            time.sleep(0.05)
        pid = learner.pid
        assert pid is not None
    finally:
        pool.stop()
    assert not isinstance(ing.learner, LearnerProcess)
    with pytest.raises(ProcessLookupError):
        for _ in range(100):
            os.kill(pid, 0)
            time.sleep(0.05)
    assert WorkerPool(JobQueue(str(tmp_path / "jobs2.sqlite")), ing, processes=0).start().ingestor.learner is not learner


def _no_load(*args, **kwargs):
    return None


def _slow_rebuild(arrays, task, demos, **kwargs):
    if task == "slow":
        time.sleep(60)
    return len(demos)


def test_a_learner_process_that_dies_during_a_learn_is_replaced(tmp_path: Path) -> None:
    """The learn in hand fails with BrokenProcessPool (the writer then sends everything to a new
    learner, ``Ingestor._learned``); the next learn starts the new child, which holds nothing."""
    from concurrent.futures.process import BrokenProcessPool

    learner = LearnerProcess(_slow_rebuild, _no_load, ArrayStore(tmp_path))
    try:
        fast = LearnRequest("fast", [("d1", "h1")], versions={"d1": _V("h1")})
        assert learner.submit(fast).result(60).update == 1
        pending = learner.submit(LearnRequest("slow", [("d1", "h1")], versions={"d1": _V("h1")}))
        time.sleep(0.5)
        _kill(learner.pid)
        with pytest.raises(BrokenProcessPool):
            pending.result(60)
        assert learner.submit(LearnRequest("fast", [("d1", "h1")])).result(60) == Missing(["d1"])
        assert learner.restarts == 1
    finally:
        learner.close()
