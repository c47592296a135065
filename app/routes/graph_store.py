"""SPARQL 1.1 Graph Store HTTP Protocol over the store's named graphs (a demonstration's graph is
``data:demo/<id>``): direct naming ``/rdf-graphs/<path>`` = the graph ``<BASE><path>``, indirect
``/rdf-graphs?graph=<IRI>`` (or ``?default`` for the store's own default graph). Reads are open;
PUT/POST/DELETE need the token. Edits bypass the ingest pipeline (task models are not recomputed).
"""

from __future__ import annotations

import pyoxigraph as ox
from fastapi import APIRouter, Depends, Query, Request, Response
from fastapi.concurrency import run_in_threadpool
from rdflib import Graph

from app.auth import require_token
from app.errors import error_response, responses
from app.sparql.results import graph_bytes, negotiate, rdf_format_of
from ontology import vocab
from ontology.backends.oxigraph import OxigraphStore, from_ox, to_ox
from ontology.store import StoreError

router = APIRouter(tags=["graph store"])

_RDF_BODY = {"requestBody": {"required": True, "content": {
    "text/turtle": {"schema": {"type": "string", "example": "<https://example.org/s> <https://example.org/p> 1 ."}},
    "application/n-triples": {"schema": {"type": "string"}},
    "application/rdf+xml": {"schema": {"type": "string"}},
    "application/ld+json": {"schema": {"type": "string"}}}}}
_GRAPH_OUT = {200: {"description": "the graph, in the negotiated RDF format",
                    "content": {"text/turtle": {}, "application/n-triples": {}, "application/rdf+xml": {},
                                "application/ld+json": {}}}, **responses(400, 404, 503)}
_WRITE_OUT = {201: {"description": "created"}, 204: {"description": "replaced / merged / deleted"},
              **responses(400, 401, 404, 413, 415, 503)}


class _Target:
    def __init__(self, iri: str | None):
        self.iri = iri  # None = the default graph

    @property
    def is_default(self) -> bool:
        return self.iri is None


def _target(request: Request, path: str | None, graph: str | None) -> _Target | Response:
    default = "default" in request.query_params
    if path is not None:
        if graph is not None or default:
            return error_response(request, 400, "direct graph URLs take neither `graph` nor `default`")
        iri = vocab.BASE + path
    elif graph is not None and default:
        return error_response(request, 400, "give either `graph=<IRI>` or `default`, not both")
    elif default:
        return _Target(None)
    elif graph is None:
        return error_response(request, 400, "name the graph: /rdf-graphs/<path>, ?graph=<IRI> or ?default")
    else:
        iri = graph
    try:
        ox.NamedNode(iri)
    except ValueError as exc:
        return error_response(request, 400, f"{iri!r} is not an IRI: {exc}", where="graph", reason=str(exc))
    return _Target(iri)


def _triples(store, t: _Target) -> list[ox.Triple]:
    if t.is_default:
        if not isinstance(store, OxigraphStore):
            return []
        return [q.triple for q in store.native.quads_for_pattern(None, None, None, ox.DefaultGraph())]
    return [ox.Triple(to_ox(s), to_ox(p), to_ox(o)) for s, p, o in store.get_graph(t.iri)]


def _exists(store, t: _Target) -> bool:
    return True if t.is_default else store.has_graph(t.iri)


async def _read(request: Request, t: _Target, head: bool) -> Response:
    store = request.app.state.store
    try:
        if not await run_in_threadpool(_exists, store, t):
            return error_response(request, 404, f"no graph <{t.iri}>")
        triples = await run_in_threadpool(_triples, store, t)
    except StoreError as exc:
        return error_response(request, 503, f"the store did not answer: {exc}")
    fmt, mime = negotiate("graph", request.headers.get("accept"), request.query_params.get("format"))
    body = await run_in_threadpool(graph_bytes, fmt, triples)
    return Response(b"" if head else body, media_type=mime, headers={"Vary": "Accept"})


async def _write(request: Request, t: _Target, mode: str) -> Response:
    state = request.app.state
    store = state.store
    parsed: list[ox.Triple] = []
    if mode != "delete":
        ctype = request.headers.get("content-type")
        fmt = rdf_format_of(ctype)
        if fmt is None:
            return error_response(request, 415, f"unsupported RDF media type {ctype!r}: use text/turtle, "
                                  "application/n-triples, application/rdf+xml or application/ld+json")
        body = await request.body()
        try:
            parsed = [q.triple for q in ox.parse(body, format=fmt, base_iri=t.iri or str(request.url),
                                                 without_named_graphs=True)]
        except (SyntaxError, ValueError) as exc:
            return error_response(request, 400, f"the body does not parse as {fmt}: {exc}")

    def apply() -> int:
        existed = _exists(store, t)
        if mode == "delete" and not existed:
            return 404
        if t.is_default:
            if not isinstance(store, OxigraphStore):
                raise StoreError("this backend exposes no default graph through the Graph Store Protocol")
            if mode in ("put", "delete"):
                store.native.clear_graph(ox.DefaultGraph())
            store.native.extend([ox.Quad(tr.subject, tr.predicate, tr.object, ox.DefaultGraph()) for tr in parsed])
            return 204
        if mode == "delete":
            store.delete_graph(t.iri)
            return 204
        g = store.get_graph(t.iri) if (mode == "post" and existed) else Graph()
        for tr in parsed:
            g.add((from_ox(tr.subject), from_ox(tr.predicate), from_ox(tr.object)))
        if not len(g) and not existed:
            if isinstance(store, OxigraphStore):
                store.native.add_graph(ox.NamedNode(t.iri))  # an empty PUT still creates the graph
            return 201
        store.put_graph(t.iri, g)
        return 204 if existed else 201

    try:
        status = await run_in_threadpool(apply)
    except StoreError as exc:
        return error_response(request, 503, f"the store did not apply the write: {exc}")
    finally:
        state.cache.invalidate()
    if status == 404:
        return error_response(request, 404, f"no graph <{t.iri}>")
    return Response(status_code=status)


_GRAPH_Q = Query(None, description="the graph IRI (indirect identification)", examples=["https://taskkb.org/data/demo/lack-101-00"])
_DEFAULT_Q = Query(None, description="present (`?default`) to address the store's default graph")


@router.get("/rdf-graphs", summary="read a graph (indirect: ?graph= or ?default)", responses=_GRAPH_OUT)
async def gsp_get(request: Request, graph: str | None = _GRAPH_Q, default: str | None = _DEFAULT_Q) -> Response:
    t = _target(request, None, graph)
    return t if isinstance(t, Response) else await _read(request, t, head=False)


@router.head("/rdf-graphs", include_in_schema=False)
async def gsp_head(request: Request, graph: str | None = None) -> Response:
    t = _target(request, None, graph)
    return t if isinstance(t, Response) else await _read(request, t, head=True)


@router.put("/rdf-graphs", summary="replace a graph (token)", responses=_WRITE_OUT, openapi_extra=_RDF_BODY,
            dependencies=[Depends(require_token)])
async def gsp_put(request: Request, graph: str | None = _GRAPH_Q, default: str | None = _DEFAULT_Q) -> Response:
    t = _target(request, None, graph)
    return t if isinstance(t, Response) else await _write(request, t, "put")


@router.post("/rdf-graphs", summary="merge triples into a graph (token)", responses=_WRITE_OUT,
             openapi_extra=_RDF_BODY, dependencies=[Depends(require_token)])
async def gsp_post(request: Request, graph: str | None = _GRAPH_Q, default: str | None = _DEFAULT_Q) -> Response:
    t = _target(request, None, graph)
    return t if isinstance(t, Response) else await _write(request, t, "post")


@router.delete("/rdf-graphs", summary="delete a graph (token)", responses=_WRITE_OUT,
               dependencies=[Depends(require_token)])
async def gsp_delete(request: Request, graph: str | None = _GRAPH_Q, default: str | None = _DEFAULT_Q) -> Response:
    t = _target(request, None, graph)
    return t if isinstance(t, Response) else await _write(request, t, "delete")


@router.get("/rdf-graphs/{path:path}", summary="read a graph (direct: <BASE><path>)", responses=_GRAPH_OUT)
async def gsp_get_direct(request: Request, path: str) -> Response:
    t = _target(request, path, None)
    return t if isinstance(t, Response) else await _read(request, t, head=False)


@router.head("/rdf-graphs/{path:path}", include_in_schema=False)
async def gsp_head_direct(request: Request, path: str) -> Response:
    t = _target(request, path, None)
    return t if isinstance(t, Response) else await _read(request, t, head=True)


@router.put("/rdf-graphs/{path:path}", summary="replace a graph (direct, token)", responses=_WRITE_OUT,
            openapi_extra=_RDF_BODY, dependencies=[Depends(require_token)])
async def gsp_put_direct(request: Request, path: str) -> Response:
    t = _target(request, path, None)
    return t if isinstance(t, Response) else await _write(request, t, "put")


@router.post("/rdf-graphs/{path:path}", summary="merge into a graph (direct, token)", responses=_WRITE_OUT,
             openapi_extra=_RDF_BODY, dependencies=[Depends(require_token)])
async def gsp_post_direct(request: Request, path: str) -> Response:
    t = _target(request, path, None)
    return t if isinstance(t, Response) else await _write(request, t, "post")


@router.delete("/rdf-graphs/{path:path}", summary="delete a graph (direct, token)", responses=_WRITE_OUT,
               dependencies=[Depends(require_token)])
async def gsp_delete_direct(request: Request, path: str) -> Response:
    t = _target(request, path, None)
    return t if isinstance(t, Response) else await _write(request, t, "delete")
