"""A remote SPARQL 1.1 endpoint as the store: Query, Update and Graph Store HTTP protocols.

Works with Oxigraph server, Apache Jena Fuseki, GraphDB, Virtuoso and Neptune (docs/ontology.md).
Plain ``urllib`` (no extra dependency). SELECT/ASK results are asked for as
application/sparql-results+json, CONSTRUCT/DESCRIBE as N-Triples, and read as they arrive with
pyoxigraph's parsers (``parse_query_results``, ``parse``), so :meth:`RemoteStore.stream` streams.

- Bindings: injected as a one-row VALUES block at the start of the WHERE group
  (``ontology.bindings``; why that equals binding is explained there).
- Base IRI: the Protocol has no parameter for it, so it is sent as a leading ``BASE <iri>`` (the
  query's own BASE, if any, still applies after it, as it would after pyoxigraph's ``base_iri``).
- ``put_graphs``: one SPARQL Update request (``DROP SILENT GRAPH`` ... + ``INSERT DATA``): atomic on
  servers that run one update request as one transaction (Oxigraph, Fuseki/TDB2, GraphDB, Neptune);
  the protocol does not promise it, so ``transaction_aware`` is False.
- ``get_graph`` / ``put_graph``: Graph Store protocol when a GSP URL is known (``?default`` for the
  default graph), else the same through SPARQL.
- ``union_default_graph``: sent as every named graph as ``default-graph-uri`` (their merge is the
  default graph) and again as ``named-graph-uri`` (so ``GRAPH ?g`` still ranges over all of them),
  which every SPARQL 1.1 server understands. A server's own default graph has no IRI, so unlike the
  embedded store's union it is not part of it (taskkb keeps its data in named graphs).
"""

from __future__ import annotations

import urllib.error
import urllib.parse
import urllib.request
from collections.abc import Iterable, Iterator, Mapping
from contextlib import contextmanager
from http.client import HTTPResponse

import pyoxigraph as ox
from rdflib import Dataset, Graph, URIRef

from ontology.bindings import bind_values
from ontology.settings import Settings
from ontology.sparql_text import iri
from ontology.store import QuerySyntaxError, ResultStream, Store, StoreError, replace_graphs_update
from ontology.terms import graph_of

FORM = "application/x-www-form-urlencoded"
_ACCEPT = "application/sparql-results+json, application/n-triples;q=0.9, text/turtle;q=0.5"
NO_GRAPH = "urn:taskkb:no-graph"  # a graph that is never there: an empty default graph


def endpoints(url: str, update: str | None = None, gsp: str | None = None) -> tuple[str, str, str | None]:
    """(query, update, gsp) URLs from a base or endpoint URL, with explicit overrides.

    - ``.../query`` (Oxigraph, Fuseki): update ``.../update``, GSP ``.../store`` (Oxigraph's layout);
    - ``.../sparql`` (Virtuoso, Neptune, Blazegraph): query and update there, GSP via SPARQL;
    - anything else is a base URL in Oxigraph's layout: ``<base>/query``, ``<base>/update``, ``<base>/store``.

    ``update`` and ``gsp`` (the settings ``store_update`` / ``store_gsp``, env ``TASKKB_STORE_UPDATE``
    / ``TASKKB_STORE_GSP``) override the derived URLs; ``gsp="none"`` turns the Graph Store protocol
    off (graphs are then read and written through SPARQL).

    >>> endpoints("http://localhost:7878")
    ('http://localhost:7878/query', 'http://localhost:7878/update', 'http://localhost:7878/store')
    >>> endpoints("http://host/sparql", gsp="none")
    ('http://host/sparql', 'http://host/sparql', None)
    """
    u = url.rstrip("/")
    derived_gsp: str | None
    if u.endswith("/query"):
        base = u[: -len("/query")]
        query, derived_update, derived_gsp = u, base + "/update", base + "/store"
    elif u.endswith("/sparql"):
        query, derived_update, derived_gsp = u, u, None
    else:
        query, derived_update, derived_gsp = u + "/query", u + "/update", u + "/store"
    if gsp:
        derived_gsp = None if gsp.lower() == "none" else gsp
    return query, update or derived_update, derived_gsp


@contextmanager
def _response_errors() -> Iterator[None]:
    """A server's answer that does not parse, or a connection lost while reading it: StoreError."""
    try:
        yield
    except (QuerySyntaxError, StoreError):
        raise
    except (SyntaxError, ValueError, OSError) as exc:
        raise StoreError(f"the server's answer could not be read: {exc}") from exc


def _mime(content_type: str | None) -> str:
    return (content_type or "").split(";")[0].strip().lower()


class RemoteStore(Store):
    """The Store interface over HTTP to a SPARQL 1.1 server."""

    default_graph_aware = True  # every SPARQL 1.1 server has one (GSP ``?default``)
    graph_aware = False  # SPARQL 1.1 Update lets a server forget empty graphs (Oxigraph keeps them)
    transaction_aware = False  # up to the server (see the module docstring)

    def __init__(self, query_url: str, update_url: str | None = None, gsp_url: str | None = None,
                 timeout: float = 60.0, headers: Mapping[str, str] | None = None):
        self.query_url = query_url
        self.update_url = update_url or query_url
        self.gsp_url = gsp_url
        self.timeout = timeout
        self.headers = dict(headers or {})

    @classmethod
    def from_url(cls, url: str, *, settings: Settings | None = None) -> RemoteStore:
        """A store for a base or endpoint URL (see :func:`endpoints`).

        The endpoint overrides and the timeout come from ``settings`` (``store_update``,
        ``store_gsp``, ``store_timeout``; default ``Settings()``, which reads ``TASKKB_STORE_*``).
        """
        settings = settings or Settings()
        q, u, g = endpoints(url, settings.store_update, settings.store_gsp)
        return cls(q, u, g, timeout=settings.store_timeout)

    # -- HTTP

    def _send(self, url: str, method: str = "GET", body: bytes | None = None,
              content_type: str | None = None, accept: str | None = None) -> HTTPResponse | urllib.error.HTTPError:
        """The response, open (a 2xx) or as the HTTPError (its status and body); StoreError if unreachable."""
        headers = dict(self.headers)
        if content_type:
            headers["Content-Type"] = content_type
        if accept:
            headers["Accept"] = accept
        req = urllib.request.Request(url, data=body, method=method, headers=headers)
        try:
            return urllib.request.urlopen(req, timeout=self.timeout)
        except urllib.error.HTTPError as exc:
            return exc
        except (urllib.error.URLError, TimeoutError, OSError) as exc:
            raise StoreError(f"{method} {url}: {getattr(exc, 'reason', exc)}") from exc

    def _request(self, url: str, method: str = "GET", body: bytes | None = None,
                 content_type: str | None = None, accept: str | None = None) -> tuple[int, str, bytes]:
        """(status, content type, body) of one request, read whole."""
        resp = self._send(url, method, body, content_type, accept)
        try:
            with resp:
                return resp.status, (resp.headers.get("Content-Type", "") if resp.headers else ""), resp.read()
        except (TimeoutError, OSError) as exc:
            raise StoreError(f"{method} {url}: {exc}") from exc

    @staticmethod
    def _fail(status: int, body: bytes, what: str) -> None:
        text = body.decode("utf-8", "replace").strip()[:2000]
        if status == 400:
            raise QuerySyntaxError(text or f"bad {what}")
        raise StoreError(f"{what} failed: HTTP {status}: {text}")

    @staticmethod
    def _text(sparql: str, bindings: Mapping | None = None, base_iri: str | None = None) -> str:
        """The text to send: bindings injected, the base IRI as a leading BASE."""
        try:
            text = bind_values(sparql, bindings)
            return f"BASE {iri(base_iri)}\n{text}" if base_iri else text
        except ValueError as exc:
            raise QuerySyntaxError(str(exc)) from exc

    def _dataset(self, default_graph: Iterable[str] | None, named_graphs: Iterable[str] | None,
                 union_default_graph: bool) -> list[tuple[str, str]]:
        """Protocol dataset parameters for the interface's dataset rule (see :meth:`Store.stream`)."""
        if default_graph is not None or named_graphs is not None:
            defaults, named = list(default_graph or []) or [NO_GRAPH], list(named_graphs or [])
        elif union_default_graph:
            every = self.graphs()
            defaults, named = every or [NO_GRAPH], every
        else:
            return []
        return [("default-graph-uri", g) for g in defaults] + [("named-graph-uri", g) for g in named]

    # -- Store interface

    def stream(self, sparql, bindings=None, *, default_graph=None, named_graphs=None, union_default_graph=False,
               base_iri=None) -> ResultStream:
        """See :meth:`Store.stream`: the response is parsed as it is read."""
        params = [("query", self._text(sparql, bindings, base_iri)),
                  *self._dataset(default_graph, named_graphs, union_default_graph)]
        resp = self._send(self.query_url, "POST", urllib.parse.urlencode(params).encode(), FORM, _ACCEPT)
        try:
            if resp.status != 200:
                self._fail(resp.status, resp.read(), "query")
            ctype = resp.headers.get("Content-Type", "")
            with _response_errors():
                results_format = ox.QueryResultsFormat.from_media_type(_mime(ctype))
                if results_format is not None:
                    native: object = ox.parse_query_results(resp, format=results_format)
                else:
                    rdf_format = ox.RdfFormat.from_media_type(_mime(ctype))
                    if rdf_format is None:
                        raise StoreError(f"unexpected query result type {ctype!r}")
                    native = ox.parse(resp, format=rdf_format)
        except BaseException:
            resp.close()
            raise
        return ResultStream(native, _response_errors, on_close=resp.close, query=sparql)

    def update(self, sparql: str, *, base_iri: str | None = None) -> None:
        """See :meth:`Store.update`."""
        status, _, body = self._request(self.update_url, "POST", self._text(sparql, base_iri=base_iri).encode("utf-8"),
                                        "application/sparql-update; charset=utf-8")
        if status not in (200, 204):
            self._fail(status, body, "update")

    def put_graphs(self, graphs: Mapping[str, Graph], delete: Iterable[str] = ()) -> None:
        """See :meth:`Store.put_graphs`: one update request."""
        text = replace_graphs_update(graphs, delete)
        if text:
            self.update(text)

    def _gsp(self, graph: str | None) -> str:
        assert self.gsp_url is not None
        sep = "&" if "?" in self.gsp_url else "?"
        if graph is None:
            return f"{self.gsp_url}{sep}default"
        return f"{self.gsp_url}{sep}{urllib.parse.urlencode({'graph': graph})}"

    def put_graph(self, graph: str | None, data: Graph) -> None:
        """See :meth:`Store.put_graph`: a Graph Store PUT when the server has one."""
        if self.gsp_url is None or not len(data):
            return super().put_graph(graph, data)
        if graph is not None:
            iri(graph)
        status, _, body = self._request(self._gsp(graph), "PUT", data.serialize(format="nt", encoding="utf-8"),
                                        "application/n-triples")
        if status not in (200, 201, 204):
            self._fail(status, body, f"PUT graph {graph or 'default'}")

    def delete_graph(self, graph: str | None) -> None:
        """See :meth:`Store.delete_graph`: a Graph Store DELETE when the server has one."""
        if self.gsp_url is None or graph is None:
            return super().delete_graph(graph)
        iri(graph)
        status, _, body = self._request(self._gsp(graph), "DELETE")
        if status not in (200, 204, 404):
            self._fail(status, body, f"DELETE graph {graph}")

    def get_graph(self, graph: str | None) -> Graph:
        """See :meth:`Store.get_graph`: a Graph Store GET when the server has one, else CONSTRUCT."""
        if graph is not None:
            iri(graph)
        if self.gsp_url is None:
            if graph is None:
                return self.query("CONSTRUCT { ?s ?p ?o } WHERE { ?s ?p ?o }").graph or Graph()
            res = self.query("CONSTRUCT { ?s ?p ?o } WHERE { GRAPH ?g { ?s ?p ?o } }", {"g": URIRef(graph)})
            return res.graph or Graph()
        status, ctype, body = self._request(self._gsp(graph), "GET", accept="application/n-triples")
        if status == 404:
            return Graph()
        if status != 200:
            self._fail(status, body, f"GET graph {graph or 'default'}")
        with _response_errors():
            fmt = ox.RdfFormat.from_media_type(_mime(ctype)) or ox.RdfFormat.N_TRIPLES
            return graph_of(q.triple for q in ox.parse(body, format=fmt))

    def graphs(self) -> list[str]:
        """See :meth:`Store.graphs`."""
        res = self.query("SELECT DISTINCT ?g WHERE { GRAPH ?g { } }")
        return sorted(str(g) for g in res.values("g") if isinstance(g, URIRef))

    def dump(self, fmt: str = "trig") -> bytes:
        """See :meth:`Store.dump`: one query over the default graph and every named graph."""
        if fmt not in ("trig", "nquads"):
            raise ValueError(f"unknown dump format {fmt!r}: trig or nquads")
        res = self.query("SELECT ?g ?s ?p ?o WHERE { { ?s ?p ?o } UNION { GRAPH ?g { ?s ?p ?o } } }")
        ds = Dataset()
        for r in res.rows:
            ctx = ds.graph(r["g"]) if "g" in r else ds.default_graph
            ctx.add((r["s"], r["p"], r["o"]))
        return ds.serialize(format=fmt, encoding="utf-8")

    def ping(self) -> bool:
        """Whether the server answers ``ASK {}``."""
        try:
            status, _, _ = self._request(
                self.query_url + "?" + urllib.parse.urlencode({"query": "ASK {}"}), accept=_ACCEPT)
            return status == 200
        except StoreError:
            return False
