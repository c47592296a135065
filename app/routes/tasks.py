"""Learned tasks: the list, each task's graph in several formats, its task model (HTN), its primitive
relationship matrix, and the online planner's question: what can be done next."""

from __future__ import annotations

from typing import Literal

from fastapi import APIRouter, Path, Query, Request, Response

from app.cache import cached_json
from app.deps import CacheDep, StoreDep
from app.error_handlers import error_response, responses
from app.models.tasks import NextNode, TaskSummary, TaskVariant
from app.services import tasks as service
from app.services.tasks import MIN_SUPPORT_STEP, MIN_SUPPORT_VALUES

router = APIRouter(tags=["tasks"])

_TASK = Path(..., description="the task name", examples=["ikea_lack"])
GraphFormat = Literal["json", "graphml", "dot", "svg", "png", "hddl", "pddl21"]
PlanningPart = Literal["domain", "problem"]
_NODE_SUPPORT_HELP = ("recompute leaving out nodes in fewer than this fraction of the demonstrations "
                      "(default 0.5; 0 keeps every node)")
_FORMAT_HELP = ("output format; hddl and pddl21 (PDDL 2.1 durative actions, durations in tenths of a second) "
                "are a zip of domain and problem; without it, the `Accept` header's (image/svg+xml, image/png, "
                "application/graphml+xml, text/vnd.graphviz), else json")
Picture = Literal["both", "graph", "tree"]
# Accept media types that choose a format when `?format=` is absent (json otherwise).
_BY_MEDIA = {"image/svg+xml": "svg", "image/png": "png", "application/graphml+xml": "graphml", "text/vnd.graphviz": "dot"}


def _negotiated(accept: str) -> str:
    """The format an ``Accept`` header asks for: the first listed media type we draw, else json."""
    for part in accept.split(","):
        media = part.split(";")[0].strip().lower()
        if media in ("application/json", "*/*"):
            return "json"
        if media in _BY_MEDIA:
            return _BY_MEDIA[media]
    return "json"


def _unknown(request: Request, task: str) -> Response:
    return error_response(request, 404, f"unknown task {task!r}: GET /tasks lists them")


@router.get("/tasks", response_model=list[TaskSummary], summary="the learned tasks")
async def tasks(request: Request, store: StoreDep, cache: CacheDep) -> Response:
    """Every learned task with its numbers of demonstrations, primitives and cooperative pairs."""
    return await cached_json(cache, request, lambda: service.list_tasks(store))


@router.get("/tasks/{task}/graph", summary="the task graph and model (json, graphml, dot, svg, png, hddl, pddl21)",
            responses={200: {"content": {"application/json": {}, "application/graphml+xml": {}, "text/vnd.graphviz": {},
                                         "image/svg+xml": {}, "image/png": {}, "application/zip": {}, "text/plain": {}}},
                       **responses(404, 422)})
async def task_graph(
    request: Request, store: StoreDep, cache: CacheDep, task: str = _TASK,
    format: GraphFormat | None = Query(None, description=_FORMAT_HELP),  # noqa: A002, B008
    part: PlanningPart | None = Query(None, description="for hddl / pddl21: only this file, as text/plain"),  # noqa: B008
    min_support: float | None = Query(None, gt=0.5, le=1.0,
                                      description="recompute with this precedence support threshold: a multiple "
                                                  "of 0.05 in (0.5, 1]"),
    min_node_support: float | None = Query(None, ge=0.0, le=1.0, description=_NODE_SUPPORT_HELP),
    variant: str | None = Query(None, description="a variant id of GET /tasks/{task}/variants (default: the primary)"),
    picture: Picture = Query("both", description="svg/png: the task graph, the task model (tree), or both"),  # noqa: B008
) -> Response:
    """The learned task graph (nodes, Hasse edges with support), its HTN, PRM and temporal model. With
    `min_support` or `min_node_support` the graph is relearned from the stored demonstrations (not
    stored); `variant` selects a variant's own model."""
    fmt = format or _negotiated(request.headers.get("accept", ""))
    if part is not None and fmt not in ("hddl", "pddl21"):
        return error_response(request, 422, f"part={part} is for format=hddl or format=pddl21, not {fmt}",
                              where="part", reason="only the planning formats have a domain and a problem")
    supports: dict[str, float | None] = {"min_support": min_support, "min_node_support": min_node_support}
    for name, value in supports.items():
        if value is None:
            continue
        offered = [v for v in MIN_SUPPORT_VALUES if name != "min_support" or v > 0.5]
        steps = round(value / MIN_SUPPORT_STEP)
        normalised = round(steps * MIN_SUPPORT_STEP, 2)  # one cache entry per value, however it is spelled
        if abs(steps * MIN_SUPPORT_STEP - value) > 1e-9 or normalised not in offered:
            reason = (f"{value!r} is not one of the values offered: relearning costs seconds per value, "
                      "so the server offers " + ", ".join(f"{v:g}" for v in offered))
            return error_response(request, 422, f"{name}: {reason}", where=f"query.{name}", reason=reason)
        supports[name] = normalised
    min_support, min_node_support = supports["min_support"], supports["min_node_support"]
    key = ("graph", task, fmt, part, min_support, min_node_support, variant, picture)
    try:
        hit = await cache.once(key, lambda: service.task_graph_document(store, task, fmt, min_support, part,
                                                                        variant, min_node_support, picture),
                               heavy=min_support is not None or min_node_support is not None)
    except KeyError as exc:  # an unknown variant
        return error_response(request, 404, str(exc.args[0]), where="variant",
                              reason=f"GET /tasks/{task}/variants lists them")
    if hit is None:
        return _unknown(request, task)
    body, media = hit
    headers = {} if format else {"Vary": "Accept"}
    if media == "application/zip":
        headers["content-disposition"] = f'attachment; filename="{task}-{fmt}.zip"'
    return Response(body, media_type=media, headers=headers)


@router.get("/tasks/{task}/variants", response_model=list[TaskVariant],
            summary="the task's variants (demonstrations by part set), each with its own model", responses=responses(404))
async def task_variants(request: Request, store: StoreDep, cache: CacheDep, task: str = _TASK) -> Response:
    """Demonstrations of one task with different part sets (2 legs or 4) are variants, each learned on
    its own; the primary one (most demonstrations) is the task's model in /graph and /next."""
    out = await cached_json(cache, request, lambda: service.list_variants(store, task))
    return _unknown(request, task) if out is None else out


@router.get("/tasks/{task}/htn", summary="the task model (HTN: sequential / parallel / partial nodes)",
            responses=responses(404))
async def task_htn(request: Request, store: StoreDep, cache: CacheDep, task: str = _TASK) -> Response:
    """The hierarchical task model: sequential, parallel and partial nodes over the primitives."""
    out = await cached_json(cache, request, lambda: (m := service.task_model(store, task)) and m.get("htn"))
    return _unknown(request, task) if out is None else out


@router.get("/tasks/{task}/prm", summary="the primitive relationship matrix (section III.B)", responses=responses(404))
async def task_prm(request: Request, store: StoreDep, cache: CacheDep, task: str = _TASK) -> Response:
    """The primitive relationship matrix of the task's nodes (paper section III.B)."""
    out = await cached_json(cache, request, lambda: (m := service.task_model(store, task)) and m.get("prm"))
    return _unknown(request, task) if out is None else out


@router.get("/tasks/{task}/next", response_model=list[NextNode],
            summary="what can be done next, with the robot's side of it (prepare, sustain)",
            responses=responses(404, 409, 422))
async def task_next(
    request: Request, store: StoreDep, cache: CacheDep, task: str = _TASK,
    done: str = Query("", description="comma-separated node ids already done", examples=["grasp_table_leg1,move_table_leg1"]),
    running: str = Query("", description="comma-separated node ids started and not yet done (a hold in progress)",
                         examples=["hold_table_top@screw_table_leg1"]),
    variant: str | None = Query(None, description="a variant id of GET /tasks/{task}/variants (default: the primary)"),
    picture: Picture = Query("both", description="svg/png: the task graph, the task model (tree), or both"),  # noqa: B008
) -> Response:
    """The actions that can be done next given what is done and what is running: each with its `id`
    (the key of `/graph`), who does it, `prepare` (prior assistive actions not yet done, in order),
    `sustain` (meantime actions that must run while it runs) and `ready` (it may start now). An online
    planner asks this after every step. A state that breaks the learned order is a 409 naming the
    missing predecessors."""
    ids = [d.strip() for d in done.split(",") if d.strip()]
    run_ids = [d.strip() for d in running.split(",") if d.strip()]

    def compute() -> list[NextNode] | None:
        try:
            return service.next_nodes(store, task, ids, run_ids, variant)
        except KeyError:
            return None

    try:
        out = await cached_json(cache, request, compute)
    except service.UnknownVariant as exc:
        return error_response(request, 404, str(exc), where="variant", reason=f"GET /tasks/{task}/variants lists them")
    except service.OrderViolation as exc:
        return error_response(request, 409, f"the done / running actions break the order of task {task!r}: {exc}",
                              where="done", reason="; ".join(exc.problems))
    except ValueError as exc:  # node ids the task graph does not have
        where = "running" if any(r in str(exc) for r in run_ids) and not any(d in str(exc) for d in ids) else "done"
        return error_response(request, 422, str(exc), where=where, reason=str(exc))
    return _unknown(request, task) if out is None else out
