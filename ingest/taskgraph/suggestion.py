"""Which learned precedences are not yet confirmed, and the next demonstration that would test them
(see ``docs/taskgraph.md``: two well-chosen demonstrations determine a series-parallel order).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ingest.taskgraph.precedence import transitive_closure

__all__ = ["grounded_relation", "suggest_demonstration"]


def grounded_relation(nodes: list[str], info: dict[str, dict[str, Any]], order: np.ndarray) -> np.ndarray:
    """The learned precedences that have a physical reason besides "the reverse was never seen".

    A learned pair i < j is *grounded* when i and j are two different primitives on the same
    object (its state progresses: grasp, move, handover, screw of one leg) or a cooperative pair
    (one is the other's ``paired_with``); the grounded relation is the transitive closure of those
    pairs, restricted to the learned order. Every other learned precedence is *unconfirmed*.

    Parameters
    ----------
    nodes : list of str
        The node ids, in the order of the rows of ``order``.
    info : dict
        Per node id, its ``primitive``, ``object`` and ``paired_with`` (as in ``TaskModel.info``);
        a node without an ``object`` has no same-object reason, without ``primitive`` its id is
        used.
    order : numpy.ndarray
        bool (n, n), the learned strict order.

    Returns
    -------
    numpy.ndarray
        bool (n, n), a sub-relation of ``order``.

    Notes
    -----
    O(n^2) for the reasons plus one :func:`~ingest.taskgraph.precedence.transitive_closure`
    (O(n^3 log n) as matrix products). Not in the paper, which takes every learned precedence as
    given; see ``docs/taskgraph.md``.

    Examples
    --------
    One demonstration, leg 1 before leg 2: only each leg's own grasp < screw is grounded.

    >>> nodes = ["g1", "s1", "g2", "s2"]
    >>> info = {"g1": {"primitive": "grasp_leg1", "object": "leg1"},
    ...         "s1": {"primitive": "screw_leg1", "object": "leg1"},
    ...         "g2": {"primitive": "grasp_leg2", "object": "leg2"},
    ...         "s2": {"primitive": "screw_leg2", "object": "leg2"}}
    >>> order = np.triu(np.ones((4, 4), dtype=bool), 1)  # g1 < s1 < g2 < s2
    >>> grounded_relation(nodes, info, order).astype(int).tolist()
    [[0, 1, 0, 0], [0, 0, 0, 0], [0, 0, 0, 1], [0, 0, 0, 0]]
    """
    n = len(nodes)
    col = {v: j for j, v in enumerate(nodes)}
    obj = [info.get(v, {}).get("object") for v in nodes]
    prim = [info.get(v, {}).get("primitive", v) for v in nodes]
    reason = np.zeros((n, n), dtype=bool)
    objs = np.array([o if o is not None else f"\0{j}" for j, o in enumerate(obj)], dtype=object)
    prims = np.array(prim, dtype=object)
    same_obj = (objs[:, None] == objs[None, :]) & (prims[:, None] != prims[None, :])
    reason |= same_obj
    for v in nodes:
        p = info.get(v, {}).get("paired_with")
        if p in col:
            reason[col[v], col[p]] = reason[col[p], col[v]] = True
    g = order & reason
    return transitive_closure(g) & order


def suggest_demonstration(nodes: list[str], order: np.ndarray, grounded: np.ndarray,
                          reference: list[str]) -> dict[str, Any]:
    """The next demonstration to ask for: a linear extension of the grounded order that reverses as
    many unconfirmed precedences (learned, not grounded) as possible.

    Greedy: repeatedly take, among the actions whose grounded predecessors are done, the one
    latest in ``reference`` (a demonstrated order). If the demonstrators can perform the result,
    the precedences it reverses are refuted; if they cannot, those are confirmed.

    Parameters
    ----------
    nodes : list of str
        The node ids, in the order of the rows of the matrices.
    order : numpy.ndarray
        bool (n, n), the learned strict order.
    grounded : numpy.ndarray
        bool (n, n), its grounded part (:func:`grounded_relation`); must be acyclic.
    reference : list of str
        A demonstrated order of (some of) the nodes; nodes missing from it count as latest, in
        the order of ``nodes``.

    Returns
    -------
    dict
        ``order`` (the suggested sequence of node ids), ``tests`` (number of unconfirmed
        precedences), ``reverses`` (how many of them the suggestion reverses) and ``reversed``
        (the first 200 of those pairs, as ``[earlier, later]`` in the learned order).

    Raises
    ------
    KeyError
        If ``reference`` contains an id that is not in ``nodes``.

    Notes
    -----
    O(n^2). For a series-parallel grounded order, and a reference that runs the branches of each
    parallel node as blocks, this is the reference with every parallel node's children reversed:
    the second half of a 2-dimensional realizer (:func:`~ingest.taskgraph.htn.realizer`, Dushnik
    and Miller 1941), so the reference and the suggestion together determine the order. Not in
    the paper, which bounds the number of demonstrations needed by the product over levels of
    the largest child count (section IV.B).

    Examples
    --------
    >>> nodes = ["g1", "s1", "g2", "s2"]
    >>> order = np.triu(np.ones((4, 4), dtype=bool), 1)  # g1 < s1 < g2 < s2
    >>> grounded = np.zeros((4, 4), dtype=bool)
    >>> grounded[0, 1] = grounded[2, 3] = True  # each leg's grasp < screw
    >>> out = suggest_demonstration(nodes, order, grounded, ["g1", "s1", "g2", "s2"])
    >>> out["order"], out["tests"], out["reverses"]
    (['g2', 's2', 'g1', 's1'], 4, 4)
    """
    n = len(nodes)
    col = {v: j for j, v in enumerate(nodes)}
    rank = np.full(n, -1.0)
    for k, v in enumerate(reference):
        rank[col[v]] = k
    missing = np.flatnonzero(rank < 0)
    rank[missing] = n + np.arange(missing.size)
    indeg = grounded.sum(axis=0).astype(np.int64)
    done = np.zeros(n, dtype=bool)
    out: list[int] = []
    for _ in range(n):
        avail = np.flatnonzero(~done & (indeg == 0))
        v = int(avail[np.argmax(rank[avail])])
        out.append(v)
        done[v] = True
        indeg -= grounded[v]
    pos = np.empty(n, dtype=np.int64)
    pos[out] = np.arange(n)
    unconfirmed = order & ~grounded
    a, b = np.nonzero(unconfirmed)
    rev = pos[a] > pos[b]
    return {
        "order": [nodes[v] for v in out],
        "tests": int(a.size),
        "reverses": int(rev.sum()),
        "reversed": [[nodes[x], nodes[y]] for x, y in zip(a[rev], b[rev], strict=True)][:200],
    }
