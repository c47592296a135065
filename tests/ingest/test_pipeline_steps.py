"""The pipeline's named steps, each on its own: plain functions over plain data and an array store."""

from __future__ import annotations

import copy
import dataclasses
import random

import numpy as np
import pytest
from testdata import load

from ingest.jobs import Conflict
from ingest.pipeline import (
    IngestResult,
    NewDemo,
    TaskUpdate,
    drop_replaced_demo_arrays,
    drop_stale_primitive_arrays,
    learn_task,
    new_demo_graph,
    new_demo_version,
    plan_batch,
    prepare,
    read_demo_paths,
    rebuild_task,
    stored_demo_version,
    task_graph_writes,
    write_demo_arrays,
    write_primitive_arrays,
)
from ingest.rdf import demo_array_prefix, primitive_array_key, task_array_prefix, task_triples
from ontology.vocab import TKB, task_graph


def _record(p, task: str | None = None) -> dict[str, str]:
    return {"hash": p.content_hash, "task": task or p.task, "format": p.source_format}


def test_plan_batch_applies_items_in_order_and_writes_nothing(variant):
    a, a2, b = (prepare(variant(did, s)) for did, s in (("a", 1.0), ("a", 1.1), ("b", 1.0)))
    c, moved = prepare(variant("c", 0.95)), prepare(variant("c", 0.95, task="other_task"))
    stored = {"a": _record(a), "b": None, "c": _record(c)}
    before = copy.deepcopy(stored)
    plan = plan_batch([(a, False), (a2, False), (b, False), (b, False), (moved, True)], stored)
    assert stored == before  # the caller's records are not touched
    out = plan.outcomes
    assert out[0] == IngestResult("a", "ikea_lack", created=False)
    assert isinstance(out[1], Conflict) and (out[1].existing_hash, out[1].new_hash) == (a.content_hash, a2.content_hash)
    assert out[2] == IngestResult("b", "ikea_lack", created=True)
    assert out[3] == IngestResult("b", "ikea_lack", created=False)  # identical to the earlier item
    assert out[4] == IngestResult("c", "other_task", created=True)
    assert list(plan.written) == ["b", "c"]
    assert plan.tasks == {"ikea_lack", "other_task"}  # c's old task is recomputed too
    assert [v.hash for v in plan.versions_of("other_task")] == [moved.content_hash]
    assert plan_batch([(a2, True)], {"a": _record(a)}).written["a"].version.hash == a2.content_hash


def test_plan_batch_puts_a_facts_failure_in_its_slot(variant, monkeypatch):
    import ingest.pipeline as pipeline

    good, bad = prepare(variant("good")), prepare(variant("bad"))
    real = pipeline.new_demo_version

    def derive(p, tol):
        if p.demo_id == "bad":
            raise RuntimeError("no facts")
        return real(p, tol)

    monkeypatch.setattr(pipeline, "new_demo_version", derive)
    plan = plan_batch([(bad, False), (good, False)], {"bad": None, "good": None})
    assert isinstance(plan.outcomes[0], RuntimeError) and plan.outcomes[1].created
    assert list(plan.written) == ["good"]


def test_demo_arrays_round_trip_to_the_same_version(arrays, tracks_files):
    p = prepare(load(tracks_files[0]))
    keys = write_demo_arrays(arrays, p)
    assert keys and sorted(keys) == arrays.keys(demo_array_prefix(p.demo_id))
    raw = read_demo_paths(arrays, p.demo_id, p.content_hash)
    assert raw.keys() == p.trajectories.keys()
    new = new_demo_version(p)
    text = p.segments.model_dump_json(exclude_none=True)  # what the demo graph keeps as tkb:segmentsJson
    back = stored_demo_version(arrays, p.demo_id, p.content_hash, text)
    assert back.hash == new.hash and back.segments == new.segments
    assert back.facts.occurrences == new.facts.occurrences and back.facts.pairs == new.facts.pairs
    assert back.facts.paths.keys() == new.facts.paths.keys()
    assert all(np.allclose(back.facts.paths[k], v, equal_nan=True) for k, v in new.facts.paths.items())


def test_drop_replaced_demo_arrays_keeps_only_the_current_content(arrays, tracks_files):
    first, second = (prepare(load(p)) for p in tracks_files[:2])
    replacement = prepare(load(tracks_files[1]).model_copy(update={"demo_id": first.demo_id}))
    assert replacement.content_hash != first.content_hash
    old, new = write_demo_arrays(arrays, first), write_demo_arrays(arrays, replacement)
    other = write_demo_arrays(arrays, second)
    drop_replaced_demo_arrays(arrays, first.demo_id, replacement.content_hash)
    assert arrays.keys(demo_array_prefix(first.demo_id)) == sorted(new)
    assert not any(arrays.has(k) for k in old) and all(arrays.has(k) for k in other)


def test_learn_task_ignores_the_order_of_its_demonstrations(truth_files):
    demos = [new_demo_version(prepare(load(p))) for p in truth_files]
    lib, model = learn_task("ikea_lack", demos)
    shuffled = demos[:]
    random.Random(1).shuffle(shuffled)
    lib2, model2 = learn_task("ikea_lack", shuffled)
    assert lib.demo_ids == sorted(d.segments.demo_id for d in demos)
    assert task_triples(lib, model).isomorphic(task_triples(lib2, model2)) and model == model2
    assert "hold_table_top" in lib.primitives and model["nodes"]
    with pytest.raises(ValueError):
        learn_task("ikea_lack", [])


def test_primitive_arrays_and_stale_ones(arrays, tracks_files):
    demos = [new_demo_version(prepare(load(p))) for p in tracks_files]
    lib, _ = learn_task("ikea_lack", demos)
    keys = write_primitive_arrays(arrays, lib)
    with_paths = {p.name for p in lib.primitives.values() if p.mean_path is not None and p.std_path is not None}
    assert with_paths and keys == {primitive_array_key("ikea_lack", name) for name in with_paths}
    arr, meta = arrays.get(primitive_array_key("ikea_lack", "hold_table_top"))
    assert arr.shape == (2, 50, 3) and meta["frame"] == "table_top"
    stale = primitive_array_key("ikea_lack", "gone")
    arrays.put(stale, np.zeros((2, 50, 3)), {})
    drop_stale_primitive_arrays(arrays, "ikea_lack", keys)
    assert set(arrays.keys(task_array_prefix("ikea_lack"))) == keys
    # a primitive gone from the library stays in the task's group file until the commit drops it
    fewer = dataclasses.replace(lib, primitives={k: v for k, v in lib.primitives.items() if k != "hold_table_top"})
    assert write_primitive_arrays(arrays, fewer) == keys - {primitive_array_key("ikea_lack", "hold_table_top")}
    assert set(arrays.keys(task_array_prefix("ikea_lack"))) == keys
    drop_stale_primitive_arrays(arrays, "ikea_lack", keys - {primitive_array_key("ikea_lack", "hold_table_top")})
    assert not arrays.has(primitive_array_key("ikea_lack", "hold_table_top"))


def test_rebuild_task_and_the_graph_writes(arrays, truth_files):
    demos = [new_demo_version(prepare(load(p))) for p in truth_files]
    update = rebuild_task(arrays, "ikea_lack", demos)
    assert update.graph is not None and (None, None, TKB.AssemblyTask) in update.graph
    assert update.array_keys == set()  # segments/1 has no trajectories: no primitive arrays
    empty = rebuild_task(arrays, "other_task", [])
    assert empty == TaskUpdate("other_task", None, set()) and arrays.keys("task") == []
    graphs, delete = task_graph_writes([update, empty])
    assert list(graphs) == [task_graph("ikea_lack")] and graphs[task_graph("ikea_lack")] is update.graph
    assert delete == [task_graph("other_task")]


def test_new_demo_graph_references_the_arrays_written(arrays, tracks_files):
    p = prepare(load(tracks_files[0]))
    keys = write_demo_arrays(arrays, p)
    g = new_demo_graph(NewDemo(p, new_demo_version(p)))
    referenced = {str(o) for o in g.objects(None, TKB.arrayId)}
    assert referenced == set(keys)


def test_a_failed_delete_keeps_the_arrays(tmp_path, tracks_files):
    """delete commits through the same step as a batch: its arrays go only once the store write succeeds."""
    from ingest.pipeline import Ingestor
    from ontology.arrays import ArrayStore
    from ontology.store import StoreError, open_store

    path, arrays = str(tmp_path / "store"), ArrayStore(str(tmp_path / "arrays"))
    store = open_store(path)
    demo = load(tracks_files[0])
    Ingestor(store, arrays).ingest(demo)
    store.close()
    before = arrays.keys()
    ro = open_store(path, read_only=True)
    try:
        ing = Ingestor(ro, arrays)
        with pytest.raises(StoreError):
            ing.delete(demo.demo_id)
        assert arrays.keys() == before and ing.record(demo.demo_id) is not None
    finally:
        ro.close()
