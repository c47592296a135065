"""The paper's own task-graph construction (section III.B, Algorithm 1), kept as ``method="paper"``
and as the published baseline for ``bench/``.

Algorithm 1 links only immediate successors (Phi_i = Phi_j + {a_j}), so it misses every edge into an
action that follows a parallel block: ``g1 s1 g2 s2 top`` and ``g2 s2 g1 s1 top`` leave ``top``
orphaned, because ``Phi_top = {g1, s1, g2, s2}`` is not ``Phi_x + {x}`` for any x. The default is the
Hasse diagram of the precedence order (:mod:`ingest.taskgraph.precedence`).
"""

from __future__ import annotations

import networkx as nx
import numpy as np

from ingest.taskgraph.precedence import immediate_successors


def paper_algorithm1(prm: np.ndarray) -> np.ndarray:
    """The paper's Algorithm 1 on its PRM: initial actions have an empty pre-order set; from the head set,
    add an edge to every ISA; the ISAs become the next head set; stop when no ISA is found.
    Returns the adjacency matrix. O(n^2) given the ISA relation."""
    isa = immediate_successors(prm)
    adj = np.zeros(prm.shape, dtype=bool)
    head = set(np.flatnonzero(~(prm == 1).any(axis=1)).tolist())
    visited: set[int] = set()
    while head:
        visited |= head
        end: set[int] = set()
        for a1 in sorted(head):
            for a2 in np.flatnonzero(isa[:, a1]).tolist():
                adj[a1, a2] = True
                end.add(a2)
        # Phi grows strictly along ISA edges, so the loop ends; ``visited`` only avoids rework.
        head = end - visited
    return adj


def paper_baseline(seqs: list[list[str]]) -> nx.DiGraph:
    """The paper's method as published, in plain Python, for ``bench/``: generationPRM by going through
    all sequences for every pair of actions, then Algorithm 1. O(m n^2) Python steps with position maps."""
    nodes = sorted({v for s in seqs for v in s})
    where = [{v: k for k, v in enumerate(s)} for s in seqs]
    phi: dict[str, frozenset[str]] = {}
    for ai in nodes:
        pre = []
        for aj in nodes:
            if ai == aj:
                continue
            seen = False
            ok = True
            for w in where:
                if ai in w and aj in w:
                    seen = True
                    if not w[aj] < w[ai]:
                        ok = False
                        break
            if seen and ok:
                pre.append(aj)
        phi[ai] = frozenset(pre)
    by_phi: dict[frozenset[str], list[str]] = {}
    for v, p in phi.items():
        by_phi.setdefault(p, []).append(v)
    g = nx.DiGraph()
    g.add_nodes_from(nodes)
    head = [v for v in nodes if not phi[v]]
    done: set[str] = set()
    while head:
        done |= set(head)
        end: list[str] = []
        for a1 in head:
            for a2 in by_phi.get(phi[a1] | {a1}, []):
                g.add_edge(a1, a2)
                end.append(a2)
        head = [v for v in dict.fromkeys(end) if v not in done]
    return g
