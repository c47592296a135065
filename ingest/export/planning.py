"""HDDL (the hierarchical PDDL of IPC 2020) for a task model: a domain and a problem.

Mapping (from the model's temporal constraints, ``TaskModel.to_json()["temporal"]``):
- every task-graph node is a primitive action ``a_<node>`` without parameters; its effect is the
  done-fluent ``(done_<node>)``, its precondition the done-fluents of its precedence and prior
  predecessors (so a plan respects the order even when read without the hierarchy);
- the assistive action of a *meantime* pair (the assistant holds the table top while the main
  operator screws a leg) is two actions, ``a_<node>_start`` and ``a_<node>_end``: the start adds
  ``(holding_<node>)``, the main action requires it, the end requires the main action done. The pair
  is one compound task ``t<k>_meantime`` whose method runs start, main, end in that order: the
  assistive action starts first and ends last, never "assistive, then main";
- the assistant does one thing at a time: its actions (and joint ones) require ``(free_assistant)``,
  which a meantime start takes and its end gives back (HDDL actions are instantaneous, so only the
  assistant's long-running holds need it);
- every other inner tree node k is a compound task ``t<k>_<type>`` with one method ``m<k>_<type>``:
  ``sequential`` -> ``:ordered-subtasks``; ``parallel`` -> ``:subtasks`` without ordering;
  ``partial`` -> ``:subtasks`` + ``:ordering`` (its explicit pairs);
- the problem's initial task network is the root task, the initial state ``(free_assistant)``, and
  there is no goal beyond decomposing the root (every primitive then runs exactly once).
Identifiers are node ids made HDDL-safe (``@`` -> ``_at_``, ``#`` -> ``_n``, other symbols ``_``).

HDDL: D. Höller, G. Behnke, P. Bercher, S. Biundo, H. Fiorino, D. Pellier, R. Alford, HDDL: an
extension to PDDL for expressing hierarchical planning problems, AAAI 2020.
"""

from __future__ import annotations

import re
from typing import Any

__all__ = ["hddl", "action_names", "safe_names", "constraints_of"]


def safe_names(names: list[str]) -> dict[str, str]:
    """Each name -> a distinct PDDL/HDDL identifier.

    Parameters
    ----------
    names : list of str
        Node ids (or any names).

    Returns
    -------
    dict of str to str
        Lower case ``[a-z][a-z0-9_-]*``: ``@`` -> ``_at_``, ``#`` -> ``_n``, other symbols ``_``,
        ``_2`` etc. on a clash.

    Notes
    -----
    O(total length).

    Examples
    --------
    >>> safe_names(["hold@screw#1", "9x", "a-b"])
    {'hold@screw#1': 'hold_at_screw_n1', '9x': 'x9x', 'a-b': 'a-b'}
    """
    out: dict[str, str] = {}
    used: set[str] = set()
    for v in names:
        s = v.lower().replace("@", "_at_").replace("#", "_n")
        s = re.sub(r"[^a-z0-9_-]", "_", s)
        if not s or not s[0].isalpha():
            s = "x" + s
        base, k = s, 1
        while s in used:
            k += 1
            s = f"{base}_{k}"
        used.add(s)
        out[v] = s
    return out


_safe = safe_names


def constraints_of(model: dict[str, Any]) -> tuple[dict[str, list[str]], dict[str, str]]:
    """The start predecessors of every node and the meantime pairs of a model JSON.

    Parameters
    ----------
    model : dict
        ``TaskModel.to_json()``; a model without ``temporal`` (stored before it existed) reads
        its task-graph edges as precedences and has no meantime pairs.

    Returns
    -------
    preds : dict of str to list of str
        Node -> the nodes that must end before it starts (precedence and prior constraints).
    meantime : dict of str to str
        Assistive node -> the main node it must contain.

    Notes
    -----
    O(n + c) for c constraints.

    Examples
    --------
    >>> m = {"nodes": [{"id": "h"}, {"id": "s"}, {"id": "m"}], "edges": [],
    ...      "temporal": {"constraints": [{"source": "m", "target": "s", "kind": "precedence"},
    ...                                   {"source": "h", "target": "s", "kind": "meantime"}]}}
    >>> constraints_of(m)
    ({'h': [], 's': ['m'], 'm': []}, {'h': 's'})
    """
    nodes = [n["id"] for n in model["nodes"]]
    preds: dict[str, list[str]] = {v: [] for v in nodes}
    meantime: dict[str, str] = {}
    temporal = model.get("temporal")
    if temporal is None:
        for e in model["edges"]:
            preds[e["target"]].append(e["source"])
        return preds, meantime
    for c in temporal["constraints"]:
        if c["kind"] == "meantime":
            meantime[c["source"]] = c["target"]
        elif c["source"] not in preds[c["target"]]:
            preds[c["target"]].append(c["source"])
    return preds, meantime


def hddl(model: dict[str, Any]) -> tuple[str, str]:
    """The HDDL domain and problem of a task model: its tree as methods, its nodes as actions.

    Parameters
    ----------
    model : dict
        ``TaskModel.to_json()`` (uses ``task``, ``nodes``, ``htn``, ``temporal`` or else ``edges``).

    Returns
    -------
    domain, problem : str
        HDDL texts (``:requirements :hierarchy``); see the module docstring for the mapping.
        A tree that is a single primitive is wrapped in a compound root task ``t_root``.

    Raises
    ------
    KeyError
        If a constraint or a tree leaf names a node that is not in ``nodes``.

    See Also
    --------
    action_names : plan action -> node id.
    ingest.export.durative.pddl21 : the temporal export (durations, both agents as resources).

    Notes
    -----
    O(n + c). The paper's task models are meant for task-level planning (section I); HDDL
    (Höller et al., AAAI 2020, see the module docstring) is the International Planning
    Competition's language for such models, so any HTN planner can use the learned task.
    Every primitive runs exactly once in every plan (a meantime assistive action as its start and
    its end); preconditions repeat the temporal constraints. A meantime assistive node that is not
    under a ``meantime`` tree node (a tree stored before they existed) is an ordinary action.

    Examples
    --------
    >>> from ingest.taskgraph.model import learn_sequences
    >>> domain, problem = hddl(learn_sequences([["a", "b", "c"], ["a", "c", "b"]], task="t").to_json())
    >>> [line.strip() for line in domain.splitlines() if "subtasks" in line]
    [':ordered-subtasks (and (s0 (a_a)) (s1 (t1_parallel))))', ':subtasks (and (s0 (a_b)) (s1 (a_c))))']
    >>> print(problem, end="")
    (define (problem t_demo)
      (:domain t)
      (:htn
        :parameters ()
        :ordered-subtasks (and (s0 (t0_sequential))))
      (:init (free_assistant))
    )
    """
    nodes = [n["id"] for n in model["nodes"]]
    role = {n["id"]: n.get("role") for n in model["nodes"]}
    name = _safe(nodes)
    domain_name = _safe([str(model.get("task", "task"))])[str(model.get("task", "task"))]
    preds, meantime = constraints_of(model)

    split: dict[str, str] = {}  # meantime assistive nodes under a meantime tree node -> main node

    def find_pairs(t: dict[str, Any]) -> None:
        if t["type"] == "meantime" and meantime.get(t["assistive"]) == t["main"]:
            split[t["assistive"]] = t["main"]
        for c in t["children"]:
            find_pairs(c)

    find_pairs(model["htn"])
    tasks: list[str] = []
    methods: list[str] = []

    def rec(t: dict[str, Any]) -> str:
        if t["type"] == "primitive":
            return f"a_{name[t['node']]}"
        k = len(tasks)
        tname = f"t{k}_{t['type']}"
        tasks.append(tname)
        methods.append("")
        if t["type"] == "meantime" and t["assistive"] in split:
            h = name[t["assistive"]]
            subs = [f"a_{h}_start", rec(t["children"][1]), f"a_{h}_end"]
        else:
            subs = [rec(c) for c in t["children"]]
        steps = " ".join(f"(s{i} ({s}))" for i, s in enumerate(subs))
        body = f"(and {steps})" if subs else "()"
        if t["type"] in ("sequential", "meantime"):
            net = f"    :ordered-subtasks {body}"
        else:
            net = f"    :subtasks {body}"
            pairs = t.get("ordering") or []
            if pairs:
                net += "\n    :ordering (and " + " ".join(f"(< s{a} s{b})" for a, b in pairs) + ")"
        methods[k] = f"  (:method m{k}_{t['type']}\n    :parameters ()\n    :task ({tname})\n{net})"
        return tname

    root = rec(model["htn"])
    if root.startswith("a_"):  # a single primitive: wrap it so the problem has a compound root
        tasks.insert(0, "t_root")
        methods.insert(0, f"  (:method m_root\n    :parameters ()\n    :task (t_root)\n    :ordered-subtasks (and (s0 ({root}))))")
        root = "t_root"

    def action(aname: str, pre: list[str], eff: list[str]) -> str:
        text = f"  (:action {aname}\n    :parameters ()\n"
        if pre:
            text += f"    :precondition (and {' '.join(pre)})\n"
        return text + f"    :effect (and {' '.join(eff)}))"

    holder = {m: h for h, m in split.items()}
    actions = []
    for v in nodes:
        busy = ["(free_assistant)"] if role.get(v) in ("assistant", "joint") else []
        pre = [f"(done_{name[p]})" for p in preds[v]]
        if v in split:
            actions.append(action(f"a_{name[v]}_start", pre + busy,
                                  [f"(holding_{name[v]})", "(not (free_assistant))"]))
            actions.append(action(f"a_{name[v]}_end", [f"(holding_{name[v]})", f"(done_{name[split[v]]})"],
                                  [f"(done_{name[v]})", f"(not (holding_{name[v]}))", "(free_assistant)"]))
            continue
        if v in holder:
            pre.append(f"(holding_{name[holder[v]]})")
            busy = []  # the assistant's part of it is the hold
        actions.append(action(f"a_{name[v]}", pre + busy, [f"(done_{name[v]})"]))
    fluents = [f"(done_{name[v]})" for v in nodes] + [f"(holding_{name[h]})" for h in split] + ["(free_assistant)"]
    lines = [f"(define (domain {domain_name})", "  (:requirements :hierarchy)",
             "  (:predicates " + " ".join(fluents) + ")"]
    lines += [f"  (:task {t} :parameters ())" for t in tasks]
    lines += methods
    lines += actions
    lines.append(")")
    domain = "\n".join(lines) + "\n"
    problem = (f"(define (problem {domain_name}_demo)\n  (:domain {domain_name})\n"
               f"  (:htn\n    :parameters ()\n    :ordered-subtasks (and (s0 ({root}))))\n  (:init (free_assistant))\n)\n")
    return domain, problem


def action_names(model: dict[str, Any]) -> dict[str, str]:
    """Plan action name -> task-graph node id, to read a plan back (HDDL and PDDL 2.1 exports).

    Parameters
    ----------
    model : dict
        ``TaskModel.to_json()``.

    Returns
    -------
    dict of str to str
        ``a_<safe id>`` -> node id for every node, and ``a_<safe id>_start`` / ``a_<safe id>_end``
        -> node id for the assistive node of every meantime pair.

    Notes
    -----
    O(n).

    Examples
    --------
    >>> from ingest.taskgraph.model import learn_sequences
    >>> action_names(learn_sequences([["hold@screw#1", "b"]]).to_json())
    {'a_hold_at_screw_n1': 'hold@screw#1', 'a_b': 'b'}
    """
    nodes = [n["id"] for n in model["nodes"]]
    _, meantime = constraints_of(model)
    out = {}
    for v, s in _safe(nodes).items():
        out[f"a_{s}"] = v
        if v in meantime:
            out[f"a_{s}_start"] = out[f"a_{s}_end"] = v
    return out
