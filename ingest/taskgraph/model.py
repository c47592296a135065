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

from collections import Counter
from dataclasses import dataclass, field
from typing import Any

import networkx as nx
import numpy as np

from ingest.formats import Segments
from ingest.semantic.occurrences import Occurrence
from ingest.semantic.pairs import Pair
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
from ingest.taskgraph.sequences import Step, sequences
from ingest.taskgraph.suggestion import grounded_relation, suggest_demonstration

METHODS = ("hasse", "paper")


@dataclass
class TaskModel:
    """What the task's demonstrations determine: nodes, PRM, precedence order, task graph, HTN."""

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

    def unconfirmed_edges(self) -> list[tuple[str, str]]:
        """Task-graph edges supported only by never having seen the reverse."""
        if self.grounded is None:
            return []
        col = {v: j for j, v in enumerate(self.nodes)}
        return [(a, b) for a, b in self.graph.edges if not self.grounded[col[a], col[b]]]

    def to_json(self) -> dict[str, Any]:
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
) -> TaskModel:
    """Learn a :class:`TaskModel` from plain sequences of node ids (one per demonstration, in start
    order; ``times`` optionally gives each step's start time, so that equal starts are unordered).
    Repeated ids within a sequence are told apart by occurrence order (``id#k``).
    O(m n^2) for the relations plus O(n^3) for closure and reduction."""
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
    before, both = before_counts(pos)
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


def _harmonise(steps: list[list[Step]]) -> list[list[Step]]:
    """Give a primitive context ids (``prim@partner``) in every demonstration when it has them in any:
    a demonstration where the table top is held only once must still say for which screw."""
    contextual = {s.primitive for seq in steps for s in seq if "@" in s.node}
    out = []
    for seq in steps:
        prim_of = {s.node: s.primitive for s in seq}
        rows = []
        for s in seq:
            if s.primitive in contextual and "@" not in s.node and s.paired_with in prim_of:
                s = Step(**{**s.__dict__, "node": f"{s.primitive}@{prim_of[s.paired_with]}"})
            rows.append(s)
        renamed = {a.node: b.node for a, b in zip(seq, rows, strict=True)}
        # copy only the steps whose partner was renamed (copying every step dominated at 1000 demos)
        out.append([s if renamed.get(s.paired_with, s.paired_with) == s.paired_with
                    else Step(**{**s.__dict__, "paired_with": renamed[s.paired_with]}) for s in rows])
    return out


def learn(demos: list[Segments], min_support: float = 1.0, method: str = "hasse",
          facts: list[tuple[list[Occurrence], list[Pair]]] | None = None) -> TaskModel:
    """Learn the task model of several ``segments/1`` demonstrations of one task (section III.B).
    ``facts``: their occurrences and pairs if already extracted (see ``ingest.taskgraph.sequences.sequences``)."""
    if not demos:
        raise ValueError("no demonstrations")
    tasks = sorted({d.task for d in demos})
    if len(tasks) > 1:
        raise ValueError(f"demonstrations of different tasks: {', '.join(tasks)}")
    steps, _ = sequences(demos, facts)
    steps = _harmonise(steps)
    info: dict[str, dict[str, Any]] = {}
    for seq in steps:
        for s in seq:
            info.setdefault(s.node, {"primitive": s.primitive, "role": s.role, "motion": s.motion,
                                     "object": s.object, "paired_with": s.paired_with})
    # An id still repeated inside one demonstration gets ``#k`` from learn_sequences; carry its info over.
    seqs = [[s.node for s in seq] for seq in steps]
    for v, c in Counter(v for s in seqs for v in set(s) if s.count(v) > 1).items():
        del c
        for k in range(1, max(s.count(v) for s in seqs) + 1):
            info[f"{v}#{k}"] = {**info[v], "paired_with": None}
    return learn_sequences(
        seqs, info, min_support, method, times=[[s.start for s in seq] for seq in steps],
        task=tasks[0], demo_ids=[d.demo_id for d in demos],
    )
