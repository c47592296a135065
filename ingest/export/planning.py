"""HDDL (the hierarchical PDDL of IPC 2020) for a task model: a domain and a problem.

Mapping:
- every task-graph node is a primitive action ``a_<node>`` without parameters; its effect is the
  done-fluent ``(done_<node>)``, its precondition the done-fluents of its task-graph predecessors
  (so a plan respects the graph even when read without the hierarchy);
- every inner tree node k is a compound task ``t<k>_<type>`` with one method ``m<k>_<type>``:
  ``sequential`` -> ``:ordered-subtasks``; ``parallel`` -> ``:subtasks`` without ordering;
  ``partial`` -> ``:subtasks`` + ``:ordering`` (its explicit pairs);
- the problem's initial task network is the root task, the initial state is empty, and there is no
  goal beyond decomposing the root (every primitive then runs exactly once).
Identifiers are node ids made HDDL-safe (``@`` -> ``_at_``, ``#`` -> ``_n``, other symbols ``_``).

HDDL: D. Höller, G. Behnke, P. Bercher, S. Biundo, H. Fiorino, D. Pellier, R. Alford, HDDL: an
extension to PDDL for expressing hierarchical planning problems, AAAI 2020.
"""

from __future__ import annotations

import re
from typing import Any

__all__ = ["hddl", "action_names"]


def _safe(names: list[str]) -> dict[str, str]:
    """Each name -> a distinct HDDL identifier (lower case, ``[a-z][a-z0-9_-]*``, ``_2`` etc. on a clash)."""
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


def hddl(model: dict[str, Any]) -> tuple[str, str]:
    """The HDDL domain and problem of a task model: its tree as methods, its nodes as actions.

    Parameters
    ----------
    model : dict
        ``TaskModel.to_json()`` (uses ``task``, ``nodes``, ``edges``, ``htn``).

    Returns
    -------
    domain, problem : str
        HDDL texts (``:requirements :hierarchy``); see the module docstring for the mapping.
        A tree that is a single primitive is wrapped in a compound root task ``t_root``.

    Raises
    ------
    KeyError
        If an edge or a tree leaf names a node that is not in ``nodes``.

    See Also
    --------
    action_names : plan action -> node id.

    Notes
    -----
    O(n + e). The paper's task models are meant for task-level planning (section I); HDDL
    (Höller et al., AAAI 2020, see the module docstring) is the International Planning
    Competition's language for such models, so any HTN planner can use the learned task.
    Every primitive runs exactly once in every plan; preconditions repeat the task-graph edges.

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
      (:init)
    )
    """
    nodes = [n["id"] for n in model["nodes"]]
    name = _safe(nodes)
    domain_name = _safe([str(model.get("task", "task"))])[str(model.get("task", "task"))]
    preds: dict[str, list[str]] = {v: [] for v in nodes}
    for e in model["edges"]:
        preds[e["target"]].append(e["source"])

    tasks: list[str] = []
    methods: list[str] = []

    def rec(t: dict[str, Any]) -> str:
        if t["type"] == "primitive":
            return f"a_{name[t['node']]}"
        k = len(tasks)
        tname = f"t{k}_{t['type']}"
        tasks.append(tname)
        methods.append("")
        subs = [rec(c) for c in t["children"]]
        steps = " ".join(f"(s{i} ({s}))" for i, s in enumerate(subs))
        body = f"(and {steps})" if subs else "()"
        if t["type"] == "sequential":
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

    lines = [f"(define (domain {domain_name})", "  (:requirements :hierarchy)",
             "  (:predicates " + " ".join(f"(done_{name[v]})" for v in nodes) + ")"]
    lines += [f"  (:task {t} :parameters ())" for t in tasks]
    lines += methods
    for v in nodes:
        pre = " ".join(f"(done_{name[p]})" for p in preds[v])
        lines.append(f"  (:action a_{name[v]}\n    :parameters ()\n"
                     + (f"    :precondition (and {pre})\n" if pre else "")
                     + f"    :effect (and (done_{name[v]})))")
    lines.append(")")
    domain = "\n".join(lines) + "\n"
    problem = (f"(define (problem {domain_name}_demo)\n  (:domain {domain_name})\n"
               f"  (:htn\n    :parameters ()\n    :ordered-subtasks (and (s0 ({root}))))\n  (:init)\n)\n")
    return domain, problem


def action_names(model: dict[str, Any]) -> dict[str, str]:
    """HDDL action name -> task-graph node id, to read a plan back.

    Parameters
    ----------
    model : dict
        ``TaskModel.to_json()``.

    Returns
    -------
    dict of str to str
        ``a_<safe id>`` -> node id, for every node.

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
    return {f"a_{s}": v for v, s in _safe(nodes).items()}
