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

The paper obtains its tree (Figure 5b) by transforming the task graph with the algorithm of Hayes
and Scassellati 2016 (its reference [2]); here it comes from the order directly, as the modular
decomposition of Gallai 1967, so that it denotes exactly the learned order (:func:`tree_order`),
also where the order is not series-parallel in the sense of Valdes, Tarjan and Lawler 1982 (full
references in the function docstrings).
"""

from __future__ import annotations

from typing import Any

import networkx as nx
import numpy as np

from ingest.taskgraph.precedence import transitive_reduction

__all__ = [
    "Tree",
    "maximal_modules",
    "decompose",
    "leaves",
    "tree_order",
    "mark_interleaving",
    "realizer",
    "random_execution",
]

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
    """The maximal proper modules of a prime order, which partition its elements.

    A *module* of an order is a set M such that every element outside M relates in the same way
    to all of M: before all, after all, or incomparable to all. An order whose comparability and
    incomparability graphs are both connected is *prime*; its maximal proper modules are then
    disjoint and cover it (Gallai's decomposition theorem [1]_), and they are the children of the
    ``partial`` node of :func:`decompose`.

    Parameters
    ----------
    order : numpy.ndarray
        bool (n, n), a strict order (``order[i, j]``: i before j) that is prime.

    Returns
    -------
    list of numpy.ndarray
        The blocks as sorted index arrays, ordered by their smallest element.

    Notes
    -----
    y is in x's block iff the smallest module containing {x, y} is proper. That module is grown
    from {x, y} by adding its *splitters* (outside elements related differently to two members)
    until there are none; a growing module that reaches another block, or a y known to be outside
    x's block, cannot be proper, so it is abandoned there. O(n^4) worst case, for the prime part
    only (about a second for a random prime order of 200 nodes). McConnell and Spinrad [2]_ give a
    linear-time modular decomposition; the prime parts of learned task orders are small enough
    that the simple closure is kept.

    On an order that is not prime the result is not a partition into modules.

    References
    ----------
    .. [1] T. Gallai. Transitiv orientierbare Graphen. Acta Mathematica Academiae Scientiarum
       Hungaricae 18:25-66, 1967.
    .. [2] R. M. McConnell, J. P. Spinrad. Modular decomposition and transitive orientation.
       Discrete Mathematics 201(1-3):189-241, 1999.

    Examples
    --------
    The N a<c, b<c, b<d with a twin x of a (x<c): {a, x} is a module, every other block is a
    single element.

    >>> nodes = ["a", "x", "b", "c", "d"]
    >>> order = np.zeros((5, 5), dtype=bool)
    >>> for u, v in [("a", "c"), ("x", "c"), ("b", "c"), ("b", "d")]:
    ...     order[nodes.index(u), nodes.index(v)] = True
    >>> [[nodes[i] for i in m] for m in maximal_modules(order)]
    [['a', 'x'], ['b'], ['c'], ['d']]
    """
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
    """The hierarchical task model of a strict order: its modular decomposition tree.

    A set of two or more elements becomes a ``parallel`` node when its comparability graph is
    disconnected (children: the components), otherwise a ``sequential`` node when its
    incomparability graph is disconnected (children: the components, earliest first), otherwise
    a ``partial`` node whose children are its maximal modules (:func:`maximal_modules`) and whose
    ``ordering`` lists the cover pairs of the order between them. A single element is a
    ``primitive`` leaf. See the module docstring for the node JSON.

    Parameters
    ----------
    order : numpy.ndarray
        (n, n), read as bool: ``order[i, j]`` when node i comes before node j. Must be a strict
        order (transitive and irreflexive), e.g. ``TaskModel.order``; a relation that is not
        transitive gives a tree that does not denote it.
    nodes : list of str
        The n node ids, in the order of the matrix rows.

    Returns
    -------
    Tree
        The root node; for no nodes, an empty ``parallel`` node.

    Raises
    ------
    ValueError
        If ``order`` is not ``len(nodes) x len(nodes)``.

    See Also
    --------
    tree_order : the order a tree denotes (``tree_order(decompose(o, nodes), nodes) == o``).

    Notes
    -----
    This is the modular decomposition of the order (Gallai [1]_): the tree has no ``partial``
    node exactly when the order is series-parallel, i.e. contains no induced N (a<c, b<c, b<d,
    a and d incomparable) (Valdes, Tarjan and Lawler [2]_). Children of parallel nodes keep the
    order of ``nodes``. O(n^3) for series-parallel orders (components by boolean frontier
    expansion at every level), plus :func:`maximal_modules` for prime parts. Linear-time
    algorithms exist ([2]_ for series-parallel recognition, McConnell and Spinrad [3]_ in
    general); the matrix form is fast enough at a few hundred nodes.

    References
    ----------
    .. [1] T. Gallai. Transitiv orientierbare Graphen. Acta Mathematica Academiae Scientiarum
       Hungaricae 18:25-66, 1967.
    .. [2] J. Valdes, R. E. Tarjan, E. L. Lawler. The recognition of series parallel digraphs.
       SIAM Journal on Computing 11(2):298-313, 1982.
    .. [3] R. M. McConnell, J. P. Spinrad. Modular decomposition and transitive orientation.
       Discrete Mathematics 201(1-3):189-241, 1999.

    Examples
    --------
    >>> def show(t):
    ...     if t["type"] == "primitive":
    ...         return t["node"]
    ...     return t["type"] + "(" + ", ".join(show(c) for c in t["children"]) + ")"
    >>> order = np.array([[0, 1, 1], [0, 0, 0], [0, 0, 0]], dtype=bool)  # a<b, a<c
    >>> show(decompose(order, ["a", "b", "c"]))
    'sequential(a, parallel(b, c))'

    The N a<c, b<c, b<d has no series-parallel tree:

    >>> n = np.zeros((4, 4), dtype=bool)
    >>> n[0, 2] = n[1, 2] = n[1, 3] = True
    >>> tree = decompose(n, ["a", "b", "c", "d"])
    >>> show(tree), tree["ordering"]
    ('partial(a, b, c, d)', [[0, 2], [1, 2], [1, 3]])
    """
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
        cover = transitive_reduction(q)
        return {"type": "partial", "children": [rec(idx[m]) for m in mods],
                "ordering": [[int(a), int(b)] for a, b in zip(*np.nonzero(cover), strict=True)]}

    return rec(np.arange(len(nodes)))


def leaves(tree: Tree) -> list[str]:
    """The primitive node ids under a tree, left to right.

    Parameters
    ----------
    tree : Tree
        Any node of a tree of :func:`decompose`.

    Returns
    -------
    list of str
        The ``node`` of every ``primitive`` descendant (the node itself if it is one).

    Notes
    -----
    O(size of the tree) (plus list concatenation per level).

    Examples
    --------
    >>> order = np.array([[0, 1, 1], [0, 0, 0], [0, 0, 0]], dtype=bool)
    >>> leaves(decompose(order, ["a", "b", "c"]))
    ['a', 'b', 'c']
    """
    if tree["type"] == "primitive":
        return [tree["node"]]
    return [v for c in tree["children"] for v in leaves(c)]


def tree_order(tree: Tree, nodes: list[str]) -> np.ndarray:
    """The strict order a tree denotes.

    Every leaf of an earlier child of a ``sequential`` node precedes every leaf of a later one
    (also of a ``meantime`` node, :func:`~ingest.taskgraph.temporal.compound_tree`: its assistive
    action starts first);
    the children of a ``partial`` node are ordered by the transitive closure of its ``ordering``
    pairs; the children of a ``parallel`` node are unordered.

    Parameters
    ----------
    tree : Tree
        A tree of :func:`decompose` (or any tree of that JSON form).
    nodes : list of str
        Row and column labels of the result; must contain every leaf of ``tree``.

    Returns
    -------
    numpy.ndarray
        bool (n, n): ``out[i, j]`` when ``nodes[i]`` comes before ``nodes[j]`` in the tree.

    Raises
    ------
    KeyError
        If a leaf of ``tree`` is not in ``nodes``.

    Notes
    -----
    O(n^2 depth). The inverse of :func:`decompose`: ``tree_order(decompose(o, nodes), nodes)``
    equals ``o`` for every strict order ``o`` (tested on hypothesis-generated orders).

    Examples
    --------
    >>> order = np.array([[0, 1, 1], [0, 0, 0], [0, 0, 0]], dtype=bool)
    >>> tree_order(decompose(order, ["a", "b", "c"]), ["a", "b", "c"]).astype(int).tolist()
    [[0, 1, 1], [0, 0, 0], [0, 0, 0]]
    """
    col = {v: j for j, v in enumerate(nodes)}
    out = np.zeros((len(nodes), len(nodes)), dtype=bool)

    def rec(t: Tree) -> list[int]:
        kids = [rec(c) for c in t["children"]]
        if t["type"] in ("sequential", "meantime"):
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
    """Record on every parallel node whether its branches were interleaved in the demonstrations.

    A demonstration interleaves a parallel node when, ordering the node's leaves by position, a
    branch resumes after another branch has started (the branch label changes more often than
    the number of branches present, minus one), rather than the branches running as blocks.

    Parameters
    ----------
    tree : Tree
        A tree of :func:`decompose`; modified in place.
    pos : numpy.ndarray
        The m x n position array of the demonstrations (NaN = absent), see
        :func:`~ingest.taskgraph.precedence.positions`.
    nodes : list of str
        The column labels of ``pos``; must contain every leaf of ``tree``.

    Returns
    -------
    Tree
        ``tree`` itself, each parallel node of two or more children with ``interleaved`` (bool)
        and ``interleaved_in`` (number of interleaving demonstrations).

    Raises
    ------
    KeyError
        If a leaf of ``tree`` is not in ``nodes``.

    Notes
    -----
    O(m L log L) per parallel node with L leaves. The paper's Figure 5b does not distinguish
    interleaved branches; it is recorded because a robot executing a parallel node may then
    switch between branches. A demonstration that contains none (or one branch only) of the
    node's leaves cannot interleave it and is not counted.

    Examples
    --------
    >>> from ingest.taskgraph.precedence import positions
    >>> nodes = ["g1", "s1", "g2", "s2"]
    >>> order = np.zeros((4, 4), dtype=bool)
    >>> order[0, 1] = order[2, 3] = True  # g1<s1, g2<s2
    >>> tree = decompose(order, nodes)
    >>> pos = positions([["g1", "s1", "g2", "s2"], ["g1", "g2", "s1", "s2"]], nodes)
    >>> t = mark_interleaving(tree, pos, nodes)
    >>> t["type"], t["interleaved"], t["interleaved_in"]
    ('parallel', True, 1)
    >>> mark_interleaving(tree, positions([["g1", "s1"], []], nodes), nodes)["interleaved_in"]  # no branch: not counted
    0
    """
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
        n_inter = int((changes > np.maximum(present.sum(axis=1) - 1, 0)).sum())
        t["interleaved"] = n_inter > 0
        t["interleaved_in"] = n_inter

    rec(tree)
    return tree


def _quotient_extension(t: Tree, reverse: bool) -> list[int]:
    """A linear extension of a partial node's ordering, smallest child index first (largest if reverse)."""
    g = nx.DiGraph(t["ordering"])
    g.add_nodes_from(range(len(t["children"])))
    key = (lambda i: -i) if reverse else (lambda i: i)
    return list(nx.lexicographical_topological_sort(g, key=key))


def realizer(tree: Tree) -> tuple[list[str], list[str]]:
    """Two linear extensions of the tree's order whose intersection is that order when it is
    series-parallel.

    The first reads the leaves left to right; the second is the same with the children of every
    parallel node reversed. A ``partial`` node's children are placed in the lexicographically
    smallest (first) and largest (second) topological order of its ``ordering``.

    Parameters
    ----------
    tree : Tree
        A tree of :func:`decompose`.

    Returns
    -------
    tuple of list of str
        The two linear extensions.

    Notes
    -----
    O(n) for series-parallel trees, plus a topological sort per ``partial`` node. A set of
    linear extensions whose intersection is the order is a *realizer*; the least size of one is
    the order's dimension (Dushnik and Miller [1]_). Reversing the parallel children makes every
    pair of parallel leaves appear in both orders and keeps every sequential pair in one, so a
    series-parallel order has dimension at most 2, and two demonstrations (these two) suffice to
    learn it. For a tree with ``partial`` nodes the two extensions need not realize the order
    (its dimension may exceed 2).

    References
    ----------
    .. [1] B. Dushnik, E. W. Miller. Partially ordered sets. American Journal of Mathematics
       63(3):600-610, 1941.

    Examples
    --------
    >>> order = np.array([[0, 1, 1], [0, 0, 0], [0, 0, 0]], dtype=bool)  # a<b, a<c
    >>> realizer(decompose(order, ["a", "b", "c"]))
    (['a', 'b', 'c'], ['a', 'c', 'b'])
    """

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
    """A random linear extension of the tree's order: one valid execution of the task.

    The branches of a parallel node are interleaved uniformly at random (every merge of the
    branches' executions is equally likely); the children of a partial node run as blocks in a
    random linear extension of their ordering; sequential children run in order.

    Parameters
    ----------
    tree : Tree
        A tree of :func:`decompose`.
    rng : numpy.random.Generator
        The source of randomness.

    Returns
    -------
    list of str
        Every leaf once, in an order :func:`tree_order` allows.

    Notes
    -----
    O(n log n). Not uniform over all linear extensions (a partial node never interleaves its
    children). Used to generate demonstrations in tests and ``bench/``.

    Examples
    --------
    >>> order = np.array([[0, 1, 1], [0, 0, 0], [0, 0, 0]], dtype=bool)  # a<b, a<c
    >>> run = random_execution(decompose(order, ["a", "b", "c"]), np.random.default_rng(0))
    >>> run[0], sorted(run[1:])
    ('a', ['b', 'c'])
    """

    def rec(t: Tree) -> list[str]:
        if t["type"] == "primitive":
            return [t["node"]]
        kids = [rec(c) for c in t["children"]]
        if t["type"] in ("sequential", "meantime"):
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
