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

__all__ = ["paper_algorithm1", "paper_baseline", "paper_literal"]


def paper_algorithm1(prm: np.ndarray) -> np.ndarray:
    """The task graph of the paper's Algorithm 1, computed on a primitive relationship matrix.

    The initial actions are those with an empty pre-order set (``Phi_i`` empty); from the head
    set, add an edge a1 -> a2 to every immediate successor a2 of every a1; the successors found
    become the next head set; stop when none is found.

    Parameters
    ----------
    prm : numpy.ndarray
        An (n, n) PRM, ``prm[i, j] = 1`` when a_j is a pre-order action of a_i (see
        :func:`~ingest.taskgraph.precedence.primitive_relationship_matrix`).

    Returns
    -------
    numpy.ndarray
        bool (n, n) adjacency matrix: ``adj[i, j]`` is an edge a_i -> a_j.

    See Also
    --------
    paper_baseline : the same algorithm on raw sequences, in plain Python.
    ingest.taskgraph.precedence.transitive_reduction : the default task graph.

    Notes
    -----
    O(n^2) for the ISA relation plus O(n + e) for the breadth-first loop. The paper replaces
    the head set by the end set each round; we skip heads already expanded, which adds the same
    edges (a node's ISAs do not depend on the round that reaches it). An action whose pre-order
    set is the union of two parallel branches is the ISA of no action and gets no incoming edge
    (see the module docstring).

    References
    ----------
    Paper section III.B, Algorithm 1 (task graph generation) and the ISA definition.

    Examples
    --------
    >>> from ingest.taskgraph.precedence import before_counts, positions, primitive_relationship_matrix
    >>> nodes = ["g1", "s1", "g2", "s2", "top"]
    >>> seqs = [["g1", "s1", "g2", "s2", "top"], ["g2", "s2", "g1", "s1", "top"]]
    >>> prm = primitive_relationship_matrix(*before_counts(positions(seqs, nodes)))
    >>> adj = paper_algorithm1(prm)
    >>> [(nodes[i], nodes[j]) for i, j in zip(*adj.nonzero())]
    [('g1', 's1'), ('g2', 's2')]
    """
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
    """The task graph of the paper's method as published, in plain Python (the ``bench/`` baseline).

    generationPRM goes through all sequences for every ordered pair of actions: a_j is a
    pre-order action of a_i when it occurs before a_i in every sequence that contains both (and
    at least one does); then Algorithm 1 links every head to its immediate successors, breadth
    first from the actions with an empty pre-order set.

    Parameters
    ----------
    seqs : list of list of str
        One sequence of action ids per demonstration; no id repeats within a sequence.

    Returns
    -------
    networkx.DiGraph
        Every action as a node, Algorithm 1's edges.

    See Also
    --------
    paper_algorithm1 : the same graph from the vectorised PRM.

    Notes
    -----
    O(m n^2) Python steps with one position map per sequence (the paper counts O(m^2 n^2)); the
    check of a pair stops at its first counter-example. Kept deliberately unvectorised so that the
    bench compares with the method as written.

    References
    ----------
    Paper section III.B, generationPRM and Algorithm 1.

    Examples
    --------
    >>> sorted(paper_baseline([["a", "b", "c"], ["a", "c", "b"]]).edges)
    [('a', 'b'), ('a', 'c')]
    >>> g = paper_baseline([["g1", "s1", "g2", "s2", "top"], ["g2", "s2", "g1", "s1", "top"]])
    >>> sorted(g.edges), g.in_degree("top")
    ([('g1', 's1'), ('g2', 's2')], 0)
    """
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


def paper_literal(seqs: list[list[str]]) -> dict[str, list[str]]:
    """The paper's method word for word, in plain Python: the ``bench/`` baseline of Algorithm 1.

    generationPRM as section III.B describes it: "to identify that a_j is the pre-order action of
    a_i, all action sequences are going through to check the occurrence of a_i, a_j. If a_j occurs
    before the occurrence of a_i in all sequences, a_j is the pre-order action of a_i" (sequences
    that hold only one of the two say nothing about the pair; at least one must hold both). Then
    Algorithm 1: the initial actions are those with an empty pre-order set, ``findFollowupAction(a1)``
    is every action a2 with ``Phi_2 = Phi_1 + a1`` (the ISA rule), and the end set becomes the head
    set until it is empty. No index is built beforehand: the occurrence of an action in a sequence
    is looked up in the sequence (``in``, ``list.index``), as the text says.

    Parameters
    ----------
    seqs : list of list of str
        One sequence of action ids per demonstration; no id repeats within a sequence.

    Returns
    -------
    dict of str to list of str
        Every action -> the actions Algorithm 1 links it to (its edges), in the order found.

    See Also
    --------
    paper_baseline : the same graph with one position map per sequence built first.

    Notes
    -----
    O(m n^3) Python steps for m sequences of n actions (n^2 pairs, m sequences, an O(n) lookup
    each; a pair stops at its first counter-example), plus O(n^2) set comparisons for the ISAs.

    References
    ----------
    Paper section III.B, generationPRM, the ISA definition and Algorithm 1.

    Examples
    --------
    >>> paper_literal([["a", "b", "c"], ["a", "c", "b"]])
    {'a': ['b', 'c'], 'b': [], 'c': []}
    >>> paper_literal([["g1", "s1", "g2", "s2", "top"], ["g2", "s2", "g1", "s1", "top"]])["s1"]
    []
    """
    actions = sorted({a for xi in seqs for a in xi})
    phi: dict[str, set[str]] = {}
    for ai in actions:  # generationPRM: the pre-order set of every action
        phi[ai] = set()
        for aj in actions:
            if aj == ai:
                continue
            both = [xi for xi in seqs if ai in xi and aj in xi]
            if both and all(xi.index(aj) < xi.index(ai) for xi in both):
                phi[ai].add(aj)
    graph: dict[str, list[str]] = {a: [] for a in actions}
    head = [a for a in actions if not phi[a]]  # findInitAction: Phi_i is empty
    while True:
        end: list[str] = []
        for a1 in head:
            follow = [a2 for a2 in actions if phi[a2] == phi[a1] | {a1}]  # findFollowupAction: the ISAs
            end.extend(follow)
            for a2 in follow:
                if a2 not in graph[a1]:
                    graph[a1].append(a2)
        if not end:
            break
        head = list(dict.fromkeys(end))
    return graph
