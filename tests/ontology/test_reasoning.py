"""HermiT on TBox + alignment + ABox: consistency, inferences, negative controls, the committed
inferred hierarchy; and (slow) the same on top of the full DUL + SOMA."""

from __future__ import annotations

import pytest
from abox import demo_abox, merged
from rdflib import Graph, Literal, URIRef
from rdflib.namespace import OWL, RDF, RDFS
from testdata import BUNDLED

from ontology.reasoning import (
    INFERRED_FILE,
    classify,
    committed_hash,
    inferred_hierarchy,
    tbox_graph,
    tbox_hash,
)
from ontology.vocab import DUL, SOMA, TBOX_GRAPH, TKB, demo_graph, task_graph

O3 = URIRef(demo_graph("demo01") + "#o3")
SCREW_PRIM = URIRef(task_graph("ikea_lack") + "#primitive-screw_table_leg1")
HOLD_PRIM = URIRef(task_graph("ikea_lack") + "#primitive-hold_table_top")


@pytest.fixture(scope="module")
def abox() -> Graph:
    return merged(demo_abox())


@pytest.fixture(scope="module")
def result(abox: Graph):
    return classify(abox)


def test_tbox_alignment_and_abox_are_consistent(result) -> None:
    assert result.consistent, result.message


def test_screw_occurrence_is_classified_as_screwing_and_dul_action(result) -> None:
    # o3 carries no rdf:type in the ABox: it is an ActionOccurrence via tkb:includesAction's range,
    # a tkb:Screwing via the defined class, and a dul:Action / dul:Event via the alignment.
    types = set(result.inferred.objects(O3, RDF.type))
    assert {TKB.ActionOccurrence, TKB.Screwing, DUL.Action, DUL.Event} <= types
    assert TKB.Holding not in types


def test_primitives_are_classified_by_role(result) -> None:
    assert TKB.MainAction in set(result.inferred.objects(SCREW_PRIM, RDF.type))
    hold = set(result.inferred.objects(HOLD_PRIM, RDF.type))
    assert TKB.AssistiveAction in hold and TKB.MainAction not in hold
    assert DUL.Task in hold


def test_negative_control_action_that_is_a_physical_object(abox: Graph) -> None:
    bad = Graph() + abox
    x = URIRef(demo_graph("demo01") + "#o99")
    bad.add((x, RDF.type, TKB.ActionOccurrence))
    bad.add((x, RDF.type, DUL.PhysicalObject))
    assert not classify(bad).consistent


def test_negative_control_two_motions(abox: Graph) -> None:
    """tkb:motion is functional and the motions are all different: screw + hold is a contradiction."""
    bad = Graph() + abox
    bad.add((O3, TKB.motion, TKB.hold))
    assert not classify(bad).consistent


def test_negative_control_wrong_datatype(abox: Graph) -> None:
    bad = Graph() + abox
    bad.add((URIRef(demo_graph("demo01") + "#o1"), TKB.startTime, Literal("soon")))
    assert not classify(bad).consistent


def test_committed_inferred_hierarchy_is_up_to_date() -> None:
    assert INFERRED_FILE.exists(), "run python -m ontology.reasoning --write"
    assert committed_hash() == tbox_hash(), "TBox changed: run python -m ontology.reasoning --write"
    committed = Graph().parse(INFERRED_FILE, format="turtle")
    fresh = inferred_hierarchy()
    strip = {(s, p, o) for s, p, o in fresh if p != OWL.versionInfo}
    assert strip == {(s, p, o) for s, p, o in committed if p != OWL.versionInfo}


def test_tbox_graph_carries_the_inferred_closure() -> None:
    g = tbox_graph()
    assert (TKB.Screwing, RDFS.subClassOf, DUL.Event) in g
    assert (TKB.Hand, RDFS.subClassOf, SOMA.PhysicalEffector) in g
    assert (TKB.performedBy, RDFS.subPropertyOf, DUL.involvesAgent) in g
    assert TBOX_GRAPH.endswith("tbox")


@pytest.mark.slow
@pytest.mark.timeout(2400)
def test_full_soma_dul_and_our_terminology_are_consistent(soma_dir) -> None:
    """HermiT on the full DUL + SOMA + our terminology + alignment (minutes; CI runs it).

    Our individuals stay out (see ``ontology.reasoning.terminology``): with them HermiT on the full
    SOMA ran for more than 35 minutes here; TBox + alignment + ABox are checked in seconds above.
    """
    from ontology.reasoning import terminology

    soma = soma_dir
    assert (soma / "SOMA.owl").exists()
    res = classify(None, with_soma=soma, tbox=terminology())
    print(f"full SOMA + DUL + taskkb terminology: consistent={res.consistent} in {res.seconds:.0f} s")
    assert res.consistent, res.message
    ours = [c for c in res.unsatisfiable if c.startswith(str(TKB))]
    assert ours == [], f"unsatisfiable under the full SOMA: {ours}"
    ancestors = set(res.inferred.objects(TKB.Screwing, RDFS.subClassOf))
    assert {TKB.ActionOccurrence, DUL.Action, DUL.Event} <= ancestors
    assert DUL.PhysicalObject in set(res.inferred.objects(TKB.TableLeg, RDFS.subClassOf))
    assert SOMA.Motion in set(res.inferred.objects(TKB.Motion, RDFS.subClassOf))


def test_real_writer_abox_is_consistent(tmp_path) -> None:
    """The graphs the real writer (ingest.pipeline -> ingest.rdf) stores for the bundled
    demonstrations pass HermiT with the TBox + alignment, and their occurrences classify."""

    from ingest.formats import parse_file
    from ingest.pipeline import Ingestor
    from ontology.arrays import ArrayStore
    from ontology.store import open_store

    bundled = sorted(BUNDLED.glob("*.truth.json"))
    assert bundled, "no bundled demonstrations"
    store = open_store("memory")
    ing = Ingestor(store, ArrayStore(tmp_path / "arrays"))
    for path in bundled:
        ing.ingest(parse_file(str(path)))
    abox = Graph()
    for g in store.graphs():
        abox += store.get_graph(g)
    res = classify(abox)
    assert res.consistent, res.message
    screws = set(abox.subjects(TKB.motion, TKB.screw))
    occurrences = {s for s in screws if (None, TKB.includesAction, s) in abox}
    assert occurrences
    for o in occurrences:
        assert {TKB.Screwing, DUL.Action} <= set(res.inferred.objects(o, RDF.type))


def test_classify_leaves_its_arguments_alone(abox: Graph) -> None:
    from ontology.reasoning import terminology

    tbox = terminology()
    before_t, before_a = set(tbox), set(abox)
    classify(abox, tbox=tbox)
    assert set(tbox) == before_t and set(abox) == before_a
