"""The N-Triples line writer writes what rdflib's serialiser writes for the same terms."""

from __future__ import annotations

import pyoxigraph as ox
import pytest
from rdflib import Graph, Literal, URIRef
from rdflib.namespace import XSD

from ontology import ntriples as nt

S, P = "https://ex.org/s#x", "https://ex.org/p"
TRICKY = ['plain', 'say "hi"', "back\\slash", "two\nlines", "cr\rhere", "tab\there", "ünïcødé ✓", "", '{"a": [1, 2]}']


def _rdflib_line(o: Literal | URIRef) -> str:
    g = Graph()
    g.add((URIRef(S), URIRef(P), o))
    return g.serialize(format="nt", encoding="utf-8").decode()


@pytest.mark.parametrize("text", TRICKY)
def test_string_literals_as_rdflib_writes_them(text: str) -> None:
    lines = nt.TripleLines()
    lines.add((S, P, nt.string(text)))
    out = lines.done()
    assert out.text == _rdflib_line(Literal(text, datatype=XSD.string))
    (quad,) = ox.parse(out.text.encode(), format=ox.RdfFormat.N_TRIPLES)  # a strict parser reads it back
    assert quad.object.value == text


@pytest.mark.parametrize("value", [0.0, -0.0, 1.5, 1e-7, 1e20, 0.1 + 0.2, 3.0, float("inf")])
def test_numbers_as_rdflib_writes_them(value: float) -> None:
    lines = nt.TripleLines()
    lines.add((S, P, nt.double(value)))
    lines.add((S, P, nt.integer(int(value) if abs(value) < 1e30 else 7)))
    got = sorted(lines.done().text.splitlines(keepends=True))
    want = sorted([_rdflib_line(Literal(float(value), datatype=XSD.double)),
                   _rdflib_line(Literal(int(value) if abs(value) < 1e30 else 7, datatype=XSD.integer))])
    assert got == want


def test_iri_objects_duplicates_and_bad_iris() -> None:
    lines = nt.TripleLines()
    lines.add((S, P, "https://ex.org/o"))
    lines.add((S, P, "https://ex.org/o"))  # a graph is a set
    out = lines.done()
    assert len(out) == 1 and out.text == _rdflib_line(URIRef("https://ex.org/o"))
    assert len(out.graph()) == 1
    with pytest.raises(ValueError, match="valid URI"):
        lines.add((S, P, "https://ex.org/a b"))
