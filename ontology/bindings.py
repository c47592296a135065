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
string literal. Blank nodes cannot be bound (SPARQL forbids them in VALUES).
"""

from __future__ import annotations

import re
from collections.abc import Mapping

from rdflib import BNode, Literal, URIRef
from rdflib.term import Identifier

_VARNAME = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")
_IRI = re.compile(r'^[^<>"{}|^`\\\x00-\x20]*$')
_LANG = re.compile(r"^[a-zA-Z]+(-[a-zA-Z0-9]+)*$")
_IRIREF_AT = re.compile(r'<[^<>"{}|^`\\\x00-\x20]*>')
_FORMS = ("SELECT", "CONSTRUCT", "DESCRIBE", "ASK")
_ESC = {"\\": "\\\\", '"': '\\"', "\n": "\\n", "\r": "\\r", "\t": "\\t", "\b": "\\b", "\f": "\\f"}


def iri(value: str) -> str:
    """``<value>``, or ValueError if it could break out of an IRIREF."""
    if not _IRI.match(value):
        raise ValueError(f"not a valid IRI for SPARQL: {value!r}")
    return f"<{value}>"


def term(t: Identifier) -> str:
    """The SPARQL text of one RDF term, safely escaped."""
    if isinstance(t, URIRef):
        return iri(str(t))
    if isinstance(t, Literal):
        body = '"' + "".join(_ESC.get(c, c) for c in str(t)) + '"'
        if t.language:
            if not _LANG.match(t.language):
                raise ValueError(f"bad language tag {t.language!r}")
            return f"{body}@{t.language}"
        if t.datatype is not None:
            return f"{body}^^{iri(str(t.datatype))}"
        return body
    if isinstance(t, BNode):
        raise TypeError("a blank node cannot be bound (SPARQL forbids blank nodes in VALUES)")
    raise TypeError(f"cannot bind {t!r}")


def _skip_string(q: str, i: int) -> int:
    """Index just past the string literal starting at ``q[i]``."""
    quote = q[i]
    long = q.startswith(quote * 3, i)
    delim = quote * 3 if long else quote
    j = i + len(delim)
    while j < len(q):
        if q[j] == "\\":
            j += 2
            continue
        if q.startswith(delim, j):
            return j + len(delim)
        j += 1
    raise ValueError("unterminated string in query")


def where_brace(q: str) -> int:
    """Index of the ``{`` that opens the query's WHERE group (skipping a CONSTRUCT template).

    A linear scan that skips comments, IRIs and string literals; -1 if there is none.
    """
    form: str | None = None
    seen_where = False
    top_groups = 0
    depth = 0
    i, n = 0, len(q)
    while i < n:
        c = q[i]
        if c == "#":
            j = q.find("\n", i)
            i = n if j < 0 else j + 1
            continue
        if c in "\"'":
            i = _skip_string(q, i)
            continue
        if c == "<":
            m = _IRIREF_AT.match(q, i)
            if m:
                i = m.end()
                continue
        if c.isalpha() and (i == 0 or not (q[i - 1].isalnum() or q[i - 1] in "_:?$")):
            m = re.match(r"[A-Za-z]+", q[i:])
            word = m.group(0).upper() if m else ""
            if depth == 0 and form is None and word in _FORMS:
                form = word
            elif depth == 0 and word == "WHERE":
                seen_where = True
            i += max(len(word), 1)
            continue
        if c == "{":
            if depth == 0:
                if form == "CONSTRUCT" and not seen_where and top_groups == 0:
                    top_groups += 1  # the template
                elif form == "CONSTRUCT" and top_groups == 0:
                    raise ValueError("cannot bind parameters in the CONSTRUCT WHERE short form: write CONSTRUCT { ... } WHERE { ... }")
                else:
                    return i
            depth += 1
        elif c == "}":
            depth -= 1
        i += 1
    return -1


def bind_values(sparql: str, bindings: Mapping[str, Identifier] | None) -> str:
    """``sparql`` with ``bindings`` injected as a one-row VALUES block at the start of its WHERE group."""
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
