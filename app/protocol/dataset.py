"""The SPARQL 1.1 Protocol's RDF dataset: ``default-graph-uri`` / ``named-graph-uri`` for a query,
``using-graph-uri`` / ``using-named-graph-uri`` for an update.

A query: with dataset parameters the dataset is exactly those graphs (a missing side is empty);
with neither, the query's own FROM / FROM NAMED apply, and without those the default graph is the
union of every graph in the store (data lives in named graphs) while GRAPH ranges over all named
graphs (:func:`query_dataset`).

An update: the store takes no dataset for updates, so the protocol dataset becomes ``USING`` /
``USING NAMED`` clauses in front of the ``WHERE`` of every DELETE/INSERT operation (SPARQL 1.1
Protocol 2.2.3: the same meaning). The IRIs were validated as IRIs by the protocol parser and are
written as IRIREFs, so nothing but an IRI can enter the text. An update that already has USING or
WITH conflicts with the parameters: 400, as the protocol requires. Both read the text with the one
SPARQL scanner, ``ontology.sparql_text``.
"""

from __future__ import annotations

from app.protocol.request import Operation, ProtocolError
from ontology.sparql_text import iri, tokens, top_level_words


def declares_from(text: str) -> bool:
    """Whether a query names its own dataset (a top-level ``FROM`` or ``FROM NAMED``).

    False for text the scanner cannot read (an unterminated string): the store then reports the
    syntax error. O(len(text)).

    >>> declares_from("SELECT * FROM <urn:g> { ?s ?p ?o }"), declares_from("SELECT * { ?s <urn:FROM> ?o }")
    (True, False)
    """
    try:
        return any(w == "FROM" for _, w in top_level_words(text))
    except ValueError:
        return False


def query_dataset(op: Operation) -> dict[str, object]:
    """The ``Store.stream`` dataset arguments for a query operation (the rule in the module docstring)."""
    if op.default_graphs is not None or op.named_graphs is not None:
        return {"default_graph": op.default_graphs or [], "named_graphs": op.named_graphs or []}
    if declares_from(op.text):
        return {}  # the union would override FROM, so only without one
    return {"union_default_graph": True}


def apply_using(update: str, using: list[str] | None, using_named: list[str] | None) -> str:
    """The update with the protocol dataset inserted; unchanged when both lists are empty.

    Raises :class:`ProtocolError` (400) when the update has its own USING or WITH. Text the scanner
    cannot read is returned unchanged, for the store to report. O(len(update)).

    >>> apply_using("DELETE { ?s ?p ?o } WHERE { ?s ?p ?o }", ["urn:g"], None)
    'DELETE { ?s ?p ?o } USING <urn:g> WHERE { ?s ?p ?o }'
    """
    if not using and not using_named:
        return update
    try:
        top = [t for t in tokens(update) if t.depth == 0]
    except ValueError:
        return update
    if any(t.text in ("USING", "WITH") for t in top):
        raise ProtocolError(400, "the update has USING or WITH clauses: do not also send using-graph-uri / using-named-graph-uri")
    clause = " ".join([f"USING {iri(g)}" for g in using or []] + [f"USING NAMED {iri(g)}" for g in using_named or []])
    out, last = [], 0
    prev = ""
    for t in top:
        # DELETE WHERE { } (DELETE right before WHERE, no template between) takes no USING
        if t.text == "WHERE" and prev != "DELETE":
            out.append(update[last:t.pos])
            out.append(clause + " ")
            last = t.pos
        prev = t.text
    out.append(update[last:])
    return "".join(out)
