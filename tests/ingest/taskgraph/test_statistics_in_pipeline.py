"""The writer's incremental path (kept task statistics, task graphs written as patches) leaves the
store exactly as learning every task from scratch and rewriting its graph would: random sequences
of uploads, replaces and deletes through one Ingestor, against a second store where each step is
followed by a full recompute of the task by a new Ingestor (which reads everything from the store).
Writes behind the writer's back (a task graph or a demonstration graph dropped) must make it read
the store again instead of trusting what it wrote last."""

from __future__ import annotations

import json
import tempfile

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from lackgen import lack_demo

from ingest.formats import parse_document
from ingest.pipeline import Ingestor, IngestResult, learn_task, new_demo_version, prepare
from ingest.rdf import task_triple_parts
from ontology.arrays import ArrayStore
from ontology.store import open_store
from ontology.vocab import demo_graph, task_graph

TASK = "ikea_lack"

OPS = st.lists(
    st.tuples(st.sampled_from(["upload", "replace", "delete", "drop graph", "drop demo"]), st.integers(0, 3),
              st.lists(st.integers(1, 4), min_size=1, max_size=4, unique=True), st.integers(0, 1)),
    min_size=1, max_size=8)


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(OPS)
def test_incremental_writes_equal_full_recomputes(ops) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        store, ref_store = open_store("memory"), open_store("memory")
        ing = Ingestor(store, ArrayStore(f"{tmp}/a"))
        ref = Ingestor(ref_store, ArrayStore(f"{tmp}/b"))
        dropped = False  # the task graph was dropped behind the writer's back, not written since
        for op, slot, legs, flips in ops:
            did = f"demo-{slot}"
            if op == "drop graph":  # the next write must rewrite the graph whole, not patch it
                store.put_graphs({}, delete=[task_graph(TASK)])
                dropped = True
                continue
            if op == "drop demo":  # in both stores: the writer's next learn must not count it
                for s in (store, ref_store):
                    s.put_graphs({}, delete=[demo_graph(did)])
                dropped = True
                continue
            if op == "delete":
                wrote = ing.delete(did)
                ref.delete(did)
            else:
                doc = parse_document({**lack_demo(legs, demo_id=did, flips=flips), "task": TASK})
                (out,) = ing.ingest_batch([(prepare(doc), op == "replace")])
                ref.ingest_batch([(prepare(doc), op == "replace")])
                wrote = isinstance(out, IngestResult) and out.created
            dropped = dropped and not wrote
            if dropped:
                continue
            Ingestor(ref_store, ArrayStore(f"{tmp}/b")).recompute_task(TASK)  # a full learn and a full rewrite
            got, want = store.get_graph(task_graph(TASK)), ref_store.get_graph(task_graph(TASK))
            assert len(got) == len(want) and got.isomorphic(want), json.dumps([op, slot, legs, flips])
        store.close()
        ref_store.close()


@settings(max_examples=15, deadline=None)
@given(st.lists(st.tuples(st.lists(st.integers(1, 4), min_size=1, max_size=4, unique=True), st.integers(0, 1)),
                min_size=2, max_size=6),
       st.data())
def test_task_triple_parts_diff_is_the_set_difference(demos, data) -> None:
    versions = [new_demo_version(prepare(parse_document({**lack_demo(legs, demo_id=f"d{k}", flips=flips), "task": "t"})))
                for k, (legs, flips) in enumerate(demos)]
    a = data.draw(st.lists(st.sampled_from(versions), min_size=1, unique_by=lambda v: v.hash))
    b = data.draw(st.lists(st.sampled_from(versions), min_size=1, unique_by=lambda v: v.hash))
    try:
        old, new = (task_triple_parts(*learn_task("t", vs)) for vs in (a, b))
    except ValueError:  # every node rare: learn refuses (tested elsewhere)
        return
    removed, added = new.diff(old)
    assert len(removed) == len(set(removed)) and len(added) == len(set(added))
    assert set(removed) == old.all() - new.all() and set(added) == new.all() - old.all()
    assert len(old) == len(old.all()) and len(new) == len(new.all())
    # what a learner process sends instead of the whole triples (ingest.learner): the delta, applied
    # to the old triples, gives the new ones, and it holds only what changed
    delta = new.delta(old)
    assert old.apply(delta) == new and old.apply(delta).all() == new.all()
    assert delta.core_removed == old.core - new.core and delta.core_added == new.core - old.core
    assert sum(len(g) + len(c) for g, c in delta.links.values()) + len(delta.core_removed) + len(delta.core_added) \
        == len(removed) + len(added)
