"""Store speed: pyoxigraph (embedded store, in memory) vs an rdflib in-memory Dataset, side by side.

Loads ~100k+ triples shaped like taskkb's (one named graph per demonstration: agents, hands, objects,
occurrences with times and trajectories by reference, observed pairs; one task graph with primitives),
then times taskkb's query shapes on both and prints the ratios (rdflib time / oxigraph time).
Run: ``.venv/bin/python bench/bench_store.py [--demos N]``.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

from rdflib import Dataset, Graph, Literal, URIRef
from rdflib.namespace import RDF, XSD

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from ontology.backends.oxigraph import OxigraphStore  # noqa: E402
from ontology.vocab import TKB, demo_graph, task_graph  # noqa: E402

MOTIONS = [TKB.grasp, TKB.move, TKB.handover, TKB.screw, TKB.hold]
PREFIX = "PREFIX tkb: <https://taskkb.org/ont/taskkb#>\n"
QUERIES = {
    "occurrences of a motion (bound)": (PREFIX + """
SELECT ?motion ?o ?s ?e WHERE { GRAPH ?g { ?o tkb:motion ?motion ; tkb:startTime ?s ; tkb:endTime ?e } }""",
                                        {"motion": TKB.screw}),
    "one demonstration's timeline": (PREFIX + """
SELECT ?g ?o ?m ?s ?agent WHERE { GRAPH ?g { ?d tkb:includesAction ?o . ?o tkb:motion ?m ; tkb:startTime ?s ;
  tkb:performedBy ?agent } } ORDER BY ?s""", None),
    "count per motion (aggregate)": (PREFIX + """
SELECT ?m (COUNT(?o) AS ?n) (AVG(?dur) AS ?mean) WHERE { GRAPH ?g { ?o tkb:motion ?m ; tkb:duration ?dur } } GROUP BY ?m""", None),
    "pairs with meantime + allen": (PREFIX + """
SELECT ?p ?main ?a ?rel WHERE { GRAPH ?g { ?p a tkb:ObservedPair ; tkb:constraint tkb:meantime ; tkb:mainAction ?main ;
  tkb:assistiveAction ?a ; tkb:allenRelation ?rel } }""", None),
    "primitive lookup (task graph)": (PREFIX + """
SELECT ?name ?prim ?mean WHERE { GRAPH ?g { ?prim a tkb:ActionPrimitive ; tkb:name ?name ; tkb:meanDuration ?mean } }""",
                                      {"name": Literal("screw_table_leg3")}),
    "regex over names": (PREFIX + """
SELECT ?o ?n WHERE { GRAPH ?g { ?o tkb:name ?n FILTER REGEX(?n, "^hold") } }""", None),
}


def build(n_demos: int) -> dict[str, Graph]:
    """{graph: triples} of ``n_demos`` synthetic LACK demonstrations + the task graph."""
    d2 = lambda x: Literal(float(x), datatype=XSD.double)  # noqa: E731
    out: dict[str, Graph] = {}
    t = task_graph("ikea_lack") + "#"
    for i in range(n_demos):
        d = demo_graph(f"bench{i:04d}") + "#"
        g = Graph()
        demo = URIRef(d + "demo")
        g.add((demo, RDF.type, TKB.Demonstration))
        g.add((demo, TKB.name, Literal(f"bench{i:04d}")))
        for a in ("h1", "h2"):
            g.add((demo, TKB.hasAgent, URIRef(d + f"agent-{a}")))
            g.add((URIRef(d + f"agent-{a}"), RDF.type, TKB.Human))
        for k in range(40):
            o = URIRef(d + f"o{k}")
            m = MOTIONS[k % len(MOTIONS)]
            name = f"{m.split('#')[-1]}_table_leg{k % 4}"
            g.add((demo, TKB.includesAction, o))
            g.add((o, RDF.type, TKB.ActionOccurrence))
            g.add((o, TKB.motion, m))
            g.add((o, TKB.name, Literal(name)))
            g.add((o, TKB.performedBy, URIRef(d + ("agent-h1" if m == TKB.screw else "agent-h2"))))
            g.add((o, TKB.startTime, d2(k * 2.0)))
            g.add((o, TKB.endTime, d2(k * 2.0 + 1.5)))
            g.add((o, TKB.duration, d2(1.5)))
            g.add((o, TKB.actsOn, URIRef(t + f"object-table_leg{k % 4}")))
            g.add((o, TKB.hasTrajectory, URIRef(d + f"traj-o{k}")))
            g.add((URIRef(d + f"traj-o{k}"), TKB.arrayId, Literal(f"demo/bench{i:04d}/o{k}")))
            g.add((URIRef(d + f"traj-o{k}"), TKB.frames, Literal(45)))
        for k in range(8):
            p = URIRef(d + f"pair-{k}")
            g.add((p, RDF.type, TKB.ObservedPair))
            g.add((p, TKB.mainAction, URIRef(d + f"o{5 * k + 3}")))
            g.add((p, TKB.assistiveAction, URIRef(d + f"o{5 * k + 4}")))
            g.add((p, TKB.constraint, TKB.meantime if k % 2 else TKB.prior))
            g.add((p, TKB.allenRelation, Literal("contains" if k % 2 else "before")))
        out[demo_graph(f"bench{i:04d}")] = g
    s = Graph()
    for m in MOTIONS:
        for leg in range(4):
            name = f"{m.split('#')[-1]}_table_leg{leg}"
            p = URIRef(t + f"primitive-{name}")
            s.add((p, RDF.type, TKB.ActionPrimitive))
            s.add((p, TKB.name, Literal(name)))
            s.add((p, TKB.meanDuration, d2(1.5)))
    out[task_graph("ikea_lack")] = s
    return out


def timed(fn, repeat: int) -> float:
    runs = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        runs.append(time.perf_counter() - t0)
    return statistics.median(runs)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--demos", type=int, default=200)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    graphs = build(args.demos)
    n = sum(len(g) for g in graphs.values())

    ox = OxigraphStore(None)
    t_ox_load = timed(lambda: ox.put_graphs(graphs), 1)
    ds = Dataset()

    def rdflib_load() -> None:
        for g, data in graphs.items():
            ctx = ds.graph(URIRef(g))
            for tr in data:
                ctx.add(tr)

    t_rl_load = timed(rdflib_load, 1)
    print(f"{n} triples in {len(graphs)} named graphs")
    print(f"{'operation':36s} {'oxigraph s':>11s} {'rdflib s':>10s} {'rdflib/oxigraph':>16s}")
    print(f"{'load (one transaction vs adds)':36s} {t_ox_load:11.3f} {t_rl_load:10.3f} {t_rl_load / t_ox_load:16.1f}")
    for label, (q, b) in QUERIES.items():
        n_ox = len(ox.query(q, b).rows)
        n_rl = len(list(ds.query(q, initBindings=b or {})))
        assert n_ox == n_rl, (label, n_ox, n_rl)
        t_ox = timed(lambda q=q, b=b: ox.query(q, b), args.repeat)
        t_rl = timed(lambda q=q, b=b: list(ds.query(q, initBindings=b or {})), args.repeat)
        print(f"{label:36s} {t_ox:11.4f} {t_rl:10.4f} {t_rl / t_ox:16.1f}   ({n_ox} rows)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
