"""The TBox in the store: graph ``data:tbox`` holds the TBox, its SOMA/DUL alignment and HermiT's
inferred hierarchy, written once per TBox version, atomically, through the store interface.

What goes in is :func:`ontology.reasoning.tbox_graph` (``taskkb.ttl`` + ``alignment.ttl`` +
``inferred/hierarchy.ttl``) plus one marker triple, ``<data:tbox> owl:versionInfo "tbox-sha256:<h>"``,
where ``h`` hashes the three files. :func:`ensure_tbox` asks the store for the marker (one ASK) and
rewrites the graph (one ``put_graphs``, so one transaction on a ``transaction_aware`` store, one
SPARQL Update request on a remote one) only when it is missing or differs. With the hierarchy in
the store, class questions need no reasoner: ``?x a/rdfs:subClassOf* dul:Action``.
"""

from __future__ import annotations

import hashlib

from rdflib import Graph, Literal, URIRef
from rdflib.namespace import OWL

from ontology.reasoning import ALIGNMENT_FILE, INFERRED_FILE, TBOX_FILE, tbox_graph
from ontology.store import Store
from ontology.vocab import TBOX_GRAPH

__all__ = ["tbox_version", "tbox_content", "ensure_tbox"]

_ASK = "ASK { GRAPH ?g { ?g <http://www.w3.org/2002/07/owl#versionInfo> ?v } }"


def tbox_version() -> str:
    """``tbox-sha256:<hex>`` over the bytes of the TBox, the alignment and the inferred hierarchy.

    Returns
    -------
    str
        Changes whenever any of the three files does.

    Examples
    --------
    >>> tbox_version().startswith("tbox-sha256:") and len(tbox_version()) == 12 + 64
    True
    """
    h = hashlib.sha256()
    for f in (TBOX_FILE, ALIGNMENT_FILE, INFERRED_FILE):
        h.update(f.read_bytes() if f.exists() else b"")
    return "tbox-sha256:" + h.hexdigest()


def tbox_content() -> Graph:
    """What graph ``data:tbox`` holds: TBox + alignment + inferred hierarchy + the version marker.

    Returns
    -------
    rdflib.Graph
        A new graph on each call; O(size of the three files).
    """
    g = tbox_graph()
    g.add((URIRef(TBOX_GRAPH), OWL.versionInfo, Literal(tbox_version())))
    return g


def ensure_tbox(store: Store) -> bool:
    """Write graph ``data:tbox`` unless the store already holds this TBox version.

    Parameters
    ----------
    store : Store
        Any backend (only the store interface is used).

    Returns
    -------
    bool
        True when the graph was (re)written, False when it was already current.

    Raises
    ------
    StoreError
        When the store cannot be read or written; nothing is half-written (one ``put_graphs``).

    Notes
    -----
    One ASK with the graph and version bound, then, when needed, one atomic replace of the graph
    (a few thousand triples). Two processes starting at once both write the same content.

    Examples
    --------
    >>> from ontology.store import open_store
    >>> s = open_store("memory")
    >>> ensure_tbox(s), ensure_tbox(s)
    (True, False)
    """
    current = store.query(_ASK, {"g": URIRef(TBOX_GRAPH), "v": Literal(tbox_version())})
    if current.boolean:
        return False
    store.put_graphs({TBOX_GRAPH: tbox_content()})
    return True
