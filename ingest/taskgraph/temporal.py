"""The temporal task model: every task-graph node an interval, every constraint with its kind
(paper sections III.B and III.C.1).

The task graph (``ingest.taskgraph.model``) orders nodes by their *start* times. A planner needs more:
how long each action lasts and what each ordering means for the intervals. Three kinds, from the
demonstrations and their cooperative pairs (``ingest.semantic.pairs``):

- ``precedence``: the source ends before the target starts (the learned order, between actions that
  are not a meantime pair's assistive side);
- ``prior``: the same for an assistive action of a *prior* pair and its main action;
- ``meantime``: the source (the assistive action of a *meantime* pair: the assistant holds the top)
  starts before the target (the main action: the screw) starts and ends after it ends.

A meantime assistive action is taken out of the precedence order: its start order against other
actions is not an end-before-start relation (the hold starts while the leg is still being moved);
its only constraint is to contain its main action. In the hierarchical model such a pair is one
compound node of type ``meantime`` (:func:`compound_tree`), never "assistive, then main".

Each node's duration (mean, min, max) comes from its occurrences in the demonstrations; each
constraint carries ``observed`` (demonstrations with both actions) and ``held`` (those in which its
interval relation held, within ``tol`` seconds).
"""

from __future__ import annotations

from collections import Counter
from itertools import chain
from typing import Any

import numpy as np

from ingest.semantic.running_stats import ExactSum, Extremes
from ingest.taskgraph import htn
from ingest.taskgraph.precedence import transitive_reduction

__all__ = ["KINDS", "AGENTS", "pair_votes", "demo_votes", "sum_votes", "meantime_partners", "temporal_model", "TemporalSums", "compound_tree", "holds",
           "order_violations", "next_actions"]

#: Constraint kinds, in the order the model lists them.
KINDS = ("precedence", "prior", "meantime")

#: The agents a role occupies: a joint action (a handover) takes both.
AGENTS = {"main": ["main"], "assistant": ["assistant"], "joint": ["main", "assistant"]}

#: A pair as node ids: (main node, assistive nodes in time order, constraint or None).
NodePair = tuple[str, list[str], str | None]


def pair_votes(pairs: list[list[NodePair]]) -> dict[tuple[str, str], Counter[str | None]]:
    """Per (assistive node, main node), in how many demonstrations each constraint held.

    A single assistive action votes for its pair's constraint. Each action of an assistive
    *sequence* votes ``prior`` when the sequence is prior (the whole sequence ended before the main
    action started) and None otherwise (a sequence's span containing the main action says nothing
    about any one of its actions). A demonstration votes once per key.

    Parameters
    ----------
    pairs : list of list of (str, list of str, str or None)
        Per demonstration, its cooperative pairs as node ids.

    Returns
    -------
    dict
        ``(assistive, main)`` -> Counter of ``"prior"`` / ``"meantime"`` / None.

    Notes
    -----
    O(total pair size).

    Examples
    --------
    >>> v = pair_votes([[("s", ["h"], "meantime"), ("m", ["g", "c"], "prior")], [("s", ["h"], "prior")]])
    >>> dict(v[("h", "s")]), dict(v[("g", "m")])
    ({'meantime': 1, 'prior': 1}, {'prior': 1})
    """
    return sum_votes([demo_votes(demo) for demo in pairs])


def demo_votes(demo: list[NodePair]) -> dict[tuple[str, str], str | None]:
    """One demonstration's vote per (assistive node, main node): its share of :func:`pair_votes`.

    Parameters
    ----------
    demo : list of (str, list of str, str or None)
        The demonstration's cooperative pairs as node ids.

    Returns
    -------
    dict
        ``(assistive, main)`` -> ``"prior"`` / ``"meantime"`` / None (see :func:`pair_votes`).

    Notes
    -----
    O(pair size); kept per demonstration by ``ingest.taskgraph.statistics`` between learns.

    Examples
    --------
    >>> demo_votes([("s", ["h"], "prior"), ("s", ["h"], "meantime")])
    {('h', 's'): 'meantime'}
    """
    seen: dict[tuple[str, str], str | None] = {}
    for main, assistive, constraint in demo:
        for a in assistive:
            if a == main:
                continue
            vote = constraint if len(assistive) == 1 else ("prior" if constraint == "prior" else None)
            if seen.get((a, main)) != "meantime":  # a meantime observation wins within one demo
                seen[(a, main)] = vote
    return seen


def sum_votes(shares: list[dict[tuple[str, str], str | None]]) -> dict[tuple[str, str], Counter[str | None]]:
    """:func:`pair_votes` from the demonstrations' :func:`demo_votes`.

    Parameters
    ----------
    shares : list of dict
        Per demonstration, :func:`demo_votes`.

    Returns
    -------
    dict
        ``(assistive, main)`` -> Counter of votes, keys in first-seen order.

    Notes
    -----
    O(total number of votes).

    Examples
    --------
    >>> dict(sum_votes([{("h", "s"): "prior"}, {("h", "s"): "prior"}])[("h", "s")])
    {'prior': 2}
    """
    out: dict[tuple[str, str], Counter[str | None]] = {}
    for seen in shares:
        for key, vote in seen.items():
            c = out.get(key)
            if c is None:
                c = out[key] = Counter()
            c[vote] += 1
    return out


def _majority(votes: Counter[str | None]) -> str | None:
    """The constraint that held in most demonstrations; meantime wins a tie with prior (as
    ``ingest.semantic.skill_library`` decides), None when neither held in most."""
    m, p, none = votes.get("meantime", 0), votes.get("prior", 0), votes.get(None, 0)
    if m >= p and m > none:
        return "meantime"
    if p > m and p > none:
        return "prior"
    return None


def meantime_partners(votes: dict[tuple[str, str], Counter[str | None]], order: np.ndarray,
                      nodes: list[str]) -> dict[str, str]:
    """Each meantime assistive node -> its main node.

    Parameters
    ----------
    votes : dict
        :func:`pair_votes`.
    order : numpy.ndarray
        bool (n, n), the learned start order.
    nodes : list of str
        Its labels.

    Returns
    -------
    dict of str to str
        Assistive node -> main node, where the majority constraint is meantime and the assistive
        action starts before the main one in the order; an assistive node meantime with several
        main nodes keeps the one with most meantime votes (then the first in ``nodes``). A main
        node keeps one meantime partner (the most voted).

    Notes
    -----
    O(number of voted pairs).

    Examples
    --------
    >>> order = np.array([[0, 1], [0, 0]], dtype=bool)
    >>> meantime_partners({("h", "s"): Counter({"meantime": 2})}, order, ["h", "s"])
    {'h': 's'}
    """
    col = {v: j for j, v in enumerate(nodes)}
    best: dict[str, tuple[int, int, str]] = {}
    for (a, m), v in votes.items():
        if a not in col or m not in col or _majority(v) != "meantime" or not order[col[a], col[m]]:
            continue
        cand = (-v["meantime"], col[m], m)
        if a not in best or cand < best[a]:
            best[a] = cand
    out: dict[str, str] = {}
    by_main: dict[str, tuple[int, int, str]] = {}
    for a, (neg, _, m) in best.items():
        cand = (neg, col[a], a)
        if m not in by_main or cand < by_main[m]:
            by_main[m] = cand
    for m, (_, _, a) in by_main.items():
        out[a] = m
    return dict(sorted(out.items(), key=lambda kv: col[kv[0]]))


def holds(kind: str, a: tuple[float, float], b: tuple[float, float], tol: float = 0.25) -> bool:
    """Whether the interval relation of a constraint kind holds between two intervals.

    Parameters
    ----------
    kind : {"precedence", "prior", "meantime"}
        See the module docstring.
    a, b : (float, float)
        Source and target (start, end).
    tol : float, default 0.25
        Seconds of slack on every comparison.

    Returns
    -------
    bool

    Examples
    --------
    >>> holds("meantime", (5.6, 10.3), (5.9, 10.1)), holds("precedence", (0, 2), (1.5, 3))
    (True, False)
    """
    if kind == "meantime":
        return a[0] <= b[0] + tol and b[1] <= a[1] + tol
    return a[1] <= b[0] + tol


def temporal_model(nodes: list[str], order: np.ndarray, roles: dict[str, str | None],
                   intervals: list[dict[str, tuple[float, float]]] | None = None,
                   pairs: list[list[NodePair]] | None = None, tol: float = 0.25,
                   votes: dict[tuple[str, str], Counter[str | None]] | None = None,
                   sums: TemporalSums | None = None) -> dict[str, Any]:
    """The temporal task model: node intervals and kinded constraints (see the module docstring).

    Parameters
    ----------
    nodes : list of str
        The task graph's nodes.
    order : numpy.ndarray
        bool (n, n), the learned start order (``TaskModel.order``).
    roles : dict of str to str or None
        Per node: ``main``, ``assistant`` or ``joint`` (unknown: main).
    intervals : list of dict, optional
        Per demonstration, node -> (start, end) in seconds. Without it, durations are unknown
        (``None``) and nothing is counted.
    pairs : list of list of (str, list of str, str or None), optional
        Per demonstration its cooperative pairs as node ids (:func:`pair_votes`). Without it every
        constraint is a precedence.
    tol : float, default 0.25
        Slack (s) when counting where a constraint held (:func:`holds`).
    votes : dict, optional
        :func:`pair_votes` of ``pairs`` if already summed (then ``pairs`` is not read).
    sums : TemporalSums, optional
        The demonstrations' intervals and votes as running sums (then ``intervals``, ``pairs`` and
        ``votes`` are not read; its ``tol`` is used): what the task's statistics keep between
        learns. Without it, the same sums are made from ``intervals`` and the votes.

    Returns
    -------
    dict
        ``unit`` ("s"), ``nodes`` (per node in ``nodes`` order: ``id``, ``role``, ``agents``,
        ``duration`` {mean, min, max} or None, ``count``), ``constraints`` (``source``,
        ``target``, ``kind``, ``observed``, ``held``; precedence and prior ones are the Hasse
        edges of the order without the meantime assistive nodes, plus every prior pair of the
        order; then one meantime constraint per pair), ``meantime`` (assistive -> main).

    Notes
    -----
    O(n^3) for the reduction, plus O(n^2) per demonstration summed (:class:`TemporalSums`; with
    kept ``sums`` only the demonstrations that changed). Durations: the correctly rounded mean of
    exact sums (:class:`~ingest.semantic.running_stats.ExactSum`), then rounded to 4 places. The paper
    names the prior and meantime constraints (section III.C.1) but builds its task graph from
    start order alone (section III.B); the kinds and durations are what a temporal planner needs
    (``ingest.export.temporal``).

    Examples
    --------
    Move a leg, then screw it while the top is held; the hold starts during the move:

    >>> nodes = ["move", "hold", "screw"]
    >>> order = np.array([[0, 1, 1], [0, 0, 1], [0, 0, 0]], dtype=bool)
    >>> roles = {"move": "main", "hold": "assistant", "screw": "main"}
    >>> demo = {"move": (0.0, 2.0), "hold": (1.5, 6.0), "screw": (2.0, 5.5)}
    >>> t = temporal_model(nodes, order, roles, [demo], [[("screw", ["hold"], "meantime")]])
    >>> [(c["source"], c["target"], c["kind"], c["held"]) for c in t["constraints"]]
    [('move', 'screw', 'precedence', 1), ('hold', 'screw', 'meantime', 1)]
    >>> t["nodes"][1]["duration"], t["nodes"][1]["agents"]
    ({'mean': 4.5, 'min': 4.5, 'max': 4.5}, ['assistant'])
    """
    order = np.asarray(order, dtype=bool)
    col = {v: j for j, v in enumerate(nodes)}
    if sums is None:
        sums = TemporalSums(tol)
        sums.update(list(zip(intervals or [], [{}] * len(intervals or []), strict=True)))
        sums.votes = votes if votes is not None else pair_votes(pairs or [])
    tol = sums.tol
    votes = sums.votes
    meantime = meantime_partners(votes, order, nodes)
    keep = np.array([v not in meantime for v in nodes], dtype=bool)
    idx = np.flatnonzero(keep)
    cover = transitive_reduction(order[np.ix_(idx, idx)])
    prior = {key for key, v in votes.items() if _majority(v) == "prior"}
    pairs_out: list[tuple[str, str, str]] = []
    for i, j in zip(*np.nonzero(cover), strict=True):
        a, b = nodes[int(idx[i])], nodes[int(idx[j])]
        pairs_out.append((a, b, "prior" if (a, b) in prior else "precedence"))
    listed = {(a, b) for a, b, _ in pairs_out}
    for a, b in sorted(prior, key=lambda k: (col.get(k[0], -1), col.get(k[1], -1))):
        if (a, b) not in listed and a in col and b in col and keep[col[a]] and keep[col[b]] \
                and order[col[a], col[b]]:
            pairs_out.append((a, b, "prior"))
    pairs_out.sort(key=lambda c: (col[c[1]], col[c[0]]))
    pairs_out += [(a, m, "meantime") for a, m in meantime.items()]

    constraints = []
    for a, b, kind in pairs_out:
        observed, held = sums.observed(a, b, kind)
        constraints.append({"source": a, "target": b, "kind": kind, "observed": observed, "held": held})
    out_nodes = []
    for v in nodes:
        d = sums.duration(v)
        role = roles.get(v) or "main"
        out_nodes.append({
            "id": v, "role": role, "agents": AGENTS.get(role, ["main"]), "count": 0 if d is None else d[0],
            "duration": None if d is None else {"mean": round(d[1], 4), "min": round(d[2], 4), "max": round(d[3], 4)},
        })
    return {"unit": "s", "nodes": out_nodes, "constraints": constraints, "meantime": meantime}


class TemporalSums:
    """The temporal model's counts over a task's demonstrations as running sums: a learn after an
    upload, replace or delete adds or subtracts that demonstration's share only.

    Per node id: the number of demonstrations with it and its durations (exact sums and min / max,
    :mod:`ingest.semantic.running_stats`); per ordered pair of node ids: demonstrations with both,
    those in which the first ends before the second starts (``precedence`` / ``prior``, within
    ``tol``) and those in which the first contains the second (``meantime``); the pair votes
    (:func:`sum_votes`). Every one is an integer count or an exact sum, so the sums after any
    sequence of changes equal those made from nothing (which is what :func:`temporal_model` does
    without kept sums).

    Parameters
    ----------
    tol : float, default 0.25
        Slack (s) of the interval relations (:func:`holds`).

    Attributes
    ----------
    votes : dict
        ``(assistive, main)`` -> Counter of votes, as :func:`sum_votes` gives.

    Examples
    --------
    >>> s = TemporalSums()
    >>> share = ({"hold": (1.5, 6.0), "screw": (2.0, 5.5)}, {("hold", "screw"): "meantime"})
    >>> s.update([share, share])
    >>> s.observed("hold", "screw", "meantime"), s.duration("hold"), dict(s.votes[("hold", "screw")])
    ((2, 2), (2, 4.5, 4.5, 4.5), {'meantime': 2})
    >>> s.update([share])
    >>> s.observed("hold", "screw", "precedence")
    (1, 0)
    """

    def __init__(self, tol: float = 0.25) -> None:
        self.tol = tol
        self.votes: dict[tuple[str, str], Counter[str | None]] = {}
        self._counted: Counter[int] = Counter()  # id(share) -> multiplicity
        self._kept: dict[int, tuple[Any, ...]] = {}
        self._col: dict[str, int] = {}
        self._both = np.zeros((0, 0), dtype=np.int64)
        self._before = np.zeros((0, 0), dtype=np.int64)
        self._contains = np.zeros((0, 0), dtype=np.int64)
        self._durations: dict[str, tuple[ExactSum, Extremes]] = {}

    def update(self, shares: list[tuple[Any, ...]]) -> None:
        """Count in the shares not counted yet and count out those counted and gone, by identity.

        Parameters
        ----------
        shares : list of tuple
            Per demonstration a tuple whose last two items are node -> (start, end) and its
            :func:`demo_votes` (the same object while the demonstration's share is the same). Kept
            (by reference) until a later update no longer lists them.

        Notes
        -----
        O(m) in C to tell which shares changed, plus O(n_d^2) per share counted in or out.
        """
        want = Counter(map(id, shares))
        kept = dict(zip(map(id, shares), shares, strict=True))
        try:
            groups: dict[tuple[tuple[str, ...], int], list[tuple[Any, ...]]] = {}
            for key in {key for key, _ in want.items() ^ self._counted.items()}:
                delta = want.get(key, 0) - self._counted.get(key, 0)
                share = kept[key] if key in kept else self._kept[key]
                groups.setdefault((tuple(sorted(share[-2])), delta), []).append(share)
            for (ids, delta), group in groups.items():  # shares with the same nodes in one numpy pass
                self._add(list(ids), group, delta)
        except BaseException:
            self.__init__(self.tol)  # type: ignore[misc]
            raise
        self._counted, self._kept = want, kept

    def add_intervals(self, nodes: list[str], start: np.ndarray, end: np.ndarray) -> None:
        """Count in demonstrations given as arrays: what :meth:`update` counts of their shares
        (without votes; set :attr:`votes`), for sums made from nothing (a full learn). They are not
        kept: a later :meth:`update` does not know them.

        Parameters
        ----------
        nodes : list of str
            The n node ids.
        start, end : numpy.ndarray
            float (m, n): per demonstration each node's start and end (s), NaN where it has none.

        Notes
        -----
        O(m n^2) in numpy passes, one per set of nodes that demonstrations share (rows grouped by
        which nodes they have).
        """
        present = ~np.isnan(start)
        if not present.size:
            return
        packed = np.ascontiguousarray(np.packbits(present, axis=1))  # a row's nodes as bytes: one key per row
        keys = packed.view(np.dtype((np.void, packed.shape[1]))).reshape(-1)
        _, first, group = np.unique(keys, return_index=True, return_inverse=True)
        group = group.reshape(-1)
        for g, row in enumerate(first.tolist()):
            rows, cols = np.flatnonzero(group == g), np.flatnonzero(present[row])
            sub = np.ix_(rows, cols)
            self._add_intervals([nodes[j] for j in cols.tolist()], start[sub], end[sub], 1)

    def _add(self, ids: list[str], shares: list[tuple[Any, ...]], times: int) -> None:
        """Count ``times`` each of ``shares``, which all have the nodes ``ids``."""
        for share in shares:
            for key, vote in share[-1].items():
                c = self.votes.setdefault(key, Counter())
                c[vote] += times
                if not c[vote]:
                    del c[vote]
                    if not c:
                        del self.votes[key]
        if not ids:
            return
        k = len(ids)
        # the g shares' (start, end) of the k nodes as one (g, k, 2) array, in C-level passes
        pairs = chain.from_iterable(map(s[-2].__getitem__, ids) for s in shares)
        se = np.fromiter(chain.from_iterable(pairs), dtype=float, count=2 * k * len(shares)).reshape(len(shares), k, 2)
        self._add_intervals(ids, se[..., 0], se[..., 1], times)

    def _add_intervals(self, ids: list[str], start: np.ndarray, end: np.ndarray, times: int) -> None:
        """Count ``times`` each row of ``start`` / ``end`` (g, k): g demonstrations with the nodes ``ids``."""
        if not ids:
            return
        for v in ids:
            if v not in self._col:
                self._col[v] = len(self._col)
        if len(self._col) > self._both.shape[0]:
            size = max(len(self._col), 2 * self._both.shape[0])
            for name in ("_both", "_before", "_contains"):
                grown = np.zeros((size, size), dtype=np.int64)
                old = getattr(self, name)
                grown[:old.shape[0], :old.shape[1]] = old
                setattr(self, name, grown)
        k, g = len(ids), start.shape[0]
        before = np.zeros((k, k), dtype=np.int64)
        contains = np.zeros((k, k), dtype=np.int64)
        step = max(1, 2**22 // (k * k))  # bounded temporaries: (step, k, k) booleans
        for a in range(0, g, step):
            s, e = start[a:a + step], end[a:a + step]
            # bools summed as uint8 into int32: ~3x faster than the default int64 reduction
            before += (e[:, :, None] <= s[:, None, :] + self.tol).view(np.uint8).sum(axis=0, dtype=np.int32)  # holds("prior")
            contains += ((s[:, :, None] <= s[:, None, :] + self.tol)
                         & (e[:, None, :] <= e[:, :, None] + self.tol)).view(np.uint8).sum(axis=0, dtype=np.int32)  # "meantime"
        idx = np.fromiter(map(self._col.__getitem__, ids), dtype=np.int64, count=k)
        sub = np.ix_(idx, idx)
        self._both[sub] += times * g
        self._before[sub] += times * before
        self._contains[sub] += times * contains
        durations = end - start
        for j, v in enumerate(ids):
            moments, extremes = self._durations.get(v) or self._durations.setdefault(v, (ExactSum(), Extremes()))
            column = durations[:, j]
            moments.add_array(column, times)
            extremes.add_many(column.tolist() * abs(times), 1 if times > 0 else -1)
            if not moments.count:
                del self._durations[v]

    def observed(self, a: str, b: str, kind: str) -> tuple[int, int]:
        """Demonstrations with both ``a`` and ``b``, and those in which constraint ``kind`` held
        from ``a`` to ``b`` (:func:`holds`)."""
        i, j = self._col.get(a), self._col.get(b)
        if i is None or j is None:
            return 0, 0
        held = self._contains if kind == "meantime" else self._before
        return int(self._both[i, j]), int(held[i, j])

    def duration(self, v: str) -> tuple[int, float, float, float] | None:
        """``(count, mean, min, max)`` of node ``v``'s durations (s); None when no demonstration has it."""
        got = self._durations.get(v)
        if got is None:
            return None
        moments, extremes = got
        return moments.count, moments.mean(), extremes.min(), extremes.max()


def compound_tree(order: np.ndarray, nodes: list[str], meantime: dict[str, str]) -> htn.Tree:
    """The hierarchical task model with every meantime pair as one compound node.

    Each meantime assistive node is made a twin of its main node (related to every other node as
    the main node is, and just before it), the order is decomposed (:func:`~ingest.taskgraph.htn.decompose`)
    and each pair becomes a node ``{"type": "meantime", "assistive": a, "main": m, "children":
    [a, m]}``: the assistive action starts first and ends last.

    Parameters
    ----------
    order : numpy.ndarray
        bool (n, n), the learned order.
    nodes : list of str
        Its labels.
    meantime : dict of str to str
        Assistive node -> main node (:func:`meantime_partners`).

    Returns
    -------
    Tree
        The tree; without meantime pairs, the tree of ``order`` itself.

    Notes
    -----
    O(n^3) as :func:`~ingest.taskgraph.htn.decompose`. A twin and its main node form a series
    module, so they are adjacent children of a sequential node (or the only two).

    Examples
    --------
    >>> order = np.array([[0, 1, 1], [0, 0, 1], [0, 0, 0]], dtype=bool)  # move < hold < screw
    >>> t = compound_tree(order, ["move", "hold", "screw"], {"hold": "screw"})
    >>> t["type"], [c["type"] for c in t["children"]], t["children"][1]["main"]
    ('sequential', ['primitive', 'meantime'], 'screw')
    """
    col = {v: j for j, v in enumerate(nodes)}
    twin = np.array(order, dtype=bool, copy=True)
    for a, m in meantime.items():
        i, j = col[a], col[m]
        twin[i, :] = twin[j, :].copy()
        twin[:, i] = twin[:, j].copy()
        twin[i, j], twin[j, i], twin[i, i] = True, False, False
    tree = htn.decompose(twin, nodes)

    def rec(t: htn.Tree) -> htn.Tree:
        if t["type"] == "primitive":
            return t
        kids = [rec(c) for c in t["children"]]
        if t["type"] == "sequential":
            grouped: list[htn.Tree] = []
            k = 0
            while k < len(kids):
                c = kids[k]
                nxt = kids[k + 1] if k + 1 < len(kids) else None
                if (c["type"] == "primitive" and nxt is not None and nxt["type"] == "primitive"
                        and meantime.get(c["node"]) == nxt["node"]):
                    grouped.append({"type": "meantime", "assistive": c["node"], "main": nxt["node"],
                                    "children": [c, nxt]})
                    k += 2
                else:
                    grouped.append(c)
                    k += 1
            if len(grouped) == 1:
                return grouped[0]
            kids = grouped
        return {**t, "children": kids}

    return rec(tree)


def _constraint_maps(temporal: dict[str, Any]) -> tuple[list[str], dict[str, list[str]], dict[str, list[str]],
                                                        dict[str, str]]:
    """Node order, start predecessors (precedence and prior), prior predecessors, meantime pairs."""
    nodes = [n["id"] for n in temporal["nodes"]]
    preds: dict[str, list[str]] = {v: [] for v in nodes}
    prior: dict[str, list[str]] = {v: [] for v in nodes}
    meantime: dict[str, str] = {}
    for c in temporal["constraints"]:
        if c["kind"] == "meantime":
            meantime[c["source"]] = c["target"]
            continue
        preds[c["target"]].append(c["source"])
        if c["kind"] == "prior":
            prior[c["target"]].append(c["source"])
    col = {v: j for j, v in enumerate(nodes)}
    for d in (preds, prior):
        for v in d:
            d[v] = sorted(set(d[v]), key=col.__getitem__)
    return nodes, preds, prior, meantime


def order_violations(temporal: dict[str, Any], done: set[str], running: set[str]) -> list[str]:
    """What a state (actions done, actions running) breaks of the temporal constraints.

    Parameters
    ----------
    temporal : dict
        :func:`temporal_model`.
    done, running : set of str
        Node ids; disjoint.

    Returns
    -------
    list of str
        One sentence per broken constraint, naming the missing action: an action done or running
        whose precedence or prior predecessor is not done; a main action done or running whose
        meantime action has not started; a meantime action done before its main action.

    Notes
    -----
    O(c) for c constraints.

    Examples
    --------
    >>> t = temporal_model(["m", "h", "s"], np.array([[0, 1, 1], [0, 0, 1], [0, 0, 0]], dtype=bool),
    ...                    {"m": "main", "h": "assistant", "s": "main"}, pairs=[[("s", ["h"], "meantime")]])
    >>> order_violations(t, {"s"}, set())
    ['s needs m done first', 's needs h running while it runs']
    >>> order_violations(t, {"m", "h"}, set())
    ['h ended before s (it must run while s runs)']
    """
    nodes, preds, _, meantime = _constraint_maps(temporal)
    holder = {m: h for h, m in meantime.items()}
    out = []
    for v in nodes:
        if v not in done and v not in running:
            continue
        out += [f"{v} needs {p} done first" for p in preds[v] if p not in done]
        h = holder.get(v)
        if h is not None and h not in done and h not in running:
            out.append(f"{v} needs {h} running while it runs")
        if v in meantime and v in done and meantime[v] not in done:
            out.append(f"{v} ended before {meantime[v]} (it must run while {meantime[v]} runs)")
    return out


def next_actions(temporal: dict[str, Any], done: set[str], running: set[str]) -> list[dict[str, Any]]:
    """What can be done next: the online planner's question over the temporal model.

    An action not done and not running is offered when its precedence predecessors are done; its
    ``prepare`` lists its prior predecessors not yet done (the robot's preparation, in node order)
    and its ``sustain`` its meantime action (the hold that must run while it runs). It is
    ``ready`` (may start now) when ``prepare`` is empty, every ``sustain`` action is running and
    none of its agents is busy with a running action (other than its sustain actions; a running
    meantime action whose main action is done only has to end and keeps no one busy).
    A meantime action is offered once its main action's predecessors are all done (ready when its
    agent is free): it starts just before its main action and ends after it (the planner ends it
    once the main action is done).

    Parameters
    ----------
    temporal : dict
        :func:`temporal_model`.
    done, running : set of str
        Node ids already done, and started but not done.

    Returns
    -------
    list of dict
        ``id``, ``ready``, ``prepare``, ``sustain``, ``sustains`` (for a meantime action: its main
        action), in node order.

    Notes
    -----
    O(n + c). The state is not checked here (:func:`order_violations`).

    Examples
    --------
    >>> t = temporal_model(["g", "m", "h", "s"], np.triu(np.ones((4, 4), dtype=bool), 1),
    ...                    {"g": "assistant", "m": "main", "h": "assistant", "s": "main"},
    ...                    pairs=[[("m", ["g"], "prior"), ("s", ["h"], "meantime")]])
    >>> [(a["id"], a["ready"], a["prepare"]) for a in next_actions(t, set(), set())]
    [('g', True, []), ('m', False, ['g'])]
    >>> [(a["id"], a["ready"], a["sustain"]) for a in next_actions(t, {"g", "m"}, set())]
    [('h', True, []), ('s', False, ['h'])]
    >>> [(a["id"], a["ready"], a["sustain"]) for a in next_actions(t, {"g", "m"}, {"h"})]
    [('s', True, ['h'])]
    >>> two = temporal_model(["g1", "g2"], np.zeros((2, 2), dtype=bool), {"g1": "assistant", "g2": "assistant"})
    >>> [(a["id"], a["ready"]) for a in next_actions(two, set(), {"g1"})]  # the assistant is busy with g1
    [('g2', False)]
    """
    nodes, preds, prior, meantime = _constraint_maps(temporal)
    holder: dict[str, list[str]] = {}
    for h, m in meantime.items():
        holder.setdefault(m, []).append(h)
    agents = {n["id"]: set(n.get("agents") or AGENTS.get(n.get("role") or "main", ["main"])) for n in temporal["nodes"]}

    # a running meantime action whose main action is done only has to end: it keeps no one busy
    busy = [r for r in running if not (r in meantime and meantime[r] in done)]

    def free(v: str, besides: list[str]) -> bool:
        """None of v's agents is busy with a running action other than ``besides``."""
        return not any(agents.get(v, set()) & agents.get(r, set()) for r in busy if r not in besides)

    out = []
    for v in nodes:
        if v in done or v in running:
            continue
        if v in meantime:
            main = meantime[v]
            if main not in done and main not in running and all(p in done for p in preds[main]):
                out.append({"id": v, "ready": free(v, []), "prepare": [], "sustain": [], "sustains": main})
            continue
        own = [p for p in preds[v] if p not in prior[v]]
        if not all(p in done for p in own):
            continue
        prepare = [p for p in prior[v] if p not in done]
        pending = set(prepare)
        if not all(q in done or q in pending for p in prepare for q in preds[p]):
            continue  # the preparation itself is not possible yet
        sustain = holder.get(v, [])
        out.append({"id": v, "ready": not prepare and all(h in running for h in sustain) and free(v, sustain),
                    "prepare": prepare, "sustain": sustain, "sustains": None})
    return out
