"""Layouts for drawing task graphs and task trees without Graphviz.

- DAG: layers by longest path from the sources (a node sits one column right of its latest
  predecessor), long edges routed through dummy points, then barycentre sweeps (down and up, 12
  rounds) to reduce crossings; columns as wide as their longest label. O(sweeps * (n + e) log n).
- Tree: one row per leaf, left to right by depth (root on the left), every inner node at the mean
  height of its children (a dendrogram), which stays readable for any number of primitives. O(n).

Coordinates are in pixels (SVG units), y growing downwards.

The DAG layout is the layered method of Sugiyama, Tagawa and Toda (Methods for visual understanding
of hierarchical system structures, IEEE Trans. Systems, Man, and Cybernetics 11(2), 1981): layers,
dummy vertices on long edges, barycentric crossing reduction.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import networkx as nx

__all__ = [
    "CHAR_W",
    "ROW_H",
    "PAD",
    "COL_GAP",
    "TREE_LABEL",
    "label_width",
    "DagLayout",
    "dag_layout",
    "TreeLayout",
    "tree_layout",
]

CHAR_W = 6.8  # px per character at font size 12
ROW_H = 34.0  # px per row of nodes (DAG columns and tree leaves)
PAD = 18.0  # px margin
COL_GAP = 70.0  # px between layer columns, room for the edges


def label_width(text: str) -> float:
    """The width in pixels of a node box for ``text``: characters plus padding, at least 40.

    Examples
    --------
    >>> label_width("a"), label_width("hold_table_top")
    (40.0, 111.2)
    """
    return max(40.0, len(text) * CHAR_W + 16.0)


@dataclass
class DagLayout:
    """A layered drawing of a DAG.

    Attributes
    ----------
    pos : dict of str to (float, float)
        Centre of each node box.
    width : dict of str to float
        Width of each node box (:func:`label_width`).
    routes : dict of (str, str) to list of (float, float)
        For every edge, the bend points (dummy vertices) it passes through; empty for an edge
        between adjacent layers.
    size : (float, float)
        Width and height of the drawing.
    layer : dict of str to int
        The column of each node, 0 for sources.
    """

    pos: dict[str, tuple[float, float]]  # centre of each node box
    width: dict[str, float]
    routes: dict[tuple[str, str], list[tuple[float, float]]]  # dummy bend points of long edges
    size: tuple[float, float]
    layer: dict[str, int] = field(default_factory=dict)


def dag_layout(nodes: list[str], edges: list[tuple[str, str]], labels: dict[str, str] | None = None) -> DagLayout:
    """Layered left-to-right layout of a DAG.

    Each node's layer is the length of the longest path from a source to it; an edge spanning
    several layers gets a dummy vertex in every layer between; then 12 barycentre sweeps (down,
    up, ...) sort each layer by the mean position of its neighbours in the previous one.

    Parameters
    ----------
    nodes : list of str
        The nodes; their order is the initial order within each layer.
    edges : list of (str, str)
        Edges between ``nodes``; together acyclic.
    labels : dict of str to str, optional
        The text of each node (default its id), for the box widths.

    Returns
    -------
    DagLayout

    Raises
    ------
    networkx.NetworkXUnfeasible
        If the edges contain a cycle.
    KeyError
        If ``labels`` misses a node.

    Notes
    -----
    O(sweeps * (n + d + e) log n) for d dummy vertices, plus O(n (n + d)) for the initial order.
    Longest-path layering, dummy vertices and barycentric ordering are the steps of Sugiyama,
    Tagawa and Toda 1981 (see the module docstring); no coordinate-assignment phase beyond
    centring each column.

    Examples
    --------
    >>> lay = dag_layout(["a", "b", "c"], [("a", "b"), ("b", "c"), ("a", "c")])
    >>> lay.layer, lay.routes[("a", "c")]
    ({'a': 0, 'b': 1, 'c': 2}, [(148.0, 69.0)])
    >>> lay.size
    (296.0, 104.0)
    """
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
    """A dendrogram drawing of a hierarchical task model.

    Attributes
    ----------
    items : list of dict
        One per tree node in depth-first order: ``id`` (its index), ``kind`` (the node type),
        ``label``, ``depth``, ``x``, ``y``, ``parent`` (an ``id`` or None), and ``node`` for
        primitives, ``ordering`` for inner nodes.
    size : (float, float)
        Width and height of the drawing.
    """

    items: list[dict[str, Any]]  # {"id", "kind", "label", "x", "y", "parent"}
    size: tuple[float, float]


#: The label of each inner node type.
TREE_LABEL = {"sequential": "sequential \u2192", "parallel": "parallel \u2225", "partial": "partial \u25c7",
              "meantime": "meantime \u2283"}


def tree_layout(tree: dict[str, Any], labels: dict[str, str] | None = None) -> TreeLayout:
    """Dendrogram layout of a hierarchical task model.

    One row per leaf, top to bottom in tree order; every inner node at the mean height of its
    children and at a column for its depth (root on the left); all leaves in one column at the
    right, like the bottom row of the paper's Figure 5b.

    Parameters
    ----------
    tree : dict
        A tree of :func:`~ingest.taskgraph.htn.decompose` (the model JSON's ``htn``).
    labels : dict of str to str, optional
        Text for primitive nodes (default their id).

    Returns
    -------
    TreeLayout

    Raises
    ------
    KeyError
        If an inner node's type is not in :data:`TREE_LABEL`.

    Notes
    -----
    O(n) for n tree nodes. Interleaved parallel nodes are labelled ``(interleaved)``.

    Examples
    --------
    >>> tree = {"type": "sequential", "children": [
    ...     {"type": "primitive", "node": "a", "children": []},
    ...     {"type": "parallel", "interleaved": False, "children": [
    ...         {"type": "primitive", "node": "b", "children": []},
    ...         {"type": "primitive", "node": "c", "children": []}]}]}
    >>> lay = tree_layout(tree)
    >>> [(it["kind"], it["depth"], it["y"]) for it in lay.items]  # doctest: +NORMALIZE_WHITESPACE
    [('sequential', 0, 60.5), ('primitive', 1, 35.0), ('parallel', 1, 86.0),
     ('primitive', 2, 69.0), ('primitive', 2, 103.0)]
    """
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
