"""A remote SPARQL 1.1 endpoint as the store: Query, Update and Graph Store HTTP protocols.

Works with Oxigraph server, Apache Jena Fuseki, GraphDB, Virtuoso and Neptune (docs/ontology.md).
Plain ``urllib`` (no extra dependency). SELECT/ASK results come as application/sparql-results+json,
CONSTRUCT/DESCRIBE as N-Triples.

- Bindings: injected as a one-row VALUES block at the start of the WHERE group
  (``ontology.bindings``; why that equals binding is explained there).
- ``put_graphs``: one SPARQL Update request (``DROP SILENT GRAPH`` ... + ``INSERT DATA``): atomic on
  servers that run one update request as one transaction (Oxigraph, Fuseki/TDB2, GraphDB, Neptune).
- ``get_graph`` / ``put_graph`` / ``delete_graph``: Graph Store protocol when a GSP URL is known,
  else the same through SPARQL.
- ``union_default_graph``: sent as the list of named graphs as ``default-graph-uri`` (their merge is
  the default graph), which every SPARQL 1.1 server understands.
"""

from __future__ import annotations

import json
import os
import urllib.error
import urllib.parse
import urllib.request
from collections.abc import Iterable, Mapping
from typing import Any

from rdflib import BNode, Dataset, Graph, Literal, URIRef
from rdflib.term import Node

from ontology.bindings import bind_values, iri
from ontology.store import QueryResult, QuerySyntaxError, Store, StoreError, replace_graphs_update

XSD_STRING = "http://www.w3.org/2001/XMLSchema#string"
_ACCEPT = "application/sparql-results+json, application/n-triples;q=0.9, text/turtle;q=0.5"
_RDF_FORMATS = {"application/n-triples": "nt", "text/plain": "nt", "text/turtle": "turtle",
                "application/rdf+xml": "xml", "application/ld+json": "json-ld"}


def endpoints(url: str, env: Mapping[str, str] | None = None) -> tuple[str, str, str | None]:
    """(query, update, gsp) URLs from a base or endpoint URL, with env overrides.

    - ``.../query`` (Oxigraph, Fuseki): update ``.../update``, GSP ``.../store`` (Oxigraph's layout);
    - ``.../sparql`` (Virtuoso, Neptune, Blazegraph): query and update there, GSP via SPARQL;
    - anything else is a base URL in Oxigraph's layout: ``<base>/query``, ``<base>/update``, ``<base>/store``.

    ``TASKKB_STORE_UPDATE`` and ``TASKKB_STORE_GSP`` override the derived URLs; ``TASKKB_STORE_GSP=none``
    turns the Graph Store protocol off (graphs are then read and written through SPARQL).
    """
    env = os.environ if env is None else env
    u = url.rstrip("/")
    gsp: str | None
    if u.endswith("/query"):
        base = u[: -len("/query")]
        query, update, gsp = u, base + "/update", base + "/store"
    elif u.endswith("/sparql"):
        query, update, gsp = u, u, None
    else:
        query, update, gsp = u + "/query", u + "/update", u + "/store"
    update = env.get("TASKKB_STORE_UPDATE") or update
    g = env.get("TASKKB_STORE_GSP")
    if g:
        gsp = None if g.lower() == "none" else g
    return query, update, gsp


def _term(b: dict[str, Any]) -> Node:
    kind = b["type"]
    if kind == "uri":
        return URIRef(b["value"])
    if kind == "bnode":
        return BNode(b["value"])
    if kind in ("literal", "typed-literal"):
        if "xml:lang" in b:
            return Literal(b["value"], lang=b["xml:lang"])
        dt = b.get("datatype")
        if dt and dt != XSD_STRING:
            return Literal(b["value"], datatype=URIRef(dt))
        return Literal(b["value"])
    raise StoreError(f"unsupported term in results: {b!r}")


class RemoteStore(Store):
    """The Store interface over HTTP to a SPARQL 1.1 server."""

    def __init__(self, query_url: str, update_url: str | None = None, gsp_url: str | None = None,
                 timeout: float = 60.0, headers: Mapping[str, str] | None = None):
        self.query_url = query_url
        self.update_url = update_url or query_url
        self.gsp_url = gsp_url
        self.timeout = timeout
        self.headers = dict(headers or {})

    @classmethod
    def from_url(cls, url: str, env: Mapping[str, str] | None = None) -> RemoteStore:
        """A store for a base or endpoint URL (see :func:`endpoints`); ``TASKKB_STORE_TIMEOUT`` seconds."""
        env = os.environ if env is None else env
        q, u, g = endpoints(url, env)
        return cls(q, u, g, timeout=float(env.get("TASKKB_STORE_TIMEOUT", "60")))

    # -- HTTP

    def _request(self, url: str, method: str = "GET", body: bytes | None = None,
                 content_type: str | None = None, accept: str | None = None) -> tuple[int, str, bytes]:
        headers = dict(self.headers)
        if content_type:
            headers["Content-Type"] = content_type
        if accept:
            headers["Accept"] = accept
        req = urllib.request.Request(url, data=body, method=method, headers=headers)
        try:
            with urllib.request.urlopen(req, timeout=self.timeout) as resp:
                return resp.status, resp.headers.get("Content-Type", ""), resp.read()
        except urllib.error.HTTPError as exc:
            return exc.code, exc.headers.get("Content-Type", "") if exc.headers else "", exc.read()
        except (urllib.error.URLError, TimeoutError, OSError) as exc:
            raise StoreError(f"{method} {url}: {getattr(exc, 'reason', exc)}") from exc

    @staticmethod
    def _fail(status: int, body: bytes, what: str) -> None:
        text = body.decode("utf-8", "replace").strip()[:2000]
        if status == 400:
            raise QuerySyntaxError(text or f"bad {what}")
        raise StoreError(f"{what} failed: HTTP {status}: {text}")

    # -- Store interface

    def query(self, sparql, bindings=None, *, default_graph=None, named_graphs=None, union_default_graph=False):
        try:
            text = bind_values(sparql, bindings)
        except ValueError as exc:
            raise QuerySyntaxError(str(exc)) from exc
        params: list[tuple[str, str]] = [("query", text)]
        defaults = list(default_graph or [])
        if union_default_graph and not defaults:
            defaults = self.graphs() or ["urn:taskkb:no-graph"]
        params += [("default-graph-uri", g) for g in defaults]
        params += [("named-graph-uri", g) for g in named_graphs or []]
        status, ctype, body = self._request(
            self.query_url, "POST", urllib.parse.urlencode(params).encode(),
            "application/x-www-form-urlencoded", _ACCEPT)
        if status != 200:
            self._fail(status, body, "query")
        mime = ctype.split(";")[0].strip().lower()
        if mime in ("application/sparql-results+json", "application/json"):
            res = json.loads(body)
            if "boolean" in res:
                return QueryResult("ask", boolean=bool(res["boolean"]))
            names = res.get("head", {}).get("vars", [])
            rows = [{k: _term(v) for k, v in b.items()} for b in res.get("results", {}).get("bindings", [])]
            return QueryResult("select", vars=names, rows=rows)
        fmt = _RDF_FORMATS.get(mime)
        if fmt is None:
            raise StoreError(f"unexpected query result type {ctype!r}")
        g = Graph()
        g.parse(data=body, format=fmt)
        return QueryResult("graph", graph=g)

    def update(self, sparql: str) -> None:
        status, _, body = self._request(self.update_url, "POST", sparql.encode("utf-8"),
                                        "application/sparql-update; charset=utf-8")
        if status not in (200, 204):
            self._fail(status, body, "update")

    def put_graphs(self, graphs: Mapping[str, Graph], delete: Iterable[str] = ()) -> None:
        text = replace_graphs_update(graphs, delete)
        if text:
            self.update(text)

    def _gsp(self, graph: str) -> str:
        assert self.gsp_url is not None
        sep = "&" if "?" in self.gsp_url else "?"
        return f"{self.gsp_url}{sep}{urllib.parse.urlencode({'graph': graph})}"

    def put_graph(self, graph: str, data: Graph) -> None:
        if self.gsp_url is None or not len(data):
            return super().put_graph(graph, data)
        iri(graph)
        status, _, body = self._request(self._gsp(graph), "PUT", data.serialize(format="nt", encoding="utf-8"),
                                        "application/n-triples")
        if status not in (200, 201, 204):
            self._fail(status, body, f"PUT graph {graph}")

    def delete_graph(self, graph: str) -> None:
        if self.gsp_url is None:
            return super().delete_graph(graph)
        iri(graph)
        status, _, body = self._request(self._gsp(graph), "DELETE")
        if status not in (200, 204, 404):
            self._fail(status, body, f"DELETE graph {graph}")

    def get_graph(self, graph: str) -> Graph:
        iri(graph)
        if self.gsp_url is None:
            res = self.query("CONSTRUCT { ?s ?p ?o } WHERE { GRAPH ?g { ?s ?p ?o } }", {"g": URIRef(graph)})
            return res.graph or Graph()
        status, ctype, body = self._request(self._gsp(graph), "GET", accept="application/n-triples")
        g = Graph()
        if status == 404:
            return g
        if status != 200:
            self._fail(status, body, f"GET graph {graph}")
        g.parse(data=body, format=_RDF_FORMATS.get(ctype.split(";")[0].strip().lower(), "nt"))
        return g

    def graphs(self) -> list[str]:
        res = self.query("SELECT DISTINCT ?g WHERE { GRAPH ?g { } }")
        return sorted(str(g) for g in res.values("g") if isinstance(g, URIRef))

    def dump(self, fmt: str = "trig") -> bytes:
        if fmt not in ("trig", "nquads"):
            raise ValueError(f"unknown dump format {fmt!r}: trig or nquads")
        res = self.query("SELECT ?g ?s ?p ?o WHERE { { ?s ?p ?o } UNION { GRAPH ?g { ?s ?p ?o } } }")
        ds = Dataset()
        for r in res.rows:
            ctx = ds.graph(r["g"]) if "g" in r else ds.default_graph
            ctx.add((r["s"], r["p"], r["o"]))
        return ds.serialize(format=fmt, encoding="utf-8")

    def ping(self) -> bool:
        try:
            status, _, _ = self._request(
                self.query_url + "?" + urllib.parse.urlencode({"query": "ASK {}"}), accept=_ACCEPT)
            return status == 200
        except StoreError:
            return False
