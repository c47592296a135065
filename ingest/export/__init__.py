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

FORMATS: dict[str, str] = {
    "json": "application/json",
    "graphml": "application/graphml+xml",
    "dot": "text/vnd.graphviz",
    "svg": "image/svg+xml",
    "png": "image/png",
    "hddl": "text/plain",
}


def _as_json(model: Any) -> dict[str, Any]:
    return model if isinstance(model, dict) else model.to_json()


def as_json(model: Any) -> str:
    return _json.dumps(_as_json(model), indent=1, sort_keys=False) + "\n"


def graphml(model: Any) -> str:
    return _graphml(_as_json(model))


def dot(model: Any) -> str:
    return _dot(_as_json(model))


def svg(model: Any, what: str = "both") -> str:
    return _svg(_as_json(model), what)


def png(model: Any, what: str = "both") -> bytes:
    return _png(_as_json(model), what)


def hddl(model: Any) -> tuple[str, str]:
    """(domain.hddl, problem.hddl)."""
    return _hddl(_as_json(model))


def render(model: Any, fmt: str) -> tuple[bytes, str]:
    """The model in format ``fmt`` (one of FORMATS) as bytes, with its media type."""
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
