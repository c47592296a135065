"""Incremental learning equals learning from scratch, exactly: random sequences of uploads,
replaces and deletes, the task model (and the skill library: counts, duration statistics, mean
trajectories, pairs, objects) learned with the task's kept statistics after each, against ``learn``
(``skill_library``) of the same demonstrations without them (and without the facts the ingestor
keeps)."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from lackgen import lack_demo
from testdata import BUNDLED, EXAMPLES

from ingest.formats import Segments, parse_document
from ingest.semantic.occurrences import extract_occurrences
from ingest.semantic.pairs import find_pairs
from ingest.semantic.skill_library import DemoFacts, SkillLibrary, skill_library
from ingest.semantic.trajectories import N_SAMPLES
from ingest.taskgraph.model import learn, learn_sequences
from ingest.taskgraph.precedence import before_counts, positions
from ingest.taskgraph.statistics import TaskStatistics
from ingest.taskgraph.variants import learn_variants

TRUTHS = [json.loads(p.read_bytes()) for p in [*sorted(EXAMPLES.glob("*.truth.json")), *sorted(BUNDLED.glob("*.truth.json"))]]


@st.composite
def demo_docs(draw: st.DrawFn) -> dict:
    """A segments/1 document of the LACK task: a generated one (legs in some order, flips, a
    mislabelled leg) or a real truth file under a stretch of its times."""
    if draw(st.booleans()):
        legs = draw(st.lists(st.integers(1, 4), min_size=1, max_size=4, unique=True))
        swap = draw(st.none() | st.sampled_from(legs))
        doc = lack_demo(legs, flips=draw(st.integers(0, 2)), swap_move_screw=swap)
    else:
        doc = json.loads(json.dumps(draw(st.sampled_from(TRUTHS))))
        k = draw(st.floats(0.8, 1.2))
        for s in doc["segments"]:
            s["start"], s["end"] = round(s["start"] * k, 4), round(s["end"] * k, 4)
    doc["task"] = "ikea_lack"
    return doc


OPS = st.lists(st.tuples(st.sampled_from(["upload", "replace", "delete"]), st.integers(0, 5), demo_docs()),
               min_size=1, max_size=12)


def _facts(demo: Segments) -> tuple[list, list]:
    occ = extract_occurrences(demo)
    return occ, find_pairs(occ)


def _library_facts(seg: Segments, facts: tuple[list, list], seed: int) -> DemoFacts:
    """The skill library's facts of a demonstration, with resampled paths for some occurrences:
    values of very different magnitudes (the exact sums rescale), some occurrences without one."""
    rng = np.random.default_rng(seed)
    occ, prs = facts
    paths = {o.id: rng.normal(size=(N_SAMPLES, 3)) * 10.0 ** rng.integers(-9, 3) for o in occ if rng.random() < 0.7}
    return DemoFacts(seg.demo_id, seg.task, occ, prs, seg.object_catalogue(), paths)


def _comparable(lib: SkillLibrary) -> tuple:
    """A skill library as plain values (its trajectories as bytes) for ``==``."""
    prims = {name: (dataclasses.replace(p, mean_path=None, std_path=None),
                    None if p.mean_path is None else (p.mean_path.tobytes(), p.std_path.tobytes()))
             for name, p in lib.primitives.items()}
    return lib.task, lib.demo_ids, lib.names, prims, lib.pairs, lib.objects


def _learned(*args, **kwargs) -> dict:
    return learn(*args, **kwargs).to_json()


def _outcome(fn, *args, **kwargs):
    """What ``fn(*args, **kwargs)`` gives, or the ValueError it raises, as a comparable value."""
    try:
        return fn(*args, **kwargs)
    except ValueError as exc:
        return ("ValueError", str(exc))


def test_every_node_rare_is_the_same_refusal_with_statistics() -> None:
    """Three demonstrations of different legs: every node is in a third of them, all are rare."""
    segs = [parse_document({**lack_demo(legs, demo_id=f"d{k}"), "task": "ikea_lack"})
            for k, legs in enumerate([[1], [2], [3, 4]])]
    stats = TaskStatistics()
    learn(segs[:1], facts=[_facts(s) for s in segs[:1]], statistics=stats)
    want = _outcome(_learned, segs)
    assert want == ("ValueError", "no demonstrations with any action")
    assert _outcome(_learned, segs, facts=[_facts(s) for s in segs], statistics=stats) == want


@settings(max_examples=40, deadline=None)
@given(OPS, st.sampled_from([1.0, 0.8]))
def test_incremental_learning_equals_learning_from_scratch(ops, min_support) -> None:
    stats, variant_stats, library_stats = TaskStatistics(), TaskStatistics(), TaskStatistics().library()
    demos: dict[str, tuple[Segments, tuple[list, list], DemoFacts]] = {}  # demo id -> (segments, kept facts)
    for step, (op, slot, doc) in enumerate(ops):
        did = f"demo-{slot}"
        if op == "delete":
            demos.pop(did, None)
        elif op == "upload" and did in demos:
            continue  # an upload under a taken id is refused (a conflict): nothing changes
        else:  # an upload, or a replace (which also uploads a new id)
            seg = parse_document({**doc, "demo_id": did})
            facts = _facts(seg)
            demos[did] = (seg, facts, _library_facts(seg, facts, step))
        if not demos:
            continue
        ordered = [demos[k] for k in sorted(demos)]
        segs, facts = [s for s, _, _ in ordered], [f for _, f, _ in ordered]
        # Equal results, or the same refusal (every node rare: nothing left to learn).
        incremental = _outcome(_learned, segs, min_support=min_support, facts=facts, statistics=stats)
        assert incremental == _outcome(_learned, segs, min_support=min_support)
        assert incremental == _outcome(_learned, segs, min_support=min_support, facts=facts)
        assert _outcome(learn_variants, segs, min_support=min_support, facts=facts, statistics=variant_stats) == \
            _outcome(learn_variants, segs, min_support=min_support)
        kept = [k for _, _, k in ordered]  # the same objects between steps, as the ingestor keeps them
        assert _comparable(skill_library("ikea_lack", kept, statistics=library_stats)) == \
            _comparable(skill_library("ikea_lack", kept))


def test_kept_pieces_are_used() -> None:
    """A second learn with one more demonstration computes that demonstration's pieces only."""
    stats = TaskStatistics()
    segs = [parse_document({**lack_demo([1, 2, 3, 4][: 1 + k % 4][::-1 if k % 2 else 1], demo_id=f"d{k}"),
                            "task": "ikea_lack"}) for k in range(12)]
    facts = [_facts(s) for s in segs]
    learn(segs[:11], facts=facts[:11], statistics=stats, min_node_support=0.0)  # no node turns rare or common
    before = stats.recomputed
    learn(segs, facts=facts, statistics=stats, min_node_support=0.0)
    assert stats.recomputed - before == 4  # its key set, steps, harmonised steps and temporal share
    assert stats.learns == 2
    # At the default support leg 3's nodes stop being rare at 12 demonstrations: the five
    # demonstrations holding them get new node ids, so their temporal shares are made again.
    learn(segs[:11], facts=facts[:11], statistics=stats)
    before = stats.recomputed
    assert learn(segs, facts=facts, statistics=stats).to_json() == learn(segs).to_json()
    assert stats.recomputed - before == 4 + 5


def test_a_kept_piece_refused_by_valid_is_made_again() -> None:
    """A piece that also depends on something compared by value (a demonstration's node ids) is
    made again when that changed, though its inputs are the same objects."""
    stats, inputs = TaskStatistics(), ([1, 2],)
    assert stats.piece("k", inputs, lambda: ("a",)) == ("a",)
    assert stats.piece("k", inputs, lambda: ("b",), valid=lambda v: v == ("a",)) == ("a",)
    assert stats.piece("k", inputs, lambda: ("b",), valid=lambda v: v == ("b",)) == ("b",)
    assert stats.recomputed == 2


@settings(max_examples=60, deadline=None)
@given(st.lists(st.lists(st.sampled_from("abcdefg"), max_size=7, unique=True), min_size=1, max_size=8), st.data())
def test_running_counts_equal_before_counts(seqs: list[list[str]], data: st.DataObject) -> None:
    stats = TaskStatistics()
    for k in range(1, len(seqs) + 1):  # grow, then drop from the front
        window = seqs[data.draw(st.integers(0, k - 1)):k]
        if not any(window):
            continue
        nodes = sorted({v for s in window for v in s})
        got = stats.counts([(s, [float(i) for i in range(len(s))]) for s in window], nodes)
        want = before_counts(positions(window, nodes))
        assert np.array_equal(got[0], want[0]) and np.array_equal(got[1], want[1])
        assert learn_sequences(window, statistics=TaskStatistics()).to_json() == learn_sequences(window).to_json()
