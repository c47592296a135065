"""SHACL shapes (``ontology/shapes.ttl``): every graph the real writer makes, for the bundled and for
simulated demonstrations (2 and 4 legs, several leg orders, from tracks and from ground-truth
segments), conforms; each kind of broken graph is caught, with a report naming what is wrong."""

from __future__ import annotations

from pathlib import Path

import pytest
from rdflib import Graph, Literal, URIRef
from rdflib.namespace import RDF, XSD
from testdata import BUNDLED

from ingest.formats import parse_document, parse_file
from ingest.parser.simulate import simulate
from ingest.pipeline import Ingestor
from ontology.arrays import ArrayStore
from ontology.shapes import validate
from ontology.store import open_store
from ontology.vocab import PROV, TKB, demo_graph, task_graph

SIMULATED = [(21, 2, [1, 0], "tracks"), (22, 4, [2, 0, 3, 1], "tracks"), (23, 4, None, "truth"),
             (24, 2, None, "truth")]


@pytest.fixture(scope="module")
def written(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Graph]:
    """Every graph the writer stores for the bundled demonstrations (task ikea_lack) and for simulated
    ones (task sim_lack, a second task)."""
    store = open_store("memory")
    ing = Ingestor(store, ArrayStore(tmp_path_factory.mktemp("arrays")))
    for path in sorted(BUNDLED.glob("*.tracks.json")):
        ing.ingest(parse_file(str(path)))
    for seed, legs, order, kind in SIMULATED:
        tracks, truth = simulate(seed, legs=legs, leg_order=order, demo_id=f"sim-{seed}")
        doc = tracks if kind == "tracks" else truth
        doc["task"] = "sim_lack"
        ing.ingest(parse_document(doc))
    return {g: store.get_graph(g) for g in store.graphs()}


def test_every_written_graph_conforms(written: dict[str, Graph]) -> None:
    assert task_graph("ikea_lack") in written and task_graph("sim_lack") in written
    assert sum(g.startswith(demo_graph("")) for g in written) == 4 + len(SIMULATED)
    for name, g in written.items():
        v = validate(g)
        assert v.conforms, f"{name}:\n{v.report[:2000]}"


def _demo(written: dict[str, Graph]) -> tuple[Graph, URIRef]:
    g = Graph() + written[demo_graph("lack-sim-01")]
    occ = next(o for o in g.subjects(TKB.motion, TKB.screw) if (o, RDF.type, TKB.ActionOccurrence) in g)
    return g, occ


def _task(written: dict[str, Graph]) -> Graph:
    return Graph() + written[task_graph("ikea_lack")]


def test_an_occurrence_that_ends_before_it_starts(written: dict[str, Graph]) -> None:
    g, occ = _demo(written)
    start = g.value(occ, TKB.startTime)
    g.set((occ, TKB.endTime, Literal(float(start) - 1.0, datatype=XSD.double)))
    v = validate(g)
    assert not v.conforms and v.violations == 1 and "starts before it ends" in v.report and str(occ) in v.report


def test_an_occurrence_with_two_motions_or_without_one(written: dict[str, Graph]) -> None:
    g, occ = _demo(written)
    g.add((occ, TKB.motion, TKB.hold))
    assert "exactly one motion" in validate(g).report
    g.remove((occ, TKB.motion, None))
    assert "exactly one motion" in validate(g).report


def test_a_main_occurrence_with_two_agents(written: dict[str, Graph]) -> None:
    g, occ = _demo(written)
    agents = set(g.objects(None, TKB.hasAgent))
    for a in agents:
        g.add((occ, TKB.performedBy, a))
    v = validate(g)
    assert not v.conforms and "only a joint occurrence" in v.report
    joint = next(o for o in g.subjects(TKB.collaborationRole, TKB.JointRole) if (o, RDF.type, TKB.ActionOccurrence) in g)
    assert len(set(g.objects(joint, TKB.performedBy))) == 2  # the writer's joint handover: two agents, conforms


def test_an_observed_pair_without_its_main_occurrence(written: dict[str, Graph]) -> None:
    g, _ = _demo(written)
    pair = next(g.subjects(RDF.type, TKB.ObservedPair))
    g.remove((pair, TKB.mainAction, None))
    assert "one main occurrence" in validate(g).report


def test_a_primitive_without_role_or_with_no_occurrences(written: dict[str, Graph]) -> None:
    g = _task(written)
    prim = next(g.subjects(RDF.type, TKB.ActionPrimitive))
    g.remove((prim, TKB.collaborationRole, None))
    g.set((prim, TKB.occurrenceCount, Literal(0, datatype=XSD.integer)))
    v = validate(g)
    assert "exactly one collaboration role" in v.report and "counts its occurrences" in v.report


def test_a_primitive_whose_mean_exceeds_its_max(written: dict[str, Graph]) -> None:
    g = _task(written)
    prim = next(g.subjects(RDF.type, TKB.ActionPrimitive))
    g.set((prim, TKB.meanDuration, Literal(float(g.value(prim, TKB.maxDuration)) + 1, datatype=XSD.double)))
    assert not validate(g).conforms


def test_a_pair_without_support_or_main_primitive(written: dict[str, Graph]) -> None:
    g = _task(written)
    pair = next(g.subjects(RDF.type, TKB.CooperativePair))
    g.remove((pair, TKB.support, None))
    g.remove((pair, TKB.mainAction, None))
    v = validate(g)
    assert "has its support" in v.report and "one main primitive" in v.report


def test_an_edge_to_a_node_of_another_task_graph(written: dict[str, Graph]) -> None:
    g = _task(written)
    edge = next(g.subjects(RDF.type, TKB.PrecedenceEdge))
    foreign = URIRef(task_graph("other") + "#node-x")
    g.add((foreign, RDF.type, TKB.TaskGraphNode))
    g.add((foreign, TKB.name, Literal("x", datatype=XSD.string)))
    g.set((edge, TKB.targetNode, foreign))
    v = validate(g)
    assert not v.conforms and "joins two nodes of its own task graph" in v.report


def test_the_shapes_file_parses_and_targets_every_written_class() -> None:
    from ontology.shapes import SHAPES_FILE, shapes

    assert Path(SHAPES_FILE).exists()
    from rdflib.namespace import SH

    targets = set(shapes().objects(None, SH.targetClass))
    assert {TKB.Demonstration, TKB.ActionOccurrence, TKB.ObservedPair, TKB.ActionPrimitive, TKB.CooperativePair,
            TKB.PrecedenceEdge, TKB.TaskGraph, TKB.TaskGraphNode} <= targets


def test_when_ingested_is_one_xsd_datetime(written: dict[str, Graph]) -> None:
    g, _ = _demo(written)
    d = next(g.subjects(RDF.type, TKB.Demonstration))
    assert g.value(d, PROV.generatedAtTime).datatype == XSD.dateTime  # the writer's commit time
    g.set((d, PROV.generatedAtTime, Literal("yesterday")))
    assert "prov:generatedAtTime, an xsd:dateTime" in validate(g).report
    g.set((d, PROV.generatedAtTime, Literal("2026-12-15T12:00:00Z", datatype=XSD.dateTime)))
    g.add((d, PROV.generatedAtTime, Literal("2026-12-15T13:00:00Z", datatype=XSD.dateTime)))
    assert "at most one prov:generatedAtTime" in validate(g).report
    g.remove((d, PROV.generatedAtTime, None))  # graphs written before it was recorded conform
    assert validate(g).conforms
