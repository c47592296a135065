"""Serialise SPARQL results and negotiate their media type.

SELECT/ASK: SPARQL 1.1 Query Results JSON, XML, CSV and TSV; CONSTRUCT/DESCRIBE: Turtle, N-Triples,
RDF/XML, JSON-LD (pyoxigraph's serialisers). Solutions are lists of pyoxigraph terms (None = unbound),
already capped by the guard, so each serialiser is linear in the result size.
"""

from __future__ import annotations

import csv
import io
import json
from collections.abc import Sequence
from xml.sax.saxutils import escape, quoteattr

import pyoxigraph as ox

from ontology.terms import XSD_STRING

RDF_LANG_STRING = "http://www.w3.org/1999/02/22-rdf-syntax-ns#langString"

#: media type -> format key, in order of preference (the first is the default).
TABULAR = {
    "application/sparql-results+json": "json",
    "application/sparql-results+xml": "xml",
    "text/csv": "csv",
    "text/tab-separated-values": "tsv",
    "application/json": "json",
    "application/xml": "xml",
    "text/xml": "xml",
}
BOOLEAN = {k: v for k, v in TABULAR.items() if v in ("json", "xml")}
GRAPH = {
    "text/turtle": "turtle",
    "application/n-triples": "ntriples",
    "application/rdf+xml": "rdfxml",
    "application/ld+json": "jsonld",
    "application/x-turtle": "turtle",
    "text/plain": "ntriples",
    "application/xml": "rdfxml",
    "application/json": "jsonld",
}
_MIME_OF = {"json": "application/sparql-results+json", "xml": "application/sparql-results+xml",
            "csv": "text/csv", "tsv": "text/tab-separated-values", "turtle": "text/turtle",
            "ntriples": "application/n-triples", "rdfxml": "application/rdf+xml", "jsonld": "application/ld+json"}
# `format=` / `output=` values clients such as SPARQLWrapper and YASGUI send
_ALIASES = {"json": "json", "srj": "json", "xml": "xml", "srx": "xml", "csv": "csv", "tsv": "tsv",
            "turtle": "turtle", "ttl": "turtle", "n3": "turtle", "nt": "ntriples", "ntriples": "ntriples",
            "n-triples": "ntriples", "rdfxml": "rdfxml", "rdf": "rdfxml", "rdf+xml": "rdfxml",
            "jsonld": "jsonld", "json-ld": "jsonld"}
_OX_RDF = {"turtle": ox.RdfFormat.TURTLE, "ntriples": ox.RdfFormat.N_TRIPLES,
           "rdfxml": ox.RdfFormat.RDF_XML, "jsonld": ox.RdfFormat.JSON_LD}


def _accept(header: str | None) -> list[tuple[str, float]]:
    out = []
    for i, part in enumerate((header or "").split(",")):
        bits = [b.strip() for b in part.split(";")]
        if not bits[0]:
            continue
        q = 1.0
        for b in bits[1:]:
            k, _, v = b.partition("=")
            if k.strip() == "q":
                try:
                    q = float(v)
                except ValueError:
                    q = 0.0
        out.append((bits[0].lower(), q - i * 1e-6))  # ties: first listed wins
    return sorted(out, key=lambda t: -t[1])


def negotiate(kind: str, accept: str | None, fmt_param: str | None = None) -> tuple[str, str]:
    """(format key, media type) for a result of ``kind`` (select | ask | graph); the default when nothing
    acceptable is offered (a lenient server beats a 406 for researchers' tools)."""
    table = GRAPH if kind == "graph" else (BOOLEAN if kind == "ask" else TABULAR)
    if fmt_param:
        key = _ALIASES.get(fmt_param.lower()) or TABULAR.get(fmt_param.lower()) or GRAPH.get(fmt_param.lower())
        if key in table.values():
            return key, _MIME_OF[key]
    for mime, q in _accept(accept):
        if q <= 0:
            continue
        if mime in table:
            return table[mime], _MIME_OF[table[mime]]
        if mime in ("*/*", "application/*", "text/*"):
            break
    key = next(iter(table.values()))
    return key, _MIME_OF[key]


def _json_term(t: ox.NamedNode | ox.BlankNode | ox.Literal | ox.Triple) -> dict:
    if isinstance(t, ox.NamedNode):
        return {"type": "uri", "value": t.value}
    if isinstance(t, ox.BlankNode):
        return {"type": "bnode", "value": t.value}
    if isinstance(t, ox.Literal):
        d: dict = {"type": "literal", "value": t.value}
        if t.language:
            d["xml:lang"] = t.language
        elif t.datatype.value != XSD_STRING:
            d["datatype"] = t.datatype.value
        return d
    return {"type": "triple", "value": {"subject": _json_term(t.subject), "predicate": _json_term(t.predicate),
                                        "object": _json_term(t.object)}}


def _xml_term(t) -> str:
    if isinstance(t, ox.NamedNode):
        return f"<uri>{escape(t.value)}</uri>"
    if isinstance(t, ox.BlankNode):
        return f"<bnode>{escape(t.value)}</bnode>"
    if isinstance(t, ox.Literal):
        if t.language:
            return f"<literal xml:lang={quoteattr(t.language)}>{escape(t.value)}</literal>"
        if t.datatype.value != XSD_STRING:
            return f"<literal datatype={quoteattr(t.datatype.value)}>{escape(t.value)}</literal>"
        return f"<literal>{escape(t.value)}</literal>"
    return f"<literal>{escape(str(t))}</literal>"


def select_bytes(fmt: str, variables: Sequence[str], rows: Sequence[Sequence[object]]) -> bytes:
    """A SELECT result in ``fmt`` (json | xml | csv | tsv)."""
    if fmt == "json":
        bindings = [{v: _json_term(t) for v, t in zip(variables, row, strict=True) if t is not None} for row in rows]
        return json.dumps({"head": {"vars": list(variables)}, "results": {"bindings": bindings}},
                          ensure_ascii=False).encode()
    if fmt == "xml":
        parts = ['<?xml version="1.0"?>\n<sparql xmlns="http://www.w3.org/2005/sparql-results#"><head>']
        parts += [f"<variable name={quoteattr(v)}/>" for v in variables]
        parts.append("</head><results>")
        for row in rows:
            parts.append("<result>")
            parts += [f"<binding name={quoteattr(v)}>{_xml_term(t)}</binding>"
                      for v, t in zip(variables, row, strict=True) if t is not None]
            parts.append("</result>")
        parts.append("</results></sparql>\n")
        return "".join(parts).encode()
    if fmt == "csv":
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\r\n")
        w.writerow(variables)
        for row in rows:
            w.writerow(["" if t is None else (f"_:{t.value}" if isinstance(t, ox.BlankNode) else
                                              getattr(t, "value", str(t))) for t in row])
        return buf.getvalue().encode()
    if fmt == "tsv":
        lines = ["\t".join(f"?{v}" for v in variables)]
        lines += ["\t".join("" if t is None else str(t) for t in row) for row in rows]
        return ("\n".join(lines) + "\n").encode()
    raise ValueError(f"unknown tabular format {fmt}")


def boolean_bytes(fmt: str, value: bool) -> bytes:
    """An ASK result in ``fmt`` (json | xml)."""
    if fmt == "xml":
        return (f'<?xml version="1.0"?>\n<sparql xmlns="http://www.w3.org/2005/sparql-results#"><head/>'
                f"<boolean>{'true' if value else 'false'}</boolean></sparql>\n").encode()
    return json.dumps({"head": {}, "boolean": value}).encode()


def graph_bytes(fmt: str, triples: Sequence[ox.Triple]) -> bytes:
    """CONSTRUCT/DESCRIBE triples (or a Graph Store graph) in ``fmt``."""
    return ox.serialize(triples, format=_OX_RDF[fmt]) or b""


def rdf_format_of(media_type: str | None) -> ox.RdfFormat | None:
    """The pyoxigraph parser for an RDF request body's media type (Graph Store PUT/POST)."""
    key = GRAPH.get((media_type or "").split(";")[0].strip().lower())
    return _OX_RDF.get(key) if key else None
