"""Class questions over ``/sparql`` on the bundled data: the TBox, the alignment and the inferred
hierarchy are in graph ``data:tbox`` from start-up, and the writer materialises the defined classes,
so ``a/rdfs:subClassOf*`` finds every occurrence and demonstration without a reasoner."""

from __future__ import annotations

import json

from live_server import Live
from rdflib import Graph
from rdflib.namespace import OWL, RDF

from app.services.demonstrations import bundled_files
from ontology.vocab import DUL, TKB

P = """PREFIX dul: <http://www.ontologydesignpatterns.org/ont/dul/DUL.owl#>
PREFIX soma: <http://www.ease-crc.org/ont/SOMA.owl#>
PREFIX rdfs: <http://www.w3.org/2000/01/rdf-schema#>
PREFIX tkb: <https://taskkb.org/ont/taskkb#>
"""


def _select(live: Live, query: str) -> list[dict[str, str]]:
    with live.client() as c:
        r = c.get("/sparql", params={"query": P + query}, headers={"accept": "application/sparql-results+json"})
    assert r.status_code == 200, r.text
    return [{k: v["value"] for k, v in b.items()} for b in r.json()["results"]["bindings"]]


def test_classes_under_dul_action(bundled_server: Live) -> None:
    got = {r["c"] for r in _select(bundled_server, "SELECT DISTINCT ?c { ?c rdfs:subClassOf* dul:Action }")}
    want = {str(DUL.Action), str(TKB.ActionOccurrence)} | {
        str(TKB[c]) for c in ("Idling", "Grasping", "Moving", "HandingOver", "Screwing", "Holding")}
    assert got == want


def test_every_occurrence_is_a_dul_action_and_every_demonstration_an_episode(bundled_server: Live) -> None:
    actions = {r["x"] for r in _select(bundled_server, "SELECT DISTINCT ?x { ?x a/rdfs:subClassOf* dul:Action }")}
    occurrences = {r["x"] for r in _select(bundled_server, "SELECT ?x { GRAPH ?g { ?d tkb:includesAction ?x } }")}
    assert occurrences and actions == occurrences
    episodes = {r["d"] for r in _select(bundled_server, "SELECT DISTINCT ?d { ?d a/rdfs:subClassOf* soma:Episode }")}
    assert len(episodes) == len(bundled_files()) == 4


def test_each_screw_occurrence_is_a_screwing(bundled_server: Live) -> None:
    for demo in range(1, 5):
        g = f"<https://taskkb.org/data/demo/lack-sim-0{demo}>"
        screws = {r["x"] for r in _select(bundled_server, f"SELECT ?x {{ GRAPH {g} {{ ?x tkb:motion tkb:screw }} }}")}
        typed = {r["x"] for r in _select(bundled_server, f"SELECT ?x {{ GRAPH {g} {{ ?x a tkb:Screwing }} }}")}
        assert screws and typed == screws, demo


def test_tbox_graph_over_the_graph_store(bundled_server: Live) -> None:
    with bundled_server.client() as c:
        r = c.get("/rdf-graphs/tbox", headers={"accept": "text/turtle"})
        assert r.status_code == 200
        g = Graph().parse(data=r.text, format="turtle")
        assert (TKB.Screwing, RDF.type, OWL.Class) in g
        assert (TKB.Screwing, None, DUL.Action) in g  # the inferred closure, not only told subclasses
        r = c.get("/sparql", params={"query": "ASK { GRAPH <https://taskkb.org/data/tbox> { ?s ?p ?o } }"})
        assert json.loads(r.text)["boolean"] is True
