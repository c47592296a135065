"""Task graph interchange formats: GraphML (networkx round-trip) and Graphviz DOT. Input: the model JSON."""

from __future__ import annotations

import io
import json
from typing import Any

import networkx as nx

NODE_KEYS = ("primitive", "role", "motion", "object", "paired_with", "support")


def to_networkx(model: dict[str, Any]) -> nx.DiGraph:
    """The task graph with node and edge attributes (None dropped: GraphML has no null)."""
    g = nx.DiGraph(task=str(model.get("task", "")), htn=json.dumps(model.get("htn"), sort_keys=True))
    for n in model["nodes"]:
        g.add_node(n["id"], **{k: n[k] for k in NODE_KEYS if n.get(k) is not None})
    for e in model["edges"]:
        g.add_edge(e["source"], e["target"], **{k: v for k, v in e.items() if k not in ("source", "target") and v is not None})
    return g


def graphml(model: dict[str, Any]) -> str:
    """GraphML of the task graph; the HTN rides along as a JSON graph attribute."""
    buf = io.BytesIO()
    nx.write_graphml(to_networkx(model), buf, encoding="utf-8")
    return buf.getvalue().decode("utf-8")


def _q(s: object) -> str:
    return '"' + str(s).replace("\\", "\\\\").replace('"', '\\"') + '"'


def dot(model: dict[str, Any]) -> str:
    """Graphviz DOT of the task graph, left to right; unconfirmed edges dashed."""
    fill = {"main": "#cfe2ff", "assistant": "#ffe5c2", "joint": "#d3f2d3"}
    lines = [f"digraph {_q(model.get('task', 'task'))} {{", "  rankdir=LR;",
             '  node [shape=box, style="rounded,filled", fontname="Helvetica"];']
    for n in model["nodes"]:
        lines.append(f"  {_q(n['id'])} [fillcolor={_q(fill.get(n.get('role') or '', '#eeeeee'))}, "
                     f"tooltip={_q('support ' + str(n.get('support')))}];")
    for e in model["edges"]:
        style = "" if e.get("confirmed", True) else ", style=dashed"
        lines.append(f"  {_q(e['source'])} -> {_q(e['target'])} [label={_q(e.get('support', ''))}{style}];")
    lines.append("}")
    return "\n".join(lines) + "\n"
