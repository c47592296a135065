"""/sparql with real clients (SPARQLWrapper, rdflib's SPARQLStore, httpx): dataset semantics, content
negotiation, errors, updates and the Graph Store Protocol."""

from __future__ import annotations

import csv
import io
import json

import pytest
from live_server import TOKEN, Live
from rdflib import Graph, Literal, URIRef
from rdflib.plugins.stores.sparqlstore import SPARQLStore, SPARQLUpdateStore
from SPARQLWrapper import JSON, POST, TURTLE, SPARQLWrapper

G1, G2 = "http://example.org/g1", "http://example.org/g2"
NT1 = b'<http://example.org/a> <http://example.org/p> "one" .\n<http://example.org/a> <http://example.org/q> <http://example.org/b> .\n'
NT2 = b'<http://example.org/c> <http://example.org/p> "two"@en .\n'


@pytest.fixture()
def loaded(sparql_server: Live) -> Live:
    with sparql_server.client() as c:
        assert c.post("/sparql/update", content="DROP ALL", headers={**sparql_server.auth,
                      "content-type": "application/sparql-update"}).status_code == 204
        for g, data in ((G1, NT1), (G2, NT2)):
            r = c.put("/rdf-graphs", params={"graph": g}, content=data,
                      headers={**sparql_server.auth, "content-type": "application/n-triples"})
            assert r.status_code == 201, r.text
    return sparql_server


def _values(result: dict, var: str) -> set[str]:
    return {b[var]["value"] for b in result["results"]["bindings"] if var in b}


def test_sparqlwrapper_select_sees_the_union_of_named_graphs(loaded: Live):
    sw = SPARQLWrapper(loaded.url + "/sparql")
    sw.setQuery("SELECT ?s ?o WHERE { ?s <http://example.org/p> ?o }")
    sw.setReturnFormat(JSON)
    result = sw.query().convert()
    assert _values(result, "o") == {"one", "two"}
    lang = [b["o"] for b in result["results"]["bindings"] if b["o"]["value"] == "two"][0]
    assert lang["xml:lang"] == "en"


def test_sparqlwrapper_post_and_construct(loaded: Live):
    sw = SPARQLWrapper(loaded.url + "/sparql")
    sw.setMethod(POST)
    sw.setQuery(f"CONSTRUCT {{ ?s ?p ?o }} WHERE {{ GRAPH <{G1}> {{ ?s ?p ?o }} }}")
    sw.setReturnFormat(TURTLE)
    data = sw.query().convert()
    g = Graph().parse(data=data, format="turtle")
    assert len(g) == 2 and (URIRef("http://example.org/a"), URIRef("http://example.org/p"), Literal("one")) in g


def test_sparqlwrapper_update_needs_and_uses_the_token(loaded: Live):
    sw = SPARQLWrapper(loaded.url + "/sparql", updateEndpoint=loaded.url + "/sparql/update")
    sw.setMethod(POST)
    sw.setQuery(f'INSERT DATA {{ GRAPH <{G2}> {{ <http://example.org/new> <http://example.org/p> "3" }} }}')
    with pytest.raises(Exception, match="401|Unauthorized"):
        sw.query()
    sw.addCustomHttpHeader("Authorization", f"Bearer {TOKEN}")
    sw.query()
    check = SPARQLWrapper(loaded.url + "/sparql")
    check.setQuery(f"ASK {{ GRAPH <{G2}> {{ <http://example.org/new> ?p ?o }} }}")
    check.setReturnFormat(JSON)
    assert check.query().convert()["boolean"] is True


def test_rdflib_sparqlstore_reads(loaded: Live):
    store = SPARQLStore(loaded.url + "/sparql", returnFormat="json")
    g = Graph(store=store)
    rows = list(g.query("SELECT ?o WHERE { <http://example.org/a> ?p ?o }"))
    assert {str(r[0]) for r in rows} == {"one", "http://example.org/b"}
    assert bool(g.query("ASK { ?s <http://example.org/p> \"two\"@en }").askAnswer)


def test_rdflib_sparqlupdatestore_writes_with_the_token(loaded: Live):
    store = SPARQLUpdateStore(loaded.url + "/sparql", loaded.url + "/sparql/update",
                              headers={"Authorization": f"Bearer {TOKEN}"})
    g = Graph(store=store, identifier=URIRef(G1))
    g.add((URIRef("http://example.org/z"), URIRef("http://example.org/p"), Literal("zed")))
    with loaded.client() as c:
        r = c.get("/sparql", params={"query": f"SELECT ?o {{ GRAPH <{G1}> {{ <http://example.org/z> ?p ?o }} }}"})
    assert _values(r.json(), "o") == {"zed"}


def test_protocol_dataset_is_exactly_the_given_graphs(loaded: Live):
    q = "SELECT ?o WHERE { ?s <http://example.org/p> ?o }"
    with loaded.client() as c:
        only1 = c.get("/sparql", params={"query": q, "default-graph-uri": G1}).json()
        named = c.get("/sparql", params={"query": "SELECT ?g { GRAPH ?g { ?s ?p ?o } }", "named-graph-uri": G2}).json()
        from_clause = c.get("/sparql", params={"query": f"SELECT ?o FROM <{G2}> WHERE {{ ?s <http://example.org/p> ?o }}"}).json()
        no_default = c.get("/sparql", params={"query": q, "named-graph-uri": G1}).json()
    assert _values(only1, "o") == {"one"}
    assert _values(named, "g") == {G2}
    assert _values(from_clause, "o") == {"two"}
    assert _values(no_default, "o") == set()


@pytest.mark.parametrize("accept,ctype", [
    ("application/sparql-results+xml", "application/sparql-results+xml"),
    ("text/csv", "text/csv"),
    ("text/tab-separated-values", "text/tab-separated-values"),
    ("application/sparql-results+json", "application/sparql-results+json"),
    ("*/*", "application/sparql-results+json"),
])
def test_select_content_negotiation(loaded: Live, accept: str, ctype: str):
    with loaded.client() as c:
        r = c.get("/sparql", params={"query": "SELECT ?o { ?s <http://example.org/p> ?o } ORDER BY ?o"},
                  headers={"accept": accept})
    assert r.status_code == 200 and r.headers["content-type"].startswith(ctype)
    if ctype == "text/csv":
        rows = list(csv.reader(io.StringIO(r.text)))
        assert rows == [["o"], ["one"], ["two"]]
    if ctype == "text/tab-separated-values":
        assert r.text.splitlines() == ["?o", '"one"', '"two"@en']
    if ctype.endswith("xml"):
        assert "<literal xml:lang=\"en\">two</literal>" in r.text


@pytest.mark.parametrize("accept", ["text/csv", "text/tab-separated-values"])
def test_tabular_columns_in_projection_order(loaded: Live, accept: str):
    star = "SELECT * { ?s <http://example.org/p> ?o } ORDER BY ?o"
    explicit = "SELECT ?o ?s { ?s <http://example.org/p> ?o } ORDER BY ?o"
    sep = "," if accept == "text/csv" else "\t"
    with loaded.client() as c:
        heads = [c.get("/sparql", params={"query": q}, headers={"accept": accept}).text.splitlines()[0]
                 for q in (star, explicit)]
    names = [h.split(sep) for h in heads]
    if accept != "text/csv":
        names = [[v.lstrip("?") for v in n] for n in names]
    assert names == [["s", "o"], ["o", "s"]]


@pytest.mark.parametrize("accept,fmt", [("text/turtle", "turtle"), ("application/n-triples", "nt"),
                                        ("application/rdf+xml", "xml"), ("application/ld+json", "json-ld")])
def test_construct_content_negotiation(loaded: Live, accept: str, fmt: str):
    with loaded.client() as c:
        r = c.post("/sparql", content=f"CONSTRUCT {{ ?s ?p ?o }} WHERE {{ GRAPH <{G1}> {{ ?s ?p ?o }} }}",
                   headers={"content-type": "application/sparql-query", "accept": accept})
    assert r.status_code == 200 and r.headers["content-type"].startswith(accept)
    assert len(Graph().parse(data=r.content, format=fmt)) == 2


def test_malformed_query_is_400_with_the_parser_message(loaded: Live):
    with loaded.client() as c:
        r = c.get("/sparql", params={"query": "SELECT ?s WHERE { ?s ?p "})
    assert r.status_code == 400
    body = r.json()
    assert body["error"].startswith("malformed query") and "1:" in body["error"]


def test_update_by_get_is_refused_and_changes_nothing(loaded: Live):
    with loaded.client() as c:
        r = c.get("/sparql", params={"update": "DROP ALL"}, headers=loaded.auth)
        left = c.get("/sparql", params={"query": "SELECT (COUNT(*) AS ?n) { ?s ?p ?o }"}).json()
    assert r.status_code == 400
    assert left["results"]["bindings"][0]["n"]["value"] == "3"


def test_graph_store_protocol_round_trip(loaded: Live):
    g3 = "http://example.org/g3"
    with loaded.client() as c:
        assert c.get("/rdf-graphs", params={"graph": g3}).status_code == 404
        assert c.put("/rdf-graphs", params={"graph": g3}, content=b"<http://x/s> <http://x/p> 1 .",
                     headers={"content-type": "text/turtle"}).status_code == 401
        assert c.put("/rdf-graphs", params={"graph": g3}, content=b"<http://x/s> <http://x/p> 1 .",
                     headers={**loaded.auth, "content-type": "text/turtle"}).status_code == 201
        assert c.post("/rdf-graphs", params={"graph": g3}, content=b"<http://x/s> <http://x/p> 2 .",
                      headers={**loaded.auth, "content-type": "text/turtle"}).status_code == 204
        got = c.get("/rdf-graphs", params={"graph": g3}, headers={"accept": "application/n-triples"})
        assert len(Graph().parse(data=got.text, format="nt")) == 2
        assert c.put("/rdf-graphs", params={"graph": g3}, content=b"not turtle <",
                     headers={**loaded.auth, "content-type": "text/turtle"}).status_code == 400
        assert c.put("/rdf-graphs", params={"graph": g3}, content=b"x",
                     headers={**loaded.auth, "content-type": "text/html"}).status_code == 415
        assert c.delete("/rdf-graphs", params={"graph": g3}, headers=loaded.auth).status_code == 204
        assert c.delete("/rdf-graphs", params={"graph": g3}, headers=loaded.auth).status_code == 404
        assert c.get("/rdf-graphs", params={"graph": "not an iri"}).status_code == 400


def test_graph_store_direct_naming_maps_to_the_deployment_base(loaded: Live):
    from ontology.vocab import BASE

    with loaded.client() as c:
        r = c.put("/rdf-graphs/demo/gsp-test", content=b"<http://x/s> <http://x/p> 1 .",
                  headers={**loaded.auth, "content-type": "text/turtle"})
        assert r.status_code == 201
        ask = c.get("/sparql", params={"query": f"ASK {{ GRAPH <{BASE}demo/gsp-test> {{ ?s ?p 1 }} }}"}).json()
        assert ask["boolean"] is True
        assert c.get("/rdf-graphs/demo/gsp-test", headers={"accept": "text/turtle"}).status_code == 200
        assert c.delete("/rdf-graphs/demo/gsp-test", headers=loaded.auth).status_code == 204


def test_json_results_are_valid_sparql_json(loaded: Live):
    with loaded.client() as c:
        r = c.get("/sparql", params={"query": "SELECT ?s ?unbound { ?s <http://example.org/q> ?o OPTIONAL { ?s <http://nope> ?unbound } }"})
    body = json.loads(r.content)
    assert body["head"]["vars"] == ["s", "unbound"]
    assert body["results"]["bindings"] == [{"s": {"type": "uri", "value": "http://example.org/a"}}]
