"""Task variants: demonstrations of one task with different part sets, each with its own model.

Two legs mounted or four are two ways of doing the LACK task, not one task seen badly: blending them
makes the four-leg steps look like rare actions of the two-leg task and reshapes its graph. So the
demonstrations of a task are grouped by their *part set* (the objects of role ``part`` they act on,
``ingest.formats.Segments.object_catalogue``), each group is learned on its own
(:func:`~ingest.taskgraph.model.learn`), and the *primary* variant (most demonstrations; then more
parts; then the key) is the task's model. The others are listed with theirs under ``variants``.
Within a variant, nodes seen in fewer than ``min_node_support`` of its demonstrations are reported
(``rare_nodes``), not planned.
"""

from __future__ import annotations

import functools
from typing import TYPE_CHECKING, Any

from ingest.formats import Segments, infer_object
from ingest.semantic.occurrences import Occurrence
from ingest.semantic.pairs import Pair
from ingest.taskgraph.model import DEFAULT_MIN_NODE_SUPPORT, learn

if TYPE_CHECKING:
    from ingest.taskgraph.statistics import TaskStatistics

__all__ = ["part_set", "variant_key", "variant_groups", "learn_variants", "variant_model"]


def part_set(demo: Segments) -> tuple[str, ...]:
    """The parts a demonstration acts on: objects of role ``part`` of its segments, sorted.

    Parameters
    ----------
    demo : Segments
        A demonstration.

    Returns
    -------
    tuple of str

    Notes
    -----
    O(segments).

    Examples
    --------
    >>> from ingest.formats import parse_document
    >>> demo = parse_document({"format": "segments/1", "demo_id": "d", "task": "lack",
    ...     "agents": {"m": {"role": "main"}, "a": {"role": "assistant"}},
    ...     "segments": [{"agent": "m", "hand": "m_r", "motion": "screw", "object": "table_leg2", "start": 0, "end": 1,
    ...                   "target": "table_top"},
    ...                  {"agent": "a", "hand": "a_l", "motion": "hold", "object": "table_top", "start": 0, "end": 1}]})
    >>> part_set(demo)
    ('table_leg2',)
    """
    c = demo.columns
    used = c.values(c.object[c.motion != c.code("idle")])
    used.discard(None)
    if demo.objects is None:  # the inferred catalogue (Segments.object_catalogue) has every object, typed by its id
        return tuple(sorted(filter(_inferred_part, used)))
    return tuple(sorted(o for o in used if o in demo.objects and demo.objects[o].role == "part"))


@functools.lru_cache(maxsize=1 << 14)  # the ids of a task repeat from one demonstration to the next
def _inferred_part(object_id: str) -> bool:
    return infer_object(object_id).role == "part"


def variant_key(parts: tuple[str, ...]) -> str:
    """The id of a variant: its parts joined by ``+`` (``"none"`` for no parts).

    Examples
    --------
    >>> variant_key(("table_leg1", "table_leg2")), variant_key(())
    ('table_leg1+table_leg2', 'none')
    """
    return "+".join(parts) if parts else "none"


def variant_groups(demos: list[Segments], statistics: TaskStatistics | None = None
                   ) -> list[tuple[str, tuple[str, ...], list[int]]]:
    """The demonstrations of a task grouped by part set, the primary variant first.

    Parameters
    ----------
    demos : list of Segments
        Demonstrations of one task.
    statistics : TaskStatistics, optional
        Keeps each demonstration's part set between calls (found by the demonstration's identity).

    Returns
    -------
    list of (str, tuple of str, list of int)
        Per variant: its key (:func:`variant_key`), its parts and the indices of its
        demonstrations; ordered by number of demonstrations (most first), then number of parts
        (more first), then key.

    Notes
    -----
    O(total segments).

    Examples
    --------
    >>> from types import SimpleNamespace
    >>> import ingest.taskgraph.variants as v
    >>> groups = {}
    >>> for i, parts in enumerate([("l1", "l2"), ("l1", "l2", "l3", "l4"), ("l1", "l2")]):
    ...     groups.setdefault(parts, []).append(i)
    >>> sorted(groups.items(), key=lambda kv: (-len(kv[1]), -len(kv[0]), v.variant_key(kv[0])))[0]
    (('l1', 'l2'), [0, 2])
    """
    groups: dict[tuple[str, ...], list[int]] = {}
    for i, d in enumerate(demos):
        parts = part_set(d) if statistics is None else statistics.piece("parts", (d,), lambda d=d: part_set(d))
        groups.setdefault(parts, []).append(i)
    if statistics is not None:
        statistics.finish()  # forget the part sets of demonstrations gone
    ordered = sorted(groups.items(), key=lambda kv: (-len(kv[1]), -len(kv[0]), variant_key(kv[0])))
    return [(variant_key(p), p, idx) for p, idx in ordered]


def learn_variants(demos: list[Segments], min_support: float = 1.0, method: str = "hasse",
                   facts: list[tuple[list[Occurrence], list[Pair]]] | None = None,
                   min_node_support: float = DEFAULT_MIN_NODE_SUPPORT,
                   statistics: TaskStatistics | None = None) -> dict[str, Any]:
    """The task model of a task's demonstrations, one model per variant (see the module docstring).

    Parameters
    ----------
    demos : list of Segments
        Demonstrations of one task.
    min_support : float, default 1.0
        See :func:`~ingest.taskgraph.model.learn`.
    method : {"hasse", "paper"}, default "hasse"
        See :func:`~ingest.taskgraph.model.learn`.
    facts : list of (occurrences, pairs), optional
        Per demonstration, as for :func:`~ingest.taskgraph.model.learn`.
    min_node_support : float, default 0.5
        Within a variant, nodes in fewer than this fraction of its demonstrations are left out
        of the model and listed in ``rare_nodes``.
    statistics : TaskStatistics, optional
        The task's kept statistics (:mod:`ingest.taskgraph.statistics`): each variant learns with
        its own part of them.

    Returns
    -------
    dict
        The primary variant's ``TaskModel.to_json()`` with ``variants``: per variant ``id``,
        ``parts``, ``demonstrations``, ``demo_ids``, ``primary`` and, for the other variants,
        ``model`` (their own ``to_json()``).

    Raises
    ------
    ValueError
        For no demonstrations, demonstrations of different tasks, or as :func:`~ingest.taskgraph.model.learn`.

    Notes
    -----
    The cost of :func:`~ingest.taskgraph.model.learn` on each group: at most that of one call on
    all the demonstrations.

    Examples
    --------
    >>> from ingest.formats import parse_document
    >>> def demo(i, legs):
    ...     segs = [{"agent": "m", "hand": "m_r", "motion": "screw", "object": f"table_leg{k}", "start": k, "end": k + 1,
    ...              "target": "table_top"} for k in legs]
    ...     return parse_document({"format": "segments/1", "demo_id": f"d{i}", "task": "lack",
    ...                            "agents": {"m": {"role": "main"}}, "segments": segs})
    >>> m = learn_variants([demo(0, [1, 2]), demo(1, [2, 1]), demo(2, [1, 2, 3, 4])])
    >>> [(v["id"], v["demonstrations"], v["primary"]) for v in m["variants"]]
    [('table_leg1+table_leg2', 2, True), ('table_leg1+table_leg2+table_leg3+table_leg4', 1, False)]
    >>> [n["id"] for n in m["nodes"]], len(m["variants"][1]["model"]["nodes"])
    (['screw_table_leg1', 'screw_table_leg2'], 4)
    """
    if not demos:
        raise ValueError("no demonstrations")
    tasks = sorted({d.task for d in demos})
    if len(tasks) > 1:
        raise ValueError(f"demonstrations of different tasks: {', '.join(tasks)}")
    primary: dict[str, Any] | None = None
    summaries = []
    for key, parts, idx in variant_groups(demos, statistics):
        sub = [demos[i] for i in idx]
        sub_facts = [facts[i] for i in idx] if facts is not None else None
        j = learn(sub, min_support, method, sub_facts, min_node_support=min_node_support,
                  statistics=statistics.variant(key) if statistics is not None else None).to_json()
        entry: dict[str, Any] = {"id": key, "parts": list(parts), "demonstrations": len(sub),
                                 "demo_ids": [d.demo_id for d in sub], "primary": primary is None}
        if primary is None:
            primary = j
        else:
            entry["model"] = j
        summaries.append(entry)
    assert primary is not None
    primary["variants"] = summaries
    return primary


def variant_model(model: dict[str, Any], variant: str | None) -> dict[str, Any]:
    """One variant's model out of a task model of :func:`learn_variants`.

    Parameters
    ----------
    model : dict
        The task model (the primary variant's, with ``variants``).
    variant : str or None
        A variant id; None or the primary's id: ``model`` itself.

    Returns
    -------
    dict

    Raises
    ------
    KeyError
        For a variant the model does not have (the message lists those it has).

    Examples
    --------
    >>> m = {"nodes": [], "variants": [{"id": "a", "primary": True}, {"id": "b", "primary": False, "model": {"x": 1}}]}
    >>> variant_model(m, "b"), variant_model(m, None) is m
    ({'x': 1}, True)
    """
    entries = model.get("variants") or []
    if variant is None:
        return model
    for v in entries:
        if v["id"] == variant:
            return model if v.get("primary") else v["model"]
    known = ", ".join(v["id"] for v in entries) or "none"
    raise KeyError(f"unknown variant {variant!r}; known: {known}")
