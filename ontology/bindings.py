"""Bind query parameters by injecting a one-row ``VALUES`` block (for stores without native binding).

``bind_values(sparql, {"motion": Literal("hold")})`` returns the query with
``VALUES (?motion) { ("hold") }`` inserted as the *first* element of the query's WHERE group.

Why that is binding: the WHERE group is evaluated as the join of its elements, left to right, and its
FILTERs apply to the whole group (SPARQL 1.1 §18.2.2). With the one-row VALUES first, every triple
pattern, OPTIONAL, MINUS, FILTER and nested group of the query sees ``?motion`` already equal to the
term, so the solutions are exactly those of the query with the term in place of the variable, and the
variable keeps its value in the results (as pyoxigraph's substitutions do). Subqueries, which do not
see outer variables, are not bound; nor are pyoxigraph's.

Why it is safe: values are RDF terms (rdflib), never text. IRIs are checked against the IRIREF
production (no ``<>"{}|^`\\``, spaces or controls) and written as ``<iri>``; literals are written
with every quote, backslash and line break escaped, language tags and datatype IRIs checked; variable
names must be plain SPARQL VARNAMEs. So a bound literal such as ``hold" } ; DROP ALL ; #`` stays one
string literal. Blank nodes cannot be bound (SPARQL forbids them in VALUES). The scanner and the term
writers are those of ``ontology.sparql_text``.
"""

from __future__ import annotations

import re
from collections.abc import Mapping

from rdflib.term import Identifier

from ontology.sparql_text import term, where_brace

_VARNAME = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")


def bind_values(sparql: str, bindings: Mapping[str, Identifier] | None) -> str:
    """``sparql`` with ``bindings`` injected as a one-row VALUES block at the start of its WHERE group.

    Parameters
    ----------
    sparql : str
        A SELECT, ASK, CONSTRUCT (long form) or DESCRIBE query with a WHERE group.
    bindings : Mapping[str, Identifier] or None
        Variable name (without ``?``) to the RDF term it is bound to; nothing to do when empty.

    Returns
    -------
    str
        The query text with ``VALUES (?a ?b) { (<term a> <term b>) }`` just inside the WHERE group's
        ``{`` (found by :func:`ontology.sparql_text.where_brace`).

    Raises
    ------
    ValueError
        A bad variable name or term, or a query without a WHERE group to bind in.

    Notes
    -----
    O(len(sparql) + size of the terms): one scan to find the group, one copy.

    Examples
    --------
    >>> from rdflib import Literal
    >>> bind_values("SELECT ?p WHERE { ?p <urn:motion> ?m }", {"m": Literal("hold")})
    'SELECT ?p WHERE { VALUES (?m) { ("hold") }  ?p <urn:motion> ?m }'
    """
    if not bindings:
        return sparql
    names = list(bindings)
    for name in names:
        if not _VARNAME.match(name):
            raise ValueError(f"bad variable name {name!r}")
    block = "VALUES (" + " ".join("?" + n for n in names) + ") { (" + " ".join(term(bindings[n]) for n in names) + ") }"
    pos = where_brace(sparql)
    if pos < 0:
        raise ValueError("the query has no WHERE group to bind parameters in")
    return sparql[: pos + 1] + " " + block + " " + sparql[pos + 1:]
