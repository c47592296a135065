"""Ingest and delete end to end: the store's graphs, the paper's two answers via SPARQL, idempotency."""

from __future__ import annotations

import copy
import json

import numpy as np
import pytest
from rdflib import Graph, URIRef
from testdata import load

from app.services.demonstrations import get_demonstration, list_demonstrations
from app.services.skills import assistive_for, find_primitives, trajectory
from app.services.tasks import list_tasks, next_nodes, task_model
from ingest.formats import Segments
from ingest.jobs import Conflict
from ingest.pipeline import Ingestor
from ontology.arrays import ArrayStore
from ontology.store import open_store
from ontology.vocab import demo_graph, task_graph


def test_paper_answers_from_segments(ingestor, store, truth_files):
    for p in truth_files:
        assert ingestor.ingest(load(p)).created
    prims = find_primitives(store, "hold", "table_top")
    assert len(prims) == 1
    got = prims[0].model_dump()
    # action: (name: 'hold_table_top', type: 'assistive action'), motion: [name: 'hold'], object: [name: 'table_top']
    assert got["action"] == {"name": "hold_table_top", "type": "assistive action"}
    assert got["motion"] == {"name": "hold"} and got["object"] == {"name": "table_top"}
    assert got["trajectory"] == [] and got["trajectory_id"] is None  # segments/1 carries no tracks
    holds = sum(1 for p in truth_files for s in load(p).segments if s.motion == "hold")
    assert got["count"] == holds and got["role"] == "assistant" and got["task"] == "ikea_lack"
    assert got["duration"]["min"] <= got["duration"]["mean"] <= got["duration"]["max"]

    ans = assistive_for(store, "screw_table_leg1").model_dump()
    assert ans["action"] == {"name": "screw_table_leg1", "type": "main action"}
    assert ans["motion"] == {"name": "screw"} and ans["object"] == {"name": "table_leg1"}
    assert ans["assistiveType"] == {"type": "meantime"}
    assert ans["assistiveAction"] == {"action": "hold_table_top"}
    pairs = {p["action"]: p for p in ans["assistive"]}
    fetch = "grasp_table_leg1,move_table_leg1_by_assistant,handover_table_leg1"
    assert pairs[fetch]["constraint"] == "prior" and pairs[fetch]["actions"] == fetch.split(",")
    assert pairs["hold_table_top"]["support"] == len(truth_files)
    assert pairs["hold_table_top"]["demonstrations"] == sorted(load(p).demo_id for p in truth_files)
    move = assistive_for(store, "move_table_leg1")
    assert move.assistiveType.type == "prior" and move.assistiveAction.action == fetch
    assert assistive_for(store, "screw_table_leg9") is None
    assert find_primitives(store, "hold", "table_top", task="other") == []


def test_store_contents_and_services(ingestor, store, truth_files):
    demos = [load(p) for p in truth_files]
    for d in demos:
        ingestor.ingest(d)
    assert set(store.graphs()) == {demo_graph(d.demo_id) for d in demos} | {task_graph("ikea_lack")}
    (task,) = list_tasks(store)
    assert task.task == "ikea_lack" and task.demonstrations == len(demos) and task.primitives == 11
    model = task_model(store, "ikea_lack")
    assert model["task"] == "ikea_lack" and model["demonstrations"] == len(demos) and model["nodes"]
    page = list_demonstrations(store, offset=1, limit=1)
    assert page.total == len(demos) and len(page.items) == 1 and page.items[0].demo_id == sorted(d.demo_id for d in demos)[1]
    detail = get_demonstration(store, demos[0].demo_id)
    assert len(detail.segments) == len(demos[0].segments)
    assert [o.id for o in detail.occurrences][:1] == ["o0"] and all(o.primitive for o in detail.occurrences)
    assert {o.motion for o in detail.occurrences} == {s.motion for s in demos[0].segments} - {"idle"}
    assert get_demonstration(store, "nope") is None


def test_next_nodes(ingestor, store, truth_files):
    for p in truth_files:
        ingestor.ingest(load(p))
    model = task_model(store, "ikea_lack")
    first = next_nodes(store, "ikea_lack", [])
    assert {n.id for n in first if n.ready} == {"grasp_table_leg1", "grasp_table_leg2"}  # legs in either order
    done: list[str] = []
    running: list[str] = []
    seen = 0
    while True:  # walking the model, every node comes up exactly once
        nxt = [n for n in next_nodes(store, "ikea_lack", done, running) if n.ready]
        if not nxt:
            break
        n = nxt[0]
        assert n.id not in done and n.id not in running
        if n.sustains is not None:
            running.append(n.id)
        else:
            done.append(n.id)
            for h in n.sustain:
                running.remove(h)
                done.append(h)
        seen += 1
    assert seen == len(model["nodes"]) and not running
    before = done[: done.index("screw_table_leg1")]
    screw = next(n for n in next_nodes(store, "ikea_lack", before) if n.id == "screw_table_leg1")
    assert screw.sustain == ["hold_table_top@screw_table_leg1"] and not screw.ready
    with pytest.raises(ValueError, match="bogus"):
        next_nodes(store, "ikea_lack", ["bogus"])


def test_idempotent_conflict_replace(ingestor, store, truth_doc):
    doc = Segments.model_validate(truth_doc)
    assert ingestor.ingest(doc).created
    before = store.dump("nquads")
    assert not ingestor.ingest(Segments.model_validate(copy.deepcopy(truth_doc))).created
    assert store.dump("nquads") == before
    changed = copy.deepcopy(truth_doc)
    changed["segments"][2]["end"] += 0.01
    with pytest.raises(Conflict):
        ingestor.ingest(Segments.model_validate(changed))
    assert store.dump("nquads") == before
    assert ingestor.ingest(Segments.model_validate(changed), replace=True).created
    from ingest.formats import content_hash

    assert ingestor.record(doc.demo_id)["hash"] == content_hash(Segments.model_validate(changed))
    assert store.dump("nquads") != before
    assert len([g for g in store.graphs() if "/demo/" in g]) == 1


def test_delete_recomputes_the_task(ingestor, store, truth_files):
    a, b = (load(p) for p in truth_files[:2])
    ingestor.ingest(a)
    only_a = store.get_graph(task_graph("ikea_lack"))
    ingestor.ingest(b)
    assert list_tasks(store)[0].demonstrations == 2
    assert ingestor.delete(b.demo_id)
    assert not ingestor.delete(b.demo_id)
    assert demo_graph(b.demo_id) not in store.graphs()
    assert list_tasks(store)[0].demonstrations == 1
    assert only_a.isomorphic(store.get_graph(task_graph("ikea_lack")))
    assert ingestor.delete(a.demo_id)
    assert store.graphs() == [] and list_tasks(store) == []


def test_recompute_from_the_store_alone(tmp_path, example_pairs):
    """A new process (new Ingestor, empty caches) on the same on-disk data gives the same task graph."""
    store = open_store(str(tmp_path / "store"))
    arrays = ArrayStore(str(tmp_path / "arrays"))
    ing = Ingestor(store, arrays)
    for tracks, _ in example_pairs:
        ing.ingest(load(tracks))
    ref = store.get_graph(task_graph("ikea_lack"))
    ref_arrays = {key: arrays.get(key)[0] for key in arrays.keys("task")}
    store.close()
    store = open_store(str(tmp_path / "store"))
    fresh = Ingestor(store, ArrayStore(str(tmp_path / "arrays")))
    store.put_graphs({}, delete=[task_graph("ikea_lack")])
    fresh.recompute_task("ikea_lack")
    assert ref.isomorphic(store.get_graph(task_graph("ikea_lack")))
    for key, arr in ref_arrays.items():
        assert np.allclose(arrays.get(key)[0], arr)
    store.close()


def test_tracks_give_trajectories(ingestor, store, arrays, tracks_files):
    for p in tracks_files:
        ingestor.ingest(load(p))
    (hold,) = find_primitives(store, "hold", "table_top")
    assert len(hold.trajectory) == 50 and all(len(p) == 3 for p in hold.trajectory)
    arr, meta = trajectory(store, arrays, hold.trajectory_id)
    assert arr.shape == (2, 50, 3) and meta["frame"] == "table_top" and meta["owner"] == "hold_table_top"
    assert np.allclose(arr[0], hold.trajectory, atol=1e-6)
    assert np.all(arr[1] >= 0)
    detail = get_demonstration(store, load(tracks_files[0]).demo_id)
    assert detail.format == "tracks/1"
    occ = next(o for o in detail.occurrences if o.trajectory_id)
    raw, meta = trajectory(store, arrays, occ.trajectory_id)
    assert raw.shape[1] == 4 and meta["frames"] == raw.shape[0] and meta["rate"] > 0
    assert np.all(raw[:, 0] >= occ.start) and np.all(raw[:, 0] < occ.end)
    assert trajectory(store, arrays, "task/ikea_lack/nothing/trajectory") is None
    # the paper's second answer holds on the parser's segments too
    ans = assistive_for(store, "screw_table_leg1")
    assert ans.assistiveType.type == "meantime" and ans.assistiveAction.action == "hold_table_top"
    assert len(ans.trajectory) == 50
    # deleting removes the demonstration's arrays
    ingestor.delete(detail.demo_id)
    assert arrays.keys(f"demo/{detail.demo_id}") == []


def test_services_return_json_serialisable_models(ingestor, store, truth_files):
    ingestor.ingest(load(truth_files[0]))
    json.dumps(assistive_for(store, "screw_table_leg1").model_dump(mode="json"))
    json.dumps([n.model_dump(mode="json") for n in next_nodes(store, "ikea_lack", [])])


def test_odd_names_find_nothing(store):
    for motion in ("ho ld", "<x>", 'a"b', ""):
        assert find_primitives(store, motion, "table_top") == []
    assert assistive_for(store, 'a"b <x>') is None
    assert get_demonstration(store, "x y") is None
    assert trajectory(store, None, "../../etc/passwd") is None


def test_replace_into_another_task_recomputes_both(ingestor, store, truth_files):
    a, b = (load(p) for p in truth_files[:2])
    ingestor.ingest(a)
    ingestor.ingest(b)
    moved = b.model_copy(update={"task": "other_task"})
    assert ingestor.ingest(moved, replace=True).created
    tasks = {t.task: t.demonstrations for t in list_tasks(store)}
    assert tasks == {"ikea_lack": 1, "other_task": 1}
    assert ingestor.delete(a.demo_id)
    assert [t.task for t in list_tasks(store)] == ["other_task"]
    assert task_graph("ikea_lack") not in store.graphs()


def test_tiny_cache_bounds_evict_and_give_the_same_store(tmp_path, truth_files):
    """The writer's caches are bounded (one demonstration, one task here): what they drop is read from
    the store again, so the store ends exactly as with the default bounds, through uploads into two
    tasks in turn, a replace, a set-aside and a delete."""
    docs = [load(p) for p in truth_files[:4]]
    outcomes = []
    for cache in (None, 1):
        store = open_store("memory")
        kw = {} if cache is None else {"cache_demos": cache, "cache_tasks": cache}
        ing = Ingestor(store, ArrayStore(str(tmp_path / f"arrays-{cache}")), **kw)
        for k, d in enumerate(docs):
            ing.ingest(d.model_copy(update={"task": ("task_a", "task_b")[k % 2]}))
        ing.ingest(docs[2].model_copy(update={"task": "task_a"}), replace=True)  # moves to the other task
        ing.set_excluded(docs[0].demo_id, True)
        assert ing.delete(docs[3].demo_id)
        if cache is not None:
            assert len(ing._cache) <= 1 and len(ing._written) <= 1 and ing.learner.tasks <= 1
            assert len(ing._index) <= 1 and len(ing._aside) <= 1
        graphs = {g: store.get_graph(g) for g in store.graphs()}
        outcomes.append((graphs, [t.model_dump() if hasattr(t, "model_dump") else t for t in list_tasks(store)],
                         {t: task_model(store, t) for t in ("task_a", "task_b")}))
        store.close()
    (ref, ref_tasks, ref_models), (got, got_tasks, got_models) = outcomes
    assert sorted(ref) == sorted(got)
    generated = URIRef("http://www.w3.org/ns/prov#generatedAtTime")
    for g in ref:  # the same triples, but for the time each demonstration was stored
        a, b = (Graph() for _ in range(2))
        for src, dst in ((ref[g], a), (got[g], b)):
            for t in src:
                if t[1] != generated:
                    dst.add(t)
        assert a.isomorphic(b), g
    assert ref_tasks == got_tasks and ref_models == got_models
