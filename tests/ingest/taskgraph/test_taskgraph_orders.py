"""Order theory on plain sequences: Hasse diagrams of what demonstrations determine, series-parallel
trees, N-shaped orders, the paper's Algorithm 1 as baseline, realizers and suggestions."""

from __future__ import annotations

import itertools

import networkx as nx
import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from ingest.taskgraph.htn import decompose, leaves, random_execution, realizer, tree_order
from ingest.taskgraph.model import learn_sequences
from ingest.taskgraph.paper_algorithm import paper_baseline, paper_literal
from ingest.taskgraph.precedence import positions


def label(shape: object, counter: list[int] | None = None) -> dict:
    """A tree of ("seq"|"par", [children]) / None (leaf) shapes, leaves named n0, n1, ..."""
    counter = counter if counter is not None else [0]
    if shape is None:
        counter[0] += 1
        return {"type": "primitive", "node": f"n{counter[0] - 1}", "children": []}
    kind, kids = shape  # type: ignore[misc]
    return {"type": "sequential" if kind == "seq" else "parallel", "children": [label(k, counter) for k in kids]}


SHAPES = st.recursive(st.none(), lambda c: st.tuples(st.sampled_from(["seq", "par"]), st.lists(c, min_size=2, max_size=3)),
                      max_leaves=14)


def determined_hasse(seqs: list[list[str]]) -> set[tuple[str, str]]:
    """Independent reference: the pairs ordered the same way in every sequence, reduced by networkx."""
    nodes = sorted({v for s in seqs for v in s})
    g = nx.DiGraph()
    g.add_nodes_from(nodes)
    for a, b in itertools.permutations(nodes, 2):
        if all(s.index(a) < s.index(b) for s in seqs):
            g.add_edge(a, b)
    return set(nx.transitive_reduction(g).edges)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(shape=SHAPES, k=st.integers(1, 6), seed=st.integers(0, 2**32 - 1))
def test_graph_is_the_hasse_diagram_of_what_the_demonstrations_determine(shape: object, k: int, seed: int) -> None:
    tree = label(shape)
    rng = np.random.default_rng(seed)
    seqs = [random_execution(tree, rng) for _ in range(k)]
    m = learn_sequences(seqs)
    assert set(m.graph.edges) == determined_hasse(seqs)
    # The learned tree denotes exactly the learned order, whatever the demonstrations were.
    assert (tree_order(m.htn, m.nodes) == m.order).all()
    assert sorted(leaves(m.htn)) == sorted(m.nodes)
    # The paper's baseline (pure Python) and our vectorised Algorithm 1 agree.
    p = learn_sequences(seqs, method="paper")
    assert set(p.graph.edges) == set(paper_baseline(seqs).edges)
    # The bench's word-for-word transcription gives the same graph.
    assert {(a, b) for a, bs in paper_literal(seqs).items() for b in bs} == set(p.graph.edges)


@settings(max_examples=60, deadline=None)
@given(shape=SHAPES)
def test_two_demonstrations_of_a_realizer_recover_a_series_parallel_order(shape: object) -> None:
    tree = label(shape)
    nodes = leaves(tree)
    truth = tree_order(tree, nodes)
    m = learn_sequences(list(realizer(tree)))
    col = [m.nodes.index(v) for v in nodes]
    assert (m.order[np.ix_(col, col)] == truth).all()

    def kinds(t: dict) -> set[str]:
        return {t["type"]} | {x for c in t["children"] for x in kinds(c)}

    assert "partial" not in kinds(m.htn)


def test_n_shaped_order_is_a_partial_node_not_a_wrong_tree() -> None:
    # a<c, b<c, b<d; a and d unordered: every linear extension of the N.
    nodes = ["a", "b", "c", "d"]
    rel = {("a", "c"), ("b", "c"), ("b", "d")}
    exts = [list(p) for p in itertools.permutations(nodes) if all(p.index(x) < p.index(y) for x, y in rel)]
    m = learn_sequences(exts)
    assert set(m.graph.edges) == rel
    assert m.htn["type"] == "partial"
    kids = [c["node"] for c in m.htn["children"]]
    assert sorted(kids) == nodes
    assert {(kids[a], kids[b]) for a, b in m.htn["ordering"]} == rel
    assert (tree_order(m.htn, m.nodes) == m.order).all()


def test_n_inside_a_larger_order_keeps_the_series_parallel_parts() -> None:
    # start ; N(a, b, c, d) where each of a and d is itself a parallel pair ; end
    rel = {("a", "c"), ("b", "c"), ("b", "d")}
    base = [list(p) for p in itertools.permutations("abcd") if all(p.index(x) < p.index(y) for x, y in rel)]
    seqs = []
    for k, e in enumerate(base):
        seq = ["s"]
        for v in e:
            seq += [f"{v}1", f"{v}2"] if (v in "ad" and k % 2) else ([f"{v}2", f"{v}1"] if v in "ad" else [v])
        seqs.append(seq + ["t"])
    m = learn_sequences(seqs)
    assert m.htn["type"] == "sequential"
    mid = m.htn["children"][1]
    assert mid["type"] == "partial" and len(mid["children"]) == 4
    assert sorted(c["type"] for c in mid["children"]) == ["parallel", "parallel", "primitive", "primitive"]
    assert (tree_order(m.htn, m.nodes) == m.order).all()


def test_paper_algorithm1_orphans_the_action_after_a_parallel_block() -> None:
    seqs = [["g1", "s1", "g2", "s2", "top"], ["g2", "s2", "g1", "s1", "top"]]
    hasse = learn_sequences(seqs)
    paper = learn_sequences(seqs, method="paper")
    assert set(hasse.graph.edges) == {("g1", "s1"), ("g2", "s2"), ("s1", "top"), ("s2", "top")}
    assert set(paper.graph.edges) == {("g1", "s1"), ("g2", "s2")}
    assert paper.graph.in_degree("top") == 0 and "top" in paper.graph
    # Both see the same PRM; only the graph construction differs.
    assert (hasse.prm == paper.prm).all()
    top, s1 = hasse.nodes.index("top"), hasse.nodes.index("s1")
    assert hasse.prm[top, s1] == 1 and hasse.prm[s1, top] == -1
    # ISA of the paper: s1 is an immediate successor of g1; top is nobody's.
    g1 = hasse.nodes.index("g1")
    assert hasse.isa[s1, g1] and not hasse.isa[top].any()


def test_interleaved_parallel_branches_are_recorded() -> None:
    blocks = learn_sequences([["a1", "a2", "b1", "b2"], ["b1", "b2", "a1", "a2"]])
    inter = learn_sequences([["a1", "b1", "a2", "b2"], ["b1", "a1", "b2", "a2"], ["a1", "a2", "b1", "b2"],
                             ["b1", "b2", "a1", "a2"]])
    assert blocks.htn["type"] == inter.htn["type"] == "parallel"
    assert blocks.htn["interleaved"] is False and blocks.htn["interleaved_in"] == 0
    assert inter.htn["interleaved"] is True and inter.htn["interleaved_in"] == 2


def test_repeated_ids_in_plain_sequences_are_numbered() -> None:
    m = learn_sequences([["pick", "place", "pick", "place"], ["pick", "place", "pick", "place"]])
    assert m.nodes == ["pick#1", "place#1", "pick#2", "place#2"]
    assert set(m.graph.edges) == set(itertools.pairwise(m.nodes))


def test_missing_actions_keep_support_and_do_not_break_others() -> None:
    m = learn_sequences([["a", "b", "c"], ["a", "c"], ["a", "c", "d"]])
    j = m.to_json()
    assert {n["id"]: n["support"] for n in j["nodes"]} == {"a": 3, "b": 1, "c": 3, "d": 1}
    assert set(m.graph.edges) == {("a", "b"), ("b", "c"), ("c", "d")}


def test_min_support_relaxes_all_to_a_fraction_and_cycles_are_broken() -> None:
    seqs = [["a", "b", "c"]] * 9 + [["b", "a", "c"]]
    assert set(learn_sequences(seqs).graph.edges) == {("a", "c"), ("b", "c")}
    assert set(learn_sequences(seqs, min_support=0.9).graph.edges) == {("a", "b"), ("b", "c")}
    # Pairwise sequences that only ever meet two at a time can form a cycle: the weakest pair loses.
    cyc = [["a", "b"]] * 3 + [["b", "c"]] * 3 + [["c", "a"]] * 2 + [["a", "c"]]
    m = learn_sequences(cyc, min_support=0.6)
    assert nx.is_directed_acyclic_graph(m.graph)
    assert m.conflicts == [("c", "a")]


def test_suggestion_without_grounding_is_the_dual_extension() -> None:
    # Only one order seen: nothing is grounded, the suggestion reverses every precedence.
    m = learn_sequences([["a", "b", "c"]])
    assert m.suggestion is not None and m.suggestion["order"] == ["c", "b", "a"]
    assert m.suggestion["reverses"] == m.suggestion["tests"] == 3


def test_realizer_intersection_is_the_order() -> None:
    tree = label(("seq", [("par", [("seq", [None, None]), None, ("par", [None, None])]), None]))
    nodes = leaves(tree)
    l1, l2 = realizer(tree)
    inter = np.array([[l1.index(a) < l1.index(b) and l2.index(a) < l2.index(b) for b in nodes] for a in nodes])
    assert (inter == tree_order(tree, nodes)).all()
    assert decompose(tree_order(tree, nodes), nodes)["type"] == "sequential"


@settings(max_examples=80, deadline=None)
@given(n=st.integers(1, 24), density=st.floats(0.02, 0.5), seed=st.integers(0, 2**32 - 1))
def test_decomposition_of_any_order_is_exact(n: int, density: float, seed: int) -> None:
    from ingest.taskgraph.precedence import transitive_closure

    rng = np.random.default_rng(seed)
    order = transitive_closure(np.triu(rng.random((n, n)) < density, 1))
    nodes = [f"v{i}" for i in range(n)]
    tree = decompose(order, nodes)
    assert (tree_order(tree, nodes) == order).all()
    assert sorted(leaves(tree)) == sorted(nodes)

    def check(t: dict) -> None:
        if t["type"] == "partial":
            # Prime: at least 4 children (the smallest prime order is the N), none a series/parallel split.
            assert len(t["children"]) >= 4
        if t["type"] in ("sequential", "parallel"):
            assert len(t["children"]) >= 2
            assert all(c["type"] != t["type"] for c in t["children"])
        for c in t["children"]:
            check(c)

    check(tree)


def test_a_demonstration_without_a_parallel_nodes_actions_does_not_count_as_interleaving_it() -> None:
    m = learn_sequences([["x", "g1", "s1", "g2", "s2"], ["x", "g2", "s2", "g1", "s1"], ["x"]])
    par = m.htn["children"][1]
    assert m.htn["type"] == "sequential" and par["type"] == "parallel"
    assert par["interleaved"] is False and par["interleaved_in"] == 0
    inter = learn_sequences([["x", "g1", "g2", "s1", "s2"], ["x", "g1", "s1", "g2", "s2"],
                             ["x", "g2", "s2", "g1", "s1"], ["x"]])
    assert inter.htn["children"][1]["interleaved_in"] == 1


@settings(max_examples=200, deadline=None)
@given(st.lists(st.lists(st.sampled_from("abcdef"), max_size=8), max_size=6), st.booleans(), st.data())
def test_positions_equal_one_assignment_per_sequence(seqs: list[list[str]], timed: bool, data: st.DataObject) -> None:
    """The one-scatter positions array equals filling it row by row (a repeated id keeps its last place)."""
    nodes = list("abcdef")
    times = [data.draw(st.lists(st.floats(-10, 10), min_size=len(s), max_size=len(s))) for s in seqs] if timed else None
    want = np.full((len(seqs), len(nodes)), np.nan)
    for k, s in enumerate(seqs):
        for i, v in enumerate(s):
            want[k, nodes.index(v)] = times[k][i] if times is not None else float(i)
    assert np.array_equal(positions(seqs, nodes, times), want, equal_nan=True)
