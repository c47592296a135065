"""One store test-suite over the three backends (memory, oxigraph on disk, remote oxigraph serve)."""

from __future__ import annotations

import sys
import threading

import pyoxigraph as ox
import pytest
from abox import demo_abox
from rdflib import BNode, Dataset, Graph, Literal, URIRef
from rdflib.compare import isomorphic
from rdflib.namespace import RDF, XSD

from ontology.ntriples import NTriples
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


def _text(g: Graph) -> NTriples:
    return NTriples(g.serialize(format="nt", encoding="utf-8").decode(), len(g))


def test_put_graphs_takes_ntriples_text_like_a_graph(store: Store) -> None:
    data = two_demos()
    store.put_graphs({G1: _text(data[G1]), G2: data[G2]})  # text and Graph in one write
    assert isomorphic(store.get_graph(G1), data[G1]) and isomorphic(store.get_graph(G2), data[G2])
    new, third = occ("d1", 7, TKB.grasp, 9.0), occ("d3", 1, TKB.hold, 4.0)
    store.put_graphs({G1: _text(new), demo_graph("d3"): _text(third)})  # one held, one not: both whole
    assert isomorphic(store.get_graph(G1), new)
    assert isomorphic(store.get_graph(demo_graph("d3")), third)
    assert len(store.get_graph(G2)) == 4  # untouched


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


# -- the interface the SPARQL Protocol and the Graph Store Protocol use (stream, base IRI, default graph, ...)

EX = "http://example.org/"


def test_capability_flags(backend) -> None:
    s = backend.store
    assert all(isinstance(getattr(s, f), bool) for f in ("default_graph_aware", "graph_aware", "transaction_aware"))
    assert s.default_graph_aware
    if backend.name in ("memory", "oxigraph"):
        assert s.graph_aware and s.transaction_aware


def test_stream_select_rows_in_variable_order(store: Store) -> None:
    store.put_graphs(two_demos())
    q = PREFIX + "SELECT ?start ?o ?none WHERE { GRAPH ?g { ?o tkb:startTime ?start } } ORDER BY ?start"
    with store.stream(q) as res:
        assert res.kind == "select" and res.variables == ["start", "o", "none"]
        first = next(res)
        assert isinstance(first, tuple) and len(first) == 3
        assert first[0].datatype == ox.NamedNode(str(XSD.double)) and float(first[0].value) == 1.0
        assert first[1] == ox.NamedNode(f"{G1}#o1") and first[2] is None
        rest = list(res)
    assert len(rest) == 2
    assert list(res) == []  # closed: nothing more


def test_select_star_columns_in_order_of_appearance(store: Store) -> None:
    store.put_graphs(two_demos())
    q = PREFIX + "SELECT * WHERE { GRAPH ?g { ?o tkb:startTime ?start ; tkb:motion ?m } } ORDER BY ?start"
    with store.stream(q) as res:
        assert res.variables == ["g", "o", "start", "m"]
        first = next(res)
    assert first[0] == ox.NamedNode(G1) and first[1] == ox.NamedNode(f"{G1}#o1")
    assert float(first[2].value) == 1.0 and first[3] == ox.NamedNode(str(TKB.hold))
    res2 = store.query(q)
    assert res2.vars == ["g", "o", "start", "m"] and res2.rows[0]["m"] == TKB.hold


def test_stream_with_bindings_ask_and_graph(store: Store) -> None:
    store.put_graphs(two_demos())
    q = PREFIX + "SELECT ?o WHERE { GRAPH ?g { ?o tkb:motion ?m } }"
    with store.stream(q, {"m": TKB.screw}) as res:
        assert sorted(row[0].value for row in res) == [f"{G1}#o2", f"{G2}#o1"]
    with store.stream(PREFIX + "ASK { GRAPH ?g { ?o tkb:motion tkb:hold } }") as res:
        assert res.kind == "ask" and res.boolean is True and list(res) == []
    with store.stream(PREFIX + "CONSTRUCT { ?o a tkb:Screwing } WHERE { GRAPH ?g { ?o tkb:motion tkb:screw } }") as res:
        triples = list(res)
    assert res.kind == "graph" and all(isinstance(t, ox.Triple) for t in triples)
    assert {t.subject.value for t in triples} == {f"{G1}#o2", f"{G2}#o1"}


def test_stream_dataset_follows_the_protocol(store: Store) -> None:
    store.put_graphs(two_demos())
    names = PREFIX + "SELECT ?n WHERE { ?o tkb:name ?n }"
    in_graphs = PREFIX + "SELECT ?g ?n WHERE { GRAPH ?g { ?o tkb:name ?n } }"

    def run(q: str, **kw) -> list[tuple]:
        with store.stream(q, **kw) as res:
            return sorted(tuple(t.value if t is not None else None for t in row) for row in res)

    assert run(names) == []  # the store's own default graph is empty
    assert run(names, default_graph=[G2]) == [("screw_1",)]
    assert run(in_graphs, default_graph=[G2]) == []  # a side not given is empty
    assert run(in_graphs, named_graphs=[G2]) == [(G2, "screw_1")]
    assert run(names, default_graph=[], named_graphs=[G1]) == []
    assert run(names, union_default_graph=True) == [("hold_1",), ("screw_1",), ("screw_2",)]
    # with the union default graph, GRAPH still ranges over every named graph
    assert [g for g, _ in run(in_graphs, union_default_graph=True)] == [G1, G1, G2]


def test_stream_and_update_resolve_against_the_base_iri(store: Store) -> None:
    with store.stream("SELECT ?x WHERE { BIND(<rel> AS ?x) }", base_iri=EX + "base/") as res:
        assert [row[0].value for row in res] == [EX + "base/rel"]
    assert store.query("SELECT ?x WHERE { BIND(<a> AS ?x) }", base_iri=EX).values("x") == [URIRef(EX + "a")]
    store.update("INSERT DATA { GRAPH <g> { <s> <p> <o> } }", base_iri=EX)
    assert store.graphs() == [EX + "g"]
    assert set(store.get_graph(EX + "g")) == {(URIRef(EX + "s"), URIRef(EX + "p"), URIRef(EX + "o"))}


@pytest.mark.parametrize("bad", ["SELECT ?x WHERE { ?x ", "ASK { ?s ?p }"])
def test_stream_syntax_error(store: Store, bad: str) -> None:
    with pytest.raises(QuerySyntaxError):
        store.stream(bad)
    with pytest.raises(QuerySyntaxError):
        store.update("INSERT DATA { <a> <b> }", base_iri=EX)


def test_stream_is_dropped_on_its_own_thread(store: Store) -> None:
    """A result abandoned by an exception inside ``with`` (a deadline) is dropped there, so handing the
    exception and the stream to another thread (as the guard's future does) drops nothing native."""
    store.put_graphs(two_demos())
    handed: dict[str, object] = {}

    def worker() -> None:
        try:
            with store.stream("SELECT * WHERE { GRAPH ?g { ?s ?p ?o } }") as res:
                handed["res"] = res
                next(res)
                raise TimeoutError("past the deadline")
        except TimeoutError as exc:
            handed["exc"] = exc

    t = threading.Thread(target=worker)
    t.start()
    t.join()
    assert isinstance(handed["exc"], TimeoutError)
    dropped_wrongly: list[BaseException | None] = []
    hook, sys.unraisablehook = sys.unraisablehook, lambda u: dropped_wrongly.append(u.exc_value)
    try:
        handed.clear()  # the last references go here, on another thread (pyoxigraph reports it as unraisable)
    finally:
        sys.unraisablehook = hook
    assert dropped_wrongly == []


def test_default_graph_read_write(store: Store) -> None:
    store.put_graphs(two_demos())
    data = occ("dflt", 1, TKB.hold, 0.5)
    store.put_graph(None, data)
    assert isomorphic(store.get_graph(None), data)
    assert store.graphs() == sorted([G1, G2])  # no named graph appeared
    more = occ("dflt", 2, TKB.move, 0.7)
    store.merge_graph(None, more)
    assert isomorphic(store.get_graph(None), data + more)
    store.put_graph(None, more)  # replace
    assert isomorphic(store.get_graph(None), more)
    store.delete_graph(None)
    assert len(store.get_graph(None)) == 0
    assert len(store.get_graph(G1)) == 8 and len(store.get_graph(G2)) == 4  # untouched


def test_create_graph(store: Store) -> None:
    g = EX + "empty"
    store.create_graph(g)
    store.create_graph(g)  # again: no error
    assert len(store.get_graph(g)) == 0
    if store.graph_aware:
        assert store.has_graph(g)
    store.merge_graph(g, occ("e", 1, TKB.hold, 1.0))
    assert store.has_graph(g) and len(store.get_graph(g)) == 4


def test_merge_graph_adds_and_keeps_blank_nodes_apart(store: Store) -> None:
    store.put_graphs(two_demos())
    store.merge_graph(G2, occ("d2", 9, TKB.grasp, 5.0))
    assert len(store.get_graph(G2)) == 8 and len(store.get_graph(G1)) == 8
    g3 = EX + "new"
    b = Graph()
    b.add((BNode(), TKB.name, Literal("anon")))
    store.merge_graph(g3, b)  # creates the graph
    store.merge_graph(g3, b)  # the same blank node label again: a new node
    assert store.has_graph(g3)
    assert len(set(store.get_graph(g3).subjects(TKB.name, Literal("anon")))) == 2
    with pytest.raises(ValueError):
        store.merge_graph("urn:bad iri", b)


def test_patches_change_only_their_triples(store: Store) -> None:
    """put_graphs(patches=): DELETE DATA + INSERT DATA in the same update as the replacements."""
    from ontology.store import GraphPatch

    store.put_graphs(two_demos())
    before = store.get_graph(G1)
    if not store.patch_aware:
        return  # such a store gets whole graphs only (the ingestor asks the flag)
    removed = occ("d1", 1, TKB.hold, 1.0)
    added = occ("d1", 7, TKB.grasp, 7.0)
    store.put_graphs({G2: occ("d2", 5, TKB.hold, 5.0)}, patches={G1: GraphPatch(removed, added)})
    got = store.get_graph(G1)
    want = Graph()
    for t in before:
        if t not in removed:
            want.add(t)
    for t in added:
        want.add(t)
    assert isomorphic(got, want) and len(got) == len(want)
    assert isomorphic(store.get_graph(G2), occ("d2", 5, TKB.hold, 5.0))


def test_task_demo_index_lists_every_demonstration(store: Store) -> None:
    """queries/task_demo_index.rq: one row of "demo_id hash" lines, as task_demos.rq row by row."""
    from ingest.rdf import task_iri
    from queries import loader

    store.put_graphs(demo_abox())
    rows = loader.run(store, "task_demos", t=task_iri("ikea_lack")).rows
    index = loader.run(store, "task_demo_index", t=task_iri("ikea_lack")).rows
    lines = sorted(str(index[0]["index"]).split("\n")) if index else []
    assert lines == sorted(f"{r['demo_id']} {r['hash']}" for r in rows)


def _task_names(store: Store, calls: list[int]) -> list[str]:
    from queries import loader

    def compute() -> list[str]:
        calls.append(1)
        return [str(r["task"]) for r in loader.run(store, "task_names").rows]

    return store.memo("task_names", compute)


def _task(name: str) -> dict[str, Graph]:
    from ontology.vocab import task_graph

    g = Graph()
    t = URIRef(f"https://taskkb.org/data/task/{name}")
    g.add((t, RDF.type, TKB.AssemblyTask))
    g.add((t, TKB.name, Literal(name)))
    return {task_graph(name): g}


def test_memo_is_reused_until_a_write_and_never_stale(backend) -> None:
    """A memoised lookup (the task names) is computed once while nothing is written and again after
    every write through the handle; a store that cannot tell (a remote one without a shared counter)
    computes it every time rather than answer from before a write."""
    store = backend.store
    calls: list[int] = []
    store.put_graphs(_task("a"))
    assert _task_names(store, calls) == ["a"]
    assert _task_names(store, calls) == ["a"]
    assert len(calls) == (1 if store.exclusive else 2)
    store.put_graphs(_task("b"))
    assert _task_names(store, calls) == ["a", "b"]
    store.delete_graph(next(iter(_task("a"))))
    assert _task_names(store, calls) == ["b"]


def test_memo_sees_another_process_write_through_the_shared_counter(oxigraph_server, tmp_path) -> None:
    """Two API processes on one remote store and one queue: each handle memoises the task names under
    the queue's shared version, so a task written by the other one is seen at once, and nothing is
    recomputed while nobody writes."""
    from ingest.jobs import JobQueue
    from ontology.backends.profiles import open_remote

    url = f"oxigraph+{oxigraph_server.url}"
    a, b = open_remote(url), open_remote(url)
    a.update("DROP ALL")
    qa, qb = JobQueue(str(tmp_path / "jobs.sqlite")), JobQueue(str(tmp_path / "jobs.sqlite"))
    a.version_source, b.version_source = qa.version, qb.version
    calls: list[int] = []
    a.put_graphs(_task("a"))
    qa.bump_version()
    assert _task_names(a, calls) == ["a"]
    assert _task_names(a, calls) == ["a"]
    assert len(calls) == 1
    b.put_graphs(_task("b"))  # the other process writes, and counts it where both look
    qb.bump_version()
    assert _task_names(a, calls) == ["a", "b"]
    assert len(calls) == 2
    qa.close()
    qb.close()
