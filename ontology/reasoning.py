"""HermiT reasoning over the taskkb TBox (+ alignment, + an ABox, + optionally full SOMA/DUL).

Policy: the service never reasons per request. The TBox is classified once when it changes
(``python -m ontology.reasoning --write``), the inferred class hierarchy is committed under
``ontology/inferred/``, and :func:`tbox_graph` (TBox + alignment + inferred hierarchy) is what the
service loads into ``data:tbox`` at start-up. SPARQL then finds e.g. every dul:Action with
``?x a/rdfs:subClassOf* dul:Action`` without a reasoner.

HermiT runs through owlready2 on the *whole world* (``sync_reasoner(world)``): passing a list of
ontologies would leave imported ones out. Cost: TBox + alignment + a demonstration ABox, a few
seconds (JVM start included); with full DUL + SOMA, minutes (docs/ontology.md has the timings).

References
----------
B. Glimm, I. Horrocks, B. Motik, G. Stoilos, Z. Wang, "HermiT: An OWL 2 Reasoner", Journal of
Automated Reasoning 53(3), 2014. J.-B. Lamy, "Owlready: Ontology-oriented programming in Python
with automatic classification and high level constructs for biomedical ontologies", Artificial
Intelligence in Medicine 80, 2017.
"""

from __future__ import annotations

import argparse
import hashlib
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

from rdflib import BNode, Graph, Literal, URIRef
from rdflib.namespace import OWL, RDF, RDFS

HERE = Path(__file__).resolve().parent
TBOX_FILE = HERE / "taskkb.ttl"
ALIGNMENT_FILE = HERE / "alignment.ttl"
INFERRED_FILE = HERE / "inferred" / "hierarchy.ttl"
INFERRED_IRI = URIRef("https://taskkb.org/ont/taskkb/inferred")
_HASH_PREFIX = "tbox-sha256:"


@dataclass
class ReasoningResult:
    """The outcome of one HermiT run (:func:`classify`).

    Attributes
    ----------
    consistent : bool
        Whether the ontology (TBox + alignment + ABox ...) is consistent.
    inferred : rdflib.Graph
        For every named class its named super-classes (``rdfs:subClassOf``, transitive closure), and
        for every named individual all its named types (``rdf:type``, asserted + inferred,
        transitively). Empty when inconsistent.
    seconds : float
        Wall time of the run, JVM start included.
    message : str
        HermiT's explanation when inconsistent (first 500 characters).
    unsatisfiable : list of str
        IRIs of the named classes equivalent to ``owl:Nothing``.
    """

    consistent: bool
    inferred: Graph = field(default_factory=Graph)
    seconds: float = 0.0
    message: str = ""
    unsatisfiable: list[str] = field(default_factory=list)


def tbox_hash() -> str:
    """sha256 over the TBox and alignment files, as stored in the committed inferred hierarchy.

    Returns
    -------
    str
        64 hex digits of the bytes of ``taskkb.ttl`` followed by ``alignment.ttl``.

    Examples
    --------
    >>> len(tbox_hash())
    64
    """
    h = hashlib.sha256()
    for f in (TBOX_FILE, ALIGNMENT_FILE):
        h.update(f.read_bytes())
    return h.hexdigest()


def tbox_sources() -> Graph:
    """The asserted TBox and alignment (``taskkb.ttl`` + ``alignment.ttl``), no inferences.

    Returns
    -------
    rdflib.Graph
        A new graph on each call.
    """
    g = Graph()
    g.parse(TBOX_FILE, format="turtle")
    g.parse(ALIGNMENT_FILE, format="turtle")
    return g


def _named(entity: object) -> str | None:
    iri = getattr(entity, "iri", None)
    if not iri or iri == str(OWL.Thing):
        return None
    return iri


def terminology() -> Graph:
    """TBox + alignment without the individuals (motions, roles, constraints) and the classes defined
    by them (``hasValue``, ``AllDifferent``): the purely terminological part.

    HermiT's cost on the full SOMA grows steeply with named individuals (PROVENANCE of the SOMA copy:
    205 s for DUL + SOMA, 750-800 s with a 25-individual ABox; here the full TBox with its 14
    individuals did not finish in 35 minutes). The full-SOMA check therefore reasons over this part,
    while TBox + alignment + ABox are checked in seconds without SOMA.

    Returns
    -------
    rdflib.Graph
        :func:`tbox_sources` without every ``owl:NamedIndividual`` and ``owl:AllDifferent`` (with
        the blank-node trees below them) and without the ``owl:equivalentClass`` definitions that
        use ``owl:hasValue``.

    Notes
    -----
    O(triples): one pass over the individuals and the equivalences, each tree walked once.
    """
    g = tbox_sources()
    for ind in set(g.subjects(RDF.type, OWL.NamedIndividual)) | set(g.subjects(RDF.type, OWL.AllDifferent)):
        _drop_tree(g, ind)
    for cls, node in list(g.subject_objects(OWL.equivalentClass)):
        if any(p == OWL.hasValue for _, p, _ in _tree(g, node)):
            g.remove((cls, OWL.equivalentClass, node))
            _drop_tree(g, node)
    return g


def _tree(g: Graph, node: object) -> list[tuple]:
    """The triples of ``node`` and of the blank nodes below it (a class expression, an rdf:List)."""
    out, todo, seen = [], [node], set()
    while todo:
        n = todo.pop()
        if n in seen:
            continue
        seen.add(n)
        for t in g.triples((n, None, None)):
            out.append(t)
            if isinstance(t[2], BNode):
                todo.append(t[2])
    return out


def _drop_tree(g: Graph, node: object) -> None:
    for t in _tree(g, node):
        g.remove(t)


def classify(abox: Graph | None = None, with_soma: Path | None = None, home: bool = False,
             tbox: Graph | None = None) -> ReasoningResult:
    """Run HermiT on TBox + alignment (+ ``abox``) (+ DUL and SOMA from the directory ``with_soma``).

    Parameters
    ----------
    abox : rdflib.Graph, optional
        Individuals to check and classify with the TBox (a demonstration's triples).
    with_soma : Path, optional
        A directory with ``DUL.owl`` and ``SOMA.owl`` (e.g. ``tests/data/soma``), loaded as well.
    home : bool
        With ``with_soma``, also load ``SOMA-HOME.owl``.
    tbox : rdflib.Graph, optional
        The terminology to use instead of :func:`tbox_sources` (e.g. :func:`terminology`).

    Returns
    -------
    ReasoningResult
        Consistency, the inferred hierarchy and inferred types, the unsatisfiable classes, and the
        wall time in seconds. An inconsistent ontology is a result, not an exception.

    Raises
    ------
    ImportError
        If owlready2 is not installed.
    owlready2.OwlReadyJavaError
        If HermiT fails in Java (other than by finding the ontology inconsistent).
    OSError
        If Java cannot be started.

    Notes
    -----
    Seconds for TBox + alignment + one demonstration; minutes with DUL + SOMA (module docstring).
    Neither ``tbox`` nor ``abox`` is changed (their union is a new graph).
    """
    import owlready2

    t0 = time.perf_counter()
    world = owlready2.World()
    sources = tbox if tbox is not None else tbox_sources()
    if abox is not None:
        sources = sources + abox  # a new graph: the caller's tbox is left as it was
    with tempfile.TemporaryDirectory(prefix="taskkb-reason-") as tmp:
        nt = Path(tmp) / "taskkb.nt"
        nt.write_bytes(sources.serialize(format="nt", encoding="utf-8"))
        world.get_ontology(nt.as_uri()).load()
        if with_soma is not None:
            for name in ["DUL.owl", "SOMA.owl"] + (["SOMA-HOME.owl"] if home else []):
                world.get_ontology((Path(with_soma) / name).as_uri()).load()
        try:
            owlready2.sync_reasoner_hermit(world, infer_property_values=False, debug=0)
        except owlready2.OwlReadyInconsistentOntologyError as exc:
            return ReasoningResult(False, Graph(), time.perf_counter() - t0, str(exc).strip()[:500])
    out = Graph()
    for cls in world.classes():
        c = _named(cls)
        if c is None:
            continue
        for anc in cls.ancestors(include_self=False):
            a = _named(anc)
            if a is not None:
                out.add((URIRef(c), RDFS.subClassOf, URIRef(a)))
    # world.individuals() lists only owl:NamedIndividual declarations; ABox writers do not declare them.
    for iri in sorted({str(s) for s in sources.subjects() if isinstance(s, URIRef)}):
        ind = world[iri]
        if not isinstance(ind, owlready2.Thing):
            continue
        i = iri
        for t in ind.is_a:
            if not isinstance(t, owlready2.ThingClass):
                continue
            for anc in t.ancestors(include_self=True):
                a = _named(anc)
                if a is not None:
                    out.add((URIRef(i), RDF.type, URIRef(a)))
    nothing = sorted(str(c.iri) for c in world.inconsistent_classes() if getattr(c, "iri", None))
    return ReasoningResult(True, out, time.perf_counter() - t0, unsatisfiable=nothing)


def check_document(path: Path) -> ReasoningResult:
    """Run HermiT on one ontology document as a tool opens it (RDF/XML, OWL/XML or N-Triples).

    Parameters
    ----------
    path : Path
        The document, e.g. ``taskkb export --format owl --tbox`` output or ``ontology/taskkb.owl``;
        nothing else is loaded (an ``owl:imports``-free document must hold its whole closure).

    Returns
    -------
    ReasoningResult
        Consistency, wall time (JVM start included) and unsatisfiable classes; ``inferred`` empty.

    Raises
    ------
    OSError
        If the file or Java cannot be read / started.

    Notes
    -----
    Seconds for the TBox + the bundled knowledge base (``bench/bench_tbox.py`` prints the time).
    """
    import owlready2

    t0 = time.perf_counter()
    world = owlready2.World()
    world.get_ontology(Path(path).resolve().as_uri()).load()
    try:
        owlready2.sync_reasoner_hermit(world, infer_property_values=False, debug=0)
    except owlready2.OwlReadyInconsistentOntologyError as exc:
        return ReasoningResult(False, Graph(), time.perf_counter() - t0, str(exc).strip()[:500])
    nothing = sorted(str(c.iri) for c in world.inconsistent_classes() if getattr(c, "iri", None))
    return ReasoningResult(True, Graph(), time.perf_counter() - t0, unsatisfiable=nothing)


def _property_closure(g: Graph) -> Graph:
    """rdfs:subPropertyOf closure (told, transitive): HermiT adds nothing here, SPARQL saves the path."""
    out = Graph()
    for p in set(g.subjects(RDFS.subPropertyOf, None)):
        for sup in g.transitive_objects(p, RDFS.subPropertyOf):
            if sup != p:
                out.add((p, RDFS.subPropertyOf, sup))
    return out


def inferred_hierarchy() -> Graph:
    """Classify the TBox + alignment now (HermiT, seconds) and return the graph to commit.

    Returns
    -------
    rdflib.Graph
        The inferred class hierarchy and individual types (:func:`classify`), the
        ``rdfs:subPropertyOf`` closure, and an ``owl:Ontology`` header whose ``owl:versionInfo`` is
        ``tbox-sha256:<tbox_hash()>``.

    Raises
    ------
    RuntimeError
        If the TBox + alignment is inconsistent.
    """
    res = classify()
    if not res.consistent:
        raise RuntimeError(f"the TBox is inconsistent: {res.message}")
    g = res.inferred + _property_closure(tbox_sources())
    g.add((INFERRED_IRI, RDF.type, OWL.Ontology))
    g.add((INFERRED_IRI, RDFS.label, Literal("taskkb inferred hierarchy")))
    g.add((INFERRED_IRI, RDFS.comment, Literal(
        "Class hierarchy and individual types inferred by HermiT from ontology/taskkb.ttl + ontology/alignment.ttl, "
        "plus the sub-property closure. Regenerate with `python -m ontology.reasoning --write`.")))
    g.add((INFERRED_IRI, OWL.versionInfo, Literal(_HASH_PREFIX + tbox_hash())))
    return g


def committed_hash(path: Path = INFERRED_FILE) -> str | None:
    """The TBox hash the committed inferred hierarchy was computed from.

    Parameters
    ----------
    path : Path
        The committed hierarchy (``ontology/inferred/hierarchy.ttl`` by default).

    Returns
    -------
    str or None
        None when the file is missing or has no ``tbox-sha256:`` version.

    Examples
    --------
    >>> committed_hash() == tbox_hash()  # the committed hierarchy is up to date
    True
    """
    if not path.exists():
        return None
    g = Graph().parse(path, format="turtle")
    for v in g.objects(INFERRED_IRI, OWL.versionInfo):
        if str(v).startswith(_HASH_PREFIX):
            return str(v)[len(_HASH_PREFIX):]
    return None


def tbox_graph() -> Graph:
    """TBox + alignment + the committed inferred hierarchy: the content of graph ``data:tbox``.

    Returns
    -------
    rdflib.Graph
        A new graph; without the hierarchy when ``ontology/inferred/hierarchy.ttl`` is missing.
    """
    g = tbox_sources()
    if INFERRED_FILE.exists():
        g.parse(INFERRED_FILE, format="turtle")
    return g


def main(argv: list[str] | None = None) -> int:
    """``python -m ontology.reasoning [--write | --check | --soma DIR]``; returns the exit status.

    ``--check`` exits 1 when the committed hierarchy is stale, ``--write`` regenerates it, and
    without either the TBox (+ DUL and SOMA with ``--soma``) is classified and its consistency
    reported (exit 1 when inconsistent).
    """
    ap = argparse.ArgumentParser(prog="python -m ontology.reasoning", description=__doc__.splitlines()[0])
    ap.add_argument("--write", action="store_true", help=f"classify and write {INFERRED_FILE.relative_to(HERE.parent)}")
    ap.add_argument("--check", action="store_true", help="exit 1 if the committed hierarchy is stale")
    ap.add_argument("--soma", type=Path, help="also load DUL + SOMA from this directory and report consistency")
    args = ap.parse_args(argv)
    if args.check:
        ok = committed_hash() == tbox_hash()
        print("up to date" if ok else "stale: run python -m ontology.reasoning --write")
        return 0 if ok else 1
    if args.write:
        g = inferred_hierarchy()
        INFERRED_FILE.parent.mkdir(parents=True, exist_ok=True)
        INFERRED_FILE.write_text(g.serialize(format="turtle"))
        print(f"wrote {INFERRED_FILE} ({len(g)} triples)")
        return 0
    res = classify(with_soma=args.soma)
    print(f"consistent={res.consistent} inferred={len(res.inferred)} seconds={res.seconds:.1f} {res.message}")
    return 0 if res.consistent else 1


if __name__ == "__main__":
    sys.exit(main())
