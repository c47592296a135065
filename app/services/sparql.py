"""Evaluate one researcher query against the store and serialise it, under a :class:`Deadline`.

Dataset semantics of the endpoint: with ``default-graph-uri`` / ``named-graph-uri`` the dataset is
exactly those graphs (a missing side is empty); with neither, the query's own FROM / FROM NAMED apply,
and without those the default graph is the union of every graph in the store (the store's own
default graph is empty: data lives in named graphs) while GRAPH ranges over all named graphs.
"""

from __future__ import annotations

from collections.abc import Iterable

import pyoxigraph as ox

from app.sparql.guards import Deadline
from app.sparql.protocol import Operation
from app.sparql.results import boolean_bytes, graph_bytes, negotiate, select_bytes
from app.sparql.using import top_level_words
from ontology.backends.oxigraph import OxigraphStore, to_ox
from ontology.store import QuerySyntaxError, Store, StoreError

_CHECK_EVERY = 256


def _dataset_kwargs(op: Operation) -> dict[str, object]:
    if op.default_graphs is None and op.named_graphs is None:
        return {}
    return {"default_graph": [ox.NamedNode(g) for g in op.default_graphs or []],
            "named_graphs": [ox.NamedNode(g) for g in op.named_graphs or []]}


def _drain(items: Iterable, deadline: Deadline) -> list:
    """The items, stopping at the deadline or the cap (raising). pyoxigraph results must be dropped on
    the thread that made them: see :func:`evaluate`."""
    out: list = []
    for i, item in enumerate(items):
        out.append(item)
        if i % _CHECK_EVERY == 0 or len(out) > deadline.max_rows:
            deadline.check(len(out))
    deadline.check(len(out))
    return out


def _native(store: OxigraphStore, op: Operation, base_iri: str | None):
    kw = _dataset_kwargs(op)
    if not kw and not _declares_from(op.text):
        kw["use_default_graph_as_union"] = True  # it would override FROM, so only without one
    try:
        return store.native.query(op.text, base_iri=base_iri, **kw)
    except SyntaxError as exc:
        raise QuerySyntaxError(str(exc)) from exc
    except OSError as exc:
        raise StoreError(str(exc)) from exc


def _declares_from(text: str) -> bool:
    return any(w == "FROM" for _, w in top_level_words(text))


def evaluate(store: Store, op: Operation, deadline: Deadline, accept: str | None,
             fmt_param: str | None = None, base_iri: str | None = None) -> tuple[bytes, str]:
    """(body, media type) of ``op`` (a query) on ``store``; raises QuerySyntaxError, StoreError,
    QueryTimeout, QueryTooLarge. Cost: the query's, plus linear serialisation of at most max_rows rows."""
    if isinstance(store, OxigraphStore):
        res = _native(store, op, base_iri)
        error: Exception | None = None
        try:
            return _serialise_native(res, deadline, accept, fmt_param)
        except Exception as exc:  # noqa: BLE001 - re-raised below
            error = exc
            error.__traceback__ = None  # the traceback's frames would keep ``res`` alive
        del res  # pyoxigraph results must be dropped on the thread that made them
        raise error
    return _evaluate_generic(store, op, deadline, accept, fmt_param)


def _serialise_native(res, deadline: Deadline, accept: str | None, fmt_param: str | None) -> tuple[bytes, str]:
    if isinstance(res, ox.QueryBoolean):
        fmt, mime = negotiate("ask", accept, fmt_param)
        return boolean_bytes(fmt, bool(res)), mime
    if isinstance(res, ox.QuerySolutions):
        variables = [v.value for v in res.variables]
        rows = _drain(res, deadline)
        rows = [tuple(sol[v] for v in variables) for sol in rows]
        fmt, mime = negotiate("select", accept, fmt_param)
        return select_bytes(fmt, variables, rows), mime
    triples = _drain(res, deadline)
    fmt, mime = negotiate("graph", accept, fmt_param)
    return graph_bytes(fmt, triples), mime


def _evaluate_generic(store: Store, op: Operation, deadline: Deadline, accept: str | None,
                      fmt_param: str | None) -> tuple[bytes, str]:
    """Another backend (remote SPARQL): through the Store interface, converted to pyoxigraph terms."""
    kw: dict[str, object] = {}
    if op.default_graphs is not None or op.named_graphs is not None:
        kw = {"default_graph": op.default_graphs or [], "named_graphs": op.named_graphs or []}
    elif not _declares_from(op.text):
        kw = {"union_default_graph": True}
    result = store.query(op.text, **kw)
    deadline.check(len(result.rows) if result.kind == "select" else len(result.graph or ()))
    if result.kind == "ask":
        fmt, mime = negotiate("ask", accept, fmt_param)
        return boolean_bytes(fmt, bool(result.boolean)), mime
    if result.kind == "select":
        fmt, mime = negotiate("select", accept, fmt_param)
        rows = [tuple(to_ox(r[v]) if v in r else None for v in result.vars) for r in result.rows]
        return select_bytes(fmt, result.vars, rows), mime
    fmt, mime = negotiate("graph", accept, fmt_param)
    triples = [ox.Triple(to_ox(s), to_ox(p), to_ox(o)) for s, p, o in result.graph or ()]
    return graph_bytes(fmt, triples), mime
