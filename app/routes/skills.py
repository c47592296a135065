"""What a robot planner asks (paper section IV.C-D): primitives by motion and object, a main action's
assistive actions, trajectories. Thin: the answers come from ``app.services.skills`` (canned SPARQL
in ``queries/*.rq`` with bound parameters), cached until the next write."""

from __future__ import annotations

import io
import re

import numpy as np
from fastapi import APIRouter, Path, Query, Request, Response
from fastapi.concurrency import run_in_threadpool
from fastapi.responses import JSONResponse

from app.cache import cached_json
from app.deps import ArraysDep, CacheDep, StoreDep
from app.error_handlers import error_response, responses
from app.models.skills import AssistiveOut, PrimitiveOut
from app.services import skills

router = APIRouter(tags=["planner"])

# Motion names are local names of tkb: IRIs; anything else cannot name a motion, so it matches nothing.
_NAME = re.compile(r"^[A-Za-z][A-Za-z0-9_\-]{0,99}$")


@router.get("/primitives", response_model=list[PrimitiveOut], summary="action primitives by motion and object",
            responses=responses(422, 503))
async def primitives(
    request: Request, store: StoreDep, cache: CacheDep,
    motion: str = Query(..., description="a motion: idle, grasp, move, handover, screw, hold", examples=["hold"]),
    object: str = Query(..., description="the object acted on", examples=["table_top"]),  # noqa: A002
    task: str | None = Query(None, description="only this task", examples=["ikea_lack"]),
) -> Response:
    """Every primitive with this motion on this object, shaped as in the paper (section IV.C) plus role,
    count, durations, task and IRI. A list: several roles can match. Unknown names give `[]`."""
    if not _NAME.match(motion):
        return JSONResponse([])
    return await cached_json(cache, request, lambda: skills.find_primitives(store, motion, object, task))


@router.get("/actions/{name}/assistive", response_model=AssistiveOut, summary="a main action's assistive actions",
            responses=responses(404, 503))
async def assistive(
    request: Request, store: StoreDep, cache: CacheDep,
    name: str = Path(..., description="a main action's primitive name", examples=["screw_table_leg1"]),
    task: str | None = Query(None, description="only this task", examples=["ikea_lack"]),
) -> Response:
    """The action, its headline assistive action and constraint (`assistiveType`: prior | meantime), and
    every observed pair with its constraint, Allen relation and support."""
    out = await cached_json(cache, request, lambda: skills.assistive_for(store, name, task))
    if out is None:
        return error_response(request, 404, f"unknown action {name!r}" + (f" in task {task!r}" if task else "")
                              + ": GET /tasks and /tasks/{task}/graph list the actions")
    return out


@router.get("/trajectories/{traj_id:path}", summary="a trajectory's numbers (JSON, or .npy)",
            responses={200: {"description": "JSON `{id, shape, meta, data}`; or the array as .npy with "
                             "`Accept: application/octet-stream`",
                             "content": {"application/json": {"example": {"id": "task/ikea_lack/hold_table_top/trajectory",
                                                                          "shape": [2, 50, 3], "meta": {}, "data": []}},
                                         "application/octet-stream": {}}}, **responses(404)})
async def trajectory(request: Request, store: StoreDep, arrays: ArraysDep, traj_id: str) -> Response:
    """Occurrence trajectories: frames x (t, x, y, z) in the reference object's frame. Primitive
    trajectories: [mean, std] x samples x (x, y, z)."""
    found = await run_in_threadpool(skills.trajectory, store, arrays, traj_id)
    if found is None:
        return error_response(request, 404, f"unknown trajectory {traj_id!r}")
    arr, meta = found
    if "application/octet-stream" in request.headers.get("accept", ""):
        buf = io.BytesIO()
        np.save(buf, np.asarray(arr), allow_pickle=False)
        return Response(buf.getvalue(), media_type="application/octet-stream",
                        headers={"Content-Disposition": f'attachment; filename="{traj_id.replace("/", "_")}.npy"'})
    arr = np.asarray(arr, dtype=float)
    data = arr.astype(object)
    data[~np.isfinite(arr)] = None  # a lost frame (NaN) is null in JSON
    return JSONResponse({"id": traj_id, "shape": list(arr.shape), "meta": meta, "data": data.tolist()})
