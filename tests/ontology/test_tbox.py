"""The TBox: it parses, owlready2 loads it, it covers docs/vocabulary.md, everything is labelled and
aligned, and the alignment is a true subset of SOMA/DUL."""

from __future__ import annotations

import re
from pathlib import Path

from rdflib import BNode, Graph, Literal, URIRef
from rdflib.namespace import OWL, RDF, RDFS
from testdata import ROOT

from ontology import alignment
from ontology.reasoning import ALIGNMENT_FILE, TBOX_FILE, tbox_sources
from ontology.vocab import DUL, SOMA, TKB

TERM_TYPES = (OWL.Class, OWL.ObjectProperty, OWL.DatatypeProperty, OWL.NamedIndividual)


def _tbox() -> Graph:
    return Graph().parse(TBOX_FILE, format="turtle")


def _terms(g: Graph) -> set[URIRef]:
    return {s for t in TERM_TYPES for s in g.subjects(RDF.type, t) if isinstance(s, URIRef) and s.startswith(str(TKB))}


def test_owlready2_loads_the_tbox(tmp_path: Path) -> None:
    import owlready2

    nt = tmp_path / "tbox.nt"
    nt.write_bytes(tbox_sources().serialize(format="nt", encoding="utf-8"))
    world = owlready2.World()
    world.get_ontology(nt.as_uri()).load()
    screwing = world[str(TKB.Screwing)]
    assert screwing is not None and isinstance(screwing, owlready2.ThingClass)
    assert world[str(TKB.motion)] is not None
    assert world[str(TKB.screw)] is not None


def test_every_vocabulary_term_is_defined() -> None:
    text = (ROOT / "docs" / "vocabulary.md").read_text()
    used = {TKB[m] for m in re.findall(r"`tkb:([A-Za-z][A-Za-z0-9]*)`", text)}
    # `tkb:<m>` style placeholders and list-item names such as tkb:idle are caught by the same regex.
    used |= {TKB[m] for m in re.findall(r"tkb:([A-Za-z][A-Za-z0-9]*)", text)}
    missing = used - _terms(_tbox())
    assert not missing, sorted(missing)


def test_every_term_has_label_and_comment() -> None:
    g = _tbox()
    for term in _terms(g):
        assert g.value(term, RDFS.label) is not None, term
        assert g.value(term, RDFS.comment) is not None, term


def test_every_class_and_property_is_aligned_to_soma_or_dul() -> None:
    """Each class/property reaches a SOMA/DUL IRI through its told super-class/property chain."""
    g = _tbox()

    def reaches(term: URIRef, rel: URIRef) -> bool:
        return any(str(o).startswith((str(DUL), str(SOMA))) for o in g.transitive_objects(term, rel) if o != term)

    for cls in g.subjects(RDF.type, OWL.Class):
        if isinstance(cls, BNode):
            continue
        assert reaches(cls, RDFS.subClassOf), cls
    for t in (OWL.ObjectProperty, OWL.DatatypeProperty):
        for p in g.subjects(RDF.type, t):
            assert reaches(p, RDFS.subPropertyOf), p


def test_alignment_declares_every_external_iri_the_tbox_builds_on() -> None:
    tbox, al = _tbox(), Graph().parse(ALIGNMENT_FILE, format="turtle")
    for rel in (RDFS.subClassOf, RDFS.subPropertyOf):
        for ext in tbox.objects(None, rel):
            if isinstance(ext, URIRef) and not ext.startswith(str(TKB)):
                assert (ext, RDF.type, None) in al, ext
    # The disjointness we rely on for the negative control.
    assert (DUL.Event, OWL.disjointWith, DUL.Object) in al or (DUL.Object, OWL.disjointWith, DUL.Event) in al


def test_alignment_is_a_subset_of_soma_and_dul_and_up_to_date(soma_dir: Path) -> None:
    upper = alignment.load_upper(soma_dir)
    al = Graph().parse(ALIGNMENT_FILE, format="turtle")
    for s, p, o in al:
        if isinstance(s, BNode) or s == alignment.ALIGNMENT_IRI:
            continue
        if isinstance(o, BNode):  # a universal restriction: the same one must be on the class in SOMA/DUL
            on, filler = al.value(o, OWL.onProperty), al.value(o, OWL.allValuesFrom)
            assert any(upper.value(r, OWL.onProperty) == on and upper.value(r, OWL.allValuesFrom) == filler
                       for r in upper.objects(s, RDFS.subClassOf)), (s, on, filler)
            continue
        assert (s, p, o) in upper, (s, p, o)
    regenerated = alignment.build_alignment(_tbox(), upper)
    named = {(s, o) for s, o in al.subject_objects(RDFS.subClassOf) if isinstance(o, URIRef)}
    assert named == {(s, o) for s, o in regenerated.subject_objects(RDFS.subClassOf) if isinstance(o, URIRef)}
    assert len(al) == len(regenerated), "alignment.ttl is stale: run python -m ontology.alignment"
    assert set(al.subject_objects(RDFS.subPropertyOf)) == set(regenerated.subject_objects(RDFS.subPropertyOf))


def _named_triples(g: Graph) -> set[tuple]:
    return {t for t in g if not any(isinstance(x, BNode) for x in t)}


def test_tbox_is_written_once_per_version_on_every_backend(backend) -> None:
    from ontology.store import Store
    from ontology.tbox import ensure_tbox, tbox_content, tbox_version
    from ontology.vocab import TBOX_GRAPH

    store: Store = backend.store
    assert ensure_tbox(store) is True
    want = tbox_content()
    got = backend.reopen().get_graph(TBOX_GRAPH)
    assert len(got) == len(want) and _named_triples(got) == _named_triples(want)
    assert ensure_tbox(backend.store) is False  # current: not rewritten
    # an older version in the store (or a researcher's edit that dropped the marker) is replaced whole
    stale = Graph()
    stale.add((URIRef(TBOX_GRAPH), OWL.versionInfo, Literal("tbox-sha256:old")))
    stale.add((TKB.Gone, RDF.type, OWL.Class))
    backend.store.put_graphs({TBOX_GRAPH: stale})
    assert ensure_tbox(backend.store) is True
    got = backend.store.get_graph(TBOX_GRAPH)
    assert (TKB.Gone, RDF.type, OWL.Class) not in got and len(got) == len(want)
    assert set(got.objects(URIRef(TBOX_GRAPH), OWL.versionInfo)) == {Literal(tbox_version())}


def test_tbox_graph_answers_class_questions_without_a_reasoner(store) -> None:
    from ontology.tbox import ensure_tbox

    ensure_tbox(store)
    q = ("PREFIX rdfs: <http://www.w3.org/2000/01/rdf-schema#> PREFIX dul: <" + str(DUL) + "> "
         "SELECT DISTINCT ?c { ?c rdfs:subClassOf* dul:Action }")
    classes = set(store.query(q, union_default_graph=True).values("c"))
    assert {TKB.ActionOccurrence, TKB.Screwing, TKB.Holding, TKB.HandingOver, DUL.Action} <= classes
    assert TKB.ActionPrimitive not in classes  # a dul:Task, not an action
