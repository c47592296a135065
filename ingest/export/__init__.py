"""Exports of a task model: json, graphml, dot, svg, png, hddl (each takes a TaskModel or its JSON).

``render(model, fmt)`` is the one entry point the CLI and the HTTP API call: it returns the bytes
and the media type of one format (for hddl, the domain and problem joined; use :func:`hddl` for both).
"""

from __future__ import annotations

import json as _json
from typing import Any

from ingest.export.drawing import png as _png
from ingest.export.drawing import svg as _svg
from ingest.export.interchange import dot as _dot
from ingest.export.interchange import graphml as _graphml
from ingest.export.planning import hddl as _hddl

__all__ = ["FORMATS", "as_json", "graphml", "dot", "svg", "png", "hddl", "render"]

#: Export format -> media type.
FORMATS: dict[str, str] = {
    "json": "application/json",
    "graphml": "application/graphml+xml",
    "dot": "text/vnd.graphviz",
    "svg": "image/svg+xml",
    "png": "image/png",
    "hddl": "text/plain",
}


def _as_json(model: Any) -> dict[str, Any]:
    """A model JSON as it is, a TaskModel as ``to_json()``."""
    return model if isinstance(model, dict) else model.to_json()


def as_json(model: Any) -> str:
    """The model JSON as text (indent 1, key order kept, trailing newline).

    Parameters
    ----------
    model : TaskModel or dict
        A model or its ``to_json()``.

    Returns
    -------
    str

    Examples
    --------
    >>> from ingest.taskgraph.model import learn_sequences
    >>> import json
    >>> json.loads(as_json(learn_sequences([["a", "b"]])))["prm"]
    {'labels': ['a', 'b'], 'matrix': [[0, -1], [1, 0]]}
    """
    return _json.dumps(_as_json(model), indent=1, sort_keys=False) + "\n"


def graphml(model: Any) -> str:
    """GraphML of a TaskModel or its JSON.

    Parameters
    ----------
    model : TaskModel or dict
        A model or its ``to_json()``.

    Returns
    -------
    str

    See Also
    --------
    ingest.export.interchange.graphml : the implementation, with an example.
    """
    return _graphml(_as_json(model))


def dot(model: Any) -> str:
    """Graphviz DOT of a TaskModel or its JSON.

    Parameters
    ----------
    model : TaskModel or dict
        A model or its ``to_json()``.

    Returns
    -------
    str

    See Also
    --------
    ingest.export.interchange.dot : the implementation, with an example.
    """
    return _dot(_as_json(model))


def svg(model: Any, what: str = "both") -> str:
    """SVG drawing of a TaskModel or its JSON.

    Parameters
    ----------
    model : TaskModel or dict
        A model or its ``to_json()``.
    what : {"both", "graph", "tree"}, default "both"
        What to draw.

    Returns
    -------
    str

    See Also
    --------
    ingest.export.drawing.svg : the implementation, with an example.
    """
    return _svg(_as_json(model), what)


def png(model: Any, what: str = "both") -> bytes:
    """PNG drawing of a TaskModel or its JSON, at the default dpi.

    Parameters
    ----------
    model : TaskModel or dict
        A model or its ``to_json()``.
    what : {"both", "graph", "tree"}, default "both"
        What to draw.

    Returns
    -------
    bytes

    See Also
    --------
    ingest.export.drawing.png : the implementation, with an example.
    """
    return _png(_as_json(model), what)


def hddl(model: Any) -> tuple[str, str]:
    """The HDDL domain and problem of a TaskModel or its JSON.

    Parameters
    ----------
    model : TaskModel or dict
        A model or its ``to_json()``.

    Returns
    -------
    domain, problem : str
        The texts of ``domain.hddl`` and ``problem.hddl``.

    See Also
    --------
    ingest.export.planning.hddl : the implementation, with an example.
    """
    return _hddl(_as_json(model))


def render(model: Any, fmt: str) -> tuple[bytes, str]:
    """The model in one export format, as bytes, with its media type.

    Parameters
    ----------
    model : TaskModel or dict
        A model or its ``to_json()``.
    fmt : str
        One of :data:`FORMATS`. For ``hddl`` the domain and the problem are joined, each after a
        ``;; domain.hddl`` / ``;; problem.hddl`` comment line; use :func:`hddl` for both apart.

    Returns
    -------
    body : bytes
        UTF-8 for the text formats.
    media_type : str
        ``FORMATS[fmt]``.

    Raises
    ------
    ValueError
        For an unknown ``fmt``.

    Notes
    -----
    The one entry point of the CLI (``taskkb graph``) and the HTTP API.

    Examples
    --------
    >>> from ingest.taskgraph.model import learn_sequences
    >>> body, media_type = render(learn_sequences([["a", "b"]]), "dot")
    >>> media_type, body.splitlines()[0]
    ('text/vnd.graphviz', b'digraph "task" {')
    >>> render({}, "pdf")
    Traceback (most recent call last):
    ...
    ValueError: unknown format 'pdf'; known: json, graphml, dot, svg, png, hddl
    """
    if fmt not in FORMATS:
        raise ValueError(f"unknown format {fmt!r}; known: {', '.join(FORMATS)}")
    if fmt == "json":
        out: str | bytes = as_json(model)
    elif fmt == "hddl":
        d, p = hddl(model)
        out = f";; domain.hddl\n{d}\n;; problem.hddl\n{p}"
    else:
        out = {"graphml": graphml, "dot": dot, "svg": svg, "png": png}[fmt](model)
    return (out.encode("utf-8") if isinstance(out, str) else out), FORMATS[fmt]
