"""A graph written straight to N-Triples text, without rdflib terms or an rdflib ``Graph``.

A writer that builds a graph only to send it to the store (a demonstration's named graph) spends
most of that on rdflib: a ``Literal`` per value, a ``Graph.add`` per triple, then the serialiser
walking it all again. :class:`TripleLines` writes each triple's line at once; :class:`NTriples` is
the text with its triple count, which ``Store.put_graphs`` takes in place of a ``Graph``
(:func:`ontology.store.as_graph` turns it into one for a backend that needs the triples).

The text is what rdflib's N-Triples serialiser writes for the same terms: IRIs as ``<iri>`` (the
same characters refused), literals quoted with the same escapes, ``xsd:double`` as Python's
``repr`` of the float and ``xsd:integer`` as ``str`` of the int (rdflib's lexical forms).

>>> t = TripleLines()
>>> t.add(("https://ex.org/s", "https://ex.org/p", double(1.5)))
>>> t.add(("https://ex.org/s", "https://ex.org/q", string('say "hi"')))
>>> nt = t.done()
>>> len(nt), nt.text.splitlines()[1]
(2, '<https://ex.org/s> <https://ex.org/q> "say \\\\"hi\\\\""^^<http://www.w3.org/2001/XMLSchema#string> .')
>>> sorted(str(o) for o in nt.graph().objects())
['1.5', 'say "hi"']
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from rdflib import Graph
from rdflib.plugins.stores.memory import SimpleMemory

XSD = "http://www.w3.org/2001/XMLSchema#"
XSD_STRING, XSD_DOUBLE, XSD_INTEGER, XSD_DATETIME = (f"{XSD}{t}" for t in ("string", "double", "integer", "dateTime"))

# the characters rdflib refuses in an IRI it serialises (rdflib.term._invalid_uri_chars)
_INVALID_IRI = re.compile(r'[<>" {}|\\^`]')


class Lit(str):
    """A literal as N-Triples writes it (``"lexical"^^<datatype>``), ready to be an object."""

    __slots__ = ()


def typed(lexical: str, datatype: str) -> Lit:
    """The literal ``lexical`` of ``datatype``, escaped as rdflib's N-Triples serialiser does.

    >>> typed("a\\nb", XSD_STRING)
    '"a\\\\nb"^^<http://www.w3.org/2001/XMLSchema#string>'
    """
    text = lexical.replace("\\", "\\\\").replace("\n", "\\n").replace('"', '\\"').replace("\r", "\\r")
    return Lit(f'"{text}"^^<{datatype}>')


def string(v: str) -> Lit:
    """An ``xsd:string`` literal."""
    return typed(v, XSD_STRING)


def double(v: float) -> Lit:
    """An ``xsd:double`` literal (lexical form ``repr(float(v))``, as rdflib writes it).

    >>> double(2)
    '"2.0"^^<http://www.w3.org/2001/XMLSchema#double>'
    """
    return Lit(f'"{float(v)!r}"^^<{XSD_DOUBLE}>')


def integer(v: int) -> Lit:
    """An ``xsd:integer`` literal."""
    return Lit(f'"{int(v)}"^^<{XSD_INTEGER}>')


def iri(value: str) -> str:
    """``<value>``, or ValueError for an IRI rdflib would not serialise either.

    >>> iri("https://ex.org/a b")
    Traceback (most recent call last):
    ...
    ValueError: "https://ex.org/a b" does not look like a valid URI: it cannot be written as N-Triples
    """
    if _INVALID_IRI.search(value):
        raise ValueError(f'"{value}" does not look like a valid URI: it cannot be written as N-Triples')
    return f"<{value}>"


@dataclass(frozen=True)
class NTriples:
    """A graph as N-Triples text: one triple a line, each ending in ``" .\\n"``.

    Attributes
    ----------
    text : str
        The lines.
    count : int
        How many triples (``len()``, as of a ``Graph``).
    """

    text: str
    count: int

    def __len__(self) -> int:
        return self.count

    def graph(self) -> Graph:
        """The triples as an rdflib ``Graph`` (context-free ``SimpleMemory``). O(text)."""
        g = Graph(store=SimpleMemory())
        if self.text:
            g.parse(data=self.text, format="nt")
        return g


class TripleLines:
    """Writes triples to N-Triples lines as they come: subject and predicate are IRIs (``str``,
    ``URIRef`` included), the object an IRI or a :class:`Lit`. O(1) per triple."""

    def __init__(self) -> None:
        self._lines: list[str] = []

    def add(self, triple: tuple[str, str, str]) -> None:
        """Write one triple (ValueError for an IRI that cannot be written)."""
        s, p, o = triple
        self._lines.append(f"{iri(s)} {iri(p)} {o if isinstance(o, Lit) else iri(o)} .\n")

    def done(self) -> NTriples:
        """The lines written so far, each once (a graph is a set: a triple added twice is one)."""
        lines = dict.fromkeys(self._lines)
        return NTriples("".join(lines), len(lines))
