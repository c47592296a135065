"""``ontology/taskkb.owl``: generated from the Turtle (in sync), one ontology with no imports, loadable
by owlready2 (which cannot read Turtle), and consistent under HermiT as a tool would open it."""

from __future__ import annotations

from rdflib import Graph
from rdflib.compare import isomorphic
from rdflib.namespace import OWL, RDF

from ontology.owl_document import OWL_FILE, TBOX_IRI, main, serialize, single_ontology, tbox_document
from ontology.reasoning import check_document, tbox_sources
from ontology.vocab import TKB


def test_taskkb_owl_is_in_sync_with_the_turtle() -> None:
    assert main(["--check"]) == 0, "run `make owl`"
    assert isomorphic(Graph().parse(OWL_FILE, format="xml"), tbox_document())


def test_taskkb_owl_is_one_ontology_without_imports() -> None:
    g = Graph().parse(OWL_FILE, format="xml")
    assert set(g.subjects(RDF.type, OWL.Ontology)) == {TBOX_IRI}
    assert not list(g.triples((None, OWL.imports, None)))
    # everything of the TBox and the alignment is in it, except the alignment's own header
    assert len(g) == len(tbox_sources()) - len(list(tbox_sources().triples((
        next(s for s in tbox_sources().subjects(RDF.type, OWL.Ontology) if s != TBOX_IRI), None, None))))


def test_owlready2_loads_taskkb_owl() -> None:
    import owlready2

    world = owlready2.World()
    onto = world.get_ontology(OWL_FILE.as_uri()).load()
    assert onto.base_iri.startswith(str(TBOX_IRI))
    screwing = world[str(TKB.Screwing)]
    assert isinstance(screwing, owlready2.ThingClass)
    assert world[str(TKB.ActionOccurrence)] in screwing.is_a
    assert len(screwing.equivalent_to) == 1  # the hasValue definition survived RDF/XML


def test_hermit_finds_taskkb_owl_consistent() -> None:
    res = check_document(OWL_FILE)
    assert res.consistent, res.message
    assert res.unsatisfiable == []


def test_serialize_is_deterministic_and_single_ontology_drops_other_headers() -> None:
    doc = tbox_document()
    assert serialize(doc) == serialize(Graph() + doc)
    merged = single_ontology([tbox_sources(), doc], TBOX_IRI)
    assert set(merged.subjects(RDF.type, OWL.Ontology)) == {TBOX_IRI}
