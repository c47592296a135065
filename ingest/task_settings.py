"""A task's parser settings and rule table, kept in the store, so that every API process and every
ingest worker, on any host, parses the task's uploads alike (``PUT /tasks/{task}/parser``).

One named graph per task (:func:`ontology.vocab.parser_graph`) holds two PROV-O entities, each with its
JSON as ``prov:value``: ``#settings`` (every parser setting) and, when the task has a rule table of its
own, ``#rules``. It is written as one graph replacement (an rdflib graph, so the JSON is a literal
written by the serializer, never text pasted into SPARQL) and read back as that graph. A deployment
from before this change kept ``<data>/parser/<task>.json``: :func:`read_legacy` still reads such a
file until the next ``PUT`` replaces it with the graph.
"""

from __future__ import annotations

import json
import os
from typing import Any

from rdflib import RDF, RDFS, Graph, Literal, URIRef

from ontology.store import Store
from ontology.vocab import PROV, parser_graph

__all__ = ["read", "write", "read_legacy", "legacy_path"]


def _entities(task: str) -> tuple[URIRef, URIRef]:
    g = parser_graph(task)
    return URIRef(f"{g}#settings"), URIRef(f"{g}#rules")


def write(store: Store, task: str, settings: dict[str, Any], rules: dict[str, Any] | None) -> None:
    """Replace ``task``'s settings graph with ``settings`` and ``rules`` (None: the default table).

    Parameters
    ----------
    store : ontology.store.Store
        Where every process reads them.
    task : str
        The task.
    settings : dict
        Every parser setting by name (``ParserConfig.as_dict``), already validated.
    rules : dict or None
        A rules/1 table, already validated; None for the default table.

    Examples
    --------
    >>> from ontology.backends.oxigraph import OxigraphStore
    >>> s = OxigraphStore(None)
    >>> write(s, "ikea_lack", {"inhand_distance": 0.06}, None)
    >>> read(s, "ikea_lack")
    {'settings': {'inhand_distance': 0.06}, 'rules': None}
    >>> read(s, "other") is None
    True
    """
    se, ru = _entities(task)
    g = Graph()
    for entity, label, value in ((se, f"parser settings of task {task}", settings),
                                 (ru, f"rule table of task {task}", rules)):
        if value is None:
            continue
        g.add((entity, RDF.type, PROV.Entity))
        g.add((entity, RDFS.label, Literal(label)))
        g.add((entity, PROV.value, Literal(json.dumps(value, sort_keys=True))))
    store.put_graphs({parser_graph(task): g})


def read(store: Store, task: str) -> dict[str, Any] | None:
    """``task``'s settings as the worker takes them (``{"settings": {...}, "rules": {...} | None}``),
    or None when the task has none of its own (one graph read, whatever the store holds).

    Parameters
    ----------
    store : ontology.store.Store
        The store :func:`write` wrote to.
    task : str
        The task.

    Returns
    -------
    dict or None
    """
    se, ru = _entities(task)
    values = {s: json.loads(str(o)) for s, o in store.get_graph(parser_graph(task)).subject_objects(PROV.value)}
    if se not in values:
        return None
    return {"settings": values[se], "rules": values.get(ru)}


def legacy_path(directory: str, task: str) -> str:
    """Where a deployment from before kept ``task``'s settings file (``<data>/parser/<task>.json``)."""
    return os.path.join(directory, f"{task}.json")


def read_legacy(directory: str | None, task: str) -> dict[str, Any] | None:
    """``task``'s settings from a file of a deployment from before (None without one)."""
    if not directory:
        return None
    try:
        with open(legacy_path(directory, task)) as f:
            return json.load(f)
    except FileNotFoundError:
        return None
