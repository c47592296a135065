"""Exports of a task model: json, graphml, dot, svg, png, hddl, pddl21 (each takes a TaskModel or its JSON).

``render(model, fmt, part)`` is the one entry point the CLI and the HTTP API call: it returns the
bytes and the media type of one format. The planning formats (hddl, pddl21) are a domain and a
problem: a zip of both, or one of them as text with ``part``.
"""

from __future__ import annotations

import io
import json as _json
import zipfile
from typing import Any

from ingest.export.drawing import png as _png
from ingest.export.drawing import svg as _svg
from ingest.export.durative import pddl21 as _pddl21
from ingest.export.interchange import dot as _dot
from ingest.export.interchange import graphml as _graphml
from ingest.export.planning import hddl as _hddl

__all__ = ["FORMATS", "PLANNING", "PARTS", "as_json", "graphml", "dot", "svg", "png", "hddl", "pddl21",
           "planning_files", "render"]

#: Export format -> media type.
FORMATS: dict[str, str] = {
    "json": "application/json",
    "graphml": "application/graphml+xml",
    "dot": "text/vnd.graphviz",
    "svg": "image/svg+xml",
    "png": "image/png",
    "hddl": "application/zip",
    "pddl21": "application/zip",
}

#: Planning formats -> the file name extension of their domain and problem.
PLANNING: dict[str, str] = {"hddl": "hddl", "pddl21": "pddl"}

#: The parts of a planning format.
PARTS = ("domain", "problem")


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


def pddl21(model: Any) -> tuple[str, str]:
    """The PDDL 2.1 (durative actions) domain and problem of a TaskModel or its JSON.

    Parameters
    ----------
    model : TaskModel or dict
        A model or its ``to_json()``.

    Returns
    -------
    domain, problem : str
        The texts of ``domain.pddl`` and ``problem.pddl``.

    See Also
    --------
    ingest.export.durative.pddl21 : the implementation, with an example.
    """
    return _pddl21(_as_json(model))


def planning_files(model: Any, fmt: str) -> dict[str, str]:
    """The files of a planning format: ``domain.<ext>`` and ``problem.<ext>``.

    Parameters
    ----------
    model : TaskModel or dict
        A model or its ``to_json()``.
    fmt : {"hddl", "pddl21"}
        See :data:`PLANNING`.

    Returns
    -------
    dict of str to str
        File name -> text, domain first.

    Examples
    --------
    >>> from ingest.taskgraph.model import learn_sequences
    >>> list(planning_files(learn_sequences([["a", "b"]]), "pddl21"))
    ['domain.pddl', 'problem.pddl']
    """
    d, p = {"hddl": hddl, "pddl21": pddl21}[fmt](model)
    ext = PLANNING[fmt]
    return {f"domain.{ext}": d, f"problem.{ext}": p}


def _zip(files: dict[str, str]) -> bytes:
    """A zip of text files with fixed timestamps (the same model gives the same bytes)."""
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as z:
        for name, text in files.items():
            z.writestr(zipfile.ZipInfo(name, date_time=(1980, 1, 1, 0, 0, 0)), text)
    return buf.getvalue()


def render(model: Any, fmt: str, part: str | None = None) -> tuple[bytes, str]:
    """The model in one export format, as bytes, with its media type.

    Parameters
    ----------
    model : TaskModel or dict
        A model or its ``to_json()``.
    fmt : str
        One of :data:`FORMATS`. A planning format (``hddl``, ``pddl21``) is a zip of
        ``domain.<ext>`` and ``problem.<ext>`` (:func:`planning_files`).
    part : {"domain", "problem"}, optional
        For a planning format: that file alone, as ``text/plain``.

    Returns
    -------
    body : bytes
        UTF-8 for the text formats.
    media_type : str
        ``FORMATS[fmt]``.

    Raises
    ------
    ValueError
        For an unknown ``fmt``, or a ``part`` that is not one of :data:`PARTS` or given for a
        format that has no parts.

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
    ValueError: unknown format 'pdf'; known: json, graphml, dot, svg, png, hddl, pddl21
    >>> render(learn_sequences([["a", "b"]]), "hddl", "problem")[1]
    'text/plain'
    """
    if fmt not in FORMATS:
        raise ValueError(f"unknown format {fmt!r}; known: {', '.join(FORMATS)}")
    if part is not None and (fmt not in PLANNING or part not in PARTS):
        raise ValueError(f"part {part!r} is for the planning formats ({', '.join(PLANNING)}) and one of "
                         f"{', '.join(PARTS)}")
    if fmt in PLANNING:
        files = planning_files(model, fmt)
        if part is not None:
            return files[f"{part}.{PLANNING[fmt]}"].encode("utf-8"), "text/plain"
        return _zip(files), FORMATS[fmt]
    if fmt == "json":
        out: str | bytes = as_json(model)
    else:
        out = {"graphml": graphml, "dot": dot, "svg": svg, "png": png}[fmt](model)
    return (out.encode("utf-8") if isinstance(out, str) else out), FORMATS[fmt]
