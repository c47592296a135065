"""The SPARQL Protocol dataset (``app.protocol.dataset``): USING clauses for an update's
``using-graph-uri``, the FROM test and the dataset rule for a query. Both read the text with the one
scanner of ``ontology.sparql_text``."""

from __future__ import annotations

import doctest

import pytest

import app.protocol.dataset as dataset
from app.protocol.dataset import apply_using, declares_from, query_dataset
from app.protocol.request import Operation, ProtocolError


def test_docstring_examples_run() -> None:
    result = doctest.testmod(dataset)
    assert result.failed == 0 and result.attempted > 0


def test_using_goes_before_each_operations_where() -> None:
    update = ("DELETE { ?s ?p ?o } INSERT { ?s ?p 'WHERE' } WHERE { ?s ?p ?o } ;\n"
              "DELETE WHERE { ?a ?b ?c } ;\n"
              "INSERT { ?x <urn:p> 1 } WHERE { ?x ?y ?z }")
    out = apply_using(update, ["urn:g1"], ["urn:g2"])
    assert out.count("USING <urn:g1> USING NAMED <urn:g2> WHERE") == 2
    assert "DELETE WHERE { ?a ?b ?c }" in out  # DELETE WHERE takes no USING
    assert "'WHERE'" in out and apply_using(update, None, []) == update
    # a DELETE template right before WHERE is not the DELETE WHERE short form
    assert apply_using("DELETE { ?s ?p ?o } WHERE { ?s ?p ?o }", ["urn:g"], None) == (
        "DELETE { ?s ?p ?o } USING <urn:g> WHERE { ?s ?p ?o }")


@pytest.mark.parametrize("update", [
    "WITH <urn:g> DELETE { ?s ?p ?o } WHERE { ?s ?p ?o }",
    "DELETE { ?s ?p ?o } USING <urn:g> WHERE { ?s ?p ?o }",
])
def test_own_using_or_with_conflicts(update: str) -> None:
    with pytest.raises(ProtocolError) as err:
        apply_using(update, ["urn:h"], None)
    assert err.value.status == 400


def test_declares_from_and_the_query_dataset() -> None:
    assert declares_from("SELECT * FROM NAMED <urn:g> { GRAPH ?g { ?s ?p ?o } }")
    assert not declares_from("SELECT * { ?s ?p 'FROM' } # FROM")
    assert not declares_from('SELECT * { ?s ?p "unterminated }')  # left to the store's parser
    q = "SELECT * { ?s ?p ?o }"
    assert query_dataset(Operation("query", q)) == {"union_default_graph": True}
    assert query_dataset(Operation("query", "SELECT * FROM <urn:g> { ?s ?p ?o }")) == {}
    assert query_dataset(Operation("query", q, ["urn:g"], None)) == {"default_graph": ["urn:g"], "named_graphs": []}
