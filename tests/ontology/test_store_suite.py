"""One store test-suite over the three backends (memory, oxigraph on disk, remote oxigraph serve)."""

from __future__ import annotations

import pytest
from abox import demo_abox
from rdflib import Dataset, Graph, Literal, URIRef
from rdflib.compare import isomorphic
from rdflib.namespace import RDF

from ontology.store import QuerySyntaxError, Store
from ontology.vocab import TKB, demo_graph

G1, G2 = demo_graph("d1"), demo_graph("d2")
PREFIX = "PREFIX tkb: <https://taskkb.org/ont/taskkb#>\n"


def occ(demo: str, k: int, motion: URIRef, start: float) -> Graph:
    g = Graph()
    o = URIRef(f"{demo_graph(demo)}#o{k}")
    g.add((o, RDF.type, TKB.ActionOccurrence))
    g.add((o, TKB.motion, motion))
    g.add((o, TKB.name, Literal(f"{motion.split('#')[-1]}_{k}")))
    g.add((o, TKB.startTime, Literal(start)))
    return g


def two_demos() -> dict[str, Graph]:
    return {G1: occ("d1", 1, TKB.hold, 1.0) + occ("d1", 2, TKB.screw, 2.0),
            G2: occ("d2", 1, TKB.screw, 3.0)}


def test_put_get_graphs(store: Store) -> None:
    data = two_demos()
    store.put_graphs(data)
    assert store.graphs() == sorted([G1, G2])
    assert isomorphic(store.get_graph(G1), data[G1])
    assert store.has_graph(G2) and not store.has_graph(demo_graph("nope"))
    assert len(store.get_graph(demo_graph("nope"))) == 0


def test_replace_is_whole_graph(store: Store) -> None:
    store.put_graphs(two_demos())
    new = occ("d1", 7, TKB.grasp, 9.0)
    store.put_graph(G1, new)
    assert isomorphic(store.get_graph(G1), new)
    assert len(store.get_graph(G2)) == 4  # untouched


def test_delete_graph_and_delete_with_put(store: Store) -> None:
    store.put_graphs(two_demos())
    store.delete_graph(G1)
    assert store.graphs() == [G2]
    store.delete_graph(G1)  # deleting a missing graph is not an error
    store.put_graphs({G1: occ("d1", 3, TKB.move, 1.0)}, delete=[G2])
    assert store.graphs() == [G1]


def test_persistence_after_reopen(backend) -> None:
    backend.store.put_graphs(two_demos())
    again = backend.reopen()
    assert again.graphs() == sorted([G1, G2])
    assert isomorphic(again.get_graph(G2), two_demos()[G2])


def test_select_with_binding(store: Store) -> None:
    store.put_graphs(two_demos())
    q = PREFIX + "SELECT ?o ?motion ?start WHERE { GRAPH ?g { ?o tkb:motion ?motion ; tkb:startTime ?start } } ORDER BY ?start"
    res = store.query(q, {"motion": TKB.screw})
    assert res.kind == "select"
    assert [float(r["start"]) for r in res.rows] == [2.0, 3.0]
    assert all(r["motion"] == TKB.screw for r in res.rows)
    assert len(store.query(q).rows) == 3


def test_binding_with_union_default_graph(store: Store) -> None:
    store.put_graphs(two_demos())
    q = PREFIX + "SELECT ?o ?name WHERE { ?o tkb:name ?name }"
    res = store.query(q, {"name": Literal("hold_1")}, union_default_graph=True)
    assert [str(r["o"]) for r in res.rows] == [f"{G1}#o1"]
    assert store.query(q, union_default_graph=False).rows == []  # data lives in named graphs only


def test_injection_attempt_is_just_a_literal(store: Store) -> None:
    store.put_graphs(two_demos())
    q = PREFIX + "SELECT ?o ?name WHERE { GRAPH ?g { ?o tkb:name ?name } }"
    evil = Literal('hold" } ; DROP ALL ; #')
    assert store.query(q, {"name": evil}).rows == []
    evil2 = Literal("hold_1' } } ; DROP ALL ; #\n")
    assert store.query(q, {"name": evil2}).rows == []
    assert store.graphs() == sorted([G1, G2])
    assert len(store.get_graph(G1)) == 8


def test_bad_bindings_are_rejected(store: Store) -> None:
    q = "SELECT ?x WHERE { ?x ?p ?o }"
    with pytest.raises((QuerySyntaxError, ValueError)):
        store.query(q, {"x": URIRef("urn:a> } ; DROP ALL ; <urn:b")})


def test_ask_construct_describe(store: Store) -> None:
    store.put_graphs(two_demos())
    assert store.query(PREFIX + "ASK { GRAPH ?g { ?o tkb:motion tkb:screw } }").boolean is True
    assert store.query(PREFIX + "ASK { GRAPH ?g { ?o tkb:motion tkb:idle } }").boolean is False
    res = store.query(PREFIX + "CONSTRUCT { ?o a tkb:Screwing } WHERE { GRAPH ?g { ?o tkb:motion ?m } }",
                      {"m": TKB.screw})
    assert res.kind == "graph" and res.graph is not None
    assert set(res.graph.subjects(RDF.type, TKB.Screwing)) == {URIRef(f"{G1}#o2"), URIRef(f"{G2}#o1")}
    d = store.query(f"DESCRIBE <{G1}#o1>", union_default_graph=True)
    assert d.graph is not None and (URIRef(f"{G1}#o1"), TKB.motion, TKB.hold) in d.graph


def test_minus_regex_optional_aggregate(store: Store) -> None:
    store.put_graphs(two_demos())
    minus = store.query(PREFIX + "SELECT ?o WHERE { GRAPH ?g { ?o a tkb:ActionOccurrence } "
                        "MINUS { GRAPH ?g { ?o tkb:motion tkb:screw } } }")
    assert minus.values("o") == [URIRef(f"{G1}#o1")]
    rx = store.query(PREFIX + 'SELECT ?n WHERE { GRAPH ?g { ?o tkb:name ?n FILTER REGEX(?n, "^SCREW", "i") } } ORDER BY ?n')
    assert [str(n) for n in rx.values("n")] == ["screw_1", "screw_2"]
    agg = store.query(PREFIX + "SELECT ?motion (COUNT(?o) AS ?n) WHERE { GRAPH ?g { ?o tkb:motion ?motion } } GROUP BY ?motion",
                      {"motion": TKB.screw})
    assert [int(r["n"]) for r in agg.rows] == [2]
    opt = store.query(PREFIX + "SELECT ?o ?t WHERE { GRAPH ?g { ?o tkb:motion ?m OPTIONAL { ?o tkb:target ?t } } }")
    assert len(opt.rows) == 3 and all("t" not in r for r in opt.rows)


def test_dump_trig_and_nquads(store: Store) -> None:
    data = two_demos()
    store.put_graphs(data)
    for fmt in ("trig", "nquads"):
        ds = Dataset()
        ds.parse(data=store.dump(fmt), format=fmt)
        got = {str(c.identifier): c for c in ds.graphs() if len(c)}
        assert set(got) == {G1, G2}, fmt
        for g, triples in data.items():
            assert isomorphic(got[g], triples), (fmt, g)
    with pytest.raises(ValueError):
        store.dump("xml")


@pytest.mark.parametrize("bad", ["SELECT ?x WHERE { ?x ", "SELEKT * WHERE {}", "ASK { ?s ?p }"])
def test_query_syntax_error(store: Store, bad: str) -> None:
    with pytest.raises(QuerySyntaxError):
        store.query(bad)


def test_update_syntax_error_changes_nothing(store: Store) -> None:
    store.put_graphs(two_demos())
    with pytest.raises(QuerySyntaxError):
        store.update("DROP ALL ; INSERT DATA { <urn:a> <urn:b> }")
    assert store.graphs() == sorted([G1, G2])


def test_put_graphs_failing_midway_leaves_everything_unchanged(store: Store) -> None:
    store.put_graphs(two_demos())
    before = {g: store.get_graph(g) for g in (G1, G2)}
    # rdflib serialises a literal predicate; the store rejects it, after the first graph's part of the update.
    bad = Graph()
    bad.add((URIRef("urn:ok"), TKB.name, Literal("x")))
    bad.add((URIRef("urn:bad"), Literal("not a predicate"), Literal("y")))
    with pytest.raises((QuerySyntaxError, ValueError)):
        store.put_graphs({G1: occ("d1", 5, TKB.idle, 0.0), G2: bad})
    # rdflib refuses to serialise an IRI with a space: rejected before anything is sent.
    worse = Graph()
    worse.add((URIRef("urn:bad iri"), TKB.name, Literal("y")))
    with pytest.raises(ValueError):
        store.put_graphs({G1: occ("d1", 5, TKB.idle, 0.0), G2: worse})
    for g, triples in before.items():
        assert isomorphic(store.get_graph(g), triples)


def test_canned_queries_agree_across_backends(store: Store) -> None:
    """queries/find_primitives.rq with bound parameters gives the answer the data implies."""
    loader = pytest.importorskip("queries.loader")
    store.put_graphs(demo_abox())
    text = loader.load("find_primitives")
    res = store.query(text, {"motion": TKB.screw, "object": Literal("table_leg1")}, union_default_graph=True)
    assert [str(r["name"]) for r in res.rows] == ["screw_table_leg1"]
    assert all(r["motion"] == TKB.screw for r in res.rows)
