"""The learned tasks: the list, a task's model (task graph, HTN, PRM), the model relearned with
another support threshold, and the online planner's question: what can be done next."""

from __future__ import annotations

import json
from collections.abc import Iterable

import networkx as nx

from app.models.tasks import AssistiveBrief, NextNode, TaskSummary
from app.services import integer
from app.services.demonstrations import stored_segments
from app.services.skills import assistive_pairs
from ingest.export import render
from ingest.rdf import task_iri
from ingest.taskgraph.model import learn
from ontology.store import Store
from queries import loader


def list_tasks(store: Store) -> list[TaskSummary]:
    """Every learned task with its counts, in name order."""
    return [TaskSummary(task=str(r["task"]), demonstrations=integer(r, "demos"), primitives=integer(r, "primitives"),
                        pairs=integer(r, "pairs"), iri=str(r["t"]))
            for r in loader.run(store, "tasks").rows]


def task_model(store: Store, task: str) -> dict | None:
    """The task model JSON (``ingest.taskgraph.TaskModel.to_json``) of a task; None if unknown."""
    rows = loader.run(store, "task_model", task=task).rows
    return json.loads(str(rows[0]["model"])) if rows else None


def relearn(store: Store, task: str, min_support: float) -> dict | None:
    """The task model recomputed from the stored demonstrations' segments with another ``min_support``
    (not stored); None if the task has no demonstrations. One query reads every demonstration."""
    rows = loader.run(store, "task_segments", t=task_iri(task)).rows
    demos = [stored_segments(str(r["segments"])) for r in rows]
    return learn(demos, min_support=min_support).to_json() if demos else None


def task_graph_document(store: Store, task: str, fmt: str, min_support: float | None = None,
                        part: str | None = None) -> tuple[bytes, str] | None:
    """A task's graph and model as one export format (``ingest.export.render``: json, graphml, dot, svg,
    png, hddl, pddl21; ``part`` one file of a planning format), as stored or relearned with
    ``min_support``; (body, media type), or None if unknown."""
    model = task_model(store, task) if min_support is None else relearn(store, task, min_support)
    return None if model is None else render(model, fmt, part)


def next_nodes(store: Store, task: str, done: Iterable[str]) -> list[NextNode]:
    """Nodes not done whose predecessors (transitively, in the task graph) are all done.

    Raises ValueError naming node ids the task graph does not have, KeyError for an unknown task.
    """
    done = [d for d in done if d]
    model = task_model(store, task)
    if model is None:
        raise KeyError(f"unknown task {task!r}")
    info = {n["id"]: n for n in model.get("nodes", [])}
    g = nx.DiGraph()
    g.add_nodes_from(str(r["id"]) for r in loader.run(store, "task_nodes", task=task).rows)
    g.add_edges_from((str(r["source"]), str(r["target"])) for r in loader.run(store, "task_edges", task=task).rows)
    unknown = sorted(set(done) - set(g.nodes))
    if unknown:
        raise ValueError(f"unknown node(s) of task {task!r}: {', '.join(unknown)}")
    finished = set(done)
    briefs: dict[str, list[AssistiveBrief]] = {}
    out = []
    for v in sorted(g.nodes, key=lambda v: (list(info).index(v) if v in info else len(info), v)):
        if v in finished or not nx.ancestors(g, v) <= finished:
            continue
        n = info.get(v, {})
        prim = n.get("primitive")
        if prim and n.get("role") == "main" and prim not in briefs:
            briefs[prim] = [AssistiveBrief(action=p.action, constraint=p.constraint, support=p.support)
                            for p in assistive_pairs(store, prim, task)]
        out.append(NextNode(node=v, primitive=prim, role=n.get("role"), motion=n.get("motion"),
                            object=n.get("object"), paired_with=n.get("paired_with"),
                            assistive=briefs.get(prim, []) if prim else []))
    return out
