"""PDDL 2.1 durative actions for a task model: the temporal planning export (a domain and a problem).

Mapping (from the model's temporal constraints, ``TaskModel.to_json()["temporal"]``):
- every task-graph node is a durative action ``a_<node>`` without parameters, of its learned mean
  duration in **tenths of a second** (integers: Aries 0.5 accepts integer durations only), at least 1;
- the two agents are resources that do one thing at a time: ``(free_main)`` and ``(free_assistant)``
  (the robot takes the assistant's role); an action takes its agents' fluents at start and gives them
  back at end; a joint action (a handover) takes both;
- *precedence* and *prior* constraints are ``at start (done_<source>)`` conditions (the source ended);
- *meantime* is an ``over all`` condition: the assistive action adds ``(active_<node>)`` at start and
  deletes it at end, and its main action requires ``(over all (active_<node>))``, so the hold starts
  before the screw and ends after it. A meantime action lasts at least its main action plus 0.2 s
  (its learned mean when longer), so that it can contain it;
- every action runs once: ``(todo_<node>)`` holds initially and goes at start; the goal is every
  ``(done_<node>)``.
Identifiers are those of the HDDL export (:func:`~ingest.export.planning.safe_names`), so
:func:`~ingest.export.planning.action_names` reads plans of both back.

PDDL 2.1: M. Fox, D. Long, PDDL2.1: an extension to PDDL for expressing temporal planning domains,
JAIR 20:61-124, 2003.
"""

from __future__ import annotations

from typing import Any

from ingest.export.planning import constraints_of, safe_names

__all__ = ["UNIT", "durations", "pddl21"]

#: Seconds per duration unit of the export.
UNIT = 0.1

_MEANTIME_MARGIN = 2  # units a meantime action outlasts its main action by


def durations(model: dict[str, Any]) -> dict[str, int]:
    """Each node's duration in export units (:data:`UNIT`).

    Parameters
    ----------
    model : dict
        ``TaskModel.to_json()``.

    Returns
    -------
    dict of str to int
        Node -> its mean duration in tenths of a second, rounded, at least 1 (10 where the model
        has no duration); a meantime assistive node at least its main node's plus 2.

    Notes
    -----
    O(n).

    Examples
    --------
    >>> m = {"nodes": [{"id": "h"}, {"id": "s"}], "edges": [], "temporal": {
    ...     "nodes": [{"id": "h", "duration": {"mean": 3.0}}, {"id": "s", "duration": {"mean": 3.04}}],
    ...     "constraints": [{"source": "h", "target": "s", "kind": "meantime"}]}}
    >>> durations(m)
    {'h': 32, 's': 30}
    """
    _, meantime = constraints_of(model)
    learned = {n["id"]: n.get("duration") for n in (model.get("temporal") or {}).get("nodes", [])}
    out = {}
    for n in model["nodes"]:
        d = learned.get(n["id"])
        out[n["id"]] = max(1, round(d["mean"] / UNIT)) if d else 10
    for h, s in meantime.items():
        out[h] = max(out[h], out[s] + _MEANTIME_MARGIN)
    return out


def pddl21(model: dict[str, Any]) -> tuple[str, str]:
    """The PDDL 2.1 domain and problem of a task model (see the module docstring for the mapping).

    Parameters
    ----------
    model : dict
        ``TaskModel.to_json()`` (uses ``task``, ``nodes`` with ``role``, ``temporal`` or else
        ``edges`` as precedences).

    Returns
    -------
    domain, problem : str
        ``:durative-actions`` texts; the domain's first lines say the duration unit.

    Raises
    ------
    KeyError
        If a constraint names a node that is not in ``nodes``.

    See Also
    --------
    ingest.export.planning.hddl : the hierarchical export.
    ingest.export.planning.action_names : plan action -> node id.

    Notes
    -----
    O(n + c) for n nodes and c constraints. The paper's semantic model states when an assistive
    action happens relative to its main action (prior, meantime: section III.C.1); a temporal
    planner (e.g. Aries through unified-planning) schedules both agents with these durations.

    Examples
    --------
    >>> m = {"task": "t", "nodes": [{"id": "h", "role": "assistant"}, {"id": "s", "role": "main"}], "edges": [],
    ...      "temporal": {"nodes": [{"id": "h", "duration": {"mean": 5.0}}, {"id": "s", "duration": {"mean": 4.0}}],
    ...                   "constraints": [{"source": "h", "target": "s", "kind": "meantime"}]}}
    >>> domain, problem = pddl21(m)
    >>> [line.strip() for line in domain.splitlines() if "over all" in line or "?duration" in line]
    [':duration (= ?duration 50)', ':duration (= ?duration 40)', ':condition (and (at start (todo_s)) (at start (free_main)) (over all (active_h)))']
    >>> problem.splitlines()[2]
    '  (:init (free_main) (free_assistant) (todo_h) (todo_s))'
    """
    nodes = [n["id"] for n in model["nodes"]]
    role = {n["id"]: n.get("role") or "main" for n in model["nodes"]}
    name = safe_names(nodes)
    domain_name = safe_names([str(model.get("task", "task"))])[str(model.get("task", "task"))]
    preds, meantime = constraints_of(model)
    dur = durations(model)
    holder = {}
    for h, s in meantime.items():
        holder.setdefault(s, []).append(h)

    actions = []
    for v in nodes:
        n = name[v]
        agents = {"joint": ["main", "assistant"], "assistant": ["assistant"]}.get(role[v], ["main"])
        cond = [f"(at start (todo_{n}))"] + [f"(at start (free_{a}))" for a in agents]
        cond += [f"(at start (done_{name[p]}))" for p in preds[v]]
        cond += [f"(over all (active_{name[h]}))" for h in holder.get(v, [])]
        eff = [f"(at start (not (todo_{n})))"] + [f"(at start (not (free_{a})))" for a in agents]
        if v in meantime:
            eff += [f"(at start (active_{n}))", f"(at end (not (active_{n})))"]
        eff += [f"(at end (free_{a}))" for a in agents] + [f"(at end (done_{n}))"]
        actions.append(f"  (:durative-action a_{n}\n    :parameters ()\n    :duration (= ?duration {dur[v]})\n"
                       f"    :condition (and {' '.join(cond)})\n    :effect (and {' '.join(eff)}))")
    fluents = ["(free_main)", "(free_assistant)"] + [f"(todo_{name[v]})" for v in nodes]
    fluents += [f"(done_{name[v]})" for v in nodes] + [f"(active_{name[h]})" for h in meantime]
    head = [f";; taskkb temporal export of task {model.get('task', 'task')}: PDDL 2.1 durative actions.",
            f";; Durations are integers in tenths of a second (1 = {UNIT} s), the learned means; a meantime",
            ";; action lasts at least its main action + 0.2 s. The robot takes the assistant's role."]
    domain = "\n".join([*head, f"(define (domain {domain_name})", "  (:requirements :durative-actions)",
                        "  (:predicates " + " ".join(fluents) + ")", *actions, ")"]) + "\n"
    init = " ".join(["(free_main)", "(free_assistant)"] + [f"(todo_{name[v]})" for v in nodes])
    goal = " ".join(f"(done_{name[v]})" for v in nodes)
    problem = (f"(define (problem {domain_name}_demo)\n  (:domain {domain_name})\n  (:init {init})\n"
               f"  (:goal (and {goal}))\n)\n")
    return domain, problem
