"""The sparql resource's service: evaluate a researcher's query (serialised, under a
:class:`Deadline`) and apply a researcher's update, through the store interface only.

The same on every backend: the store streams the result (``Store.stream``) and this module drains
it, checking the deadline and the row cap as it goes, on the worker thread that made it.
The dataset rule is the Protocol's (``app.protocol.dataset``). The store's errors leave as the
Protocol's answers (:class:`ProtocolError`): a malformed operation 400, a store that did not answer 503.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import TypeVar

from app.protocol.dataset import apply_using, query_dataset
from app.protocol.guards import Deadline
from app.protocol.request import Operation, ProtocolError
from app.protocol.results import boolean_bytes, graph_bytes, negotiate, select_bytes
from ontology.store import QuerySyntaxError, Store, StoreError
from queries import loader

_CHECK_EVERY = 256
T = TypeVar("T")


def drain(items: Iterable[T], deadline: Deadline) -> list[T]:
    """The items, read until the end, the deadline or the cap (both raise: QueryTimeout, QueryTooLarge).

    The deadline is checked every ``_CHECK_EVERY`` items and as soon as the cap is passed, so a
    query stops within one check interval of its deadline once it yields solutions. Linear in the
    items read.
    """
    out: list[T] = []
    for i, item in enumerate(items):
        out.append(item)
        if i % _CHECK_EVERY == 0 or len(out) > deadline.max_rows:
            deadline.check(len(out))
    deadline.check(len(out))
    return out


def evaluate(store: Store, op: Operation, deadline: Deadline, accept: str | None,
             fmt_param: str | None = None, base_iri: str | None = None) -> tuple[bytes, str]:
    """(body, media type) of ``op`` (a query) on ``store``, in the format negotiated from ``accept``
    (or ``fmt_param``, the ``format=`` parameter).

    Raises ProtocolError (400 malformed, 503 the store did not answer), QueryTimeout, QueryTooLarge.
    Runs on one thread from start to end (the guard's worker): the streamed result is made, drained
    and dropped there. Cost: the query's, plus linear serialisation of at most ``deadline.max_rows`` rows.
    """
    try:
        return _evaluate(store, op, deadline, accept, fmt_param, base_iri)
    except QuerySyntaxError as exc:
        raise ProtocolError(400, f"malformed query: {exc}") from exc
    except StoreError as exc:
        raise ProtocolError(503, f"the store did not answer: {exc}") from exc


def _evaluate(store: Store, op: Operation, deadline: Deadline, accept: str | None, fmt_param: str | None,
              base_iri: str | None) -> tuple[bytes, str]:
    with store.stream(op.text, base_iri=base_iri, **query_dataset(op)) as res:  # type: ignore[arg-type]
        if res.kind == "ask":
            fmt, mime = negotiate("ask", accept, fmt_param)
            return boolean_bytes(fmt, bool(res.boolean)), mime
        items = drain(res, deadline)
    if res.kind == "select":
        fmt, mime = negotiate("select", accept, fmt_param)
        return select_bytes(fmt, res.variables, items), mime  # type: ignore[arg-type]
    fmt, mime = negotiate("graph", accept, fmt_param)
    return graph_bytes(fmt, items), mime  # type: ignore[arg-type]


def update(store: Store, op: Operation, base_iri: str | None = None) -> None:
    """Apply ``op`` (an update) with its Protocol dataset as USING clauses, in one store update.

    Raises ProtocolError: 400 when the update is malformed or has its own USING / WITH, 503 when the
    store did not apply it.
    """
    try:
        store.update(apply_using(op.text, op.default_graphs, op.named_graphs), base_iri=base_iri)
    except QuerySyntaxError as exc:
        raise ProtocolError(400, f"malformed update: {exc}") from exc
    except StoreError as exc:
        raise ProtocolError(503, f"the store did not apply the update: {exc}") from exc


def cookbook_examples() -> list[dict[str, str]]:
    """The query cookbook (``queries/cookbook``, ``docs/queries.md``) as the SPARQL console's examples:
    name, what it asks (and where from), and the query text, whole (its own PREFIX lines)."""
    return [{"name": r.title, "about": f"{r.question} ({r.source})" if r.source else r.question, "query": r.text,
             "id": r.id, "group": "cookbook"} for r in loader.cookbook()]
