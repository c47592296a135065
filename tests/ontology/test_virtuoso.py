"""Virtuoso's quirks against a real Virtuoso: what ``DROP ALL`` may touch, cut results, blank nodes
split across reads, exact doubles in exports."""

from __future__ import annotations

import io

import pytest
from rdflib import BNode, Graph, Literal, URIRef
from rdflib.namespace import XSD

from ontology.backends.profiles import open_remote
from ontology.backends.virtuoso import _NODEID, VirtuosoStore, _NodeIdReader
from ontology.store import StoreError

G = "http://example.org/g"


@pytest.fixture
def vstore(virtuoso_server) -> VirtuosoStore:
    s = open_remote(virtuoso_server.store_url)
    assert isinstance(s, VirtuosoStore)
    s.update("DROP ALL")
    return s


def test_drop_all_keeps_virtuosos_own_graphs(vstore: VirtuosoStore) -> None:
    g = Graph()
    g.add((URIRef("urn:s"), URIRef("urn:p"), Literal("x")))
    vstore.put_graphs({G: g})
    vstore.put_graph(None, g)
    vstore.update("DROP ALL")
    assert vstore.graphs() == [] and len(vstore.get_graph(None)) == 0
    own = vstore.query("ASK { GRAPH <http://www.openlinksw.com/schemas/virtrdf#> { ?s ?p ?o } }", union_default_graph=True)
    assert own.boolean is True  # Virtuoso still has the graph it runs on


def test_exports_keep_every_digit_and_every_row(vstore: VirtuosoStore) -> None:
    g = Graph()
    for k in range(12_000):  # past Debian's ResultSetMaxRows (10,000)
        g.add((URIRef(f"urn:s{k}"), URIRef("urn:v"), Literal(1.2345678901234 + k, datatype=XSD.double)))
    b = BNode()
    g.add((b, URIRef("urn:p"), Literal("blank")))
    vstore.put_graphs({G: g})
    back = vstore.get_graph(G)
    assert len(back) == len(g)
    assert (URIRef("urn:s0"), URIRef("urn:v"), Literal("1.2345678901234", datatype=XSD.double)) in back
    with pytest.raises(StoreError, match="ResultSetMaxRows"):  # a cut answer is refused, never short
        vstore.query(f"SELECT ?s WHERE {{ GRAPH <{G}> {{ ?s ?p ?o }} }}", union_default_graph=True)


def test_node_id_labels_are_renamed_across_chunk_boundaries() -> None:
    body = b'[' + b", ".join(b'{ ' + _NODEID + b"b%d\" }" % k for k in range(50)) + b']'
    for size in (1, 7, len(_NODEID) - 1, 4096):
        r = _NodeIdReader(io.BytesIO(body))
        out = b""
        while chunk := r.read(size):
            out += chunk
        assert b"nodeID://" not in out and out.count(b'"value": "b') == 50, size
