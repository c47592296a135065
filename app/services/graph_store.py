"""The graph store resource's service: the SPARQL 1.1 Graph Store Protocol's operations (read,
replace, merge, delete, create) over the store interface, with the status each one answers.

A target graph is a named graph's IRI, or None for the store's own default graph. Each write is one
store update (``Store.put_graph``, ``merge_graph``, ``delete_graph``), so one transaction on a
``transaction_aware`` store. The store's errors leave as the Protocol's answers
(:class:`ProtocolError`): data the store refuses 400, a store that did not answer 503.
"""

from __future__ import annotations

import uuid
from collections.abc import Iterable

import pyoxigraph as ox
from rdflib import Graph

from app.protocol.request import ProtocolError
from app.protocol.results import rdf_format_of
from ontology import vocab
from ontology.ids import check_path
from ontology.shapes import validate
from ontology.store import QuerySyntaxError, Store, StoreError
from ontology.terms import graph_of, triples_to_ox

_REPORT_CHARS = 20_000  # a report this long already names far more violations than anyone reads
UNSUPPORTED = ("use text/turtle, application/n-triples, application/rdf+xml or application/ld+json"
               " (and multipart/form-data of those for POST)")


def direct_graph(path: str) -> str:
    """The graph a direct URL ``/rdf-graphs/<path>`` names: ``<BASE><path>``; ProtocolError 400 unless
    each part of ``path`` is a valid name (``ontology.ids``: no ``.``, ``..``, ``-``)."""
    try:
        check_path(path, "graph path")
    except ValueError as exc:
        raise ProtocolError(400, str(exc)) from None
    return vocab.BASE + path


def parse(parts: Iterable[tuple[str | None, bytes]], base_iri: str) -> Graph:
    """The triples of RDF documents given as (media type, body), merged; relative IRIs against ``base_iri``.

    Raises ProtocolError: 415 for a media type that is not RDF, 400 for a body that does not parse.
    Linear in the bodies' size.
    """
    data = Graph()
    for media_type, body in parts:
        fmt = rdf_format_of(media_type)
        if fmt is None:
            raise ProtocolError(415, f"unsupported RDF media type {media_type!r}: {UNSUPPORTED}")
        try:
            data += graph_of(q.triple for q in ox.parse(body, format=fmt, base_iri=base_iri, without_named_graphs=True))
        except (SyntaxError, ValueError) as exc:
            raise ProtocolError(400, f"the body does not parse as {fmt}: {exc}") from exc
    return data


def exists(store: Store, graph: str | None) -> bool:
    """Whether the target graph is there (the default graph always is)."""
    return True if graph is None else store.has_graph(graph)


def read(store: Store, graph: str | None) -> list[ox.Triple] | None:
    """The target graph's triples (for the serialisers), or None when there is no such graph.

    A store that is not ``default_graph_aware`` has an empty default graph. Raises ProtocolError
    (503) when the store did not answer.
    """
    try:
        if not exists(store, graph):
            return None
        if graph is None and not store.default_graph_aware:
            return []
        return triples_to_ox(store.get_graph(graph))
    except StoreError as exc:
        raise ProtocolError(503, f"the store did not answer: {exc}") from exc


def shaped(graph: str | None) -> bool:
    """Whether writes into ``graph`` must conform to the shapes: a demonstration or task graph."""
    return graph is not None and graph.startswith((vocab.demo_graph(""), vocab.task_graph("")))


def check_shapes(store: Store, graph: str | None, mode: str, data: Graph) -> None:
    """Refuse (ProtocolError 422, with the SHACL report) a PUT or POST that would leave a demonstration
    or task graph violating ``ontology/shapes.ttl``; other graphs and deletes pass unchecked.

    A PUT is checked as sent, a POST as merged with what the graph holds. Cost: pyshacl over the
    resulting graph (about a second for a task graph).
    """
    if mode not in ("put", "post") or not shaped(graph):
        return
    result = data if mode == "put" else store.get_graph(graph) + data
    v = validate(result)
    if not v.conforms:
        report = v.report if len(v.report) <= _REPORT_CHARS else v.report[:_REPORT_CHARS] + "\n[report cut]"
        raise ProtocolError(422, f"the data for <{graph}> violates the shapes of ontology/shapes.ttl "
                                 f"({v.violations} focus node(s)); nothing was written. SHACL report:\n{report}")


def write(store: Store, graph: str | None, mode: str, data: Graph) -> int:
    """Apply a Graph Store write and return its status: 201 created, 204 done, 404 nothing to delete.

    ``mode`` is ``put`` (replace the graph with ``data``), ``post`` (merge ``data`` into it, its blank
    nodes new) or ``delete``. A PUT or POST creates a missing named graph, even with no triples
    (kept by ``graph_aware`` stores). Raises ProtocolError: 422 when a demonstration or task graph
    would violate the shapes (:func:`check_shapes`), 400 when the store refuses the data, 503 when it
    did not apply the write (or has no default graph of its own to write).
    """
    try:
        check_shapes(store, graph, mode, data)
        return _write(store, graph, mode, data)
    except QuerySyntaxError as exc:
        raise ProtocolError(400, f"the store refused the data: {exc}") from exc
    except StoreError as exc:
        raise ProtocolError(503, f"the store did not apply the write: {exc}") from exc


def _write(store: Store, graph: str | None, mode: str, data: Graph) -> int:
    existed = exists(store, graph)
    if graph is None and not store.default_graph_aware:
        raise StoreError("this store has no default graph of its own to write")
    if mode == "delete":
        if not existed:
            return 404
        store.delete_graph(graph)
        return 204
    if mode == "put":
        store.put_graph(graph, data)
    elif mode == "post":
        store.merge_graph(graph, data)
    else:
        raise ValueError(f"unknown Graph Store write {mode!r}")
    if graph is not None and not existed and not len(data):
        store.create_graph(graph)  # an empty PUT / POST still creates the graph
    return 204 if existed else 201


def new_graph_iri() -> str:
    """A fresh graph IRI of this deployment, for a POST to the graph store itself."""
    return f"{vocab.BASE}graphs/{uuid.uuid4().hex}"
