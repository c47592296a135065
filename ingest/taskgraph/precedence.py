"""The precedence relation of a task's demonstrations (paper section III.B): node positions, the
primitive relationship matrix (PRM), the immediate-successor relation, the precedence order (an
acyclic transitive closure) and its Hasse diagram (transitive reduction).

Positions are an m x n array (m demonstrations, n nodes, NaN where a node is missing); pairwise
relations are numpy comparisons, O(m n^2) time (the paper states O(m^2 n^2)).
"""

from __future__ import annotations

from collections import Counter

import numpy as np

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
