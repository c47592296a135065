"""Exports of a task model: JSON, GraphML, DOT, SVG, PNG and HDDL (solved by a real HTN planner)."""

from __future__ import annotations

import itertools
import json
import struct
import xml.etree.ElementTree as ET
from pathlib import Path

import networkx as nx
import pytest
from lackgen import lack_demo
from plans import check_hddl_plan

from ingest import export
from ingest.export.planning import action_names
from ingest.formats import parse_document
from ingest.taskgraph.model import TaskModel, learn, learn_sequences

SVG = "{http://www.w3.org/2000/svg}"


def big_model() -> TaskModel:
    """Five legs and a flip: 31 actions."""
    orders = [[1, 2, 3, 4, 5], [5, 4, 3, 2, 1], [2, 4, 1, 5, 3]]
    return learn([parse_document(lack_demo(o, f"d{k}", flips=1)) for k, o in enumerate(orders)])


def n_model() -> TaskModel:
    rel = {("a", "c"), ("b", "c"), ("b", "d")}
    exts = [list(p) for p in itertools.permutations("abcd") if all(p.index(x) < p.index(y) for x, y in rel)]
    return learn_sequences([["start", *e, "end"] for e in exts], task="n_task")


def test_json_is_serialisable_and_has_the_contract_keys() -> None:
    j = json.loads(export.render(big_model(), "json")[0])
    assert set(j) >= {"task", "nodes", "edges", "htn", "prm", "demonstrations", "suggestion", "unconfirmed"}
    assert len(j["prm"]["labels"]) == len(j["prm"]["matrix"]) == len(j["nodes"]) == 31
    assert set(j["nodes"][0]) == {"id", "primitive", "role", "motion", "object", "paired_with", "support"}


def test_graphml_round_trips_through_networkx(tmp_path: Path) -> None:
    m = big_model()
    path = tmp_path / "g.graphml"
    path.write_text(export.graphml(m))
    g = nx.read_graphml(path)
    assert set(g.nodes) == set(m.graph.nodes) and set(g.edges) == set(m.graph.edges)
    assert g.nodes["hold_table_top@screw_table_leg3"]["role"] == "assistant"
    assert all(g.edges[e]["support"] == m.graph.edges[e]["support"] for e in g.edges)
    assert json.loads(g.graph["htn"]) == json.loads(json.dumps(m.htn))


def test_dot_names_every_node_and_edge() -> None:
    m = big_model()
    text = export.dot(m)
    assert text.startswith('digraph "ikea_lack" {') and text.rstrip().endswith("}")
    for a, b in m.graph.edges:
        assert f'"{a}" -> "{b}"' in text


def _boxes(root: ET.Element, cls: str) -> list[tuple[float, float, float, float]]:
    out = []
    for g in root.iter(f"{SVG}g"):
        if g.get("class") == cls:
            r = g.find(f"{SVG}rect")
            assert r is not None
            out.append((float(r.get("x")), float(r.get("y")), float(r.get("width")), float(r.get("height"))))  # type: ignore[arg-type]
    return out


def test_svg_is_well_formed_with_one_node_element_per_node_and_no_overlaps() -> None:
    m = big_model()
    root = ET.fromstring(export.svg(m).encode())
    assert root.tag == f"{SVG}svg"
    boxes = _boxes(root, "node")
    assert len(boxes) == len(m.nodes) == 31
    ids = {g.get("id") for g in root.iter(f"{SVG}g") if g.get("class") == "node"}
    assert ids == {f"node-{v}" for v in m.nodes}
    leaves = _boxes(root, "htn-primitive")
    assert len(leaves) == 31
    for group in (boxes, leaves):
        for (x1, y1, w1, h1), (x2, y2, w2, h2) in itertools.combinations(group, 2):
            assert x1 + w1 <= x2 or x2 + w2 <= x1 or y1 + h1 <= y2 or y2 + h2 <= y1
    w, h = float(root.get("width")), float(root.get("height"))  # type: ignore[arg-type]
    for x, y, bw, bh in boxes + leaves:
        assert 0 <= x and x + bw <= w and 0 <= y and y + bh <= h
    assert len([p for p in root.iter(f"{SVG}path") if p.get("class") == "edge"]) == m.graph.number_of_edges()
    only_graph = ET.fromstring(export.svg(m, "graph").encode())
    assert not _boxes(only_graph, "htn-primitive") and len(_boxes(only_graph, "node")) == 31


def test_png_has_signature_and_sane_size() -> None:
    data = export.png(big_model())
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    width, height = struct.unpack(">II", data[16:24])
    assert 400 <= width <= 12000 and 300 <= height <= 12000


def _solve(domain: str, problem: str, tmp_path: Path) -> list[str]:
    from unified_planning.io import PDDLReader
    from unified_planning.shortcuts import OneshotPlanner, get_environment

    get_environment().credits_stream = None
    (tmp_path / "domain.hddl").write_text(domain)
    (tmp_path / "problem.hddl").write_text(problem)
    prob = PDDLReader().parse_problem(str(tmp_path / "domain.hddl"), str(tmp_path / "problem.hddl"))
    with OneshotPlanner(name="aries") as planner:
        result = planner.solve(prob)
    assert result.plan is not None, result.status
    return [a.action.name for a in result.plan.action_plan.actions]


@pytest.mark.parametrize("make", [big_model, n_model], ids=["lack5+flip", "n_shape"])
def test_hddl_parses_and_aries_plans_every_primitive_once_in_a_graph_order(make, tmp_path: Path) -> None:  # noqa: ANN001
    m = make()
    j = m.to_json()
    domain, problem = export.hddl(m)
    plan = _solve(domain, problem, tmp_path)
    check_hddl_plan(j, plan)
    meantime = j["temporal"]["meantime"]
    back = action_names(j)
    steps = [back[a] for a in plan if not (back[a] in meantime and a.endswith("_end"))]
    pos = {v: k for k, v in enumerate(steps)}
    assert all(pos[a] < pos[b] for a, b in m.graph.edges if a not in meantime and b not in meantime)
    if make is n_model:
        assert ":ordering" in domain
    else:
        assert len(meantime) == 5
