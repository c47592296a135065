"""Which learned precedences are not yet confirmed, and the next demonstration that would test them
(see ``docs/taskgraph.md``: two well-chosen demonstrations determine a series-parallel order).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ingest.taskgraph.precedence import transitive_closure


def grounded_relation(nodes: list[str], info: dict[str, dict[str, Any]], order: np.ndarray) -> np.ndarray:
    """Learned precedences with a physical reason besides "the reverse was never seen": two different
    primitives on the same object (its state progresses: grasp, move, handover, screw of one leg), or a
    cooperative pair (``paired_with``). Returns the transitive closure of those pairs, restricted to the
    learned order. O(n^2 + n^3 / word)."""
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
    """The next demonstration to ask for: a linear extension of the grounded order that reverses as many
    unconfirmed precedences (learned, not grounded) as possible. Greedy: repeatedly take, among the
    actions whose grounded predecessors are done, the one latest in ``reference`` (a demonstrated
    order). For a series-parallel grounded order this is the reference with every parallel node's
    children reversed, the second half of a 2-dimensional realizer. O(n^2)."""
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
