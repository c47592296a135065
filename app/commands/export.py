"""``taskkb export [--format trig|nquads|ttl|owl] [--tbox] [--demo ID] [--task T] [-o FILE]``: the
knowledge base (or some of its demonstrations and tasks) as files RDF and ontology tools open.

- ``trig`` / ``nquads`` keep the named graphs (one per demonstration and per task, and ``data:tbox``
  with ``--tbox``); the export's ontology header is in the default graph.
- ``ttl`` / ``owl`` (Turtle, RDF/XML) merge them into one ontology: one ``owl:Ontology`` header,
  no ``owl:imports``; with ``--tbox`` the TBox, its SOMA/DUL alignment and the inferred hierarchy
  are in it, so Protégé opens it and HermiT classifies it with nothing else loaded.

Without ``--demo`` / ``--task``: every named graph but ``data:tbox`` (the TBox comes from
``--tbox``, the same content the server writes there). Prefixes are taskkb's (``ontology.vocab``).
"""

from __future__ import annotations

import argparse
import os
import sys

from app.commands import CliError, add_store_arguments, open_for_reading

HELP = "export the knowledge base as TriG, N-Quads, Turtle or OWL (RDF/XML), optionally with the TBox"
FORMATS = ["trig", "nquads", "ttl", "owl"]


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The output format, what to export, the output file, and the store to read."""
    p.add_argument("--format", choices=FORMATS, default="trig",
                   help="trig (default) and nquads keep the named graphs; ttl and owl (RDF/XML) merge them "
                        "into one ontology")
    p.add_argument("--tbox", action="store_true",
                   help="include the TBox, its SOMA/DUL alignment and the inferred hierarchy (graph data:tbox)")
    p.add_argument("--demo", action="append", default=[], metavar="ID",
                   help="export this demonstration's graph (repeatable; default: every graph)")
    p.add_argument("--task", action="append", default=[], metavar="T",
                   help="export this task's graph: skill library, task graph, model (repeatable)")
    p.add_argument("-o", "--output", help="write to this file (atomically) instead of stdout")
    add_store_arguments(p)


def _document(args: argparse.Namespace) -> bytes:
    import pyoxigraph as ox
    from rdflib import Graph, Literal, URIRef
    from rdflib.namespace import OWL, RDF, RDFS

    from ontology.owl_document import serialize, single_ontology
    from ontology.store import StoreError
    from ontology.tbox import tbox_content, tbox_version
    from ontology.terms import triples_to_ox
    from ontology.vocab import BASE, PREFIXES, TBOX_GRAPH, demo_graph, task_graph

    store = open_for_reading(args)
    try:
        present = set(store.graphs())
        wanted = [demo_graph(d) for d in args.demo] + [task_graph(t) for t in args.task]
        missing = [g for g in wanted if g not in present]
        if missing:
            raise CliError(f"not in the knowledge base: {', '.join(missing)} (see `taskkb query` for what is there)")
        names = wanted or sorted(present - {TBOX_GRAPH})
        graphs = {g: store.get_graph(g) for g in names}
    except StoreError as exc:
        raise CliError(str(exc)) from exc
    finally:
        store.close()
    if args.tbox:
        graphs[TBOX_GRAPH] = tbox_content()
    iri = URIRef(BASE)
    what = ("the TBox with its SOMA/DUL alignment and inferred hierarchy, and " if args.tbox else "") + (
        f"{len(names)} graph(s) of the knowledge base: {', '.join(names)}" if names else "no instance graphs")
    header = {RDFS.label: Literal("taskkb knowledge base"), RDFS.comment: Literal(f"Exported by taskkb: {what}."),
              OWL.versionInfo: Literal(tbox_version())}
    # the vocabulary's prefixes; not data: (instance IRIs hold '/' and '#', which it would escape)
    prefixes = {k: v for k, v in PREFIXES.items() if k != "data"}
    if args.format in ("ttl", "owl"):
        return serialize(single_ontology(graphs.values(), iri, header), args.format, prefixes)
    head = Graph()
    head.add((iri, RDF.type, OWL.Ontology))
    for p, v in header.items():
        head.add((iri, p, v))
    quads = [ox.Quad(t.subject, t.predicate, t.object, ox.DefaultGraph()) for t in triples_to_ox(head)]
    for name, g in graphs.items():
        gn = ox.NamedNode(name)
        quads += [ox.Quad(t.subject, t.predicate, t.object, gn) for t in sorted(triples_to_ox(g), key=str)]
    fmt = {"trig": ox.RdfFormat.TRIG, "nquads": ox.RdfFormat.N_QUADS}[args.format]
    return ox.serialize(quads, format=fmt, prefixes=prefixes) or b""


def run(args: argparse.Namespace) -> int:
    """Write the export to stdout or, atomically, to ``--output``."""
    data = _document(args)
    if not args.output:
        sys.stdout.buffer.write(data)
        sys.stdout.flush()
        return 0
    tmp = f"{args.output}.tmp-{os.getpid()}"
    try:
        with open(tmp, "wb") as f:
            f.write(data)
        os.replace(tmp, args.output)
    except OSError as exc:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise CliError(f"cannot write {args.output}: {exc.strerror}") from exc
    return 0
