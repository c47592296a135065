"""Task graphs from several demonstrations of one task (paper section III.B).

Input: sequences of task-graph node ids, one per demonstration (``ingest.sequences`` makes them from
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
- the hierarchical task model (``ingest.htn``), and which precedences are not yet confirmed with the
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

from ingest import htn
from ingest.formats import Segments
from ingest.occurrences import Occurrence
from ingest.pairs import Pair
from ingest.sequences import Step, sequences

METHODS = ("hasse", "paper")
_EPS = 1e-9


# ---------------------------------------------------------------------------------------------
# Sequences and positions
# ---------------------------------------------------------------------------------------------

def disambiguate(seqs: list[list[str]]) -> list[list[str]]:
    """Rename a node id that repeats within one sequence to ``id#1``, ``id#2``, ... by occurrence order.

    A node id is renamed in every sequence when it repeats in any of them, so that the first
    occurrence has the same id everywhere. O(total length).
    """
    repeated = {v for s in seqs if len(set(s)) < len(s) for v, c in Counter(s).items() if c > 1}
    out: list[list[str]] = []
    for s in seqs:
        seen: Counter[str] = Counter()
        row = []
        for v in s:
            if v in repeated:
                seen[v] += 1
                row.append(f"{v}#{seen[v]}")
            else:
                row.append(v)
        out.append(row)
    return out


def node_order(seqs: list[list[str]]) -> list[str]:
    """All node ids, ordered by mean relative position over the sequences that contain them, then id.
    O(total length + n log n)."""
    ids = sorted({v for s in seqs for v in s})
    pos = positions(seqs, ids)
    lengths = np.array([max(len(s) - 1, 1) for s in seqs], dtype=float)[:, None]
    mean = np.nanmean(pos / lengths, axis=0)
    return [ids[j] for j in np.lexsort((np.arange(len(ids)), mean))]


def positions(seqs: list[list[str]], nodes: list[str], times: list[list[float]] | None = None) -> np.ndarray:
    """The m x n array of each node's position (index, or start time when ``times`` is given) in each
    sequence, NaN where the node does not occur. O(total length)."""
    col = {v: j for j, v in enumerate(nodes)}
    pos = np.full((len(seqs), len(nodes)), np.nan)
    for k, s in enumerate(seqs):
        if not s:
            continue
        idx = np.fromiter((col[v] for v in s), dtype=np.int64, count=len(s))
        pos[k, idx] = np.asarray(times[k], dtype=float) if times is not None else np.arange(len(s), dtype=float)
    return pos


def before_counts(pos: np.ndarray, chunk: int = 16) -> tuple[np.ndarray, np.ndarray]:
    """``before[i, j]``: in how many sequences node i starts strictly before node j; ``both[i, j]``: how
    many sequences contain both. Vectorised over chunks of sequences: O(m n^2) time, O(chunk n^2) memory."""
    m, n = pos.shape
    present = ~np.isnan(pos)
    pf = present.astype(np.float64)
    both = np.rint(pf.T @ pf).astype(np.int64)
    before = np.zeros((n, n), dtype=np.int64)
    with np.errstate(invalid="ignore"):  # NaN (absent) compares False: no relation
        for a in range(0, m, chunk):
            p = pos[a:a + chunk]
            # Summing the bools as uint8 into int32 is ~3x faster than the default int64 reduction.
            before += (p[:, :, None] < p[:, None, :]).view(np.uint8).sum(axis=0, dtype=np.int32)
    return before, both


def supported(before: np.ndarray, both: np.ndarray, min_support: float) -> np.ndarray:
    """``R[i, j]``: i before j in at least ``min_support`` of the sequences that contain both. O(n^2)."""
    return (both > 0) & (before >= min_support * both - _EPS)


def primitive_relationship_matrix(before: np.ndarray, both: np.ndarray, min_support: float = 1.0) -> np.ndarray:
    """The paper's PRM (section III.B): ``prm[i, j] = 1`` when a_j is a pre-order action of a_i (a_j before a_i
    in all sequences containing both, or in ``min_support`` of them), -1 when post-order, 0 independent. O(n^2)."""
    r = supported(before, both, min_support)
    out = np.zeros(r.shape, dtype=np.int8)
    out[r.T] = 1
    out[r] = -1
    np.fill_diagonal(out, 0)
    return out


def immediate_successors(prm: np.ndarray) -> np.ndarray:
    """The paper's ISA relation: ``isa[i, j]`` when a_i is an immediate successor of a_j, i.e.
    ``Phi_i = Phi_j + {a_j}`` with ``Phi_i = {k : prm[i, k] = 1}``. Rows are hashed: O(n^2)."""
    n = prm.shape[0]
    phi = prm == 1
    index: dict[bytes, list[int]] = {}
    for i in range(n):
        index.setdefault(np.packbits(phi[i]).tobytes(), []).append(i)
    isa = np.zeros((n, n), dtype=bool)
    for j in range(n):
        if phi[j, j]:
            continue
        target = phi[j].copy()
        target[j] = True
        for i in index.get(np.packbits(target).tobytes(), []):
            isa[i, j] = True
    return isa


# ---------------------------------------------------------------------------------------------
# Orders
# ---------------------------------------------------------------------------------------------

def transitive_closure(rel: np.ndarray) -> np.ndarray:
    """Transitive closure of a relation (bool n x n) by repeated squaring, ``C <- C or C.C``:
    O(n^3 log n) as float32 matmuls (milliseconds at n = 200). A cycle shows as a True diagonal."""
    c = rel.astype(bool).copy()
    while True:
        f = c.astype(np.float32)
        nxt = c | ((f @ f) > 0)
        if (nxt == c).all():
            return c
        c = nxt


def transitive_reduction(order: np.ndarray) -> np.ndarray:
    """Cover relation (Hasse diagram) of a strict order: ``order & not (order @ order)``. O(n^3) matmul."""
    o = order.astype(np.float32)
    return order & ~((o @ o) > 0)


def acyclic_order(rel: np.ndarray, strength: np.ndarray) -> tuple[np.ndarray, list[tuple[int, int]]]:
    """The transitive closure of ``rel``; when ``rel`` has cycles (possible with missing actions or a low
    ``min_support``), pairs are added strongest first and a pair whose reverse is already implied is
    dropped and returned as a conflict. O(n^3) acyclic, O(e n^2) otherwise."""
    closure = transitive_closure(rel)
    if not closure.diagonal().any():
        return closure, []
    closure = np.zeros_like(rel)
    conflicts: list[tuple[int, int]] = []
    ii, jj = np.nonzero(rel)
    for k in np.lexsort((jj, ii, -strength[ii, jj])):
        a, b = int(ii[k]), int(jj[k])
        if closure[a, b]:
            continue
        if closure[b, a]:
            conflicts.append((a, b))
            continue
        up = closure[:, a].copy()
        up[a] = True
        down = closure[b].copy()
        down[b] = True
        closure |= np.outer(up, down)
    return closure, conflicts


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


# ---------------------------------------------------------------------------------------------
# Demonstrations needed
# ---------------------------------------------------------------------------------------------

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


# ---------------------------------------------------------------------------------------------
# The model
# ---------------------------------------------------------------------------------------------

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
    ``facts``: their occurrences and pairs if already extracted (see ``ingest.sequences.sequences``)."""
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
