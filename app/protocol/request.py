"""Parse an HTTP request into a SPARQL 1.1 Protocol operation (query or update), or say why not.

The rules are those of https://www.w3.org/TR/sparql11-protocol/ sections 2.1 and 2.2: a query arrives
as ``query=`` in the URL (GET), in a form-encoded body, or as a direct ``application/sparql-query``
body; an update as a form ``update=`` or a direct ``application/sparql-update`` body, never by GET.
Exactly one operation string; UTF-8 only; dataset IRIs must be IRIs. Linear in the request size.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, field
from urllib.parse import parse_qsl

import pyoxigraph as ox

FORM = "application/x-www-form-urlencoded"
QUERY_TYPE = "application/sparql-query"
UPDATE_TYPE = "application/sparql-update"


class ProtocolError(ValueError):
    """A request the protocol rejects or could not serve: ``status`` (400, 405, 415; 503 when the
    store did not answer) and a message naming the problem."""

    def __init__(self, status: int, message: str):
        self.status = status
        super().__init__(message)


@dataclass
class Operation:
    """One Protocol operation: a query or an update, its text, its dataset and every request parameter."""

    kind: str  # "query" | "update"
    text: str
    default_graphs: list[str] | None = None  # query: default-graph-uri; update: using-graph-uri
    named_graphs: list[str] | None = None  # query: named-graph-uri; update: using-named-graph-uri
    params: dict[str, list[str]] = field(default_factory=dict)


def _media_type(content_type: str | None) -> tuple[str, str | None]:
    if not content_type:
        return "", None
    parts = [p.strip() for p in content_type.split(";")]
    charset = None
    for p in parts[1:]:
        k, _, v = p.partition("=")
        if k.strip().lower() == "charset":
            charset = v.strip().strip('"').lower()
    return parts[0].lower(), charset


def _decode(body: bytes, charset: str | None, what: str) -> str:
    if charset not in (None, "utf-8", "utf8"):
        raise ProtocolError(415, f"the {what} must be UTF-8 encoded, not {charset}")
    try:
        return body.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ProtocolError(400, f"the {what} is not valid UTF-8: {exc}") from exc


def _iris(values: Iterable[str], name: str) -> list[str] | None:
    out = []
    for v in values:
        try:
            ox.NamedNode(v)
        except ValueError as exc:
            raise ProtocolError(400, f"{name}: {v!r} is not an IRI ({exc})") from exc
        out.append(v)
    return out or None


def _group(pairs: Iterable[tuple[str, str]]) -> dict[str, list[str]]:
    params: dict[str, list[str]] = {}
    for k, v in pairs:
        params.setdefault(k, []).append(v)
    return params


def _one(params: dict[str, list[str]], name: str) -> str:
    values = params.get(name, [])
    if len(values) != 1:
        raise ProtocolError(400, f"exactly one `{name}` parameter is allowed, got {len(values)}")
    return values[0]


def parse_request(method: str, url_params: list[tuple[str, str]], content_type: str | None,
                  body: bytes, *, allow_update: bool = True) -> Operation:
    """The operation a Protocol request asks for; raises :class:`ProtocolError`."""
    method = method.upper()
    params = _group(url_params)
    mtype, charset = _media_type(content_type)
    text: str | None = None
    kind = "query"
    if method in ("GET", "HEAD"):
        if "update" in params:
            raise ProtocolError(400, "SPARQL Update is not allowed by GET: POST it to /sparql/update")
        if "query" not in params:
            raise ProtocolError(400, "missing the `query` parameter")
    elif method == "POST":
        if mtype == FORM:
            form = _group(parse_qsl(_decode(body, charset, "form body"), keep_blank_values=True))
            if "query" in form and "update" in form:
                raise ProtocolError(400, "a request carries either `query` or `update`, not both")
            if "update" in form:
                kind = "update"
            elif "query" not in form and "query" not in params:
                raise ProtocolError(400, "the form has neither a `query` nor an `update` field")
            for k, v in form.items():
                params.setdefault(k, []).extend(v)
        elif mtype == QUERY_TYPE:
            if "query" in params:
                raise ProtocolError(400, "a direct query POST must not also carry `query` in the URL")
            text = _decode(body, charset, "query")
        elif mtype == UPDATE_TYPE:
            kind = "update"
            text = _decode(body, charset, "update")
        elif not mtype:
            raise ProtocolError(400, f"a POST needs a Content-Type: {FORM}, {QUERY_TYPE} or {UPDATE_TYPE}")
        else:
            raise ProtocolError(415, f"unsupported Content-Type {mtype!r}: use {FORM}, {QUERY_TYPE} or {UPDATE_TYPE}")
    else:
        raise ProtocolError(405, f"{method} is not a SPARQL Protocol method: use GET or POST")
    if kind == "update":
        if not allow_update:
            raise ProtocolError(400, "updates go to /sparql/update")
        if text is None:
            text = _one(params, "update")
        elif "update" in params:
            raise ProtocolError(400, "a direct update POST must not also carry `update` in the URL")
        return Operation("update", text, _iris(params.get("using-graph-uri", []), "using-graph-uri"),
                         _iris(params.get("using-named-graph-uri", []), "using-named-graph-uri"), params)
    if text is None:
        text = _one(params, "query")
    if "update" in params:
        raise ProtocolError(400, "a request carries either `query` or `update`, not both")
    return Operation("query", text, _iris(params.get("default-graph-uri", []), "default-graph-uri"),
                     _iris(params.get("named-graph-uri", []), "named-graph-uri"), params)
