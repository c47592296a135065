"""The learning path's array passes against their definitions: Boolean products, the reversed pairs
of each demonstration (``disagreements``), a demonstration's part set, the temporal sums' intervals."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from lackgen import lack_demo
from testdata import BUNDLED, EXAMPLES

from ingest.formats import Segments, parse_document, parse_file
from ingest.taskgraph.model import learn_sequences
from ingest.taskgraph.precedence import bool_product, positions, transitive_closure, transitive_reduction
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
    assert got == _reversed_pairs(model)
    if min_support == 1.0:
        assert got == []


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
