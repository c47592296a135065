"""The one SPARQL scanner (``ontology.sparql_text``) and what is built on it: keywords are found only
outside comments, strings, IRIs, variables and prefixed names; the WHERE group is found past a
CONSTRUCT template; the scan is linear. The modules' docstring examples run too."""

from __future__ import annotations

import doctest
import importlib

import pytest
from rdflib import Literal, URIRef

from ontology.bindings import bind_values
from ontology.sparql_text import iri, projection_order, term, tokens, top_level_words, where_brace

MODULES = ["ontology.sparql_text", "ontology.bindings", "ontology.terms", "ontology.backends.remote"]


@pytest.mark.parametrize("module", MODULES)
def test_docstring_examples_run(module: str) -> None:
    result = doctest.testmod(importlib.import_module(module), optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    assert result.failed == 0 and result.attempted > 0


@pytest.mark.parametrize("hidden", [
    '"WHERE"', "'WHERE'", '"""a\n WHERE "b" """', "'''WHERE'''", r'"say \"WHERE\""', "<urn:WHERE>",
    "?WHERE", "$WHERE", "ex:WHERE", ":WHERE", "_:WHERE", "ex:a.WHERE", "1e5",
])
def test_keywords_hidden_in_other_tokens_are_not_keywords(hidden: str) -> None:
    text = f"SELECT * {{ ?s ?p {hidden} }} # WHERE in a comment\n"
    assert [w for _, w in top_level_words(text)] == ["SELECT"]
    assert [t.text for t in tokens(text) if t.kind == "word"] == ["SELECT"]


def test_depth_and_positions() -> None:
    text = "ASK { { ?s ?p ?o } UNION { FILTER(?o < 3) } }"
    toks = list(tokens(text))
    assert [(t.text, t.depth) for t in toks] == [
        ("ASK", 0), ("{", 0), ("{", 1), ("}", 1), ("UNION", 1), ("{", 1), ("FILTER", 2), ("}", 1), ("}", 0)]
    assert all(text.startswith(t.text, t.pos) or text[t.pos:].upper().startswith(t.text) for t in toks)


@pytest.mark.parametrize(("query", "group"), [
    ("SELECT ?s WHERE { ?s ?p ?o }", "{ ?s ?p ?o }"),
    ("SELECT * FROM <urn:g> { ?s ?p ?o }", "{ ?s ?p ?o }"),
    ("PREFIX x: <urn:x#> SELECT (COUNT(*) AS ?n) { ?s x:p '}' }", "{ ?s x:p '}' }"),
    ("CONSTRUCT { ?s a <urn:C> } WHERE { ?s ?p ?o }", "{ ?s ?p ?o }"),
    ("CONSTRUCT { ?s <urn:WHERE> 'WHERE' } { ?s ?p ?o }", "{ ?s ?p ?o }"),
    ("ASK { ?s ?p ?o }", "{ ?s ?p ?o }"),
    ("DESCRIBE ?s WHERE { ?s ?p ?o }", "{ ?s ?p ?o }"),
])
def test_where_brace(query: str, group: str) -> None:
    assert query[where_brace(query):] == group


def test_where_brace_without_a_group_and_the_construct_short_form() -> None:
    assert where_brace("DESCRIBE <urn:x>") == -1
    with pytest.raises(ValueError, match="short form"):
        where_brace("CONSTRUCT WHERE { ?s ?p ?o }")
    with pytest.raises(ValueError, match="unterminated"):
        where_brace('SELECT "open { ?s ?p ?o }')


def test_binding_lands_in_the_where_group_not_a_string_or_the_template() -> None:
    q = "CONSTRUCT { ?s <urn:says> \"{ WHERE }\" } WHERE { ?s ?p ?o }"
    out = bind_values(q, {"o": Literal("x")})
    assert out.endswith('WHERE { VALUES (?o) { ("x") }  ?s ?p ?o }')


class _Counted(str):
    """A query text that counts the characters the scanner takes out of it by indexing or slicing."""

    taken = 0

    def __getitem__(self, key: int | slice) -> str:  # type: ignore[override]
        out = str.__getitem__(self, key)
        _Counted.taken += len(out)
        return out


def test_the_scan_is_linear() -> None:
    """200 000 words and prefixed names: the scanner takes each character out of the text a bounded
    number of times (a quadratic scan, copying the rest at each word, takes ~10^11). Counted, not timed."""
    text = _Counted("SELECT * WHERE { " + "?s ex:p a , b ; " * 50_000 + "}")
    _Counted.taken = 0
    assert where_brace(text) == len("SELECT * WHERE ")
    assert top_level_words(text) == [(0, "SELECT"), (9, "WHERE")]
    assert _Counted.taken <= 4 * len(text)


def test_term_writers_refuse_what_could_escape() -> None:
    assert iri("urn:a") == "<urn:a>"
    for bad in ("urn:a> } ; DROP ALL ; <urn:b", "urn:a b", "urn:{x}"):
        with pytest.raises(ValueError):
            iri(bad)
    assert term(Literal('x" } ; DROP ALL ; #')) == r'"x\" } ; DROP ALL ; #"'
    with pytest.raises(ValueError):
        term(Literal("x", lang="en } ;"))
    assert term(URIRef("urn:a")) == "<urn:a>"


@pytest.mark.parametrize("query, names, expected", [
    ("SELECT * WHERE { ?s ?p ?o }", ["o", "p", "s"], ["s", "p", "o"]),
    ("select distinct * { ?z <urn:p> ?a . BIND(1 AS ?b) }", ["a", "b", "z"], ["z", "a", "b"]),
    ("PREFIX ex: <urn:x#> SELECT * # ?c first in a comment\n { ?b ex:p '?a' ; ex:q ?c }", ["b", "c"], ["b", "c"]),
    ("SELECT * { { SELECT ?y ?x { ?x ?p ?y } } ?z ?q ?x }", ["p", "q", "x", "y", "z"], ["y", "x", "p", "z", "q"]),
    ("SELECT ?o ?s { ?s ?p ?o }", ["o", "s"], ["o", "s"]),  # an explicit projection stays as written
    ("SELECT (COUNT(?x) AS ?n) ?g { ?x ?p ?g } GROUP BY ?g", ["n", "g"], ["n", "g"]),
    ("ASK { ?s ?p ?o }", [], []),
    ("SELECT * { ?s ?p 'unterminated }", ["o", "p", "s"], ["o", "p", "s"]),
])
def test_projection_order_is_the_order_of_appearance_for_select_star(query: str, names: list[str],
                                                                     expected: list[str]) -> None:
    assert projection_order(query, names) == expected
