"""``/sparql`` (SPARQL 1.1 Protocol queries, and updates by POST) and ``/sparql/update``.

Thin: the protocol parser, the guard and the serialisers live in ``app/protocol``, evaluation in the
sparql service (``app/services/sparql.py``); the store, guard and cache come from ``app/deps.py``.
"""

from __future__ import annotations

import ipaddress
from dataclasses import dataclass

from fastapi import APIRouter, HTTPException, Request, Response
from fastapi.concurrency import run_in_threadpool

from app.auth import check_token
from app.deps import CacheDep, GuardDep, PoolDep, SettingsDep, StoreDep
from app.error_handlers import error_response, responses
from app.protocol.guards import Busy, QueryTimeout, QueryTooLarge, refuse_remote
from app.protocol.request import Operation, ProtocolError, parse_request
from app.services import sparql as service
from app.services.sparql_pool import WorkerDied

router = APIRouter(tags=["sparql"])

_DATASET_PARAMS = [
    {"name": "default-graph-uri", "in": "query", "required": False, "style": "form", "explode": True,
     "schema": {"type": "array", "items": {"type": "string", "format": "uri"}},
     "description": "a graph of the default graph (repeatable); with none, the default graph is the union of all graphs"},
    {"name": "named-graph-uri", "in": "query", "required": False, "style": "form", "explode": True,
     "schema": {"type": "array", "items": {"type": "string", "format": "uri"}},
     "description": "a graph GRAPH may range over (repeatable)"},
    {"name": "format", "in": "query", "required": False, "schema": {"type": "string", "example": "json"},
     "description": "result format overriding Accept: json, xml, csv, tsv, turtle, ntriples, rdfxml, jsonld"},
]
_EXAMPLE = "PREFIX tkb: <https://taskkb.org/ont/taskkb#>\nSELECT ?name WHERE { ?p a tkb:AssistiveAction ; tkb:name ?name } LIMIT 10"
_RESULTS = {
    200: {"description": "the result, in the negotiated format",
          "content": {"application/sparql-results+json": {"example": {
              "head": {"vars": ["name"]}, "results": {"bindings": [{"name": {"type": "literal", "value": "hold_table_top"}}]}}},
              "application/sparql-results+xml": {}, "text/csv": {}, "text/tab-separated-values": {},
              "text/turtle": {}, "application/n-triples": {}, "application/rdf+xml": {}, "application/ld+json": {}}},
    **responses(400, 401, 413, 415, 503),
}
_GET_DOC = {"parameters": [{"name": "query", "in": "query", "required": True, "schema": {"type": "string", "example": _EXAMPLE},
                            "description": "the SPARQL 1.1 query"}, *_DATASET_PARAMS]}
_POST_DOC = {
    "parameters": _DATASET_PARAMS,
    "requestBody": {"required": True, "content": {
        "application/x-www-form-urlencoded": {"schema": {"type": "object", "properties": {
            "query": {"type": "string", "example": _EXAMPLE}, "update": {"type": "string"}}}},
        "application/sparql-query": {"schema": {"type": "string", "example": _EXAMPLE}},
    }},
}
_UPDATE_DOC = {
    "parameters": [
        {"name": "using-graph-uri", "in": "query", "required": False, "style": "form", "explode": True,
         "schema": {"type": "array", "items": {"type": "string", "format": "uri"}}},
        {"name": "using-named-graph-uri", "in": "query", "required": False, "style": "form", "explode": True,
         "schema": {"type": "array", "items": {"type": "string", "format": "uri"}}}],
    "requestBody": {"required": True, "content": {
        "application/sparql-update": {"schema": {"type": "string",
                                                 "example": "INSERT DATA { GRAPH <https://example.org/g> { <https://example.org/s> <https://example.org/p> 1 } }"}},
        "application/x-www-form-urlencoded": {"schema": {"type": "object", "required": ["update"],
                                                         "properties": {"update": {"type": "string"}}}}}},
}


def _base_iri(request: Request) -> str:
    """The request URL without its query string: the base IRI of the operation's relative IRIs."""
    return str(request.url.replace(query=""))


def _client(request: Request) -> str:
    """Whom the fair share counts: the client's address; on loopback, its connection (every local
    process would otherwise be one client). A proxy's clients are told apart by their forwarded
    address, which uvicorn takes from ``X-Forwarded-For`` only when the proxy is on loopback (its
    ``forwarded_allow_ips``), with port 0.

    >>> from starlette.requests import Request
    >>> [_client(Request({"type": "http", "client": c})) for c in (("127.0.0.1", 50123), ("10.1.2.3", 50123))]
    ['127.0.0.1:50123', '10.1.2.3']
    """
    if request.client is None:
        return "?"
    host, port = request.client.host, request.client.port
    try:
        loopback = ipaddress.ip_address(host).is_loopback
    except ValueError:  # a name (test clients)
        loopback = False
    return f"{host}:{port}" if loopback and port else host


@dataclass
class _Deps:
    """What a Protocol request uses (from ``app/deps.py``)."""

    store: StoreDep
    guard: GuardDep
    pool: PoolDep
    cache: CacheDep
    settings: SettingsDep


async def _dispatch(request: Request, deps: _Deps, allow_update: bool, only_update: bool = False) -> Response:
    body = await request.body() if request.method == "POST" else b""
    try:
        op = parse_request(request.method, request.query_params.multi_items(), request.headers.get("content-type"),
                           body, allow_update=allow_update)
        if only_update and op.kind != "update":
            raise ProtocolError(415, "this endpoint takes SPARQL Update: application/sparql-update or a form `update=`")
        refuse_remote(op, deps.settings.sparql_remote_allow)
    except ProtocolError as exc:
        return error_response(request, exc.status, str(exc))
    if op.kind == "update":
        return await _update(request, deps, op)
    return await _query(request, deps, op)


async def _query(request: Request, deps: _Deps, op: Operation) -> Response:
    accept = request.headers.get("accept")
    fmt = op.params.get("format", op.params.get("output", [None]))[0]
    base = _base_iri(request)
    try:
        if deps.pool is not None:  # every store of ours: killable worker processes
            body, mime = await deps.pool.query(op, accept, fmt, base, _client(request))
        else:
            body, mime = await deps.guard.run(lambda d: service.evaluate(deps.store, op, d, accept, fmt, base))
    except ProtocolError as exc:  # malformed (400), or the store did not answer (503)
        return error_response(request, exc.status, str(exc))
    except (QueryTimeout, Busy, WorkerDied) as exc:
        return error_response(request, 503, str(exc), headers={"Retry-After": "5"})
    except QueryTooLarge as exc:
        return error_response(request, 413, str(exc))
    return Response(body, media_type=mime, headers={"Vary": "Accept"})


async def _update(request: Request, deps: _Deps, op: Operation) -> Response:
    try:
        check_token(request, deps.settings)
    except HTTPException as exc:  # from require_token (401, or 403 for a refused open write), as our error shape
        return error_response(request, exc.status_code, str(exc.detail), headers=exc.headers)
    try:
        if deps.pool is not None:  # in a killable worker (tried first on a private checkpoint where there is one)
            await deps.pool.update(op, _base_iri(request), _client(request))
        else:
            await run_in_threadpool(service.update, deps.store, op, _base_iri(request))
    except ProtocolError as exc:  # malformed or conflicting dataset (400), or not applied (503)
        return error_response(request, exc.status, str(exc))
    except (QueryTimeout, Busy, WorkerDied) as exc:
        return error_response(request, 503, str(exc), headers={"Retry-After": "5"})
    except QueryTooLarge as exc:
        return error_response(request, 413, str(exc))
    finally:
        await run_in_threadpool(deps.cache.invalidate)  # a write to the job database: not on the event loop
    return Response(status_code=204)


@router.get("/sparql", summary="SPARQL 1.1 query (GET)", openapi_extra=_GET_DOC, responses=_RESULTS)
async def sparql_get(request: Request, store: StoreDep, guard: GuardDep, pool: PoolDep,
                     cache: CacheDep, settings: SettingsDep) -> Response:
    """A SPARQL query in `query=`. Without `default-graph-uri`, the default graph is the union of all graphs."""
    return await _dispatch(request, _Deps(store, guard, pool, cache, settings), allow_update=False)


@router.post("/sparql", summary="SPARQL 1.1 query (POST form or direct), or an update", openapi_extra=_POST_DOC,
             responses=_RESULTS)
async def sparql_post(request: Request, store: StoreDep, guard: GuardDep, pool: PoolDep,
                      cache: CacheDep, settings: SettingsDep) -> Response:
    """Form-encoded `query=` (or `update=`, token required), or a direct `application/sparql-query` body
    (or `application/sparql-update`, token required)."""
    return await _dispatch(request, _Deps(store, guard, pool, cache, settings), allow_update=True)


@router.post("/sparql/update", summary="SPARQL 1.1 Update (token required)", status_code=204,
             openapi_extra=_UPDATE_DOC, responses={204: {"description": "applied"}, **responses(400, 401, 415, 503)})
async def sparql_update(request: Request, store: StoreDep, guard: GuardDep, pool: PoolDep,
                        cache: CacheDep, settings: SettingsDep) -> Response:
    """SPARQL Update, applied in one transaction; needs `Authorization: Bearer <token>` when the server has one.
    Edits here bypass the ingest pipeline: task models are not recomputed."""
    return await _dispatch(request, _Deps(store, guard, pool, cache, settings), allow_update=True, only_update=True)
