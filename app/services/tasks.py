"""The learned tasks: the list, a task's model (task graph, HTN, PRM), the model relearned with
another support threshold, and the online planner's question: what can be done next."""

from __future__ import annotations

import json
from collections.abc import Iterable

from app.models.tasks import NextNode, TaskSummary, TaskVariant
from app.services import integer
from app.services.demonstrations import stored_segments
from ingest import export
from ingest.export import render
from ingest.rdf import task_iri
from ingest.taskgraph.model import DEFAULT_MIN_NODE_SUPPORT
from ingest.taskgraph.temporal import AGENTS, next_actions, order_violations
from ingest.taskgraph.variants import learn_variants, variant_model
from ontology.store import Store
from ontology.vocab import task_graph
from queries import loader

#: ``min_support`` values the web API relearns with (each costs seconds over hundreds of demonstrations)
MIN_SUPPORT_STEP = 0.05
MIN_SUPPORT_VALUES = tuple(round(MIN_SUPPORT_STEP * k, 2) for k in range(21))

def list_tasks(store: Store) -> list[TaskSummary]:
    """Every learned task with its counts, in name order."""
    return [TaskSummary(task=str(r["task"]), demonstrations=integer(r, "demos"), primitives=integer(r, "primitives"),
                        pairs=integer(r, "pairs"), iri=str(r["t"]))
            for r in loader.run(store, "tasks").rows]


def task_model(store: Store, task: str) -> dict | None:
    """The task model JSON (``ingest.taskgraph.TaskModel.to_json``) of a task; None if unknown."""
    rows = loader.run(store, "task_model", dataset=[task_graph(task)], task=task).rows
    return json.loads(str(rows[0]["model"])) if rows else None


def relearn(store: Store, task: str, min_support: float | None = None,
            min_node_support: float | None = None) -> dict | None:
    """The task model recomputed from the stored demonstrations' segments with another ``min_support``
    or ``min_node_support`` (not stored); None if the task has no demonstrations. One query reads every
    demonstration."""
    rows = loader.run(store, "task_segments", t=task_iri(task)).rows
    demos = sorted((stored_segments(str(r["segments"])) for r in rows), key=lambda d: d.demo_id)
    if not demos:
        return None
    stored = task_model(store, task) or {}
    aside = set(stored.get("excluded", []))  # set aside stays aside (as learn_task)
    kept = [d for d in demos if d.demo_id not in aside]
    if min_node_support is None:  # the server's setting, as the stored model was learned with
        min_node_support = float(stored.get("min_node_support", DEFAULT_MIN_NODE_SUPPORT))
    model = learn_variants(kept or demos, min_support=1.0 if min_support is None else min_support,
                           min_node_support=min_node_support)
    model["excluded"] = sorted(d.demo_id for d in demos if d.demo_id in aside) if kept else []
    return model


def model_of(store: Store, task: str, variant: str | None = None, min_support: float | None = None,
             min_node_support: float | None = None) -> dict | None:
    """A task's model (one variant's with ``variant``), as stored or relearned with the thresholds; None
    if the task is unknown. Raises KeyError naming the variants for an unknown ``variant``."""
    if min_support is None and min_node_support is None:
        model = task_model(store, task)
    else:
        model = relearn(store, task, min_support, min_node_support)
    return None if model is None else variant_model(model, variant)


def list_variants(store: Store, task: str) -> list[TaskVariant] | None:
    """The variants of a task (demonstrations grouped by part set), each with its own model; None if unknown."""
    model = task_model(store, task)
    if model is None:
        return None
    entries = model.get("variants") or [{"id": "all", "parts": [], "demonstrations": model.get("demonstrations", 0),
                                         "demo_ids": model.get("demo_ids", []), "primary": True}]
    own = {k: v for k, v in model.items() if k != "variants"}
    return [TaskVariant(id=v["id"], parts=v["parts"], demonstrations=v["demonstrations"], demo_ids=v["demo_ids"],
                        primary=v["primary"], model=own if v["primary"] else v["model"]) for v in entries]


def task_graph_document(store: Store, task: str, fmt: str, min_support: float | None = None,
                        part: str | None = None, variant: str | None = None,
                        min_node_support: float | None = None, picture: str = "both") -> tuple[bytes, str] | None:
    """A task's graph and model as one export format (``ingest.export.render``: json, graphml, dot, svg,
    png, hddl, pddl21; ``part`` one file of a planning format; for svg and png, ``picture`` is the
    task graph, the tree or both), as stored or relearned with ``min_support`` / ``min_node_support``,
    of one ``variant``; (body, media type), or None if unknown."""
    model = model_of(store, task, variant, min_support, min_node_support)
    if model is None:
        return None
    if fmt == "svg":
        return export.svg(model, picture).encode(), export.FORMATS["svg"]
    if fmt == "png":
        return export.png(model, picture), export.FORMATS["png"]
    return render(model, fmt, part)


class UnknownVariant(Exception):  # noqa: N818 - a 404 answer
    """A variant id the task does not have (the message lists those it has)."""


class OrderViolation(Exception):  # noqa: N818 - it is the answer (409), not a failure
    """A ``done`` / ``running`` state that breaks the task's temporal constraints (HTTP 409)."""

    def __init__(self, problems: list[str]):
        super().__init__("; ".join(problems))
        self.problems = problems


def temporal_of(model: dict) -> dict:
    """The model's temporal model; for a model stored before it existed, its edges as precedences."""
    if model.get("temporal") is not None:
        return model["temporal"]
    nodes = [{"id": n["id"], "role": n.get("role") or "main", "duration": None,
              "agents": AGENTS.get(n.get("role") or "main", ["main"])} for n in model.get("nodes", [])]
    return {"unit": "s", "nodes": nodes, "meantime": {},
            "constraints": [{"source": e["source"], "target": e["target"], "kind": "precedence"}
                            for e in model.get("edges", [])]}


def next_nodes(store: Store, task: str, done: Iterable[str], running: Iterable[str] = (),
               variant: str | None = None) -> list[NextNode]:
    """What can be done next given the actions done and running (``ingest.taskgraph.temporal.next_actions``).

    Raises KeyError for an unknown task, :class:`UnknownVariant` for an unknown variant, ValueError
    naming node ids the task does not have (or an id both done and running), :class:`OrderViolation`
    naming the missing predecessors.
    """
    done_set, running_set = {d for d in done if d}, {r for r in running if r}
    model = task_model(store, task)
    if model is None:
        raise KeyError(f"unknown task {task!r}")
    try:
        model = variant_model(model, variant)
    except KeyError as exc:
        raise UnknownVariant(str(exc.args[0])) from None
    temporal = temporal_of(model)
    info = {n["id"]: n for n in model.get("nodes", [])}
    unknown = sorted((done_set | running_set) - set(info))
    if unknown:
        raise ValueError(f"unknown node(s) of task {task!r}: {', '.join(unknown)}")
    both = sorted(done_set & running_set)
    if both:
        raise ValueError(f"node(s) both done and running: {', '.join(both)}")
    problems = order_violations(temporal, done_set, running_set)
    if problems:
        raise OrderViolation(problems)
    timing = {n["id"]: n for n in temporal["nodes"]}
    out = []
    for a in next_actions(temporal, done_set, running_set):
        n, t = info.get(a["id"], {}), timing.get(a["id"], {})
        out.append(NextNode(id=a["id"], primitive=n.get("primitive"), role=n.get("role"),
                            agents=t.get("agents") or AGENTS.get(n.get("role") or "main", ["main"]),
                            motion=n.get("motion"), object=n.get("object"), paired_with=n.get("paired_with"),
                            duration=(t.get("duration") or {}).get("mean"), ready=a["ready"],
                            prepare=a["prepare"], sustain=a["sustain"], sustains=a["sustains"]))
    return out
