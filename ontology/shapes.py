"""SHACL validation of the graphs the writer makes (``ontology/shapes.ttl``, checked with pyshacl).

A demonstration graph and a task graph are validated each on its own: the shapes only ask for what
one graph holds (each occurrence one motion, one agent (two when joint), start < end; each primitive
its role, motion, object and counts; each pair its primitives, constraint and support; task-graph
edges between nodes of the same task graph). No inference: the writer types every node it describes.

Reference: W3C, "Shapes Constraint Language (SHACL)", Recommendation, 2017; pySHACL.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from pathlib import Path

from rdflib import Graph

__all__ = ["SHAPES_FILE", "Validation", "shapes", "validate"]

SHAPES_FILE = Path(__file__).resolve().parent / "shapes.ttl"


@dataclass(frozen=True)
class Validation:
    """The outcome of :func:`validate`: ``conforms``, the number of ``violations`` and pyshacl's text ``report``."""

    conforms: bool
    violations: int
    report: str


@functools.cache
def shapes() -> Graph:
    """The shapes graph (``ontology/shapes.ttl``), parsed once."""
    return Graph().parse(SHAPES_FILE, format="turtle")


def validate(data: Graph) -> Validation:
    """Validate one graph against the shapes.

    Parameters
    ----------
    data : rdflib.Graph
        A demonstration graph or a task graph (``ingest.rdf``), or a Graph Store write into one.

    Returns
    -------
    Validation
        ``conforms`` with the violation count and the report (one ``Constraint Violation`` block
        per failing focus node and constraint, naming the node, the path and the message).

    Notes
    -----
    pyshacl's cost: roughly linear in the focus nodes times the constraints on them; the SPARQL
    constraints (joint agents, edges within their task graph) are one query per focus node. About a
    second for a bundled task graph; import of pyshacl itself about a second, once.

    Examples
    --------
    >>> from rdflib import URIRef, Literal, RDF
    >>> from ontology.vocab import TKB
    >>> g = Graph()
    >>> x = URIRef("https://taskkb.org/data/demo/d#o1")
    >>> _ = g.add((x, RDF.type, TKB.ActionOccurrence)); _ = g.add((x, TKB.motion, TKB.screw))
    >>> v = validate(g)
    >>> v.conforms, "startTime" in v.report
    (False, True)
    """
    from pyshacl import validate as shacl

    conforms, results, text = shacl(data, shacl_graph=shapes(), inference="none", advanced=True,
                                    allow_warnings=False)
    from rdflib.namespace import SH

    violations = len(set(results.subjects(SH.focusNode, None)) & set(results.subjects(SH.resultSeverity, SH.Violation)))
    return Validation(bool(conforms), violations, str(text))
