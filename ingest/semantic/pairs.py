"""Cooperative action pairs and their temporal constraints (paper section III.C.1).

A pair ``p = [a_m, a_a]`` joins a main action with the assistive action(s) that work on an object
physically interactively with it: the same object, or an object in touch with it during the main
action (the leg being screwed touches the table top the assistant holds). The assistive side may be
a sequence: the assistant's grasp, move and the joint handover of a leg before the main operator
moves and screws it.

The paper's printed constraint formulas are garbled (its *meantime* reads ``t_am^r < t_am^r``). We
implement the meanings the text gives, with a tolerance ``tol`` (default 0.25 s, about 8 frames at
30 fps, the size of a segmentation boundary error):

- **prior**: the assistive action is done before the main action starts: ``a.end <= m.start + tol``;
- **meantime**: the assistive action spans the main action: ``a.start <= m.start + tol`` and
  ``a.end >= m.end - tol``.

Each pair also records the Allen interval relation (13 relations, endpoints equal within ``tol``;
J. F. Allen, Maintaining knowledge about temporal intervals, Communications of the ACM 26(11),
1983).
"""

from __future__ import annotations

from dataclasses import dataclass

from ingest.semantic.occurrences import Occurrence

__all__ = [
    "DEFAULT_TOL",
    "DEFAULT_EPISODE_GAP",
    "ALLEN",
    "allen_relation",
    "temporal_constraint",
    "Pair",
    "find_pairs",
]

#: Seconds within which two interval endpoints count as equal (a segmentation boundary error).
DEFAULT_TOL = 0.25
#: Seconds: assistive actions on one object closer than this belong to one episode.
DEFAULT_EPISODE_GAP = 1.0

#: Allen's 13 interval relations, in the order of his table (``a before b`` ... ``a after b``).
ALLEN = (
    "before", "meets", "overlaps", "finished_by", "contains", "starts", "equals",
    "started_by", "during", "finishes", "overlapped_by", "met_by", "after",
)


def _cmp(x: float, y: float, tol: float) -> int:
    """-1, 0, 1 as x is below, within ``tol`` of, or above y."""
    return 0 if abs(x - y) <= tol else (-1 if x < y else 1)


def allen_relation(a: tuple[float, float], b: tuple[float, float], tol: float = DEFAULT_TOL) -> str:
    """Allen's interval relation of ``a`` to ``b``, with endpoints equal within a tolerance.

    Parameters
    ----------
    a, b : tuple of float
        Intervals (start, end), start < end.
    tol : float, default DEFAULT_TOL
        Two endpoints closer than this count as equal.

    Returns
    -------
    str
        One of :data:`ALLEN`, read "a <relation> b" (``"contains"``: a contains b).

    Notes
    -----
    O(1). The end of a against the start of b decides ``before`` / ``meets``, the start of a
    against the end of b ``after`` / ``met_by``; otherwise the intervals overlap and the two
    start and the two end comparisons pick one of the nine remaining relations. With ``tol = 0``
    these are Allen's exact relations [1]_; with a tolerance they still partition every pair of
    intervals, one relation each.

    References
    ----------
    .. [1] J. F. Allen. Maintaining knowledge about temporal intervals. Communications of the ACM
       26(11):832-843, 1983.

    Examples
    --------
    >>> allen_relation((0, 1), (2, 3)), allen_relation((0, 2), (2, 3)), allen_relation((0, 4), (1, 3))
    ('before', 'meets', 'contains')
    >>> allen_relation((0.0, 3.0), (0.1, 3.2))  # endpoints within 0.25 s
    'equals'
    >>> allen_relation((0.0, 3.0), (0.1, 3.2), tol=0)
    'overlaps'
    """
    (a1, a2), (b1, b2) = a, b
    end_vs_start = _cmp(a2, b1, tol)
    if end_vs_start < 0:
        return "before"
    if end_vs_start == 0 and _cmp(a1, b1, tol) < 0:
        return "meets"
    start_vs_end = _cmp(a1, b2, tol)
    if start_vs_end > 0:
        return "after"
    if start_vs_end == 0 and _cmp(a2, b2, tol) > 0:
        return "met_by"
    table = {
        (-1, -1): "overlaps", (-1, 0): "finished_by", (-1, 1): "contains",
        (0, -1): "starts", (0, 0): "equals", (0, 1): "started_by",
        (1, -1): "during", (1, 0): "finishes", (1, 1): "overlapped_by",
    }
    return table[(_cmp(a1, b1, tol), _cmp(a2, b2, tol))]


def temporal_constraint(assistive: tuple[float, float], main: tuple[float, float], tol: float = DEFAULT_TOL) -> str | None:
    """The temporal constraint an assistive action satisfies with respect to its main action.

    ``prior`` when the assistive action is done before the main action starts
    (``a.end <= m.start + tol``), else ``meantime`` when it spans the main action
    (``a.start <= m.start + tol`` and ``a.end >= m.end - tol``), else None.

    Parameters
    ----------
    assistive, main : tuple of float
        Intervals (start, end); for an assistive sequence, its first start and last end.
    tol : float, default DEFAULT_TOL
        Seconds of slack on every comparison.

    Returns
    -------
    str or None
        ``"prior"``, ``"meantime"`` or None. Prior is tested first.

    Notes
    -----
    O(1). These are the meanings the text of section III.C.1 gives; its printed formulas are
    garbled (see the module docstring). In Allen's terms (:func:`allen_relation` with the same
    ``tol``), for intervals longer than ``2 * tol``, prior is ``before`` or ``meets`` and meantime
    is ``contains``, ``started_by``, ``finished_by`` or ``equals``.

    Examples
    --------
    >>> temporal_constraint((0, 1), (2, 3)), temporal_constraint((0, 4), (1, 3))
    ('prior', 'meantime')
    >>> print(temporal_constraint((2, 3), (0, 4)))  # during the main action: neither
    None
    """
    (a1, a2), (m1, m2) = assistive, main
    if a2 <= m1 + tol:
        return "prior"
    if a1 <= m1 + tol and a2 >= m2 - tol:
        return "meantime"
    return None


@dataclass
class Pair:
    """One observed cooperative pair ``p = [a_m, a_a]`` in one demonstration (section III.C.1).

    Attributes
    ----------
    main : Occurrence
        The main action a_m (role ``main``).
    assistive : list of Occurrence
        The assistive action(s) a_a, time-ordered: one action or a sequence.
    relation : str
        Allen relation of the assistive span to the main interval (:func:`allen_relation`).
    constraint : str or None
        ``prior``, ``meantime`` or None (:func:`temporal_constraint`).
    """

    main: Occurrence
    assistive: list[Occurrence]  # time-ordered; a single action or a sequence
    relation: str  # Allen relation of the assistive span to the main interval
    constraint: str | None  # prior | meantime | None

    @property
    def span(self) -> tuple[float, float]:
        """The assistive side's interval: first start, last end."""
        return (self.assistive[0].start, max(a.end for a in self.assistive))


def _episodes(items: list[Occurrence], gap: float) -> list[list[Occurrence]]:
    """Runs of time-sorted occurrences, a new run after a gap of more than ``gap`` seconds."""
    items = sorted(items, key=lambda o: (o.start, o.end))
    out: list[list[Occurrence]] = []
    for o in items:
        if out and o.start <= max(x.end for x in out[-1]) + gap:
            out[-1].append(o)
        else:
            out.append([o])
    return out


def find_pairs(
    occurrences: list[Occurrence],
    touching: dict[str, set[str]] | None = None,
    tol: float = DEFAULT_TOL,
    episode_gap: float = DEFAULT_EPISODE_GAP,
) -> list[Pair]:
    """The cooperative pairs of one demonstration: main actions with the assistive actions that
    work on the same object, or an object in touch with it, physically interactively.

    For each main occurrence and each object it touches, the assistive occurrences (role
    assistant or joint) on that object are grouped into episodes (runs with gaps <
    ``episode_gap``); the latest episode that starts before the main action ends gives two kinds
    of partner: its actions that overlap the main action by more than ``tol`` (each its own pair,
    usually *meantime*), and the sequence of its actions that end before the main action starts
    (one pair, usually *prior*). An action already a meantime partner of an earlier main action is
    not reused as a prior partner of a later one (the table top held for leg 1 is not "prior" to
    screwing leg 2).

    Parameters
    ----------
    occurrences : list of Occurrence
        The demonstration's occurrences (:func:`~ingest.semantic.occurrences.extract_occurrences`).
    touching : dict of str to set of str, optional
        Maps a main occurrence id to further objects in touch with its object during it; the
        main object, a screw's ``target`` (Table II: a screw has intouch(l, b)) and the objects
        the parser measured in touch with it (``Occurrence.touching``, from the segments'
        ``touching``) always count.
    tol : float, default DEFAULT_TOL
        Seconds of slack for overlaps, constraints and Allen relations.
    episode_gap : float, default DEFAULT_EPISODE_GAP
        Seconds that separate two episodes of assistive actions on one object.

    Returns
    -------
    list of Pair
        By main action start, then object, the prior pair before the overlap pairs.

    Notes
    -----
    O(M * A) for M main and A assistive occurrences. The paper's rule is "if a_m and a_a work on
    an object physical interactively" (section III.C.1); which actions that selects is ours.

    Examples
    --------
    The assistant fetches and hands over a leg, then holds the top while the leg is screwed:

    >>> from ingest.semantic.occurrences import Occurrence
    >>> occ = [Occurrence("o0", "assistant", "grasp", "table_leg1", 0.0, 1.0),
    ...        Occurrence("o1", "assistant", "move", "table_leg1", 1.0, 2.0),
    ...        Occurrence("o2", "joint", "handover", "table_leg1", 2.0, 3.0),
    ...        Occurrence("o3", "main", "move", "table_leg1", 3.0, 4.0),
    ...        Occurrence("o4", "assistant", "hold", "table_top", 3.5, 6.5),
    ...        Occurrence("o5", "main", "screw", "table_leg1", 4.0, 6.0, target="table_top")]
    >>> for p in find_pairs(occ):
    ...     print(p.main.id, [a.id for a in p.assistive], p.relation, p.constraint)
    o3 ['o0', 'o1', 'o2'] meets prior
    o5 ['o0', 'o1', 'o2'] before prior
    o5 ['o4'] contains meantime

    A hold on an object the screw does not name, measured in touch with the screwed leg:

    >>> occ = [Occurrence("o0", "assistant", "hold", "bracket", 0.0, 5.0),
    ...        Occurrence("o1", "main", "screw", "table_leg1", 1.0, 4.0, target="table_top",
    ...                   touching=["bracket", "table_top"])]
    >>> [(p.main.id, [a.id for a in p.assistive], p.constraint) for p in find_pairs(occ)]
    [('o1', ['o0'], 'meantime')]
    """
    assist = [o for o in occurrences if o.role != "main"]
    if not assist:  # nobody to pair with
        return []
    mains = sorted((o for o in occurrences if o.role == "main"), key=lambda o: o.start)
    by_object: dict[str, list[list[Occurrence]]] = {}
    for obj in {o.object for o in assist}:
        by_object[obj] = _episodes([o for o in assist if o.object == obj], episode_gap)
    used_meantime: set[str] = set()
    pairs: list[Pair] = []
    for m in mains:
        objs = {m.object} | ({m.target} if m.target else set()) | set(m.touching)
        if touching and m.id in touching:
            objs |= touching[m.id]
        for obj in sorted(objs):
            starters = [e for e in by_object.get(obj, []) if e[0].start < m.end - tol]
            if not starters:
                continue
            episode = max(starters, key=lambda e: max(x.end for x in e))
            overlap = [a for a in episode if min(a.end, m.end) - max(a.start, m.start) > tol]
            before = [a for a in episode if a.end <= m.start + tol and a.id not in used_meantime]
            if before:
                span = (before[0].start, max(a.end for a in before))
                pairs.append(Pair(m, before, allen_relation(span, (m.start, m.end), tol),
                                  temporal_constraint(span, (m.start, m.end), tol)))
            for a in overlap:
                if a in before:
                    continue
                iv = (a.start, a.end)
                c = temporal_constraint(iv, (m.start, m.end), tol)
                pairs.append(Pair(m, [a], allen_relation(iv, (m.start, m.end), tol), c))
                if c == "meantime":
                    used_meantime.add(a.id)
    return pairs
