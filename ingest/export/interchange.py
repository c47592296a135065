"""Task graph interchange formats: GraphML (networkx round-trip) and Graphviz DOT. Input: the model JSON."""

from __future__ import annotations

import io
import json
from typing import Any

import networkx as nx

__all__ = ["NODE_KEYS", "to_networkx", "graphml", "dot"]

#: Node attributes carried into GraphML, from the model JSON's ``nodes``.
NODE_KEYS = ("primitive", "role", "motion", "object", "paired_with", "support")


def to_networkx(model: dict[str, Any]) -> nx.DiGraph:
    """The task graph of a model JSON as a networkx DiGraph, with node and edge attributes.

    Parameters
    ----------
    model : dict
        ``TaskModel.to_json()``.

    Returns
    -------
    networkx.DiGraph
        Graph attributes ``task`` and ``htn`` (the tree as a JSON string), node attributes
        :data:`NODE_KEYS`, edge attributes everything but ``source`` / ``target``; None values
        are dropped (GraphML has no null).

    Notes
    -----
    O(n + e).

    Examples
    --------
    >>> from ingest.taskgraph.model import learn_sequences
    >>> g = to_networkx(learn_sequences([["a", "b", "c"], ["a", "c", "b"]], task="t").to_json())
    >>> g.graph["task"], sorted(g.edges(data=True))[0]
    ('t', ('a', 'b', {'support': 1.0, 'count': 2, 'confirmed': False}))
    """
    g = nx.DiGraph(task=str(model.get("task", "")), htn=json.dumps(model.get("htn"), sort_keys=True))
    for n in model["nodes"]:
        g.add_node(n["id"], **{k: n[k] for k in NODE_KEYS if n.get(k) is not None})
    for e in model["edges"]:
        g.add_edge(e["source"], e["target"], **{k: v for k, v in e.items() if k not in ("source", "target") and v is not None})
    return g


def graphml(model: dict[str, Any]) -> str:
    """GraphML of the task graph; the HTN rides along as a JSON graph attribute.

    Parameters
    ----------
    model : dict
        ``TaskModel.to_json()``.

    Returns
    -------
    str
        A UTF-8 GraphML document; ``networkx.read_graphml`` reads back :func:`to_networkx`'s
        graph, attributes and their types included.

    Notes
    -----
    O(n + e).

    Examples
    --------
    >>> import networkx as nx
    >>> from ingest.taskgraph.model import learn_sequences
    >>> text = graphml(learn_sequences([["a", "b", "c"], ["a", "c", "b"]]).to_json())
    >>> sorted(nx.parse_graphml(text).edges)
    [('a', 'b'), ('a', 'c')]
    """
    buf = io.BytesIO()
    nx.write_graphml(to_networkx(model), buf, encoding="utf-8")
    return buf.getvalue().decode("utf-8")


def _q(s: object) -> str:
    """A DOT double-quoted string."""
    return '"' + str(s).replace("\\", "\\\\").replace('"', '\\"') + '"'


def dot(model: dict[str, Any]) -> str:
    """Graphviz DOT of the task graph, left to right; unconfirmed edges dashed.

    Parameters
    ----------
    model : dict
        ``TaskModel.to_json()``.

    Returns
    -------
    str
        A ``digraph`` with nodes filled by role and edges labelled with their support.

    Notes
    -----
    O(n + e). Written directly, so Graphviz is needed only to render it.

    Examples
    --------
    >>> from ingest.taskgraph.model import learn_sequences
    >>> print(dot(learn_sequences([["a", "b"]], task="t").to_json()), end="")
    digraph "t" {
      rankdir=LR;
      node [shape=box, style="rounded,filled", fontname="Helvetica"];
      "a" [fillcolor="#eeeeee", tooltip="support 1"];
      "b" [fillcolor="#eeeeee", tooltip="support 1"];
      "a" -> "b" [label="1.0", style=dashed];
    }
    """
    fill = {"main": "#cfe2ff", "assistant": "#ffe5c2", "joint": "#d3f2d3"}
    lines = [f"digraph {_q(model.get('task', 'task'))} {{", "  rankdir=LR;",
             '  node [shape=box, style="rounded,filled", fontname="Helvetica"];']
    for n in model["nodes"]:
        lines.append(f"  {_q(n['id'])} [fillcolor={_q(fill.get(n.get('role') or '', '#eeeeee'))}, "
                     f"tooltip={_q('support ' + str(n.get('support')))}];")
    for e in model["edges"]:
        style = "" if e.get("confirmed", True) else ", style=dashed"
        lines.append(f"  {_q(e['source'])} -> {_q(e['target'])} [label={_q(e.get('support', ''))}{style}];")
    lines.append("}")
    return "\n".join(lines) + "\n"
