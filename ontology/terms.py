"""RDF terms both ways between rdflib (the store interface's terms) and pyoxigraph (the wire terms).

The store interface speaks rdflib (``QueryResult`` rows, ``Graph``); streamed results
(:class:`ontology.store.ResultStream`) and the result serialisers speak pyoxigraph terms, which both
backends produce without conversion (the embedded store natively, the remote store by parsing the
server's response with pyoxigraph). This module is backend-neutral: app code converts with it
without importing a backend.
"""

from __future__ import annotations

from collections.abc import Iterable

import pyoxigraph as ox
from rdflib import BNode, Graph, Literal, URIRef
from rdflib.term import Identifier, Node

XSD_STRING = "http://www.w3.org/2001/XMLSchema#string"

#: A term of a streamed result: what a solution binds or a triple holds.
OxTerm = ox.NamedNode | ox.BlankNode | ox.Literal | ox.Triple


def to_ox(term: Identifier) -> ox.NamedNode | ox.BlankNode | ox.Literal:
    """The pyoxigraph term for an rdflib IRI, blank node or literal.

    >>> to_ox(Literal("hold", lang="en"))
    <Literal value=hold language=en>
    """
    if isinstance(term, URIRef):
        return ox.NamedNode(str(term))
    if isinstance(term, BNode):
        return ox.BlankNode(str(term))
    if isinstance(term, Literal):
        if term.language:
            return ox.Literal(str(term), language=term.language)
        if term.datatype:
            return ox.Literal(str(term), datatype=ox.NamedNode(str(term.datatype)))
        return ox.Literal(str(term))
    raise TypeError(f"cannot bind {term!r}")


def from_ox(term: object) -> Node:
    """The rdflib term for a pyoxigraph IRI, blank node or literal (``xsd:string`` becomes a plain literal).

    >>> from_ox(ox.Literal("2", datatype=ox.NamedNode("http://www.w3.org/2001/XMLSchema#integer"))).toPython()
    2
    """
    if isinstance(term, ox.NamedNode):
        return URIRef(term.value)
    if isinstance(term, ox.BlankNode):
        return BNode(term.value)
    if isinstance(term, ox.Literal):
        if term.language:
            return Literal(term.value, lang=term.language)
        dt = term.datatype.value
        if dt == XSD_STRING:
            return Literal(term.value)
        return Literal(term.value, datatype=URIRef(dt))
    raise TypeError(f"unsupported term {term!r}")


def triples_to_ox(graph: Iterable[tuple[Node, Node, Node]]) -> list[ox.Triple]:
    """The triples of an rdflib graph as pyoxigraph triples (for the serialisers)."""
    return [ox.Triple(to_ox(s), to_ox(p), to_ox(o)) for s, p, o in graph]  # type: ignore[arg-type]


def graph_of(triples: Iterable[ox.Triple]) -> Graph:
    """An rdflib graph holding pyoxigraph triples."""
    g = Graph()
    for t in triples:
        g.add((from_ox(t.subject), from_ox(t.predicate), from_ox(t.object)))
    return g
