"""Hierarchical task model: the learned precedence order as a tree (paper section III.B, Figure 5b).

The tree is the modular decomposition of the order (series-parallel decomposition where it exists):

- the components of the *comparability* graph of a set, when there are several, are ``parallel``
  children (nothing orders one against another);
- otherwise the components of the *incomparability* graph, when there are several, are totally
  ordered: they are ``sequential`` children, earliest first;
- otherwise the set is prime (the order contains an N: a<c, b<c, b<d, with a, d incomparable): it has
  no exact series-parallel tree, so a ``partial`` node holds its maximal modules as children and the
  cover pairs of their quotient order as explicit ``ordering`` (child indices), never a wrong tree.

Recurse into every child. Node JSON: ``{"type", "children", "node" (primitive), "ordering" (partial),
"interleaved" (parallel: were branches ever interleaved in a demonstration), "interleaved_in"}``.
"""

from __future__ import annotations

from typing import Any

import networkx as nx
import numpy as np

Tree = dict[str, Any]


def _components(adj: np.ndarray) -> list[np.ndarray]:
    """Connected components of a symmetric bool matrix, as sorted index arrays, by breadth-first
    frontier expansion with numpy row ORs. O(n^2 * diameter / word)."""
    left = np.ones(adj.shape[0], dtype=bool)
    out: list[np.ndarray] = []
    while left.any():
        comp = np.zeros_like(left)
        comp[int(np.argmax(left))] = True
        frontier = comp.copy()
        while frontier.any():
            frontier = adj[frontier].any(axis=0) & ~comp
            comp |= frontier
        out.append(np.flatnonzero(comp))
        left &= ~comp
    return out


def _relation_codes(order: np.ndarray) -> np.ndarray:
    """codes[z, m]: 1 when z < m, 2 when m < z, 0 otherwise."""
    return order.astype(np.int8) + 2 * order.T.astype(np.int8)


def _module_within(codes: np.ndarray, seed: list[int], outside: np.ndarray) -> np.ndarray | None:
    """The smallest module containing ``seed`` (grown by its splitters: outside elements related
    differently to two members), or None as soon as it reaches an element of ``outside``.
    O(n * |M|) per round, at most n rounds."""
    n = codes.shape[0]
    member = np.zeros(n, dtype=bool)
    member[seed] = True
    while True:
        sub = codes[:, member]
        split = (sub.min(axis=1) != sub.max(axis=1)) & ~member
        if not split.any():
            return member
        if (split & outside).any():
            return None
        member |= split


def maximal_modules(order: np.ndarray) -> list[np.ndarray]:
    """The maximal proper modules of a prime order (they partition it). y is in x's block iff the
    smallest module of {x, y} is proper; a growing module that reaches another block, or a y known
    to be outside x's block, cannot be proper, so it is abandoned there. O(n^4) worst case, for the
    prime part only (about a second for a random prime order of 200 nodes)."""
    n = order.shape[0]
    codes = _relation_codes(order)
    assigned = np.zeros(n, dtype=bool)
    out: list[np.ndarray] = []
    for x in range(n):
        if assigned[x]:
            continue
        block = np.zeros(n, dtype=bool)
        block[x] = True
        outside = assigned.copy()
        for y in range(n):
            if y == x or block[y] or outside[y]:
                continue
            m = _module_within(codes, [x, y], outside)
            if m is None or m.all():
                outside[y] = True
            else:
                block |= m
        assigned |= block
        out.append(np.flatnonzero(block))
    return out


def decompose(order: np.ndarray, nodes: list[str]) -> Tree:
    """The hierarchical task model of a strict order (bool n x n, ``order[i, j]``: i before j).
    Children of parallel nodes keep the order of ``nodes``. O(n^3) for series-parallel orders."""
    order = np.asarray(order, dtype=bool)
    if order.shape != (len(nodes), len(nodes)):
        raise ValueError(f"order is {order.shape} but there are {len(nodes)} nodes")
    if not nodes:
        return {"type": "parallel", "children": [], "interleaved": False, "interleaved_in": 0}

    def rec(idx: np.ndarray) -> Tree:
        if idx.size == 1:
            return {"type": "primitive", "node": nodes[int(idx[0])], "children": []}
        sub = order[np.ix_(idx, idx)]
        comp = sub | sub.T
        parts = _components(comp)
        if len(parts) > 1:
            return {"type": "parallel", "children": [rec(idx[p]) for p in parts],
                    "interleaved": False, "interleaved_in": 0}
        inc = ~comp
        np.fill_diagonal(inc, False)
        parts = _components(inc)
        if len(parts) > 1:
            # Series blocks: every element of an earlier block precedes every element of a later one.
            parts.sort(key=lambda p: int(sub[:, p].sum(axis=0).min()))
            return {"type": "sequential", "children": [rec(idx[p]) for p in parts]}
        mods = maximal_modules(sub)
        reps = np.array([int(m[0]) for m in mods])
        q = sub[np.ix_(reps, reps)]
        qo = q.astype(np.float32)
        cover = q & ~((qo @ qo) > 0)
        return {"type": "partial", "children": [rec(idx[m]) for m in mods],
                "ordering": [[int(a), int(b)] for a, b in zip(*np.nonzero(cover), strict=True)]}

    return rec(np.arange(len(nodes)))


def leaves(tree: Tree) -> list[str]:
    """The primitive node ids under ``tree``, left to right."""
    if tree["type"] == "primitive":
        return [tree["node"]]
    return [v for c in tree["children"] for v in leaves(c)]


def tree_order(tree: Tree, nodes: list[str]) -> np.ndarray:
    """The strict order a tree denotes (bool n x n over ``nodes``): sequential children in order, partial
    children by the transitive closure of their ordering pairs, parallel children unordered. O(n^2 depth)."""
    col = {v: j for j, v in enumerate(nodes)}
    out = np.zeros((len(nodes), len(nodes)), dtype=bool)

    def rec(t: Tree) -> list[int]:
        kids = [rec(c) for c in t["children"]]
        if t["type"] == "sequential":
            for a in range(len(kids)):
                for b in range(a + 1, len(kids)):
                    out[np.ix_(kids[a], kids[b])] = True
        elif t["type"] == "partial":
            g = nx.DiGraph(t["ordering"])
            g.add_nodes_from(range(len(kids)))
            for a, b in nx.transitive_closure_dag(g).edges:
                out[np.ix_(kids[a], kids[b])] = True
        return [col[t["node"]]] if t["type"] == "primitive" else [v for k in kids for v in k]

    rec(tree)
    return out


def mark_interleaving(tree: Tree, pos: np.ndarray, nodes: list[str]) -> Tree:
    """Set ``interleaved`` / ``interleaved_in`` on every parallel node: in how many demonstrations (rows
    of the m x n position array ``pos``, NaN = absent) a branch resumed after another branch had started,
    rather than the branches running as blocks. O(m L log L) per parallel node with L leaves."""
    col = {v: j for j, v in enumerate(nodes)}

    def rec(t: Tree) -> None:
        for c in t["children"]:
            rec(c)
        if t["type"] != "parallel" or len(t["children"]) < 2:
            return
        cols, labels = [], []
        for b, c in enumerate(t["children"]):
            for v in leaves(c):
                cols.append(col[v])
                labels.append(b)
        p = pos[:, cols]
        lab = np.asarray(labels)[np.argsort(p, axis=1, kind="stable")]  # NaN sorts last
        valid = np.sort(~np.isnan(p), axis=1)[:, ::-1]
        changes = ((lab[:, 1:] != lab[:, :-1]) & valid[:, 1:]).sum(axis=1)
        present = np.zeros((p.shape[0], len(t["children"])), dtype=bool)
        for b in range(len(t["children"])):
            present[:, b] = (~np.isnan(p[:, np.asarray(labels) == b])).any(axis=1)
        n_inter = int((changes > present.sum(axis=1) - 1).sum())
        t["interleaved"] = n_inter > 0
        t["interleaved_in"] = n_inter

    rec(tree)
    return tree


def _quotient_extension(t: Tree, reverse: bool) -> list[int]:
    g = nx.DiGraph(t["ordering"])
    g.add_nodes_from(range(len(t["children"])))
    key = (lambda i: -i) if reverse else (lambda i: i)
    return list(nx.lexicographical_topological_sort(g, key=key))


def realizer(tree: Tree) -> tuple[list[str], list[str]]:
    """Two linear extensions whose intersection is the tree's order when it is series-parallel (order
    dimension <= 2): left-to-right, and the same with every parallel node's children reversed. O(n)."""

    def rec(t: Tree, rev: bool) -> list[str]:
        if t["type"] == "primitive":
            return [t["node"]]
        kids = t["children"]
        if t["type"] == "parallel" and rev:
            kids = kids[::-1]
        if t["type"] == "partial":
            kids = [kids[i] for i in _quotient_extension(t, rev)]
        return [v for c in kids for v in rec(c, rev)]

    return rec(tree, False), rec(tree, True)


def random_execution(tree: Tree, rng: np.random.Generator) -> list[str]:
    """A random valid execution of the tree: parallel branches interleaved uniformly at random,
    partial children as blocks in a random linear extension of their ordering. O(n log n)."""

    def rec(t: Tree) -> list[str]:
        if t["type"] == "primitive":
            return [t["node"]]
        kids = [rec(c) for c in t["children"]]
        if t["type"] == "sequential":
            return [v for k in kids for v in k]
        if t["type"] == "partial":
            g = nx.DiGraph(t["ordering"])
            g.add_nodes_from(range(len(kids)))
            prio = rng.permutation(len(kids))
            return [v for i in nx.lexicographical_topological_sort(g, key=lambda i: prio[i]) for v in kids[i]]
        labels = np.repeat(np.arange(len(kids)), [len(k) for k in kids])
        rng.shuffle(labels)
        its = [iter(k) for k in kids]
        return [next(its[b]) for b in labels]

    return rec(tree)
