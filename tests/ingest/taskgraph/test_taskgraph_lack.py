"""Task graphs and task models of LACK demonstrations (segments/1), through ``learn`` and ``taskkb graph``."""

from __future__ import annotations

import itertools
import json
from pathlib import Path

import networkx as nx
import pytest
from lackgen import lack_demo, leg_chain, leg_tree

from app.cli import main as cli
from ingest.formats import Segments, parse_document, parse_file
from ingest.taskgraph.htn import leaves, tree_order
from ingest.taskgraph.model import learn


def demos(orders: list[list[int]], **kw: object) -> list[Segments]:
    return [parse_document(lack_demo(o, f"d{k}", **kw)) for k, o in enumerate(orders)]  # type: ignore[misc]


def chain_edges(leg: int) -> set[tuple[str, str]]:
    c = leg_chain(leg)
    return set(itertools.pairwise(c))


def par(*kids: object) -> tuple[str, list]:
    return ("parallel", sorted(kids, key=str))


def shape(t: dict) -> object:
    """The tree with leaves as node ids and inner nodes as (type, children); parallel children sorted."""
    if t["type"] == "primitive":
        return t["node"]
    kids = [shape(c) for c in t["children"]]
    return (t["type"], sorted(kids, key=str) if t["type"] == "parallel" else kids)


def test_paper_lack_case_two_legs_both_orders() -> None:
    m = learn(demos([[1, 2], [2, 1]]))
    assert set(m.graph.edges) == chain_edges(1) | chain_edges(2)
    assert shape(m.htn) == par(("sequential", leg_tree(1)), ("sequential", leg_tree(2)))
    assert m.htn["interleaved"] is False
    j = m.to_json()
    assert {n["id"] for n in j["nodes"]} == set(leg_chain(1) + leg_chain(2))
    hold = next(n for n in j["nodes"] if n["id"] == "hold_table_top@screw_table_leg1")
    assert (hold["primitive"], hold["role"], hold["motion"], hold["object"]) == ("hold_table_top", "assistant", "hold", "table_top")
    assert hold["paired_with"] == "screw_table_leg1" and hold["support"] == 2
    assert next(n for n in j["nodes"] if n["id"] == "handover_table_leg2")["role"] == "joint"


def test_one_leg_order_only_learns_a_sequence_and_suggests_the_other() -> None:
    m = learn(demos([[1, 2], [1, 2]]))
    assert shape(m.htn) == ("sequential", leg_tree(1) + leg_tree(2))
    j = m.to_json()
    assert ["screw_table_leg1", "grasp_table_leg2"] in j["unconfirmed"]["edges"]
    # Physically grounded steps of one leg are confirmed: same object, different primitives.
    assert ["grasp_table_leg1", "move_table_leg1_by_assistant"] not in j["unconfirmed"]["edges"]
    order = j["suggestion"]["order"]
    assert order.index("screw_table_leg2") < order.index("grasp_table_leg1")  # leg 2 first
    # Following the suggestion reveals the parallel structure.
    leg2_first = [n for n in order if n.endswith("leg2") or n.endswith("leg2_by_assistant")]
    assert leg2_first == [n for n in order if "leg2" in n]
    m2 = learn(demos([[1, 2], [1, 2], [2, 1]]))
    assert m2.htn["type"] == "parallel"


def test_four_legs_and_a_final_flip_is_a_join() -> None:
    m = learn(demos([[1, 2, 3, 4], [4, 3, 2, 1]], flips=1))
    legs = [("sequential", leg_tree(k)) for k in (1, 2, 3, 4)]
    assert shape(m.htn) == ("sequential", [par(*legs), "move_table_top"])
    assert set(m.graph.predecessors("move_table_top")) == {f"screw_table_leg{k}" for k in (1, 2, 3, 4)}
    # The paper's Algorithm 1 leaves the join orphaned.
    p = learn(demos([[1, 2, 3, 4], [4, 3, 2, 1]], flips=1), method="paper")
    assert p.graph.in_degree("move_table_top") == 0
    assert set(p.graph.edges) == set(m.graph.edges) - {(f"screw_table_leg{k}", "move_table_top") for k in (1, 2, 3, 4)}


def test_repeated_primitive_without_pair_is_numbered_by_occurrence() -> None:
    m = learn(demos([[1, 2], [2, 1]], flips=2))
    assert {"move_table_top#1", "move_table_top#2"} <= set(m.nodes)
    assert ("move_table_top#1", "move_table_top#2") in m.graph.edges
    assert m.graph.has_edge("screw_table_leg1", "move_table_top#1")
    # Told apart by pairing: one hold per screw, each ordered with its own leg only.
    assert m.graph.has_edge("hold_table_top@screw_table_leg2", "screw_table_leg2")
    assert not nx.has_path(m.graph, "hold_table_top@screw_table_leg1", "screw_table_leg2")


def test_missing_action_keeps_support_and_the_others_relation() -> None:
    full = lack_demo([1, 2], "full")
    partial = lack_demo([2, 1], "partial")
    partial["segments"] = [s for s in partial["segments"] if not (s["motion"] == "grasp" and s["object"] == "table_leg1")]
    m = learn([parse_document(full), parse_document(partial)])
    j = m.to_json()
    support = {n["id"]: n["support"] for n in j["nodes"]}
    assert support["grasp_table_leg1"] == 1 and support["screw_table_leg1"] == 2
    # grasp leg 1 was only seen in the leg-1-first demonstration, so it precedes leg 2 there;
    # the rest of leg 1 was seen in both orders and stays parallel to leg 2.
    assert shape(m.htn) == ("sequential", ["grasp_table_leg1", par(
        ("sequential", leg_tree(1)[1:]), ("sequential", leg_tree(2)))])
    assert ("grasp_table_leg1", "move_table_leg1_by_assistant") in m.graph.edges


def test_prm_is_the_papers_definition() -> None:
    ds = demos([[1, 2], [2, 1], [1, 2]])
    m = learn(ds)
    j = m.to_json()
    labels, mat = j["prm"]["labels"], j["prm"]["matrix"]
    seqs = m.sequences
    for i, a in enumerate(labels):
        for k, b in enumerate(labels):
            b_first = all(s.index(b) < s.index(a) for s in seqs)
            a_first = all(s.index(a) < s.index(b) for s in seqs)
            want = 1 if (i != k and b_first) else (-1 if (i != k and a_first) else 0)
            assert mat[i][k] == want, (a, b)
    assert set(j) >= {"task", "nodes", "edges", "htn", "prm"}
    for e in j["edges"]:
        assert set(e) >= {"source", "target", "support"} and e["support"] == 1.0


def test_tree_denotes_the_learned_order() -> None:
    m = learn(demos([[1, 2, 3], [3, 1, 2], [2, 3, 1]], flips=1))
    assert (tree_order(m.htn, m.nodes) == m.order).all()
    assert sorted(leaves(m.htn)) == sorted(m.nodes)


def _write(tmp: Path, docs: list[dict]) -> list[str]:
    paths = []
    for d in docs:
        p = tmp / f"{d['demo_id']}.segments.json"
        p.write_text(json.dumps(d))
        paths.append(str(p))
    return paths


def test_cli_one_corrupted_demo_among_twenty_with_min_support(tmp_path: Path) -> None:
    orders = [[1, 2] if k % 2 else [2, 1] for k in range(20)]
    docs = [lack_demo(o, f"d{k}", swap_move_screw=1 if k == 7 else None) for k, o in enumerate(orders)]
    paths = _write(tmp_path, docs)
    clean_paths = [p for k, p in enumerate(paths) if k != 7]
    outs = {}
    for name, args in {"strict": paths, "relaxed": [*paths, "--min-support", "0.95"], "clean": clean_paths}.items():
        out = tmp_path / f"{name}.json"
        assert cli(["graph", *args, "-o", str(out)]) == 0
        outs[name] = json.loads(out.read_text())
    edges = {k: {(e["source"], e["target"]) for e in v["edges"]} for k, v in outs.items()}
    assert edges["relaxed"] == edges["clean"] == chain_edges(1) | chain_edges(2)
    assert ("move_table_leg1", "hold_table_top@screw_table_leg1") not in edges["strict"]
    assert shape(outs["relaxed"]["htn"]) == shape(outs["clean"]["htn"])
    support = {(e["source"], e["target"]): e["support"] for e in outs["relaxed"]["edges"]}
    assert support[("hold_table_top@screw_table_leg1", "screw_table_leg1")] == pytest.approx(0.95)


def test_cli_formats_and_errors(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    paths = _write(tmp_path, [lack_demo([1, 2], "a"), lack_demo([2, 1], "b")])
    for fmt in ("graphml", "dot", "svg", "png"):
        out = tmp_path / f"g.{fmt}"
        assert cli(["graph", *paths, "--format", fmt, "-o", str(out)]) == 0
        assert out.stat().st_size > 100
    assert cli(["graph", *paths, "--format", "hddl", "-o", str(tmp_path / "hddl")]) == 0
    assert (tmp_path / "hddl" / "domain.hddl").read_text().startswith("(define (domain")
    assert (tmp_path / "hddl" / "problem.hddl").exists()
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({**lack_demo([1], "x"), "format": "segments/9"}))
    out = tmp_path / "never.json"
    assert cli(["graph", *paths, str(bad), "-o", str(out)]) == 2
    assert "format" in capsys.readouterr().err and not out.exists()
    assert cli(["graph", *paths, "--min-support", "0.5", "-o", str(out)]) == 2
    assert "--min-support" in capsys.readouterr().err and not out.exists()
    assert cli(["graph", *paths, "--format", "hddl"]) == 2
    other = {**lack_demo([1], "y"), "task": "other_task"}
    assert cli(["graph", *paths, *_write(tmp_path, [other]), "-o", str(out)]) == 2
    assert "different tasks" in capsys.readouterr().err and not out.exists()


def test_example_truth_files(examples_dir: Path) -> None:
    ds = [parse_file(str(p)) for p in sorted(examples_dir.glob("*.truth.json"))]
    m = learn(ds)  # type: ignore[arg-type]
    # Both examples assemble leg 1 first: one sequence, its cross-leg edge unconfirmed.
    assert m.htn["type"] == "sequential"
    assert nx.is_directed_acyclic_graph(m.graph) and nx.is_weakly_connected(m.graph)
    assert m.to_json()["suggestion"]["order"][-1] == "screw_table_leg1"


def test_cli_reads_tracks_through_the_parser(examples_dir: Path, tmp_path: Path) -> None:
    tracks = sorted(str(p) for p in examples_dir.glob("*.tracks.json"))
    truth = sorted(str(p) for p in examples_dir.glob("*.truth.json"))
    outs = []
    for name, files in (("tracks", tracks), ("truth", truth)):
        out = tmp_path / f"{name}.json"
        assert cli(["graph", *files, "-o", str(out)]) == 0
        outs.append(json.loads(out.read_text()))
    assert {n["id"] for n in outs[0]["nodes"]} == {n["id"] for n in outs[1]["nodes"]}
    assert shape(outs[0]["htn"]) == shape(outs[1]["htn"])
