"""The graph store resource's service: the SPARQL 1.1 Graph Store Protocol's operations (read,
replace, merge, delete, create) over the store interface, with the status each one answers.

A target graph is a named graph's IRI, or None for the store's own default graph. Each write is one
store update (``Store.put_graph``, ``merge_graph``, ``delete_graph``), so one transaction on a
``transaction_aware`` store.
"""

from __future__ import annotations

import uuid

import pyoxigraph as ox
from rdflib import Graph

from ontology import vocab
from ontology.store import Store, StoreError
from ontology.terms import triples_to_ox


def exists(store: Store, graph: str | None) -> bool:
    """Whether the target graph is there (the default graph always is)."""
    return True if graph is None else store.has_graph(graph)


def read(store: Store, graph: str | None) -> list[ox.Triple] | None:
    """The target graph's triples (for the serialisers), or None when there is no such graph.

    A store that is not ``default_graph_aware`` has an empty default graph.
    """
    if not exists(store, graph):
        return None
    if graph is None and not store.default_graph_aware:
        return []
    return triples_to_ox(store.get_graph(graph))


def write(store: Store, graph: str | None, mode: str, data: Graph) -> int:
    """Apply a Graph Store write and return its status: 201 created, 204 done, 404 nothing to delete.

    ``mode`` is ``put`` (replace the graph with ``data``), ``post`` (merge ``data`` into it, its blank
    nodes new) or ``delete``. A PUT or POST creates a missing named graph, even with no triples
    (kept by ``graph_aware`` stores). Raises StoreError, and StoreError for the default graph of a
    store that has none of its own.
    """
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


def create(store: Store, data: Graph) -> str:
    """A new named graph holding ``data`` (the Graph Store Protocol's POST to the store); its IRI."""
    graph = new_graph_iri()
    write(store, graph, "post", data)
    return graph
