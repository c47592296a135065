"""Batched writes: a batch means what its items mean one by one, and it is written all or nothing."""

from __future__ import annotations

import copy
import json
from pathlib import Path

import numpy as np
import pytest
from testdata import load

from app.services.skills import assistive_for
from app.services.tasks import list_tasks
from ingest.jobs import Conflict, JobQueue
from ingest.pipeline import Ingestor, IngestResult, Prepared, prepare
from ingest.worker import WorkerPool
from ontology.arrays import ArrayStore
from ontology.store import StoreError, open_store
from ontology.vocab import demo_graph, task_graph


def _outcome(r: IngestResult | Exception) -> tuple:
    if isinstance(r, Conflict):
        return ("conflict", r.demo_id, r.existing_hash, r.new_hash)
    if isinstance(r, Exception):
        return ("error", type(r).__name__, str(r))
    return ("ok", r.demo_id, r.task, r.created)


def _one_by_one(ing: Ingestor, items: list[tuple[Prepared, bool]]) -> list[tuple]:
    out = []
    for p, replace in items:
        try:
            out.append(_outcome(ing.ingest_prepared(p, replace=replace)))
        except Exception as exc:  # noqa: BLE001 - compared with the batch's slot
            out.append(_outcome(exc))
    return out


_AT = "<http://www.w3.org/ns/prov#generatedAtTime>"


def _quads(store) -> set[str]:
    """The store's quads, each demonstration's ingest time (its commit's, which differs between runs) cut off."""
    return {q.split(_AT)[0] + _AT if _AT in q else q for q in store.dump("nquads").decode().splitlines()}


def _ingest_times(store) -> list[str]:
    return [q.split(_AT)[1].split('"')[1] for q in store.dump("nquads").decode().splitlines() if _AT in q]


def _arrays(arrays: ArrayStore) -> dict[str, np.ndarray]:
    return {key: arrays.get(key)[0] for key in arrays.keys("demo") + arrays.keys("task")}


def test_batch_equals_one_by_one(tmp_path: Path, variant, tracks_files):
    a, b, c = (variant(f"batch-{x}", s) for x, s in (("a", 1.0), ("b", 1.05), ("c", 0.95)))
    a2, b2 = variant("batch-a", 1.1), variant("batch-b", 0.9)
    moved = variant("batch-c", 0.95, task="other_task")
    tracks = prepare(load(tracks_files[0]))
    first = [(prepare(a), False)]  # in the store before the batch
    batch = [
        (prepare(a), False),  # identical to the store's: not created
        (prepare(a2), False),  # other content under a stored id: conflict
        (prepare(b), False),  # new
        (prepare(b), False),  # identical to an earlier item of the batch: not created
        (prepare(b2), False),  # other content than the earlier item: conflict
        (prepare(b2), True),  # ... unless replace
        (prepare(c), False),
        (prepare(moved), True),  # moves c to another task: both tasks recomputed
        (tracks, False),  # with trajectories: arrays
        (prepare(a2), True),
    ]
    runs = {}
    for mode in ("single", "batch"):
        (tmp_path / mode).mkdir()
        store = open_store(str(tmp_path / mode / "store"))
        arrays = ArrayStore(str(tmp_path / mode / "arrays"))
        ing = Ingestor(store, arrays)
        assert _one_by_one(ing, first) == [("ok", "batch-a", "ikea_lack", True)]
        got = _one_by_one(ing, batch) if mode == "single" else [_outcome(r) for r in ing.ingest_batch(batch)]
        runs[mode] = (got, _quads(store), _arrays(arrays), assistive_for(store, "screw_table_leg1").model_dump(),
                      _ingest_times(store))
        store.close()
    single, batched = runs["single"], runs["batch"]
    assert batched[0] == single[0]
    assert [o[0] for o in single[0]] == ["ok", "conflict", "ok", "ok", "conflict", "ok", "ok", "ok", "ok", "ok"]
    assert [o[3] for o in single[0] if o[0] == "ok"] == [False, True, False, True, True, True, True, True]
    assert batched[1] == single[1]  # the same quads: demo graphs and recomputed task graphs
    assert batched[2].keys() == single[2].keys() and all(np.array_equal(batched[2][key], v, equal_nan=True)
                                                         for key, v in single[2].items())
    assert batched[3] == single[3]
    # every demonstration graph says when it was written: one time for the batch's one transaction,
    # one per commit one by one
    assert len(batched[4]) == len(single[4]) == 4 and len(set(batched[4])) == 1 and len(set(single[4])) == 4
    store = open_store(str(tmp_path / "batch" / "store"))
    try:
        tasks = {t.task: t.demonstrations for t in list_tasks(store)}
        assert tasks == {"ikea_lack": 3, "other_task": 1}  # a, b, the tracks demo; c moved
        assert demo_graph("batch-c") in store.graphs() and task_graph("other_task") in store.graphs()
    finally:
        store.close()


def test_a_failed_store_write_writes_nothing_of_the_batch(tmp_path: Path, variant):
    path = str(tmp_path / "store")
    arrays = ArrayStore(str(tmp_path / "arrays"))
    store = open_store(path)
    Ingestor(store, arrays).ingest(variant("atom-a"))
    before = _quads(store)
    store.close()
    items = [(prepare(variant("atom-b", 1.05)), False), (prepare(variant("atom-a", 1.1)), True)]
    ro = open_store(path, read_only=True)  # every write fails, after the batch is built
    try:
        ing = Ingestor(ro, arrays)
        with pytest.raises(StoreError):
            ing.ingest_batch(items)
        assert _quads(ro) == before  # no demo graph of the batch, the task graph as it was
        assert ing.record("atom-b") is None
        with pytest.raises(StoreError):  # the same ingestor retries: the failure left no cached state behind
            ing.ingest_batch(items)
    finally:
        ro.close()
    store = open_store(path)
    try:
        out = Ingestor(store, arrays).ingest_batch(items)
        assert [_outcome(r) for r in out] == [("ok", "atom-b", "ikea_lack", True), ("ok", "atom-a", "ikea_lack", True)]
        assert list_tasks(store)[0].demonstrations == 2
    finally:
        store.close()


def test_fresh_process_recomputes_many_demos_from_the_store(tmp_path: Path, variant):
    """More cache misses than are read one by one: the segments come from one task query."""
    path = str(tmp_path / "store")
    arrays = ArrayStore(str(tmp_path / "arrays"))
    store = open_store(path)
    docs = [variant(f"many-{i:02d}", 0.9 + 0.01 * i) for i in range(24)]
    out = Ingestor(store, arrays).ingest_batch([(prepare(d), False) for d in docs])
    assert all(isinstance(r, IngestResult) and r.created for r in out)
    ref = store.get_graph(task_graph("ikea_lack"))
    store.put_graphs({}, delete=[task_graph("ikea_lack")])
    fresh = Ingestor(store, arrays)
    fresh.recompute_task("ikea_lack")
    assert ref.isomorphic(store.get_graph(task_graph("ikea_lack")))
    # the fresh ingestor's cache now serves the next write: one more demo changes the count by one
    assert fresh.ingest(variant("many-new", 1.2)).created
    assert list_tasks(store)[0].demonstrations == 25
    store.close()


def test_pool_coalesces_queued_jobs(tmp_path: Path, ingestor, store, variant):
    q = JobQueue(str(tmp_path / "jobs.sqlite"))
    docs = [json.loads(variant(f"pool-{i:02d}", 0.9 + 0.01 * i).model_dump_json()) for i in range(20)]
    jobs = [q.submit(json.dumps(d).encode()) for d in docs]
    changed = copy.deepcopy(docs[3])
    changed["segments"][2]["end"] += 0.01
    jobs.append(q.submit(json.dumps(changed).encode(), replace=True))
    pool = WorkerPool(q, ingestor, processes=0).start()  # every job is ready at once: one batch
    try:
        assert pool.drain(120)
    finally:
        pool.stop()
    final = [q.get(j.job) for j in jobs]
    assert [j.state for j in final] == ["done"] * len(jobs), [j.error for j in final]
    assert [j.completions for j in final] == [1] * len(jobs)
    assert [j.attempts for j in final] == [1] * len(jobs)
    assert ingestor.record("pool-03")["hash"] == final[-1].content_hash  # the replace, applied after the first
    assert list_tasks(store)[0].demonstrations == 20


def test_a_failed_replace_keeps_the_old_arrays(tmp_path: Path, tracks_files):
    """A replace whose store write fails loses nothing: the arrays the old RDF references are still there."""
    from ingest.formats import parse_file
    from queries import loader

    path = str(tmp_path / "store")
    arrays = ArrayStore(str(tmp_path / "arrays"))
    first, second = parse_file(str(tracks_files[0])), parse_file(str(tracks_files[1]))
    store = open_store(path)
    Ingestor(store, arrays).ingest(first)
    store.close()
    replacement = prepare(second.model_copy(update={"demo_id": first.demo_id}))
    assert replacement.content_hash != prepare(first).content_hash and replacement.trajectories

    def referenced(s) -> set[str]:
        q = "SELECT ?id WHERE { GRAPH ?g { ?t <https://taskkb.org/ont/taskkb#arrayId> ?id } }"
        return {str(r["id"]) for r in s.query(q).rows if str(r["id"]).startswith("demo/")}

    def primitives() -> dict[str, tuple[list, dict]]:
        return {k: (arrays.get(k)[0].tolist(), arrays.get(k)[1]) for k in arrays.keys("task")}

    ro = open_store(path, read_only=True)
    try:
        old_refs = referenced(ro)
        old_primitives = primitives()
        assert old_refs and old_primitives
        with pytest.raises(StoreError):
            Ingestor(ro, arrays).ingest_batch([(replacement, True)])
        assert referenced(ro) == old_refs
        assert all(arrays.has(key) for key in old_refs)  # the old content's arrays survived
        assert primitives() == old_primitives  # and the primitives' trajectories the old RDF describes
    finally:
        ro.close()
    store = open_store(path)
    try:
        Ingestor(store, arrays).ingest_batch([(replacement, True)])
        new_refs = referenced(store)
        assert new_refs and new_refs.isdisjoint(old_refs)
        assert set(arrays.keys(f"demo/{first.demo_id}")) == new_refs  # the replaced arrays are gone
        assert primitives() != old_primitives  # the new content's trajectories, promoted after the commit
        assert loader.run(store, "demo_record", demo_id=first.demo_id).rows
    finally:
        store.close()
