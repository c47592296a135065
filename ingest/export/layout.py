"""Layouts for drawing task graphs and task trees without Graphviz.

- DAG: layers by longest path from the sources (a node sits one column right of its latest
  predecessor), long edges routed through dummy points, then barycentre sweeps (down and up, 12
  rounds) to reduce crossings; columns as wide as their longest label. O(sweeps * (n + e) log n).
- Tree: one row per leaf, left to right by depth (root on the left), every inner node at the mean
  height of its children (a dendrogram), which stays readable for any number of primitives. O(n).

Coordinates are in pixels (SVG units), y growing downwards.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import networkx as nx

CHAR_W = 6.8  # px per character at font size 12
ROW_H = 34.0
PAD = 18.0
COL_GAP = 70.0


def label_width(text: str) -> float:
    return max(40.0, len(text) * CHAR_W + 16.0)


@dataclass
class DagLayout:
    pos: dict[str, tuple[float, float]]  # centre of each node box
    width: dict[str, float]
    routes: dict[tuple[str, str], list[tuple[float, float]]]  # dummy bend points of long edges
    size: tuple[float, float]
    layer: dict[str, int] = field(default_factory=dict)


def dag_layout(nodes: list[str], edges: list[tuple[str, str]], labels: dict[str, str] | None = None) -> DagLayout:
    """Layered left-to-right layout of a DAG (see module doc)."""
    labels = labels or {v: v for v in nodes}
    g = nx.DiGraph()
    g.add_nodes_from(nodes)
    g.add_edges_from(edges)
    layer: dict[str, int] = {}
    for v in nx.topological_sort(g):
        layer[v] = max((layer[u] + 1 for u in g.predecessors(v)), default=0)
    # Dummy chain for every edge spanning more than one layer, so barycentres see it.
    h = nx.DiGraph()
    h.add_nodes_from(nodes)
    chains: dict[tuple[str, str], list[str]] = {}
    lay = dict(layer)
    for a, b in edges:
        prev = a
        chain = []
        for k in range(layer[a] + 1, layer[b]):
            d = f"\0{a}\0{b}\0{k}"
            lay[d] = k
            h.add_edge(prev, d)
            chain.append(d)
            prev = d
        h.add_edge(prev, b)
        chains[(a, b)] = chain
    n_layers = max(lay.values(), default=-1) + 1
    rows: list[list[str]] = [[] for _ in range(n_layers)]
    for v in sorted(lay, key=lambda v: (lay[v], nodes.index(v) if v in layer else len(nodes))):
        rows[lay[v]].append(v)
    idx = {v: i for r in rows for i, v in enumerate(r)}
    for sweep in range(12):
        rng = range(1, n_layers) if sweep % 2 == 0 else range(n_layers - 2, -1, -1)
        for li in rng:
            nb = h.predecessors if sweep % 2 == 0 else h.successors

            def bary(v: str, nb: Any = nb) -> float:
                ps = [idx[u] for u in nb(v)]
                return sum(ps) / len(ps) if ps else idx[v]

            rows[li].sort(key=lambda v: (bary(v), idx[v]))
            for i, v in enumerate(rows[li]):
                idx[v] = i
    col_w = [max((label_width(labels[v]) for v in r if v in layer), default=20.0) for r in rows]
    xs, x = [], PAD
    for w in col_w:
        xs.append(x + w / 2)
        x += w + COL_GAP
    tallest = max((len(r) for r in rows), default=1)
    height = tallest * ROW_H + 2 * PAD
    pos: dict[str, tuple[float, float]] = {}
    for li, r in enumerate(rows):
        top = (height - len(r) * ROW_H) / 2
        for i, v in enumerate(r):
            pos[v] = (xs[li], top + (i + 0.5) * ROW_H)
    routes = {e: [pos[d] for d in ch] for e, ch in chains.items()}
    real = {v: pos[v] for v in nodes}
    return DagLayout(real, {v: label_width(labels[v]) for v in nodes}, routes,
                     (max(x - COL_GAP + PAD, 80.0), max(height, 60.0)), layer)


@dataclass
class TreeLayout:
    items: list[dict[str, Any]]  # {"id", "kind", "label", "x", "y", "parent"}
    size: tuple[float, float]


TREE_LABEL = {"sequential": "sequential \u2192", "parallel": "parallel \u2225", "partial": "partial \u25c7"}


def tree_layout(tree: dict[str, Any], labels: dict[str, str] | None = None) -> TreeLayout:
    """Dendrogram layout of an HTN tree (see module doc)."""
    labels = labels or {}
    items: list[dict[str, Any]] = []
    counter = {"leaf": 0}
    depth_w = 130.0

    def rec(t: dict[str, Any], depth: int, parent: int | None) -> float:
        me = len(items)
        if t["type"] == "primitive":
            y = PAD + (counter["leaf"] + 0.5) * ROW_H
            counter["leaf"] += 1
            items.append({"id": me, "kind": "primitive", "node": t["node"],
                          "label": labels.get(t["node"], t["node"]), "depth": depth, "y": y, "parent": parent})
            return y
        label = TREE_LABEL[t["type"]]
        if t["type"] == "parallel" and t.get("interleaved"):
            label += " (interleaved)"
        items.append({"id": me, "kind": t["type"], "label": label, "depth": depth, "y": 0.0, "parent": parent,
                      "ordering": t.get("ordering")})
        ys = [rec(c, depth + 1, me) for c in t["children"]]
        items[me]["y"] = sum(ys) / len(ys) if ys else PAD
        return items[me]["y"]

    rec(tree, 0, None)
    max_depth = max((it["depth"] for it in items), default=0)
    # Leaves line up in one column at the right, like Figure 5b's bottom row.
    for it in items:
        it["x"] = PAD + 50 + (max_depth if it["kind"] == "primitive" else it["depth"]) * depth_w
    leaf_w = max((label_width(it["label"]) for it in items if it["kind"] == "primitive"), default=40.0)
    width = PAD + 50 + max_depth * depth_w + leaf_w + 2 * PAD
    height = counter["leaf"] * ROW_H + 2 * PAD
    return TreeLayout(items, (width, max(height, 60.0)))
