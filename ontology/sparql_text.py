"""SPARQL text: one scanner for the places taskkb reads query text, and safe writers of terms.

Three callers need to find keywords and groups in SPARQL text without a full parser: binding
injection (``ontology.bindings``: the ``{`` that opens the WHERE group), the Protocol's
``using-graph-uri`` (``app.protocol.dataset``: the top-level ``WHERE`` of each update operation) and
its dataset rule (a query that declares ``FROM``). All of them go through :func:`tokens`, which
skips comments, string literals, IRIs, variables and prefixed names, so a keyword inside any of
those is never taken for one. The writers :func:`iri` and :func:`term` are the only way a value
enters SPARQL text in taskkb: IRIs checked against the IRIREF production, literals escaped.
"""

from __future__ import annotations

import functools
import re
from collections.abc import Iterator
from dataclasses import dataclass

from rdflib import BNode, Literal, URIRef
from rdflib.term import Identifier

_WORD = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")
_VARNAME = re.compile(r"[A-Za-z0-9_]+")
_STAR = re.compile(r"\s*(?:(?:DISTINCT|REDUCED)\s*)?\*", re.IGNORECASE)
_LOCAL = re.compile(r"[A-Za-z0-9_\-.:%\\]*")  # the local part of a prefixed name (PN_LOCAL, loosely)
_IRIREF_AT = re.compile(r'<[^<>"{}|^`\\\x00-\x20]*>')
_IRI = re.compile(r'^[^<>"{}|^`\\\x00-\x20]*$')
_LANG = re.compile(r"^[a-zA-Z]+(-[a-zA-Z0-9]+)*$")
_ESC = {"\\": "\\\\", '"': '\\"', "\n": "\\n", "\r": "\\r", "\t": "\\t", "\b": "\\b", "\f": "\\f"}
_FORMS = ("SELECT", "CONSTRUCT", "DESCRIBE", "ASK")


@dataclass(frozen=True)
class Token:
    """A keyword (``kind`` "word", ``text`` upper-cased) or a brace (``kind`` and ``text`` "{" or "}")
    at offset ``pos``; ``depth`` is the number of groups around it (a top-level group's two braces
    and the keywords between groups have depth 0)."""

    pos: int
    kind: str
    text: str
    depth: int


def _skip_string(text: str, i: int) -> int:
    """Index just past the string literal that starts at ``text[i]``; ValueError if it never ends."""
    quote = text[i]
    delim = quote * 3 if text.startswith(quote * 3, i) else quote
    j, n = i + len(delim), len(text)
    while j < n:
        if text[j] == "\\":
            j += 2
            continue
        if text.startswith(delim, j):
            return j + len(delim)
        j += 1
    raise ValueError("unterminated string in query")


def tokens(text: str, variables: bool = False) -> Iterator[Token]:
    """The keywords and braces of SPARQL ``text``, in order, with their brace depth.

    Skipped, so that nothing inside them is taken for a keyword or a brace: ``#`` comments, string
    literals (short and long, with escapes), IRIREFs ``<...>``, variables ``?x`` / ``$x``, prefixed
    names ``pre:local`` and blank node labels ``_:b``. A ``<`` that does not open an IRIREF is an
    operator. Words are ``[A-Za-z_][A-Za-z0-9_]*`` not glued to a letter, digit, ``_`` or ``:``
    before them (so ``1e5`` and ``tkb:WHERE`` hold none).

    Parameters
    ----------
    text : str
        A SPARQL query or update (need not be valid: the scanner only looks at its lexical shape).
    variables : bool
        Also yield each variable (``kind`` "var", ``text`` its name without ``?`` / ``$``).

    Yields
    ------
    Token
        Each keyword and brace, left to right.

    Raises
    ------
    ValueError
        On a string literal that is never closed.

    Notes
    -----
    One pass, O(len(text)): every character is looked at a bounded number of times (the regular
    expressions match at a position, they never rescan a suffix).

    Examples
    --------
    >>> [(t.text, t.depth) for t in tokens('SELECT ?where { ?s <urn:WHERE> "WHERE" } # WHERE')]
    [('SELECT', 0), ('{', 0), ('}', 0)]
    >>> [t.text for t in tokens("PREFIX tkb: <urn:t#> ASK { tkb:where a tkb:Where }")]
    ['PREFIX', 'ASK', '{', 'A', '}']
    """
    depth, i, n = 0, 0, len(text)
    while i < n:
        c = text[i]
        if c == "#":
            j = text.find("\n", i)
            i = n if j < 0 else j + 1
        elif c in "\"'":
            i = _skip_string(text, i)
        elif c == "<" and (m := _IRIREF_AT.match(text, i)):
            i = m.end()
        elif c == "{":
            yield Token(i, "{", "{", depth)
            depth += 1
            i += 1
        elif c == "}":
            depth -= 1
            yield Token(i, "}", "}", depth)
            i += 1
        elif c in "?$":  # a variable: never a keyword
            m = _VARNAME.match(text, i + 1)
            if m and variables:
                yield Token(i, "var", m.group(), depth)
            i = m.end() if m else i + 1
        elif c == ":":  # a prefixed name with the empty prefix, or the rest of one
            i = _local_end(text, i + 1)
        elif (m := _WORD.match(text, i)) and (i == 0 or not (text[i - 1].isalnum() or text[i - 1] in ":_")):
            if m.end() < n and text[m.end()] == ":":  # pre:local or _:label
                i = _local_end(text, m.end() + 1)
            else:
                yield Token(i, "word", m.group().upper(), depth)
                i = m.end()
        else:
            i += 1


def _local_end(text: str, i: int) -> int:
    """Index past the local part of a prefixed name starting at ``i`` (a trailing ``.`` ends the triple)."""
    end = _LOCAL.match(text, i).end()  # type: ignore[union-attr]  # the pattern matches the empty string
    while end > i and text[end - 1] == ".":
        end -= 1
    return end


def top_level_words(text: str) -> list[tuple[int, str]]:
    """(offset, upper-cased keyword) of the keywords outside every brace (see :func:`tokens`).

    O(len(text)).

    >>> top_level_words("SELECT * FROM <urn:g> WHERE { ?s ?p ?o FILTER(?o) }")
    [(0, 'SELECT'), (9, 'FROM'), (22, 'WHERE')]
    """
    return [(t.pos, t.text) for t in tokens(text) if t.kind == "word" and t.depth == 0]


def projection_order(text: str, variables: list[str]) -> list[str]:
    """``variables`` (a SELECT result's) in the order the query projects them.

    For ``SELECT *`` that is the order in which the variables first appear in the query text (what
    SPARQL clients such as Jena print; pyoxigraph sorts them by name); variables the text does not
    show keep their place at the end. Any other query, and text the scanner cannot read, returns
    ``variables`` unchanged (an explicit projection is already in order).

    Parameters
    ----------
    text : str
        The query.
    variables : list of str
        The result's variable names, as the store reports them.

    Returns
    -------
    list of str
        The same names, reordered.

    Notes
    -----
    One pass of :func:`tokens`, O(len(text) + len(variables)); a text without ``*`` is not scanned,
    and the order of a text up to 64 KiB is memoised (the canned queries are asked with the same
    text on every lookup).

    Examples
    --------
    >>> projection_order("SELECT * { ?s ?p ?o }", ["o", "p", "s"])
    ['s', 'p', 'o']
    >>> projection_order("SELECT ?o ?s { ?s ?p ?o }", ["o", "s"])
    ['o', 's']
    """
    if "*" not in text:
        return list(variables)
    if len(text) <= _MEMO_TEXT:
        return list(_memo_order(text, tuple(variables)))
    return _order(text, variables)


_MEMO_TEXT = 64 * 1024


@functools.lru_cache(maxsize=512)
def _memo_order(text: str, variables: tuple[str, ...]) -> tuple[str, ...]:
    return tuple(_order(text, list(variables)))


def _order(text: str, variables: list[str]) -> list[str]:
    """:func:`projection_order`, scanning ``text``."""
    try:
        toks = list(tokens(text, variables=True))
    except ValueError:
        return list(variables)
    select = next((t for t in toks if t.kind == "word" and t.depth == 0 and t.text == "SELECT"), None)
    if select is None or not _STAR.match(text, select.pos + len("SELECT")):
        return list(variables)
    first: dict[str, int] = {}
    for t in toks:
        if t.kind == "var" and t.pos > select.pos:
            first.setdefault(t.text, t.pos)
    end = len(text)
    return sorted(variables, key=lambda v: first.get(v, end))  # stable: unseen names keep their order


def where_brace(text: str) -> int:
    """Offset of the ``{`` that opens a query's WHERE group, skipping a CONSTRUCT template; -1 if none.

    The WHERE group is the first top-level group after the query form, except in ``CONSTRUCT
    { template } WHERE { ... }``, where it is the second. ``CONSTRUCT WHERE { ... }`` (the short form,
    whose template is its pattern) has no separate group: ValueError, since a value injected there
    would also enter the template.

    Parameters
    ----------
    text : str
        A SPARQL query.

    Returns
    -------
    int
        The offset of the ``{``, or -1 when the query has no group (``DESCRIBE <iri>``).

    Raises
    ------
    ValueError
        On the CONSTRUCT WHERE short form, or an unterminated string.

    Notes
    -----
    One pass of :func:`tokens`, O(len(text)).

    Examples
    --------
    >>> q = "CONSTRUCT { ?s a <urn:C> } WHERE { ?s ?p ?o }"
    >>> q[where_brace(q):]
    '{ ?s ?p ?o }'
    >>> where_brace("DESCRIBE <urn:x>")
    -1
    """
    form: str | None = None
    seen_where = False
    template_seen = False
    for t in tokens(text):
        if t.depth != 0:
            continue
        if t.kind == "word":
            if form is None and t.text in _FORMS:
                form = t.text
            elif t.text == "WHERE":
                seen_where = True
        elif t.kind == "{":
            if form == "CONSTRUCT" and not template_seen:
                if seen_where:
                    raise ValueError("cannot bind parameters in the CONSTRUCT WHERE short form: "
                                     "write CONSTRUCT { ... } WHERE { ... }")
                template_seen = True  # the template
                continue
            return t.pos
    return -1


_GAP = re.compile(r"(?:\s+|#[^\n]*(?:\n|$))*")


def _after_gap(text: str, i: int) -> int:
    """Index of the first character at or after ``i`` that is neither white space nor a comment."""
    return _GAP.match(text, i).end()  # type: ignore[union-attr]  # the pattern matches the empty string


def remote_targets(text: str) -> list[tuple[str, str | None]]:
    """(keyword, IRI) of every ``SERVICE`` and ``LOAD`` in SPARQL ``text``: the places that make a
    server fetch a URL.

    The IRI is the ``<...>`` that follows the keyword (after an optional ``SILENT``), without its
    brackets; None when anything else follows (a variable, a prefixed name, an IRI with escapes), so
    a caller that allows some IRIs can refuse what it cannot read.

    Parameters
    ----------
    text : str
        A SPARQL query or update.

    Returns
    -------
    list of (str, str or None)
        ``("SERVICE" | "LOAD", iri or None)`` in text order.

    Raises
    ------
    ValueError
        On an unterminated string.

    Notes
    -----
    One pass of :func:`tokens`, O(len(text)). SPARQL's ``\\u`` escapes cannot spell a keyword, and an
    escaped IRI is reported as None.

    Examples
    --------
    >>> remote_targets('ASK { SERVICE SILENT <http://h/sparql> { ?s ?p ?o } } # LOAD <x>')
    [('SERVICE', 'http://h/sparql')]
    >>> remote_targets('SELECT * { SERVICE ?where { ?s ?p "SERVICE" } }')
    [('SERVICE', None)]
    >>> remote_targets('LOAD <http://h/data.ttl> INTO GRAPH <urn:g>')
    [('LOAD', 'http://h/data.ttl')]
    """
    out: list[tuple[str, str | None]] = []
    for t in tokens(text):
        if t.kind != "word" or t.text not in ("SERVICE", "LOAD"):
            continue
        i = _after_gap(text, t.pos + len(t.text))
        if text[i:i + 6].upper() == "SILENT":
            i = _after_gap(text, i + 6)
        m = _IRIREF_AT.match(text, i)
        out.append((t.text, m.group()[1:-1] if m else None))
    return out


def iri(value: str) -> str:
    """``<value>``, or ValueError if ``value`` could break out of an IRIREF.

    >>> iri("https://taskkb.org/data/demo/d1")
    '<https://taskkb.org/data/demo/d1>'
    """
    if not _IRI.match(value):
        raise ValueError(f"not a valid IRI for SPARQL: {value!r}")
    return f"<{value}>"


def term(t: Identifier) -> str:
    """The SPARQL text of one RDF term, safely escaped (ValueError / TypeError if it cannot be written).

    >>> term(Literal('say "hi"\\n', lang="en"))
    '"say \\\\"hi\\\\"\\\\n"@en'
    """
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
