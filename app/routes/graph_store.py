"""SPARQL 1.1 Graph Store HTTP Protocol over the store's named graphs (a demonstration's graph is
``data:demo/<id>``): direct naming ``/rdf-graphs/<path>`` = the graph ``<BASE><path>``, indirect
``/rdf-graphs?graph=<IRI>`` (or ``?default`` for the store's own default graph); a POST to
``/rdf-graphs`` itself creates a new graph and answers its IRI in ``Location``. A POST body may also
be ``multipart/form-data`` with one RDF document per part. Reads are open; PUT/POST/DELETE need the
token. Edits bypass the ingest pipeline (task models are not recomputed).

Thin: the operations and their statuses are the graph store service's (``app/services/graph_store.py``);
the store and the cache come from ``app/deps.py``.
"""

from __future__ import annotations

import pyoxigraph as ox
from fastapi import APIRouter, Depends, Query, Request, Response
from fastapi.concurrency import run_in_threadpool
from rdflib import Graph
from starlette.datastructures import UploadFile

from app.auth import require_token
from app.deps import CacheDep, StoreDep
from app.error_handlers import error_response, responses
from app.protocol.request import ProtocolError
from app.protocol.results import graph_bytes, negotiate
from app.services import graph_store as service

router = APIRouter(tags=["graph store"])

_RDF_TYPES = {
    "text/turtle": {"schema": {"type": "string", "example": "<https://example.org/s> <https://example.org/p> 1 ."}},
    "application/n-triples": {"schema": {"type": "string"}},
    "application/rdf+xml": {"schema": {"type": "string"}},
    "application/ld+json": {"schema": {"type": "string"}}}
_RDF_BODY = {"requestBody": {"required": True, "content": _RDF_TYPES}}
_POST_BODY = {"requestBody": {"required": True, "content": {
    **_RDF_TYPES, "multipart/form-data": {"schema": {"type": "object", "additionalProperties": {
        "type": "string", "format": "binary"}}}}}}
_GRAPH_OUT = {200: {"description": "the graph, in the negotiated RDF format",
                    "content": {"text/turtle": {}, "application/n-triples": {}, "application/rdf+xml": {},
                                "application/ld+json": {}}}, **responses(400, 404, 503)}
_WRITE_OUT = {201: {"description": "created"}, 204: {"description": "replaced / merged / deleted"},
              **responses(400, 401, 404, 413, 415, 422, 503)}


class _Target:
    """The graph a request names: an IRI, or None for the default graph."""

    def __init__(self, iri: str | None):
        self.iri = iri  # None = the default graph


class _NewGraph:
    """The request names the graph store itself: a POST there creates a graph."""


def _target(request: Request, path: str | None, graph: str | None, *, store_ok: bool = False) -> _Target | _NewGraph | Response:
    default = "default" in request.query_params
    if path is not None:
        if graph is not None or default:
            return error_response(request, 400, "direct graph URLs take neither `graph` nor `default`")
        try:
            iri = service.direct_graph(path)
        except ProtocolError as exc:
            return error_response(request, exc.status, str(exc))
    elif graph is not None and default:
        return error_response(request, 400, "give either `graph=<IRI>` or `default`, not both")
    elif default:
        return _Target(None)
    elif graph is None:
        if store_ok:
            return _NewGraph()
        return error_response(request, 400, "name the graph: /rdf-graphs/<path>, ?graph=<IRI> or ?default")
    else:
        iri = graph
    try:
        ox.NamedNode(iri)
    except ValueError as exc:
        return error_response(request, 400, f"{iri!r} is not an IRI: {exc}", where="graph", reason=str(exc))
    return _Target(iri)


async def _read(request: Request, store: StoreDep, t: _Target, head: bool) -> Response:
    try:
        triples = await run_in_threadpool(service.read, store, t.iri)
    except ProtocolError as exc:
        return error_response(request, exc.status, str(exc))
    if triples is None:
        return error_response(request, 404, f"no graph <{t.iri}>")
    fmt, mime = negotiate("graph", request.headers.get("accept"), request.query_params.get("format"))
    body = await run_in_threadpool(graph_bytes, fmt, triples)
    return Response(b"" if head else body, media_type=mime, headers={"Vary": "Accept"})


async def _payload(request: Request, base_iri: str, multipart: bool) -> Graph:
    """The request body's triples (each part of a multipart/form-data body); ProtocolError 400 / 415."""
    ctype = request.headers.get("content-type")
    if multipart and (ctype or "").split(";")[0].strip().lower() == "multipart/form-data":
        form = await request.form()
        parts = [(p.content_type, await p.read()) for p in form.values() if isinstance(p, UploadFile)]
        if not parts:
            raise ProtocolError(400, "the multipart/form-data body has no RDF document part")
    else:
        parts = [(ctype, await request.body())]
    return await run_in_threadpool(service.parse, parts, base_iri)


async def _write(request: Request, store: StoreDep, cache: CacheDep, t: _Target | _NewGraph, mode: str) -> Response:
    location = service.new_graph_iri() if isinstance(t, _NewGraph) else None
    target = location if location is not None else t.iri  # type: ignore[union-attr]
    data = Graph()
    try:
        if mode != "delete":
            data = await _payload(request, target or str(request.url), multipart=mode == "post")
    except ProtocolError as exc:
        return error_response(request, exc.status, str(exc))
    try:
        status = await run_in_threadpool(service.write, store, target, mode, data)
    except ProtocolError as exc:
        return error_response(request, exc.status, str(exc))
    finally:
        await run_in_threadpool(cache.invalidate)  # a write to the job database: not on the event loop
    if status == 404:
        return error_response(request, 404, f"no graph <{target}>")
    return Response(status_code=status, headers={"Location": location} if location else None)


_GRAPH_Q = Query(None, description="the graph IRI (indirect identification)", examples=["https://taskkb.org/data/demo/lack-101-00"])
_DEFAULT_Q = Query(None, description="present (`?default`) to address the store's default graph")


@router.get("/rdf-graphs", summary="read a graph (indirect: ?graph= or ?default)", responses=_GRAPH_OUT)
async def gsp_get(request: Request, store: StoreDep, graph: str | None = _GRAPH_Q,
                  default: str | None = _DEFAULT_Q) -> Response:
    """Read the graph `?graph=<IRI>` (or the default graph, `?default`), in the negotiated RDF format."""
    t = _target(request, None, graph)
    return t if isinstance(t, Response) else await _read(request, store, t, head=False)


@router.head("/rdf-graphs", include_in_schema=False)
async def gsp_head(request: Request, store: StoreDep, graph: str | None = None) -> Response:
    """GET's headers without the body."""
    t = _target(request, None, graph)
    return t if isinstance(t, Response) else await _read(request, store, t, head=True)


@router.put("/rdf-graphs", summary="replace a graph (token)", responses=_WRITE_OUT, openapi_extra=_RDF_BODY,
            dependencies=[Depends(require_token)])
async def gsp_put(request: Request, store: StoreDep, cache: CacheDep, graph: str | None = _GRAPH_Q,
                  default: str | None = _DEFAULT_Q) -> Response:
    """Replace the graph with the body (201 when it is new)."""
    t = _target(request, None, graph)
    return t if isinstance(t, Response) else await _write(request, store, cache, t, "put")


@router.post("/rdf-graphs", summary="merge triples into a graph, or create a graph (token)", responses=_WRITE_OUT,
             openapi_extra=_POST_BODY, dependencies=[Depends(require_token)])
async def gsp_post(request: Request, store: StoreDep, cache: CacheDep, graph: str | None = _GRAPH_Q,
                   default: str | None = _DEFAULT_Q) -> Response:
    """Merge the body into the graph (201 when it is new); with neither `graph` nor `default`, create a
    new graph of the body and answer 201 with its IRI in `Location`."""
    t = _target(request, None, graph, store_ok=True)
    return t if isinstance(t, Response) else await _write(request, store, cache, t, "post")


@router.delete("/rdf-graphs", summary="delete a graph (token)", responses=_WRITE_OUT,
               dependencies=[Depends(require_token)])
async def gsp_delete(request: Request, store: StoreDep, cache: CacheDep, graph: str | None = _GRAPH_Q,
                     default: str | None = _DEFAULT_Q) -> Response:
    """Delete the graph (404 when there is none); `?default` empties the default graph."""
    t = _target(request, None, graph)
    return t if isinstance(t, Response) else await _write(request, store, cache, t, "delete")


@router.get("/rdf-graphs/{path:path}", summary="read a graph (direct: <BASE><path>)", responses=_GRAPH_OUT)
async def gsp_get_direct(request: Request, store: StoreDep, path: str) -> Response:
    """Read the graph `<BASE><path>`."""
    t = _target(request, path, None)
    return t if isinstance(t, Response) else await _read(request, store, t, head=False)


@router.head("/rdf-graphs/{path:path}", include_in_schema=False)
async def gsp_head_direct(request: Request, store: StoreDep, path: str) -> Response:
    """GET's headers without the body."""
    t = _target(request, path, None)
    return t if isinstance(t, Response) else await _read(request, store, t, head=True)


@router.put("/rdf-graphs/{path:path}", summary="replace a graph (direct, token)", responses=_WRITE_OUT,
            openapi_extra=_RDF_BODY, dependencies=[Depends(require_token)])
async def gsp_put_direct(request: Request, store: StoreDep, cache: CacheDep, path: str) -> Response:
    """Replace the graph `<BASE><path>` with the body."""
    t = _target(request, path, None)
    return t if isinstance(t, Response) else await _write(request, store, cache, t, "put")


@router.post("/rdf-graphs/{path:path}", summary="merge into a graph (direct, token)", responses=_WRITE_OUT,
             openapi_extra=_POST_BODY, dependencies=[Depends(require_token)])
async def gsp_post_direct(request: Request, store: StoreDep, cache: CacheDep, path: str) -> Response:
    """Merge the body into the graph `<BASE><path>`."""
    t = _target(request, path, None)
    return t if isinstance(t, Response) else await _write(request, store, cache, t, "post")


@router.delete("/rdf-graphs/{path:path}", summary="delete a graph (direct, token)", responses=_WRITE_OUT,
               dependencies=[Depends(require_token)])
async def gsp_delete_direct(request: Request, store: StoreDep, cache: CacheDep, path: str) -> Response:
    """Delete the graph `<BASE><path>`."""
    t = _target(request, path, None)
    return t if isinstance(t, Response) else await _write(request, store, cache, t, "delete")
