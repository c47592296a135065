"""Read-side services over the knowledge store: every read is a canned query in ``queries/*.rq``.

The HTTP routes serve these results as they are. ``find_primitives`` and ``assistive_for`` give the
paper's two example answers (section IV.C) field for field.
"""

from __future__ import annotations

import json
import re
from collections.abc import Iterable
from typing import Any

import networkx as nx
import numpy as np
from rdflib.term import Node

from app.models.knowledge import (
    ActionRef,
    AssistiveActionRef,
    AssistiveBrief,
    AssistiveOut,
    AssistivePair,
    DemoDetail,
    DemoPage,
    DemoSummary,
    Duration,
    NameRef,
    NextNode,
    OccurrenceOut,
    PrimitiveOut,
    TaskSummary,
    TypeRef,
)
from ontology.store import Store
from ontology.vocab import TKB
from queries import loader

ROLE_NAMES = {str(TKB.MainRole): "main", str(TKB.AssistantRole): "assistant", str(TKB.JointRole): "joint"}


def _local(term: Node | None) -> str | None:
    """The local name of a tkb: IRI (``tkb:hold`` -> ``hold``)."""
    if term is None:
        return None
    s = str(term)
    return s.rsplit("#", 1)[-1]


def _str(row: dict[str, Node], key: str) -> str | None:
    v = row.get(key)
    return None if v is None else str(v)


def _num(row: dict[str, Node], key: str) -> float:
    return float(row[key].toPython())  # type: ignore[union-attr]


def _int(row: dict[str, Node], key: str) -> int:
    return int(row[key].toPython())  # type: ignore[union-attr]


def _points(row: dict[str, Node]) -> list[list[float]]:
    return json.loads(str(row["points"])) if "points" in row else []


def _primitive(row: dict[str, Node], name: str, obj: str) -> dict[str, Any]:
    return {
        "action": ActionRef(name=name, type=str(row["type"])),
        "motion": NameRef(name=_local(row["motion"]) or ""),
        "object": NameRef(name=obj),
        "trajectory": _points(row),
        "role": ROLE_NAMES.get(str(row["role"]), _local(row["role"]) or ""),
        "task": str(row["task"]),
    }


def find_primitives(store: Store, motion: str, object: str, task: str | None = None) -> list[PrimitiveOut]:  # noqa: A002
    """Primitives with this motion acting on this object (in one task, or in all)."""
    if not re.fullmatch(r"[A-Za-z0-9_.\-]+", motion):
        return []  # not a motion name: no tkb: IRI can match it
    res = loader.run(store, "find_primitives", motion=TKB[motion], object=object, task=task)
    out = []
    for r in res.rows:
        base = _primitive(r, str(r["name"]), str(r["object"]))
        out.append(PrimitiveOut(
            **base, count=_int(r, "count"),
            duration=Duration(mean=_num(r, "mean"), min=_num(r, "min"), max=_num(r, "max")),
            iri=str(r["primitive"]), trajectory_id=_str(r, "array_id"),
        ))
    return out


def _pairs(store: Store, action: str, task: str) -> list[AssistivePair]:
    rows = loader.run(store, "assistive_actions", action=action, task=task).rows
    pairs = []
    for r in rows:
        seq = str(r["sequence"])
        demos = str(r["demos"]).split(",") if str(r.get("demos", "")) else []
        pairs.append(AssistivePair(
            action=seq, actions=seq.split(","), constraint=_local(r.get("constraint")), allen=str(r["allen"]),
            support=_int(r, "support"), prior_support=_int(r, "prior"), meantime_support=_int(r, "meantime"),
            demonstrations=sorted(demos),
        ))
    pairs.sort(key=lambda p: (-p.support, p.constraint != "meantime", p.action))
    return pairs


def _headline(pairs: list[AssistivePair]) -> AssistivePair | None:
    """The meantime pair with most support if any, else the best-supported pair."""
    meantime = [p for p in pairs if p.constraint == "meantime"]
    pool = meantime or pairs
    return max(pool, key=lambda p: (p.support, len(p.demonstrations), [-ord(c) for c in p.action])) if pool else None


def assistive_for(store: Store, action: str, task: str | None = None) -> AssistiveOut | None:
    """A main action with its assistive actions and their temporal constraint; None if unknown."""
    rows = loader.run(store, "primitive", action=action, task=task).rows
    if not rows:
        return None
    r = rows[0]  # several tasks may name a primitive alike: the first task in name order
    t = str(r["task"])
    pairs = _pairs(store, action, t)
    best = _headline(pairs)
    return AssistiveOut(
        **{k: v for k, v in _primitive(r, action, str(r["object"])).items()},
        assistiveType=TypeRef(type=best.constraint) if best is not None and best.constraint else None,
        assistiveAction=AssistiveActionRef(action=best.action) if best is not None else None,
        assistive=pairs,
    )


def list_tasks(store: Store) -> list[TaskSummary]:
    return [TaskSummary(task=str(r["task"]), demonstrations=_int(r, "demos"), primitives=_int(r, "primitives"),
                        pairs=_int(r, "pairs"), iri=str(r["t"]))
            for r in loader.run(store, "tasks").rows]


def task_model(store: Store, task: str) -> dict | None:
    """The task model JSON (``ingest.taskgraph.TaskModel.to_json``) of a task; None if unknown."""
    rows = loader.run(store, "task_model", task=task).rows
    return json.loads(str(rows[0]["model"])) if rows else None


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
                            for p in _pairs(store, prim, task)]
        out.append(NextNode(node=v, primitive=prim, role=n.get("role"), motion=n.get("motion"),
                            object=n.get("object"), paired_with=n.get("paired_with"),
                            assistive=briefs.get(prim, []) if prim else []))
    return out


def trajectory(store: Store, arrays: Any, traj_id: str) -> tuple[np.ndarray, dict] | None:
    """A trajectory's numbers and metadata by id (its ``tkb:arrayId``); None if unknown.

    Occurrence trajectories: (frames, 4) columns t, x, y, z. Primitive trajectories: (2, 50, 3), mean
    and std. Metadata: the array store's plus what the graph says (owner, frame, samples, rate).
    """
    rows = loader.run(store, "trajectory", array_id=traj_id).rows
    if not rows:
        return None
    r = rows[0]
    meta: dict[str, Any] = {"id": traj_id, "iri": str(r["traj"]), "owner": _str(r, "owner_name"),
                            "frame": _str(r, "frame")}
    for key in ("samples", "frames"):
        if key in r:
            meta[key] = _int(r, key)
    if "rate" in r:
        meta["rate"] = _num(r, "rate")
    arr = None
    if arrays is not None:
        try:
            arr, extra = arrays.get(traj_id)
            meta = {**dict(extra or {}), **meta}
        except KeyError:
            arr = None
    if arr is None and "points" in r and "spread" in r:  # the graph keeps a primitive's mean and std too
        arr = np.stack([np.asarray(json.loads(str(r["points"]))), np.asarray(json.loads(str(r["spread"])))])
    if arr is None:
        return None
    return np.asarray(arr), meta


def list_demonstrations(store: Store, offset: int = 0, limit: int = 50, task: str | None = None) -> DemoPage:
    if offset < 0 or limit < 0:
        raise ValueError("offset and limit must be >= 0")
    rows = loader.run(store, "demonstrations", task=task).rows
    items = [DemoSummary(demo_id=str(r["demo_id"]), task=str(r["task"]), format=str(r["format"]),
                         content_hash=str(r["hash"]), duration=_num(r, "duration"), occurrences=_int(r, "occurrences"))
             for r in rows[offset:offset + limit]]
    return DemoPage(total=len(rows), offset=offset, limit=limit, items=items)


def get_demonstration(store: Store, demo_id: str) -> DemoDetail | None:
    rows = loader.run(store, "demonstration", demo_id=demo_id).rows
    if not rows:
        return None
    r = rows[0]
    seg = json.loads(str(r["segments"]))
    occs = [OccurrenceOut(
        id=str(o["id"]), primitive=_str(o, "primitive"), role=ROLE_NAMES.get(str(o["role"]), _local(o["role"]) or ""),
        motion=_local(o["motion"]) or "", object=str(o["object"]), target=_str(o, "target"),
        start=_num(o, "start"), end=_num(o, "end"),
        agents=sorted(filter(None, str(o.get("agents", "")).split(","))),
        hands=sorted(filter(None, str(o.get("hands", "")).split(","))),
        trajectory_id=_str(o, "array_id"),
    ) for o in loader.run(store, "demo_occurrences", demo_id=demo_id).rows]
    return DemoDetail(demo_id=demo_id, task=str(r["task"]), format=str(r["format"]), content_hash=str(r["hash"]),
                      duration=_num(r, "duration"), agents=seg.get("agents", {}), segments=seg.get("segments", []),
                      occurrences=occs)
