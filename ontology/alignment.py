"""Build ``ontology/alignment.ttl``: the few SOMA/DUL axioms the taskkb TBox relies on.

The TBox (``taskkb.ttl``) names SOMA/DUL classes and properties as its super-classes and
super-properties. So that a clone reasons correctly without ``../shared``, this module extracts from
the real SOMA + DUL files exactly the axioms about those IRIs that matter for our reasoning:

- every named super-class chain up to ``dul:Entity``, and every named super-property chain;
- the domains and ranges of those properties (and the chains above those classes);
- the inverses of those properties, and the universal restrictions (``owl:allValuesFrom`` a named
  class) on classes of the closure along properties of the closure, e.g. dul:Role: only classifies
  dul:Object, dul:Object: only isClassifiedBy dul:Role; these are what make a misaligned property
  clash (existential restrictions cannot, and are left out);
- the disjointness axioms between classes of that closure (``owl:disjointWith`` pairs, and
  ``owl:AllDisjointClasses`` restricted to the closure, which the full axiom entails).

Every axiom written is an axiom of SOMA/DUL (an AllDisjointClasses restricted to fewer members is
entailed by the original), so the alignment is consistent with the full ontologies by construction;
``tests/ontology`` checks that. Property characteristics (dul:associatedWith is symmetric and
transitive) are left out: we do not rely on them, and they only slow HermiT down.

Regenerate with ``python -m ontology.alignment [SOMA_DIR]`` (default ``tests/data/soma``).
Cost: one parse of DUL + SOMA (~1 s) and a closure walk linear in the triples touched.
"""

from __future__ import annotations

import sys
from pathlib import Path

from rdflib import BNode, Graph, Literal, URIRef
from rdflib.collection import Collection
from rdflib.namespace import OWL, RDF, RDFS

from ontology.vocab import DUL, SOMA

HERE = Path(__file__).resolve().parent
TBOX = HERE / "taskkb.ttl"
ALIGNMENT = HERE / "alignment.ttl"
DEFAULT_SOMA = HERE.parent / "tests" / "data" / "soma"  # the test fixture a source checkout has
ALIGNMENT_IRI = URIRef("https://taskkb.org/ont/taskkb/alignment")


def _external(term: object) -> bool:
    return isinstance(term, URIRef) and (str(term).startswith(str(DUL)) or str(term).startswith(str(SOMA)))


def load_upper(soma_dir: Path, home: bool = False) -> Graph:
    """DUL + SOMA (+ SOMA-HOME) parsed by rdflib.

    Parameters
    ----------
    soma_dir : Path
        A directory with ``DUL.owl`` and ``SOMA.owl`` (RDF/XML), and ``SOMA-HOME.owl`` if ``home``.
    home : bool
        Also parse ``SOMA-HOME.owl``.

    Returns
    -------
    rdflib.Graph

    Raises
    ------
    OSError
        If a file is missing.
    """
    g = Graph()
    names = ["DUL.owl", "SOMA.owl"] + (["SOMA-HOME.owl"] if home else [])
    for name in names:
        g.parse(soma_dir / name, format="xml")
    return g


def build_alignment(tbox: Graph, upper: Graph) -> Graph:
    """The SOMA/DUL axioms above the external IRIs ``tbox`` uses as super-classes/properties.

    A worklist closure: starting from the DUL/SOMA objects of the TBox's ``rdfs:subClassOf`` and
    ``rdfs:subPropertyOf``, it collects, in ``upper``, the named super-class and super-property
    chains, the properties' domains, ranges and inverses, and the classes of the universal
    restrictions along properties of the closure, until nothing new is reached; then the
    restrictions and the disjointness axioms restricted to the closure (see the module docstring).

    Parameters
    ----------
    tbox : rdflib.Graph
        The taskkb TBox (``taskkb.ttl``).
    upper : rdflib.Graph
        DUL + SOMA (:func:`load_upper`).

    Returns
    -------
    rdflib.Graph
        The alignment, with an ``owl:Ontology`` header (``ALIGNMENT_IRI``); every axiom in it is an
        axiom of ``upper`` or entailed by one.

    Notes
    -----
    Linear in the triples of ``upper`` about the closure's IRIs (each IRI is expanded once), plus a
    pass over ``upper``'s ``owl:AllDisjointClasses`` axioms.

    Examples
    --------
    >>> from rdflib import Graph, URIRef
    >>> from rdflib.namespace import RDFS
    >>> upper = Graph()
    >>> _ = upper.add((DUL.Action, RDFS.subClassOf, DUL.Event))
    >>> _ = upper.add((DUL.Event, RDFS.subClassOf, DUL.Entity))
    >>> tbox = Graph()
    >>> _ = tbox.add((URIRef("https://taskkb.org/ont/taskkb#Grasp"), RDFS.subClassOf, DUL.Action))
    >>> out = build_alignment(tbox, upper)
    >>> sorted((s.split("#")[-1], o.split("#")[-1]) for s, o in out.subject_objects(RDFS.subClassOf))
    [('Action', 'Event'), ('Event', 'Entity')]
    """
    classes: set[URIRef] = set()
    props: set[URIRef] = set()
    todo_c = [o for o in tbox.objects(None, RDFS.subClassOf) if _external(o)]
    todo_p = [o for o in tbox.objects(None, RDFS.subPropertyOf) if _external(o)]
    out = Graph()
    out.bind("dul", DUL)
    out.bind("soma", SOMA)
    out.bind("owl", OWL)
    restrictions: list[tuple[URIRef, URIRef, URIRef]] = []
    while todo_c or todo_p:
        while todo_p:
            p = todo_p.pop()
            if p in props:
                continue
            props.add(p)
            for t in upper.objects(p, RDF.type):
                if t in (OWL.ObjectProperty, OWL.DatatypeProperty):
                    out.add((p, RDF.type, t))
            for sup in upper.objects(p, RDFS.subPropertyOf):
                if _external(sup):
                    out.add((p, RDFS.subPropertyOf, sup))
                    todo_p.append(sup)
            for rel in (RDFS.domain, RDFS.range):
                for c in upper.objects(p, rel):
                    if isinstance(c, URIRef):
                        out.add((p, rel, c))
                        if _external(c):
                            todo_c.append(c)
            # Inverses, so that a universal restriction on the inverse (Role: only classifies Object) binds.
            for a, b in [*((p, o) for o in upper.objects(p, OWL.inverseOf)), *((x, p) for x in upper.subjects(OWL.inverseOf, p))]:
                if _external(a) and _external(b):
                    out.add((a, OWL.inverseOf, b))
                    todo_p.extend((a, b))
        while todo_c:
            c = todo_c.pop()
            if c in classes:
                continue
            classes.add(c)
            out.add((c, RDF.type, OWL.Class))
            for sup in upper.objects(c, RDFS.subClassOf):
                if _external(sup):
                    out.add((c, RDFS.subClassOf, sup))
                    todo_c.append(sup)
                elif isinstance(sup, BNode) and (sup, RDF.type, OWL.Restriction) in upper:
                    on, filler = upper.value(sup, OWL.onProperty), upper.value(sup, OWL.allValuesFrom)
                    if _external(on) and _external(filler):
                        restrictions.append((c, on, filler))
        # Universal restrictions along properties of the closure: they are what makes a misuse clash.
        for _, on, filler in restrictions:
            if on in props and filler not in classes:
                todo_c.append(filler)
    for c, on, filler in sorted(set(restrictions)):
        if on in props:
            r = BNode()
            out.add((r, RDF.type, OWL.Restriction))
            out.add((r, OWL.onProperty, on))
            out.add((r, OWL.allValuesFrom, filler))
            out.add((c, RDFS.subClassOf, r))
    for c in classes:
        for d in upper.objects(c, OWL.disjointWith):
            if d in classes:
                out.add((c, OWL.disjointWith, d))
    for ax in upper.subjects(RDF.type, OWL.AllDisjointClasses):
        members = [m for m in Collection(upper, next(upper.objects(ax, OWL.members))) if m in classes]
        if len(members) >= 2:
            node = BNode()
            out.add((node, RDF.type, OWL.AllDisjointClasses))
            lst = BNode()
            Collection(out, lst, members)
            out.add((node, OWL.members, lst))
    out.add((ALIGNMENT_IRI, RDF.type, OWL.Ontology))
    out.add((ALIGNMENT_IRI, RDFS.label, Literal("taskkb alignment to SOMA/DUL")))
    out.add((ALIGNMENT_IRI, RDFS.comment, Literal(
        "The SOMA/DUL axioms the taskkb TBox relies on, extracted from SOMA (ease-crc/soma, LGPL-3.0) and "
        "its DUL copy by ontology/alignment.py: super-class and super-property chains, domains, ranges and "
        "disjointness. A subset of SOMA/DUL, so consistent with them.")))
    return out


def main(argv: list[str]) -> int:
    """``python -m ontology.alignment [SOMA_DIR]``: rewrite ``ontology/alignment.ttl``; returns 0."""
    soma_dir = Path(argv[0]) if argv else DEFAULT_SOMA
    tbox = Graph().parse(TBOX)
    out = build_alignment(tbox, load_upper(soma_dir))
    header = ("# Generated by `python -m ontology.alignment` from SOMA/DUL (see ../shared/ontologies/soma/PROVENANCE.md).\n"
              "# Do not edit by hand; tests/ontology checks it is a subset of SOMA + DUL.\n")
    ALIGNMENT.write_text(header + out.serialize(format="turtle"))
    print(f"wrote {ALIGNMENT} ({len(out)} triples)")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
