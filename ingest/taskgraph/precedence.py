"""The precedence relation of a task's demonstrations (paper section III.B): node positions, the
primitive relationship matrix (PRM), the immediate-successor relation, the precedence order (an
acyclic transitive closure) and its Hasse diagram (transitive reduction).

Positions are an m x n array (m demonstrations, n nodes, NaN where a node is missing); pairwise
relations are numpy comparisons, O(m n^2) time (the paper states O(m^2 n^2)).
"""

from __future__ import annotations

from collections import Counter
from itertools import chain

import numpy as np

__all__ = [
    "disambiguate",
    "node_order",
    "positions",
    "before_counts",
    "supported",
    "primitive_relationship_matrix",
    "immediate_successors",
    "product_counts",
    "bool_product",
    "transitive_closure",
    "transitive_reduction",
    "acyclic_order",
]

# Slack for comparing a count with ``min_support * both`` in floating point.
_EPS = 1e-9


# ---------------------------------------------------------------------------------------------
# Sequences and positions
# ---------------------------------------------------------------------------------------------

def disambiguate(seqs: list[list[str]]) -> list[list[str]]:
    """Rename a node id that repeats within one sequence to ``id#1``, ``id#2``, ... by occurrence order.

    A node id is renamed in every sequence when it repeats in any of them, so that the first
    occurrence has the same id everywhere.

    Parameters
    ----------
    seqs : list of list of str
        One sequence of node ids per demonstration, in start order.

    Returns
    -------
    list of list of str
        New lists (the input is not modified) in which every id occurs at most once per sequence.

    Notes
    -----
    O(total length). The paper (section III.B) assumes every action occurs once per
    demonstration; the k-th occurrence becoming its own node ``id#k`` is our extension.

    Examples
    --------
    >>> disambiguate([["a", "b", "a"], ["b", "a"]])
    [['a#1', 'b', 'a#2'], ['b', 'a#1']]
    """
    twice = [s for s in seqs if len(set(s)) < len(s)]
    if not twice:  # nothing to rename (the common case): copies
        return list(map(list, seqs))
    repeated = {v for s in twice for v, c in Counter(s).items() if c > 1}
    out: list[list[str]] = []
    for s in seqs:
        if repeated.isdisjoint(s):  # nothing to rename here: a copy
            out.append(list(s))
            continue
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

    The relative position of a node in a sequence of length L is its index divided by ``L - 1``
    (by 1 for a sequence of one node), so 0 is first and 1 last whatever the length.

    Parameters
    ----------
    seqs : list of list of str
        Sequences of node ids in which no id repeats within a sequence (see :func:`disambiguate`).

    Returns
    -------
    list of str
        Every id that occurs in ``seqs``, each once; ties in mean position are broken by id.

    Notes
    -----
    O(total length + n log n) for n distinct ids. This fixes the row and column order of every
    matrix of the task model; it has no meaning in the paper beyond a readable layout.

    Examples
    --------
    >>> node_order([["b", "a", "c"], ["a", "b", "c"]])
    ['a', 'b', 'c']
    >>> node_order([["c", "a"], ["c", "b"]])
    ['c', 'a', 'b']
    """
    ids = sorted(set(chain.from_iterable(seqs)))
    pos = positions(seqs, ids)
    lengths = np.array([max(len(s) - 1, 1) for s in seqs], dtype=float)[:, None]
    mean = np.nanmean(pos / lengths, axis=0)
    return [ids[j] for j in np.lexsort((np.arange(len(ids)), mean))]


def positions(seqs: list[list[str]], nodes: list[str], times: list[list[float]] | None = None) -> np.ndarray:
    """The m x n array of each node's position in each sequence, NaN where the node does not occur.

    Parameters
    ----------
    seqs : list of list of str
        m sequences of node ids; no id repeats within a sequence (a repeated id keeps its last
        position).
    nodes : list of str
        The n column labels; every id of ``seqs`` must be among them.
    times : list of list of float, optional
        Each step's start time, one list per sequence, of the same lengths as ``seqs``. When given,
        the position is the start time instead of the index, so two steps with equal starts are
        unordered.

    Returns
    -------
    numpy.ndarray
        Float array of shape (m, n): ``pos[k, j]`` is the index (or start time) of ``nodes[j]`` in
        ``seqs[k]``, NaN when absent.

    Raises
    ------
    KeyError
        If a sequence contains an id that is not in ``nodes``.

    Notes
    -----
    O(total length) plus O(m n) to allocate the array.

    Examples
    --------
    >>> positions([["a", "b", "c"], ["a", "c"]], ["a", "b", "c"]).tolist()
    [[0.0, 1.0, 2.0], [0.0, nan, 1.0]]
    >>> positions([["a", "b"], ["b"]], ["a", "b"], times=[[0.0, 1.5], [2.0]]).tolist()
    [[0.0, 1.5], [nan, 2.0]]
    """
    col = {v: j for j, v in enumerate(nodes)}
    pos = np.full((len(seqs), len(nodes)), np.nan)
    lengths = np.fromiter((len(s) for s in seqs), dtype=np.int64, count=len(seqs))
    total = int(lengths.sum())
    if not total:
        return pos
    # One scatter for all sequences (no numpy call per sequence): row k's steps in order, so a
    # repeated id keeps its last position as with one assignment per row.
    idx = np.fromiter(map(col.__getitem__, chain.from_iterable(seqs)), dtype=np.int64, count=total)
    rows = np.repeat(np.arange(len(seqs)), lengths)
    if times is not None:
        if [len(t) for t in times] != lengths.tolist():
            raise ValueError("times must have one start time per step of every sequence")
        values = np.fromiter(chain.from_iterable(times), dtype=float, count=total)
    else:
        values = np.arange(total, dtype=float) - np.repeat(np.cumsum(lengths) - lengths, lengths)
    pos[rows, idx] = values
    return pos


def before_counts(pos: np.ndarray, chunk: int = 16) -> tuple[np.ndarray, np.ndarray]:
    """Count, for every ordered pair of nodes, the sequences in which the first starts strictly
    before the second, and the sequences that contain both.

    Parameters
    ----------
    pos : numpy.ndarray
        The m x n position array of :func:`positions` (NaN = absent).
    chunk : int, default 16
        Sequences compared per vectorised step; bounds the temporary memory.

    Returns
    -------
    before : numpy.ndarray
        int64 (n, n): ``before[i, j]`` is the number of sequences with ``pos[k, i] < pos[k, j]``.
    both : numpy.ndarray
        int64 (n, n): ``both[i, j]`` is the number of sequences containing nodes i and j (the
        diagonal counts the sequences containing i).

    Notes
    -----
    O(m n^2) time and O(chunk n^2) memory: one broadcast comparison per chunk of sequences, and
    ``both = P^T P`` for the 0/1 presence matrix P (:func:`product_counts`). The paper (section III.B) goes through all
    sequences for every pair, O(m^2 n^2) by its own count.

    Examples
    --------
    >>> pos = positions([["a", "b", "c"], ["a", "c", "b"]], ["a", "b", "c"])
    >>> before, both = before_counts(pos)
    >>> before.tolist()
    [[0, 2, 2], [0, 0, 1], [0, 1, 0]]
    >>> both.tolist()
    [[2, 2, 2], [2, 2, 2], [2, 2, 2]]
    """
    m, n = pos.shape
    present = ~np.isnan(pos)
    both = product_counts(present.T, present)  # P^T P
    before = np.zeros((n, n), dtype=np.int64)
    with np.errstate(invalid="ignore"):  # NaN (absent) compares False: no relation
        for a in range(0, m, chunk):
            p = pos[a:a + chunk]
            # Summing the bools as uint8 into int32 is ~3x faster than the default int64 reduction.
            before += (p[:, :, None] < p[:, None, :]).view(np.uint8).sum(axis=0, dtype=np.int32)
    return before, both


def supported(before: np.ndarray, both: np.ndarray, min_support: float) -> np.ndarray:
    """The "i precedes j" relation: i before j in at least ``min_support`` of the sequences that
    contain both.

    Parameters
    ----------
    before, both : numpy.ndarray
        The counts of :func:`before_counts`.
    min_support : float
        Fraction in (0, 1]; 1 is the paper's "in all sequences".

    Returns
    -------
    numpy.ndarray
        bool (n, n): ``R[i, j]`` when ``both[i, j] > 0`` and ``before[i, j] >= min_support *
        both[i, j]``. Pairs never seen together are unrelated.

    Notes
    -----
    O(n^2). With ``min_support <= 0.5`` a pair can be related both ways; :func:`learn_sequences
    <ingest.taskgraph.model.learn_sequences>` therefore requires it to be above 0.5.

    Examples
    --------
    >>> pos = positions([["a", "b", "c"], ["a", "c", "b"], ["a", "b", "c"]], ["a", "b", "c"])
    >>> before, both = before_counts(pos)
    >>> supported(before, both, 1.0).astype(int).tolist()
    [[0, 1, 1], [0, 0, 0], [0, 0, 0]]
    >>> supported(before, both, 0.6).astype(int).tolist()
    [[0, 1, 1], [0, 0, 1], [0, 0, 0]]
    """
    return (both > 0) & (before >= min_support * both - _EPS)


def primitive_relationship_matrix(before: np.ndarray, both: np.ndarray, min_support: float = 1.0) -> np.ndarray:
    """The paper's primitive relationship matrix (PRM) of the demonstrated actions.

    ``prm[i, j] = alpha_{a_i a_j}``: 1 when a_j is a *pre-order* action of a_i (a_j occurs before
    a_i in all sequences that contain both, or in ``min_support`` of them), -1 when a_j is a
    *post-order* action of a_i (a_i before a_j), 0 when they are independent.

    Parameters
    ----------
    before, both : numpy.ndarray
        The counts of :func:`before_counts`.
    min_support : float, default 1.0
        See :func:`supported`.

    Returns
    -------
    numpy.ndarray
        int8 (n, n) with entries in {-1, 0, 1}, zero diagonal, ``prm == -prm.T`` when
        ``min_support > 0.5``.

    See Also
    --------
    supported : the relation R with ``prm == R.T - R``.

    Notes
    -----
    O(n^2). The paper's typeset matrix lists ``alpha_{a_j a_i}`` in row i, column j, i.e. ours
    transposed; we follow the symbol, which is the definition. "In all sequences" is read as "in
    all sequences containing both" so that an action missing from a demonstration does not break
    the relations of the others.

    References
    ----------
    Paper section III.B, definitions of pre-order, post-order and independent actions.

    Examples
    --------
    >>> pos = positions([["a", "b", "c"], ["a", "c", "b"]], ["a", "b", "c"])
    >>> primitive_relationship_matrix(*before_counts(pos)).tolist()
    [[0, -1, -1], [1, 0, 0], [1, 0, 0]]
    """
    r = supported(before, both, min_support)
    out = np.zeros(r.shape, dtype=np.int8)
    out[r.T] = 1
    out[r] = -1
    np.fill_diagonal(out, 0)
    return out


def immediate_successors(prm: np.ndarray) -> np.ndarray:
    """The paper's immediate-successor relation (ISA) of a PRM.

    a_i is an immediate successor action of a_j when ``Phi_i = Phi_j + {a_j}``, where
    ``Phi_i = {k : prm[i, k] = 1}`` is the pre-order set of a_i.

    Parameters
    ----------
    prm : numpy.ndarray
        An (n, n) PRM as returned by :func:`primitive_relationship_matrix`.

    Returns
    -------
    numpy.ndarray
        bool (n, n): ``isa[i, j]`` when a_i is an ISA of a_j (so a_j is an IPA of a_i).

    Notes
    -----
    O(n^2): every pre-order set is hashed once (as packed bits), then each ``Phi_j + {a_j}`` is
    looked up. Unlike the cover relation of the order (:func:`transitive_reduction`), ISA needs
    equal pre-order sets: an action after two parallel branches is the ISA of neither.

    References
    ----------
    Paper section III.B, the ISA and IPA definitions.

    Examples
    --------
    Both b and c have the pre-order set {a}, so both are immediate successors of a:

    >>> pos = positions([["a", "b", "c"], ["a", "c", "b"]], ["a", "b", "c"])
    >>> immediate_successors(primitive_relationship_matrix(*before_counts(pos))).astype(int).tolist()
    [[0, 0, 0], [1, 0, 0], [1, 0, 0]]
    """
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

#: Products of at least this many multiply-adds go to BLAS (its threads pay off); smaller ones are
#: an ``einsum`` on the calling thread (see :func:`product_counts`).
_BLAS_FROM = 1 << 26


def product_counts(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``a @ b`` of 0/1 matrices as exact counts: ``out[i, j]`` = the number of k with ``a[i, k]``
    and ``b[k, j]``.

    Parameters
    ----------
    a, b : numpy.ndarray
        (n, k) and (k, p), read as bool.

    Returns
    -------
    numpy.ndarray
        int64 (n, p).

    Notes
    -----
    O(n k p). Below ``2**26`` multiply-adds (a 400-node square), one integer ``einsum``, which
    runs in numpy's own loop on the calling thread; above, a float64 BLAS product (exact: counts
    below 2**53). A BLAS ``@`` is faster on an idle core, but OpenBLAS runs a 100-node product on
    every core and its threads then spin waiting for the next call: CPU time spent, no work done,
    and on a loaded machine one such product took 100x its single-thread time.

    Examples
    --------
    >>> a = np.array([[1, 1, 0], [0, 1, 1]], dtype=bool)
    >>> product_counts(a, a.T).tolist()
    [[2, 1], [1, 2]]
    """
    a, b = np.asarray(a, dtype=bool), np.asarray(b, dtype=bool)
    if a.shape[0] * a.shape[1] * b.shape[1] >= _BLAS_FROM:
        return np.rint(a.astype(np.float64) @ b.astype(np.float64)).astype(np.int64)
    return np.einsum("ik,kj->ij", a.astype(np.int32), b.astype(np.int32)).astype(np.int64)


def bool_product(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The Boolean matrix product: ``out[i, j]`` when ``a[i, k]`` and ``b[k, j]`` for some k.

    Parameters
    ----------
    a, b : numpy.ndarray
        (n, k) and (k, p), read as bool.

    Returns
    -------
    numpy.ndarray
        bool (n, p).

    Notes
    -----
    O(n k p): :func:`product_counts` > 0.

    Examples
    --------
    >>> a = np.array([[0, 1, 0], [0, 0, 1], [0, 0, 0]], dtype=bool)
    >>> bool_product(a, a).astype(int).tolist()
    [[0, 0, 1], [0, 0, 0], [0, 0, 0]]
    """
    return product_counts(a, b) > 0


def transitive_closure(rel: np.ndarray) -> np.ndarray:
    """Transitive closure of a relation given as a boolean matrix.

    ``C[i, j]`` is True when there is a path of one or more steps from i to j in ``rel``.

    Parameters
    ----------
    rel : numpy.ndarray
        (n, n), any dtype read as bool: ``rel[i, j]`` is an edge i -> j.

    Returns
    -------
    numpy.ndarray
        bool (n, n), a new array. A cycle through i shows as ``C[i, i]``.

    Notes
    -----
    Repeated squaring, ``C <- C or C.C``, until nothing changes: after k rounds every path of up
    to 2^k steps is covered, so at most ceil(log2 n) + 1 rounds of float32 matrix products, O(n^3
    log n) (milliseconds at n = 200). Closure is equivalent to Boolean matrix multiplication, which
    removes the log factor [1]_, and has the same complexity as transitive reduction [2]_.

    References
    ----------
    .. [1] M. J. Fischer, A. R. Meyer. Boolean matrix multiplication and transitive closure. 12th
       Annual Symposium on Switching and Automata Theory, 129-131, 1971.
    .. [2] A. V. Aho, M. R. Garey, J. D. Ullman. The transitive reduction of a directed graph. SIAM
       Journal on Computing 1(2):131-137, 1972.

    Examples
    --------
    >>> rel = np.array([[0, 1, 0], [0, 0, 1], [0, 0, 0]], dtype=bool)
    >>> transitive_closure(rel).astype(int).tolist()
    [[0, 1, 1], [0, 0, 1], [0, 0, 0]]
    >>> transitive_closure(np.array([[0, 1], [1, 0]], dtype=bool)).astype(int).tolist()
    [[1, 1], [1, 1]]
    """
    c = rel.astype(bool).copy()
    while True:
        nxt = c | bool_product(c, c)
        if (nxt == c).all():
            return c
        c = nxt


def transitive_reduction(order: np.ndarray) -> np.ndarray:
    """Transitive reduction of a strict order: its cover relation (Hasse diagram).

    ``H[i, j]`` when i < j and there is no k with i < k < j; for a strict order this is the
    unique smallest relation with the same transitive closure.

    Parameters
    ----------
    order : numpy.ndarray
        bool (n, n), a strict order: transitive and irreflexive (e.g. the output of
        :func:`acyclic_order`).

    Returns
    -------
    numpy.ndarray
        bool (n, n): ``order & not (order @ order)``.

    Notes
    -----
    O(n^3), one :func:`bool_product`. The formula relies on ``order`` being transitive: on a
    relation that is not, it removes only the edges bridged by a two-step path, so close such a
    relation first with :func:`transitive_closure`. For a DAG the transitive reduction is unique
    and computable as fast as the closure [1]_; this is the default task graph (``method="hasse"``),
    where the paper uses its Algorithm 1 instead (:mod:`ingest.taskgraph.paper_algorithm`).

    References
    ----------
    .. [1] A. V. Aho, M. R. Garey, J. D. Ullman. The transitive reduction of a directed graph. SIAM
       Journal on Computing 1(2):131-137, 1972.

    Examples
    --------
    >>> order = np.array([[0, 1, 1], [0, 0, 1], [0, 0, 0]], dtype=bool)
    >>> transitive_reduction(order).astype(int).tolist()
    [[0, 1, 0], [0, 0, 1], [0, 0, 0]]
    """
    order = np.asarray(order, dtype=bool)
    return order & ~bool_product(order, order)


def acyclic_order(rel: np.ndarray, strength: np.ndarray) -> tuple[np.ndarray, list[tuple[int, int]]]:
    """The strict order generated by a precedence relation, breaking its cycles by strength.

    When ``rel`` is acyclic this is its transitive closure. When it has cycles (possible with
    missing actions or a low ``min_support``), its pairs are added strongest first, and a pair
    whose reverse is already implied by the pairs kept so far is dropped and reported.

    Parameters
    ----------
    rel : numpy.ndarray
        bool (n, n): ``rel[i, j]`` when i precedes j (e.g. ``supported(...)``).
    strength : numpy.ndarray
        float (n, n): how strongly ``rel[i, j]`` is supported (the learned model uses the fraction
        ``before / both``). Ties go to the smaller (i, j).

    Returns
    -------
    order : numpy.ndarray
        bool (n, n), transitive and irreflexive.
    conflicts : list of tuple of int
        The dropped pairs (i, j) of ``rel``, in the order they were considered; empty when ``rel``
        is acyclic.

    Notes
    -----
    O(n^3 log n) when acyclic (one :func:`transitive_closure`), O(e n^2) for e pairs otherwise:
    the closure is kept up to date by an outer product per kept pair. The greedy is Tideman's
    ranked-pairs rule [1]_ (lock in pairs by decreasing strength unless they close a cycle),
    applied to precedences instead of votes.

    References
    ----------
    .. [1] T. N. Tideman. Independence of clones as a criterion for voting rules. Social Choice and
       Welfare 4(3):185-206, 1987.

    Examples
    --------
    A 3-cycle a<b (0.9), b<c (0.8), c<a (0.6): the weakest pair is dropped.

    >>> rel = np.array([[0, 1, 0], [0, 0, 1], [1, 0, 0]], dtype=bool)
    >>> strength = np.array([[0, 0.9, 0], [0, 0, 0.8], [0.6, 0, 0]])
    >>> order, conflicts = acyclic_order(rel, strength)
    >>> order.astype(int).tolist(), conflicts
    ([[0, 1, 1], [0, 0, 1], [0, 0, 0]], [(2, 0)])
    """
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
