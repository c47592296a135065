"""Task graphs from several demonstrations of one task (paper section III.B).

Input: sequences of task-graph node ids, one per demonstration (``ingest.taskgraph.sequences`` makes them from
``segments/1``). Output, in a :class:`TaskModel`:

- the **PRM** (primitive relationship matrix) exactly as the paper defines it:
  ``prm[i, j] = alpha_{a_i a_j}`` is 1 when a_j is a *pre-order* action of a_i (a_j occurs before a_i),
  -1 when a_j is a *post-order* action of a_i (a_i occurs before a_j), 0 when independent. The paper's
  typeset matrix lists ``alpha_{a_j a_i}`` in row i, column j, i.e. it is our matrix transposed; the
  symbol, not the layout, is the definition. "In all sequences" is read as "in every sequence that
  contains both", so an action missing from some demonstrations does not break the others' relation;
  ``min_support`` < 1 relaxes "all" to a fraction of them;
- the **immediate-successor relation** (ISA) of the paper: a_i is an ISA of a_j when
  ``Phi_i = Phi_j + {a_j}`` (Phi = pre-order set);
- the **precedence order**: the transitive closure of the relation above;
- the **task graph**: its transitive reduction (Hasse diagram, default ``method="hasse"``) or the paper's
  Algorithm 1 (``method="paper"``, the published baseline: initial actions with empty pre-order sets,
  then ISA edges breadth first). Algorithm 1 misses every edge into an action that follows a parallel
  block: ``g1 s1 g2 s2 top`` and ``g2 s2 g1 s1 top`` leave ``top`` orphaned, because
  ``Phi_top = {g1, s1, g2, s2}`` is not ``Phi_x + {x}`` for any x;
- the hierarchical task model (``ingest.taskgraph.htn``), and which precedences are not yet confirmed with the
  next demonstration that would test them (see ``docs/taskgraph.md``).

Positions are an m x n array (m demonstrations, n nodes, NaN where a node is missing); pairwise
relations are numpy comparisons, O(m n^2) time (the paper states O(m^2 n^2)).
"""

from __future__ import annotations

import itertools
from collections import Counter
from dataclasses import dataclass, field
from operator import attrgetter
from typing import TYPE_CHECKING, Any

import networkx as nx
import numpy as np
from msgspec.structs import replace

from ingest.formats import Segments
from ingest.semantic.occurrences import Occurrence, occurrences_of
from ingest.semantic.pairs import Pair, find_pairs
from ingest.taskgraph import htn
from ingest.taskgraph.paper_algorithm import paper_algorithm1
from ingest.taskgraph.precedence import (
    acyclic_order,
    before_counts,
    disambiguate,
    immediate_successors,
    node_order,
    positions,
    primitive_relationship_matrix,
    transitive_closure,
    transitive_reduction,
)
from ingest.taskgraph.sequences import Step, sequences, sequences_and_pairs
from ingest.taskgraph.suggestion import grounded_relation, suggest_demonstration
from ingest.taskgraph.temporal import TemporalSums, compound_tree, demo_votes, sum_votes, temporal_model

if TYPE_CHECKING:
    from ingest.taskgraph.statistics import TaskStatistics

__all__ = ["METHODS", "DEFAULT_MIN_NODE_SUPPORT", "TaskModel", "learn_sequences", "learn"]

#: Task-graph constructions: the Hasse diagram of the order (default) or the paper's Algorithm 1.
METHODS = ("hasse", "paper")

#: Nodes seen in fewer than this fraction of the demonstrations are reported, not planned (:func:`learn`).
DEFAULT_MIN_NODE_SUPPORT = 0.5


@dataclass
class TaskModel:
    """What the task's demonstrations determine: nodes, PRM, precedence order, task graph, HTN.

    Made by :func:`learn` or :func:`learn_sequences`; every matrix is indexed by ``nodes``.

    Attributes
    ----------
    task : str
        The task id.
    nodes : list of str
        Node ids, by mean relative position (:func:`~ingest.taskgraph.precedence.node_order`).
    info : dict
        Per node: ``primitive``, ``role``, ``motion``, ``object``, ``paired_with`` (may be empty).
    support : dict
        Per node: the number of demonstrations containing it.
    prm : numpy.ndarray
        int8 (n, n), the paper's primitive relationship matrix, ``prm[i, j] = alpha_{a_i a_j}``.
    isa : numpy.ndarray
        bool (n, n), ``isa[i, j]`` when a_i is an immediate successor of a_j.
    order : numpy.ndarray
        bool (n, n), the learned strict precedence order.
    graph : networkx.DiGraph
        The task graph; edge attributes ``support`` (fraction of the demonstrations with both in
        which the source came first) and ``count``, node attributes from ``info`` and ``support``.
    htn : Tree
        The hierarchical task model (:func:`~ingest.taskgraph.htn.decompose`).
    sequences : list of list of str
        The node sequences learned from, one per demonstration.
    method : str
        ``"hasse"`` or ``"paper"`` (see :data:`METHODS`).
    min_support : float
        Fraction of the demonstrations containing a pair that must agree on its order.
    demo_ids : list of str
        One per demonstration.
    conflicts : list of (str, str)
        Precedences dropped to keep the order acyclic.
    grounded : numpy.ndarray or None
        The grounded part of ``order`` (:func:`~ingest.taskgraph.suggestion.grounded_relation`).
    suggestion : dict or None
        The next demonstration to ask for (:func:`~ingest.taskgraph.suggestion.suggest_demonstration`).
    temporal : dict or None
        The temporal task model: node durations and kinded constraints
        (:func:`~ingest.taskgraph.temporal.temporal_model`).
    rare_nodes : list of dict
        Nodes left out for being in fewer than ``min_node_support`` of the demonstrations:
        ``{"id", "support"}`` (demonstrations containing it).
    min_node_support : float
        See :func:`learn`.
    """

    task: str
    nodes: list[str]
    info: dict[str, dict[str, Any]]
    support: dict[str, int]
    prm: np.ndarray
    isa: np.ndarray
    order: np.ndarray
    graph: nx.DiGraph
    htn: dict[str, Any]
    sequences: list[list[str]]
    method: str = "hasse"
    min_support: float = 1.0
    demo_ids: list[str] = field(default_factory=list)
    conflicts: list[tuple[str, str]] = field(default_factory=list)
    grounded: np.ndarray | None = None
    suggestion: dict[str, Any] | None = None
    temporal: dict[str, Any] | None = None
    rare_nodes: list[dict[str, Any]] = field(default_factory=list)
    min_node_support: float = 0.0

    def unconfirmed_edges(self) -> list[tuple[str, str]]:
        """Task-graph edges supported only by never having seen the reverse.

        Returns
        -------
        list of (str, str)
            The edges of ``graph`` that are not in ``grounded`` (none when ``grounded`` is None).

        Examples
        --------
        b and a act on the same object, so a < b is grounded; a < c is not:

        >>> info = {"a": {"primitive": "grasp_x", "object": "x"}, "b": {"primitive": "move_x", "object": "x"}}
        >>> learn_sequences([["a", "b", "c"], ["a", "c", "b"]], info).unconfirmed_edges()
        [('a', 'c')]
        """
        if self.grounded is None:
            return []
        col = {v: j for j, v in enumerate(self.nodes)}
        return [(a, b) for a, b in self.graph.edges if not self.grounded[col[a], col[b]]]

    def _disagreements(self) -> list[dict[str, Any]]:
        """Per demonstration, the pairs of the learned order it has the other way round. O(m n^2)."""
        pos = positions(self.sequences, self.nodes)[:len(self.demo_ids)]
        first, then = np.nonzero(self.order)  # the learned pairs, i before j, in row-major order
        out = []
        step = max(1, 2**22 // max(1, first.size))  # bounded temporaries: (step, pairs) booleans
        for a in range(0, pos.shape[0], step):
            rev = pos[a:a + step, then] < pos[a:a + step, first]  # j first here (NaN: absent, False)
            for k in np.flatnonzero(rev.any(axis=1)).tolist():
                pairs = zip(first[rev[k]].tolist(), then[rev[k]].tolist(), strict=True)
                out.append({"demo_id": self.demo_ids[a + k], "pairs": [[self.nodes[i], self.nodes[j]] for i, j in pairs]})
        return out

    def to_json(self) -> dict[str, Any]:
        """The model as JSON-ready data, the input of every export (:mod:`ingest.export`).

        Returns
        -------
        dict
            ``task, method, min_support, demonstrations, demo_ids, nodes, edges, htn, prm,
            immediate_successors, precedences, unconfirmed, suggestion, conflicts, disagreements,
            rare_nodes, min_node_support, temporal``; ``prm`` is ``{"labels", "matrix"}``, edges are
            sorted by (source, target) position in ``nodes``; ``disagreements`` lists the
            demonstrations that reverse a pair of the learned order (``{"demo_id", "pairs"}``,
            possible when ``min_support`` < 1).

        Examples
        --------
        >>> j = learn_sequences([["a", "b", "c"], ["a", "c", "b"]]).to_json()
        >>> j["prm"]
        {'labels': ['a', 'b', 'c'], 'matrix': [[0, -1, -1], [1, 0, 0], [1, 0, 0]]}
        >>> [(e["source"], e["target"], e["support"], e["count"]) for e in j["edges"]]
        [('a', 'b', 1.0, 2), ('a', 'c', 1.0, 2)]
        """
        nodes = []
        for v in self.nodes:
            i = self.info.get(v, {})
            nodes.append({
                "id": v, "primitive": i.get("primitive", v.split("#")[0]), "role": i.get("role"),
                "motion": i.get("motion"), "object": i.get("object"), "paired_with": i.get("paired_with"),
                "support": self.support[v],
            })
        col = {v: j for j, v in enumerate(self.nodes)}
        edges = [{"source": a, "target": b, "support": d["support"], "count": d["count"],
                  "confirmed": bool(self.grounded[col[a], col[b]]) if self.grounded is not None else False}
                 for a, b, d in sorted(self.graph.edges(data=True), key=lambda e: (col[e[0]], col[e[1]]))]
        isa = {self.nodes[j]: [self.nodes[i] for i in np.flatnonzero(self.isa[:, j])]
               for j in range(len(self.nodes)) if self.isa[:, j].any()}
        grounded = self.grounded if self.grounded is not None else np.zeros_like(self.order)
        return {
            "task": self.task,
            "method": self.method,
            "min_support": self.min_support,
            "demonstrations": len(self.sequences),
            "demo_ids": self.demo_ids,
            "nodes": nodes,
            "edges": edges,
            "htn": self.htn,
            "prm": {"labels": list(self.nodes), "matrix": self.prm.astype(int).tolist()},
            "immediate_successors": isa,
            "precedences": int(self.order.sum()),
            "unconfirmed": {
                "precedences": int((self.order & ~grounded).sum()),
                "edges": [[a, b] for a, b in self.unconfirmed_edges()],
            },
            "suggestion": self.suggestion,
            "conflicts": [[a, b] for a, b in self.conflicts],
            "disagreements": self._disagreements(),
            "rare_nodes": self.rare_nodes,
            "min_node_support": self.min_node_support,
            "temporal": self.temporal if self.temporal is not None else temporal_model(
                self.nodes, self.order, {v: self.info.get(v, {}).get("role") for v in self.nodes}),
        }


def learn_sequences(
    seqs: list[list[str]],
    node_info: dict[str, dict[str, Any]] | None = None,
    min_support: float = 1.0,
    method: str = "hasse",
    *,
    times: list[list[float]] | None = None,
    task: str = "task",
    demo_ids: list[str] | None = None,
    statistics: TaskStatistics | None = None,
) -> TaskModel:
    """Learn a :class:`TaskModel` from plain sequences of node ids, one per demonstration.

    Repeated ids within a sequence are told apart by occurrence order (``id#k``). Then: the PRM
    of the paper, the precedence order (pairs in the same order in at least ``min_support`` of
    the sequences containing both, closed transitively, cycles broken by strength), the task
    graph (its Hasse diagram, or the paper's Algorithm 1), the hierarchical task model, the
    grounded precedences and the suggested next demonstration.

    Parameters
    ----------
    seqs : list of list of str
        Node ids in start order, one list per demonstration.
    node_info : dict, optional
        Per node id: ``primitive``, ``role``, ``motion``, ``object``, ``paired_with``.
    min_support : float, default 1.0
        In (0.5, 1]; 1 is the paper's "in all sequences".
    method : {"hasse", "paper"}, default "hasse"
        The task-graph construction; with ``"paper"`` the tree is decomposed from the closure of
        the paper's graph, so graph and tree agree.
    times : list of list of float, optional
        Each step's start time, so that equal starts are unordered.
    task : str, default "task"
        The task id recorded on the model.
    demo_ids : list of str, optional
        One id per sequence; default ``d0, d1, ...``.
    statistics : TaskStatistics, optional
        Keeps the pairwise counts as running sums between calls (the same model, from the shares of
        the sequences added and dropped since the last call); see :mod:`ingest.taskgraph.statistics`.

    Returns
    -------
    TaskModel

    Raises
    ------
    ValueError
        For an unknown ``method``, ``min_support`` outside (0.5, 1], no non-empty sequence, or
        ``times`` not matching ``seqs``.

    See Also
    --------
    learn : the same from ``segments/1`` demonstrations.

    Notes
    -----
    O(m n^2) for the relations of m sequences over n nodes, plus O(n^3 log n) for the closure
    and O(n^3) for the reduction and the tree (series-parallel case); the paper states O(m^2 n^2)
    for its method (section IV.B).

    References
    ----------
    Paper section III.B; where we depart from it, see the module docstring.

    Examples
    --------
    >>> m = learn_sequences([["g1", "s1", "g2", "s2", "top"], ["g2", "s2", "g1", "s1", "top"]])
    >>> sorted(m.graph.edges)
    [('g1', 's1'), ('g2', 's2'), ('s1', 'top'), ('s2', 'top')]
    >>> sorted(learn_sequences(m.sequences, method="paper").graph.edges)  # Algorithm 1 orphans top
    [('g1', 's1'), ('g2', 's2')]
    >>> m.htn["type"], [c["type"] for c in m.htn["children"]]
    ('sequential', ['parallel', 'primitive'])
    """
    if method not in METHODS:
        raise ValueError(f"method must be one of {', '.join(METHODS)}, got {method!r}")
    if not (0.5 < min_support <= 1.0):
        raise ValueError(f"min_support must be in (0.5, 1], got {min_support}: at 0.5 or less a pair could precede both ways")
    if not seqs or not any(seqs):
        raise ValueError("no demonstrations with any action")
    if times is not None and [len(t) for t in times] != [len(s) for s in seqs]:
        raise ValueError("times must have one start time per step of every sequence")
    seqs = disambiguate([list(s) for s in seqs])
    nodes = node_order(seqs)
    info = {v: dict((node_info or {}).get(v, {})) for v in nodes}
    pos = positions(seqs, nodes, times)
    if statistics is None:
        before, both = before_counts(pos)
    else:
        given = times if times is not None else [[float(k) for k in range(len(s))] for s in seqs]
        before, both = statistics.counts(list(zip(seqs, given, strict=True)), nodes)
    prm = primitive_relationship_matrix(before, both, min_support)
    rel = prm.T == 1  # rel[i, j]: i before j
    frac = np.divide(before, both, out=np.zeros(before.shape), where=both > 0)
    order, conflicts = acyclic_order(rel, frac)
    if method == "hasse":
        adj = transitive_reduction(order)
    else:
        adj = paper_algorithm1(prm)
    g = nx.DiGraph()
    support = {v: int(np.count_nonzero(~np.isnan(pos[:, j]))) for j, v in enumerate(nodes)}
    for v in nodes:
        g.add_node(v, **{k: x for k, x in info[v].items() if x is not None}, support=support[v])
    for i, j in zip(*np.nonzero(adj), strict=True):
        g.add_edge(nodes[i], nodes[j], support=round(float(frac[i, j]), 6), count=int(before[i, j]))
    graph_order = order if method == "hasse" else transitive_closure(adj)
    tree = htn.decompose(graph_order, nodes)
    htn.mark_interleaving(tree, pos, nodes)
    grounded = grounded_relation(nodes, info, order)
    reference = max(seqs, key=len)
    model = TaskModel(
        task=task, nodes=nodes, info=info, support=support, prm=prm, isa=immediate_successors(prm),
        order=order, graph=g, htn=tree, sequences=seqs, method=method, min_support=min_support,
        demo_ids=demo_ids or [f"d{k}" for k in range(len(seqs))],
        conflicts=[(nodes[a], nodes[b]) for a, b in conflicts], grounded=grounded,
    )
    model.suggestion = suggest_demonstration(nodes, order, grounded, reference)
    return model


def _harmonise(steps: list[list[Step]], statistics: TaskStatistics | None = None) -> list[list[Step]]:
    """Give a primitive context ids (``prim@partner``) in every demonstration when it has them in any:
    a demonstration where the table top is held only once must still say for which screw."""
    # only the demonstrations with a context id are walked step by step (most have none)
    contextual = frozenset(s.primitive for seq in steps if "@" in "\n".join(map(_NODE, seq))
                           for s in seq if "@" in s.node)
    if statistics is None:
        return [_harmonise_one(seq, contextual) for seq in steps]
    contextual = statistics.shared("contextual", contextual)
    return [statistics.piece("harmonised", (seq, contextual), lambda seq=seq: _harmonise_one(seq, contextual))
            for seq in steps]


def _harmonise_one(seq: list[Step], contextual: frozenset[str]) -> list[Step]:
    """One demonstration's steps with context ids for the ``contextual`` primitives."""
    if not contextual:  # nothing to rename
        return list(seq)
    prim_of = {s.node: s.primitive for s in seq}
    rows = []
    for s in seq:
        if s.primitive in contextual and "@" not in s.node and s.paired_with in prim_of:
            s = replace(s, node=f"{s.primitive}@{prim_of[s.paired_with]}")
        rows.append(s)
    renamed = {a.node: b.node for a, b in zip(seq, rows, strict=True)}
    # copy only the steps whose partner was renamed (copying every step dominated at 1000 demos)
    return [s if renamed.get(s.paired_with, s.paired_with) == s.paired_with
            else replace(s, paired_with=renamed[s.paired_with]) for s in rows]


def _drop_rare(steps: list[list[Step]], min_node_support: float) -> tuple[list[list[Step]], list[dict[str, Any]]]:
    """The steps without the nodes in fewer than ``min_node_support`` of the demonstrations, and those nodes."""
    counts = Counter(itertools.chain.from_iterable(set(map(_NODE, seq)) for seq in steps))
    need = min_node_support * len(steps) - 1e-9
    rare = {v: c for v, c in counts.items() if c < need}
    if not rare:
        return steps, []
    kept = [[s for s in seq if s.node not in rare] for seq in steps]
    return kept, [{"id": v, "support": c} for v, c in sorted(rare.items(), key=lambda kv: (-kv[1], kv[0]))]


def learn(demos: list[Segments], min_support: float = 1.0, method: str = "hasse",
          facts: list[tuple[list[Occurrence], list[Pair]]] | None = None,
          min_node_support: float = DEFAULT_MIN_NODE_SUPPORT,
          statistics: TaskStatistics | None = None) -> TaskModel:
    """Learn the task model of several ``segments/1`` demonstrations of one task (section III.B).

    Each demonstration becomes its step sequence (:func:`~ingest.taskgraph.sequences.sequences`),
    a primitive that has context ids (``prim@partner``) in any demonstration gets them in all,
    and the sequences with their start times go to :func:`learn_sequences`.

    Parameters
    ----------
    demos : list of Segments
        Demonstrations of one task.
    min_support : float, default 1.0
        See :func:`learn_sequences`.
    method : {"hasse", "paper"}, default "hasse"
        See :func:`learn_sequences`.
    facts : list of (occurrences, pairs), optional
        Their occurrences and pairs if already extracted (see
        :func:`~ingest.taskgraph.sequences.sequences`).
    min_node_support : float, default 0.5
        Nodes in fewer than this fraction of the demonstrations are left out (reported in
        ``rare_nodes``): an odd demonstration does not reshape the task; 0 keeps every node.
    statistics : TaskStatistics, optional
        What an earlier learn of the task kept (each demonstration's steps, the running counts):
        the same model, at the cost of what changed (:mod:`ingest.taskgraph.statistics`).

    Returns
    -------
    TaskModel
        With ``task`` and ``demo_ids`` from the demonstrations.

    Raises
    ------
    ValueError
        For no demonstrations, demonstrations of different tasks, or the errors of
        :func:`learn_sequences`.

    Notes
    -----
    O(s log s) per demonstration of s segments, then :func:`learn_sequences`.

    Examples
    --------
    >>> from ingest.formats import parse_document
    >>> rows = [("a", "a_r", "grasp", "table_leg1", 0, 1), ("a", "a_r", "move", "table_leg1", 1, 2),
    ...         ("a", "a_r", "handover", "table_leg1", 2, 3), ("m", "m_r", "handover", "table_leg1", 2, 3),
    ...         ("m", "m_r", "move", "table_leg1", 3, 4), ("m", "m_r", "screw", "table_leg1", 4, 6),
    ...         ("a", "a_l", "hold", "table_top", 3.5, 6.5)]
    >>> demo = parse_document({"format": "segments/1", "demo_id": "d1", "task": "lack",
    ...     "agents": {"m": {"role": "main"}, "a": {"role": "assistant"}},
    ...     "segments": [dict(zip(("agent", "hand", "motion", "object", "start", "end"), r)) for r in rows]})
    >>> model = learn([demo])
    >>> model.nodes  # doctest: +NORMALIZE_WHITESPACE
    ['grasp_table_leg1', 'move_table_leg1_by_assistant', 'handover_table_leg1', 'move_table_leg1',
     'hold_table_top', 'screw_table_leg1']
    >>> model.unconfirmed_edges()
    [('move_table_leg1', 'hold_table_top')]
    """
    if not demos:
        raise ValueError("no demonstrations")
    tasks = sorted({d.task for d in demos})
    if len(tasks) > 1:
        raise ValueError(f"demonstrations of different tasks: {', '.join(tasks)}")
    if not (0.0 <= min_node_support <= 1.0):
        raise ValueError(f"min_node_support must be in [0, 1], got {min_node_support}")
    if facts is None and statistics is None:  # a full learn: plain demonstrations' steps straight from arrays
        steps, pairs, _ = sequences_and_pairs(demos)
    else:
        if facts is None:
            facts = [(os, find_pairs(os)) for os in occurrences_of(demos)]
        steps, _ = sequences(demos, facts, statistics)
        pairs = [prs for _, prs in facts]
    harmonised = _harmonise(steps, statistics)
    steps, rare = _drop_rare(harmonised, min_node_support)
    # the first step of each node (no dict made for the others): the last of the steps reversed
    every = list(itertools.chain.from_iterable(steps))
    every_node = list(map(_NODE, every))
    first = dict(zip(reversed(every_node), reversed(every), strict=True))
    info: dict[str, dict[str, Any]] = {
        v: {"primitive": s.primitive, "role": s.role, "motion": s.motion, "object": s.object, "paired_with": s.paired_with}
        for v, s in ((v, first[v]) for v in dict.fromkeys(every_node))}
    # An id still repeated inside one demonstration gets ``#k`` from learn_sequences; carry its info over.
    bounds = list(itertools.pairwise(itertools.accumulate(map(len, steps), initial=0)))
    seqs = [every_node[a:b] for a, b in bounds]
    most: dict[str, int] = {}  # id -> the most times one demonstration repeats it (one count per sequence)
    for s in seqs:
        if len(set(s)) == len(s):
            continue
        counts = Counter(s)
        for v in set(s):
            if counts[v] > 1:
                most[v] = max(most.get(v, 0), counts[v])
    for v, top in most.items():
        for k in range(1, top + 1):
            info[f"{v}#{k}"] = {**info[v], "paired_with": None}
    every_start = list(map(_START, every))
    times = [every_start[a:b] for a, b in bounds]
    model = learn_sequences(seqs, info, min_support, method, times=times, task=tasks[0], statistics=statistics,
                            demo_ids=[d.demo_id for d in demos])
    _add_temporal(model, steps, pairs, times, statistics, harmonised)
    model.rare_nodes, model.min_node_support = rare, min_node_support
    if statistics is not None:
        statistics.finish()
    return model


_NODE, _START, _END, _OCCURRENCE = attrgetter("node"), attrgetter("start"), attrgetter("end"), attrgetter("occurrence")
_INTERVAL = attrgetter("start", "end")


def _temporal_share(seq: list[Step], ids: list[str], prs: list[Pair]) -> tuple[tuple[str, ...], dict[str, tuple[float, float]],
                                                                              dict[tuple[str, str], str | None]]:
    """One demonstration's share of the temporal model: its node ids, node -> (start, end) and its
    pair votes (:func:`_share_votes`)."""
    return tuple(ids), dict(zip(ids, map(_INTERVAL, seq), strict=True)), _share_votes(seq, ids, prs)


def _share_votes(seq: list[Step], ids: list[str], prs: list[Pair]) -> dict[tuple[str, str], str | None]:
    """One demonstration's pair votes by node id (:func:`~ingest.taskgraph.temporal.demo_votes`)."""
    if not prs:
        return {}
    node_of = dict(zip(map(_OCCURRENCE, seq), ids, strict=True))
    node_pairs = [(node_of[p.main.id], [node_of[a.id] for a in p.assistive if a.id in node_of], p.constraint)
                  for p in prs if p.main.id in node_of]
    return demo_votes(node_pairs)


def _intervals(steps: list[list[Step]], seqs: list[list[str]], nodes: list[str]) -> tuple[np.ndarray, np.ndarray]:
    """Start and end (m, n) of each node in each demonstration, NaN where it has none: the shares'
    intervals as arrays (``seqs`` names each demonstration's steps, no id twice). O(total steps)."""
    col = dict(zip(nodes, itertools.count()))
    lengths = list(map(len, seqs))
    total = sum(lengths)
    idx = np.fromiter(map(col.__getitem__, itertools.chain.from_iterable(seqs)), dtype=np.int64, count=total)
    rows = np.repeat(np.arange(len(seqs)), lengths)
    every = list(itertools.chain.from_iterable(steps))
    start, end = np.full((len(seqs), len(nodes)), np.nan), np.full((len(seqs), len(nodes)), np.nan)
    start[rows, idx] = np.fromiter(map(_START, every), dtype=float, count=total)
    end[rows, idx] = np.fromiter(map(_END, every), dtype=float, count=total)
    return start, end


def _add_temporal(model: TaskModel, steps: list[list[Step]], pairs: list[list[Pair]],
                  times: list[list[float]], statistics: TaskStatistics | None = None,
                  harmonised: list[list[Step]] | None = None) -> None:
    """Give a model learned from demonstrations its temporal model (intervals, pair kinds) and, for
    the Hasse construction, the hierarchical model with meantime pairs as compound nodes. With
    ``statistics``, each demonstration's share is kept while its harmonised steps (``harmonised``,
    before rare nodes were dropped), its pairs and its node ids are the same: the ids name the kept
    steps, so equal ids mean the same steps were dropped. Without, the intervals are counted as
    arrays (:meth:`~ingest.taskgraph.temporal.TemporalSums.add_intervals`): the same counts."""
    roles = {v: model.info.get(v, {}).get("role") for v in model.nodes}
    if statistics is None:
        sums = TemporalSums()
        sums.add_intervals(model.nodes, *_intervals(steps, model.sequences, model.nodes))
        sums.votes = sum_votes([_share_votes(seq, ids, prs) for seq, ids, prs in zip(steps, model.sequences, pairs, strict=True)
                                if prs])
    else:  # the kept shares' running sums: only the demonstrations that changed are counted
        keys = harmonised if harmonised is not None else steps
        shares = [statistics.piece("temporal", (key, prs), lambda seq=seq, ids=ids, prs=prs: _temporal_share(seq, ids, prs),
                                   valid=lambda share, ids=ids: share[0] == tuple(ids))
                  for seq, ids, prs, key in zip(steps, model.sequences, pairs, keys, strict=True)]
        sums = statistics.temporal()
        sums.update(shares)  # (ids, intervals, votes): the last two are what it counts
    model.temporal = temporal_model(model.nodes, model.order, roles, sums=sums)
    if model.temporal["meantime"] and model.method == "hasse":
        model.htn = compound_tree(model.order, model.nodes, model.temporal["meantime"])
        htn.mark_interleaving(model.htn, positions(model.sequences, model.nodes, times), model.nodes)
