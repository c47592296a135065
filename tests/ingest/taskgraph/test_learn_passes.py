"""The learning path's array passes against their definitions: Boolean products, the reversed pairs
of each demonstration (``disagreements``), a demonstration's part set, the temporal sums' intervals."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from lackgen import lack_demo
from testdata import BUNDLED, EXAMPLES

from ingest.formats import Segments, parse_document, parse_file
from ingest.taskgraph import precedence
from ingest.taskgraph.model import learn_sequences
from ingest.taskgraph.precedence import (
    bool_product,
    positions,
    product_counts,
    transitive_closure,
    transitive_reduction,
)
from ingest.taskgraph.temporal import TemporalSums, holds
from ingest.taskgraph.variants import part_set


@settings(max_examples=60, deadline=None)
@given(st.integers(1, 12), st.integers(1, 12), st.integers(1, 12), st.floats(0.0, 1.0), st.integers(0, 2**32 - 1))
def test_bool_product_is_the_integer_product_thresholded(n: int, k: int, p: int, density: float, seed: int) -> None:
    rng = np.random.default_rng(seed)
    a, b = rng.random((n, k)) < density, rng.random((k, p)) < density
    expect = (a.astype(np.int64) @ b.astype(np.int64)) > 0
    got = bool_product(a, b)
    assert got.dtype == bool and got.shape == (n, p)
    assert (got == expect).all()
    counts = a.astype(np.int64) @ b.astype(np.int64)
    assert (product_counts(a, b) == counts).all()
    blas, precedence._BLAS_FROM = precedence._BLAS_FROM, 0  # the large-product branch (BLAS), on the same input
    try:
        assert (product_counts(a, b) == counts).all() and product_counts(a, b).dtype == np.int64
    finally:
        precedence._BLAS_FROM = blas


@settings(max_examples=40, deadline=None)
@given(st.integers(1, 15), st.floats(0.0, 0.5), st.integers(0, 2**32 - 1))
def test_closure_and_reduction_by_paths(n: int, density: float, seed: int) -> None:
    rel = np.triu(np.random.default_rng(seed).random((n, n)) < density, 1)  # a DAG
    reach = rel.copy()
    for k in range(n):  # Warshall
        reach |= reach[:, [k]] & reach[[k], :]
    assert (transitive_closure(rel) == reach).all()
    two_step = (reach.astype(int) @ reach.astype(int)) > 0
    assert (transitive_reduction(reach) == (reach & ~two_step)).all()


def _reversed_pairs(model) -> list[dict]:  # type: ignore[no-untyped-def]
    """The definition, one demonstration and one pair at a time: pairs of the learned order
    (i before j) that the demonstration has the other way round, in (i, j) row-major order."""
    pos = positions(model.sequences, model.nodes)
    out = []
    for d, row in zip(model.demo_ids, pos, strict=False):
        pairs = [[model.nodes[i], model.nodes[j]] for i in range(len(model.nodes)) for j in range(len(model.nodes))
                 if model.order[i, j] and row[j] < row[i]]
        if pairs:
            out.append({"demo_id": d, "pairs": pairs})
    return out


@settings(max_examples=60, deadline=None)
@given(st.lists(st.permutations(["a", "b", "c", "d", "e"]).map(list), min_size=1, max_size=12),
       st.sampled_from([0.51, 0.6, 0.75, 1.0]), st.data())
def test_disagreements_are_the_reversed_pairs(seqs: list[list[str]], min_support: float, data: st.DataObject) -> None:
    # some sequences lose a node or two (absent nodes disagree with nothing)
    seqs = [s[:data.draw(st.integers(max(1, len(s) - 2), len(s)))] for s in seqs]
    model = learn_sequences(seqs, min_support=min_support)
    got = model.to_json()["disagreements"]
    assert got == _reversed_pairs(model)  # (at min_support 1 too: the closure can imply a pair a shorter demonstration reverses)


def test_disagreements_name_the_demonstration_and_pairs() -> None:
    model = learn_sequences([["a", "b", "c"]] * 3 + [["b", "a", "c"]], min_support=0.75)
    assert model.to_json()["disagreements"] == [{"demo_id": "d3", "pairs": [["a", "b"]]}]


def _part_set_by_catalogue(demo: Segments) -> tuple[str, ...]:
    """The definition: objects of a non-idle segment whose catalogue entry has role ``part``."""
    catalogue = demo.object_catalogue()
    used = {s.object for s in demo.segments if s.motion != "idle" and s.object is not None}
    return tuple(sorted(o for o in used if o in catalogue and catalogue[o].role == "part"))


def test_part_set_is_the_catalogue_parts() -> None:
    demos = [parse_file(str(p)) for p in [*sorted(EXAMPLES.glob("*.truth.json")), *sorted(BUNDLED.glob("*.json"))]]
    demos = [d for d in demos if isinstance(d, Segments)]
    demos += [parse_document(lack_demo(order, flips=1)) for order in ([1, 2], [3, 1, 4, 2])]
    given_doc = lack_demo([1, 2])
    given_doc["objects"] = {"table_leg1": {"type": "table_leg", "role": "part"},
                            "table_leg2": {"type": "table_leg", "role": "support"},
                            "table_top": {"type": "table_top", "role": "base"}}
    demos.append(parse_document(given_doc))
    assert len(demos) >= 5
    for d in demos:
        assert part_set(d) == _part_set_by_catalogue(d), d.demo_id
    assert part_set(demos[-1]) == ("table_leg1",)


@settings(max_examples=40, deadline=None)
@given(st.lists(st.lists(st.tuples(st.floats(0, 10), st.floats(0.1, 5)), min_size=3, max_size=3), min_size=1, max_size=6))
def test_temporal_sums_count_what_holds(rows: list[list[tuple[float, float]]]) -> None:
    ids = ["x", "y", "z"]
    shares = [({v: (s, s + d) for v, (s, d) in zip(ids, row, strict=True)}, {}) for row in rows]
    sums = TemporalSums()
    sums.update(shares)
    for a in ids:
        for b in ids:
            iv = [(sh[0][a], sh[0][b]) for sh in shares]
            assert sums.observed(a, b, "prior") == (len(shares), sum(holds("prior", x, y) for x, y in iv))
            assert sums.observed(a, b, "meantime") == (len(shares), sum(holds("meantime", x, y) for x, y in iv))
    for v in ids:
        durations = [sh[0][v][1] - sh[0][v][0] for sh in shares]
        count, _, low, high = sums.duration(v)  # type: ignore[misc]
        assert (count, low, high) == (len(shares), min(durations), max(durations))


# --- steps straight from the occurrence arrays (sequences_and_pairs) against the object path ---

_HANDS = {"m.l": "m", "m.r": "m", "a.l": "a", "a.r": "a"}
_ACTS = [("grasp", "table_leg1"), ("move", "table_leg1"), ("screw", "table_leg1"), ("hold", "table_top"),
         ("handover", "table_leg2"), ("move", "table_leg2"), ("idle", None), ("move", "x_y"), ("move_x", "y"),
         ("move", "z")]  # move_z after move_x_y by name, before it by (motion, object)
_SEGS = st.lists(st.tuples(st.sampled_from(sorted(_HANDS)), st.sampled_from(_ACTS), st.integers(0, 10), st.integers(1, 3),
                           st.booleans()), min_size=0, max_size=12)


def _doc(k: int, rows: list, main_only: bool) -> Segments:
    segs = [{"agent": _HANDS[h], "hand": h, "motion": m, "object": o, "start": s / 2, "end": (s + d) / 2,
             **({"touching": ["table_top"]} if touch and m != "idle" else {})}
            for h, (m, o), s, d, touch in rows if not (main_only and (_HANDS[h] != "m" or m == "handover"))]
    segs = segs or [{"agent": "m", "hand": "m.r", "motion": "idle", "start": 0, "end": 1}]
    return Segments.model_validate({"format": "segments/1", "demo_id": f"d{k}", "task": "t",
                                    "agents": {"m": {"role": "main"}, "a": {"role": "assistant"}}, "segments": segs},
                                   context={"motions": ["idle", "grasp", "move", "screw", "hold", "handover", "move_x"]})


def _object_path(demos: list[Segments]):  # type: ignore[no-untyped-def]
    from ingest.semantic.names import primitive_names
    from ingest.semantic.occurrences import extract_occurrences
    from ingest.semantic.pairs import find_pairs
    from ingest.taskgraph.sequences import demo_steps

    facts = [(os, find_pairs(os)) for os in map(extract_occurrences, demos)]
    names = primitive_names({o.key for os, _ in facts for o in os})
    return [demo_steps(os, prs, names) for os, prs in facts], [prs for _, prs in facts], names


@settings(max_examples=150, deadline=None)
@given(st.lists(st.tuples(_SEGS, st.booleans()), min_size=1, max_size=6))
def test_steps_from_arrays_equal_the_object_path(demos: list) -> None:
    from ingest.semantic.occurrences import occurrence_columns, occurrences_of
    from ingest.taskgraph.sequences import sequences, sequences_and_pairs

    docs = [_doc(k, rows, main_only) for k, (rows, main_only) in enumerate(demos)]
    want = _object_path(docs)
    assert sequences_and_pairs(docs) == want
    assert sequences(docs) == (want[0], want[2])
    select = np.array([main_only for _, main_only in demos])
    every = occurrences_of(docs)
    assert occurrence_columns(docs).objects(select) == [os if keep else [] for os, keep in zip(every, select, strict=True)]


def test_steps_from_arrays_on_the_examples_and_plain_demonstrations() -> None:
    from ingest.taskgraph.model import learn
    from ingest.taskgraph.sequences import sequences_and_pairs

    lack = [d for d in (parse_file(str(p)) for p in sorted(EXAMPLES.glob("*.truth.json"))) if isinstance(d, Segments)]
    plain = [_doc(k, [("m.r", a, 2 * i, 1, False) for i, a in enumerate(order)], True)
             for k, order in enumerate([_ACTS[:3], [_ACTS[2], _ACTS[0], _ACTS[1]], [_ACTS[1], _ACTS[0]]])]
    tie = [_doc(9, [("m.r", ("move", "z"), 0, 1, False), ("m.l", ("move_x", "y"), 0, 1, False)], True)]
    assert [s.node for s in sequences_and_pairs(tie)[0][0]] == ["move_x_y", "move_z"]  # equal times: by node
    for docs in (lack, plain, lack[:1] + plain, tie + plain):
        assert sequences_and_pairs(docs) == _object_path(docs)
    # the full learn (steps from arrays) equals the learn from facts (the writer's path: objects)
    from ingest.semantic.occurrences import occurrences_of
    from ingest.semantic.pairs import find_pairs

    for docs in (plain, plain + plain[:1]):
        facts = [(os, find_pairs(os)) for os in occurrences_of(docs)]
        assert learn(docs, min_node_support=0).to_json() == learn(docs, facts=facts, min_node_support=0).to_json()


@settings(max_examples=60, deadline=None)
@given(st.lists(st.lists(st.none() | st.tuples(st.integers(0, 20), st.integers(1, 8)), min_size=4, max_size=4),
                min_size=0, max_size=8))
def test_temporal_sums_from_arrays_equal_the_shares(rows: list) -> None:
    """add_intervals (a full learn) counts what update counts of the same demonstrations' shares."""
    nodes = ["a", "b", "c", "d"]
    start = np.array([[np.nan if x is None else x[0] / 4 for x in row] for row in rows]).reshape(len(rows), 4)
    end = np.array([[np.nan if x is None else (x[0] + x[1]) / 4 for x in row] for row in rows]).reshape(len(rows), 4)
    arrays, shares = TemporalSums(), TemporalSums()
    arrays.add_intervals(nodes, start, end)
    shares.update([({v: (s, e) for v, s, e in zip(nodes, srow, erow, strict=True) if not np.isnan(s)}, {})
                   for srow, erow in zip(start.tolist(), end.tolist(), strict=True)])
    for a in nodes:
        assert arrays.duration(a) == shares.duration(a)
        for b in nodes:
            for kind in ("precedence", "meantime"):
                assert arrays.observed(a, b, kind) == shares.observed(a, b, kind)
