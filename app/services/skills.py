"""The skill library as a planner asks it (paper section IV.C-D): primitives by motion and object, a
main action's assistive actions, trajectories.

``find_primitives`` and ``assistive_for`` give the paper's two example answers field for field.
"""

from __future__ import annotations

import json
import re
from typing import Any
from urllib.parse import unquote

import numpy as np
from rdflib.term import Node

from app.models.skills import (
    ActionRef,
    AssistiveActionRef,
    AssistiveOut,
    AssistivePair,
    Duration,
    NameRef,
    PrimitiveOut,
    TypeRef,
)
from app.services import integer, local_name, number, points, role_name, text
from ontology.arrays import ArrayStore
from ontology.store import Store
from ontology.vocab import TKB, demo_graph, task_graph
from queries import loader

_DEMO_PREFIX = demo_graph("")


def _demo_id(demo: str) -> str:
    """The demo id of a demonstration IRI (``data:demo/<id>#demo``; ids are ``[A-Za-z0-9_.:-]+``)."""
    return unquote(demo[len(_DEMO_PREFIX):].split("#", 1)[0]) if demo.startswith(_DEMO_PREFIX) else demo


def _task_dataset(store: Store, task: str | None) -> list[str]:
    """The graphs a lookup reads: ``task``'s named graph, or every task's for None (found by one
    cheap query, memoised until the store changes: ``Store.memo``), never the union of all graphs,
    whose cost grows with the demonstrations (the Oxigraph server joined ``?o tkb:name ?object`` over
    every demonstration graph first)."""
    if task is not None:
        return [task_graph(task)]
    names = store.memo("task_names", lambda: [str(r["task"]) for r in loader.run(store, "task_names").rows])
    return [task_graph(t) for t in names]


def _primitive(row: dict[str, Node], name: str, obj: str) -> dict[str, Any]:
    return {
        "action": ActionRef(name=name, type=str(row["type"])),
        "motion": NameRef(name=local_name(row["motion"]) or ""),
        "object": NameRef(name=obj),
        "trajectory": points(row),
        "role": role_name(row["role"]),
        "task": str(row["task"]),
    }


def find_primitives(store: Store, motion: str, object: str, task: str | None = None) -> list[PrimitiveOut]:  # noqa: A002
    """Primitives with this motion acting on this object (in one task, or in all)."""
    if not re.fullmatch(r"[A-Za-z0-9_.\-]+", motion):
        return []  # not a motion name: no tkb: IRI can match it
    # with a task, its graph only: the cost does not grow with the number of demonstrations
    res = loader.run(store, "find_primitives", dataset=_task_dataset(store, task), motion=TKB[motion], object=object, task=task)
    out = []
    for r in res.rows:
        base = _primitive(r, str(r["name"]), str(r["object"]))
        out.append(PrimitiveOut(
            **base, count=integer(r, "count"),
            duration=Duration(mean=number(r, "mean"), min=number(r, "min"), max=number(r, "max")),
            iri=str(r["primitive"]), trajectory_id=text(r, "array_id"),
        ))
    return out


def assistive_pairs(store: Store, action: str, task: str) -> list[AssistivePair]:
    """The cooperative pairs of a main action in a task, best supported first (meantime before prior)."""
    rows = loader.run(store, "assistive_actions", dataset=_task_dataset(store, task), action=action, task=task).rows
    pairs = []
    for r in rows:
        seq = str(r["sequence"])
        demos = [_demo_id(d) for d in str(r.get("demos", "")).split()]
        pairs.append(AssistivePair(
            action=seq, actions=seq.split(","), constraint=local_name(r.get("constraint")), allen=str(r["allen"]),
            support=integer(r, "support"), prior_support=integer(r, "prior"), meantime_support=integer(r, "meantime"),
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
    rows = loader.run(store, "primitive", dataset=_task_dataset(store, task), action=action, task=task).rows
    if not rows:
        return None
    r = rows[0]  # several tasks may name a primitive alike: the first task in name order
    pairs = assistive_pairs(store, action, str(r["task"]))
    best = _headline(pairs)
    return AssistiveOut(
        **_primitive(r, action, str(r["object"])),
        assistiveType=TypeRef(type=best.constraint) if best is not None and best.constraint else None,
        assistiveAction=AssistiveActionRef(action=best.action) if best is not None else None,
        assistive=pairs,
    )


def trajectory(store: Store, arrays: ArrayStore | None, traj_id: str) -> tuple[np.ndarray, dict] | None:
    """A trajectory's numbers and metadata by id (its ``tkb:arrayId``); None if unknown.

    Occurrence trajectories: (frames, 4) columns t, x, y, z. Primitive trajectories: (2, 50, 3), mean
    and std. Metadata: the array store's plus what the graph says (owner, frame, samples, rate).
    """
    rows = loader.run(store, "trajectory", array_id=traj_id).rows
    if not rows:
        return None
    r = rows[0]
    meta: dict[str, Any] = {"id": traj_id, "iri": str(r["traj"]), "owner": text(r, "owner_name"),
                            "frame": text(r, "frame")}
    for key in ("samples", "frames"):
        if key in r:
            meta[key] = integer(r, key)
    if "rate" in r:
        meta["rate"] = number(r, "rate")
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
