"""Namespaces and IRI builders. One base namespace for the vocabulary, one per deployment for individuals."""

from __future__ import annotations

import re
from urllib.parse import quote

from rdflib import Namespace

from ontology.settings import VocabularySettings

TKB = Namespace("https://taskkb.org/ont/taskkb#")  # the TBox (ontology/taskkb.ttl)
DUL = Namespace("http://www.ontologydesignpatterns.org/ont/dul/DUL.owl#")
SOMA = Namespace("http://www.ease-crc.org/ont/SOMA.owl#")
PROV = Namespace("http://www.w3.org/ns/prov#")  # how a demonstration was made (W3C PROV-O)

#: Individuals of this deployment: ``Settings.base`` (TASKKB_BASE), read once, when the vocabulary is imported.
BASE = VocabularySettings().base
DATA = Namespace(BASE)

PREFIXES = {"tkb": str(TKB), "dul": str(DUL), "soma": str(SOMA), "prov": str(PROV), "data": BASE,
            "rdf": "http://www.w3.org/1999/02/22-rdf-syntax-ns#",
            "rdfs": "http://www.w3.org/2000/01/rdf-schema#",
            "owl": "http://www.w3.org/2002/07/owl#", "xsd": "http://www.w3.org/2001/XMLSchema#"}


def _slug(s: str) -> str:
    return quote(re.sub(r"\s+", "_", s), safe="-_.~")


def demo_graph(demo_id: str) -> str:
    """The named graph of one demonstration."""
    return f"{BASE}demo/{_slug(demo_id)}"


def task_graph(task: str) -> str:
    """The named graph of one task's skill library, task graph and task model."""
    return f"{BASE}task/{_slug(task)}"


def parser_graph(task: str) -> str:
    """The named graph of one task's parser settings and rule table (``PUT /tasks/{task}/parser``)."""
    return f"{BASE}parser/{_slug(task)}"


def individual(*parts: str) -> str:
    """An individual of this deployment: ``BASE`` + the slugged parts joined by ``/``."""
    return BASE + "/".join(_slug(p) for p in parts)


TBOX_GRAPH = f"{BASE}tbox"  # the TBox + alignment + inferred hierarchy, loaded once
