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
- ``union_default_graph``: the server's own mechanism when its profile knows one (``union``:
  ``oxigraph`` sends Oxigraph's ``union-default-graph`` parameter, ``jena`` Jena's
  ``urn:x-arq:UnionGraph`` as the default graph, ``native`` nothing, the server's default graph
  being the union, as Virtuoso's is), so a query costs the same with 10 graphs or 10,000. The
  generic fallback (``graphs``) sends every named graph as ``default-graph-uri`` and again as
  ``named-graph-uri``, which every SPARQL 1.1 server understands but costs O(number of graphs).
- Credentials (:class:`Credentials`): HTTP Basic or bearer sent with every request to the update
  and Graph Store endpoints, HTTP Digest answered when the server asks (Virtuoso's ``/sparql-auth``).
- Update batching: with ``max_update_triples`` (a server that refuses large updates), data goes in
  as several ``INSERT DATA`` requests of at most that many triples (no longer one transaction).
- :meth:`RemoteStore.probe` (run by ``open_store``): the three endpoints answer as SPARQL endpoints
  (a Graph Store round trip on a probe graph), else a StoreError that names the endpoint.
- A result the server truncated (Virtuoso's ``X-SPARQL-MaxRows``) is a StoreError, never a short answer.

Server profiles (``oxigraph+http://``, ``fuseki+http://``, ``virtuoso+http://``, ``sparql+http://``)
are in ``ontology.backends.profiles``; Virtuoso's quirks in ``ontology.backends.virtuoso``.
"""

from __future__ import annotations

import base64
import urllib.error
import urllib.parse
import urllib.request
from collections.abc import Iterable, Iterator, Mapping
from contextlib import contextmanager
from dataclasses import dataclass
from http.client import HTTPResponse

import pyoxigraph as ox
from rdflib import BNode, Dataset, Graph, URIRef

from ontology.bindings import bind_values
from ontology.ntriples import NTriples
from ontology.settings import Settings
from ontology.sparql_text import iri, top_level_words
from ontology.store import (
    GraphPatch,
    QuerySyntaxError,
    ResultStream,
    Store,
    StoreError,
    as_graph,
    graph_update,
    replace_graphs_update,
)
from ontology.terms import graph_of

FORM = "application/x-www-form-urlencoded"
_ACCEPT = "application/sparql-results+json, application/n-triples;q=0.9, text/turtle;q=0.5"
_ACCEPT_GRAPH = "application/n-triples, text/turtle;q=0.5"
NO_GRAPH = "urn:taskkb:no-graph"  # a graph that is never there: an empty default graph
PROBE_GRAPH = "urn:taskkb:probe"  # written and removed by :meth:`RemoteStore.probe`
JENA_UNION = "urn:x-arq:UnionGraph"
UNION_MODES = ("graphs", "oxigraph", "jena", "native")


@dataclass(frozen=True)
class Credentials:
    """How to authenticate to a server's update and Graph Store endpoints.

    ``scheme`` is ``basic`` (user and password, sent with every write), ``digest`` (answered when
    the server challenges, as Virtuoso's ``/sparql-auth`` does) or ``bearer`` (``token``).

    >>> Credentials("dba", "secret").header()
    'Basic ZGJhOnNlY3JldA=='
    >>> Credentials(token="t0k", scheme="bearer").header()
    'Bearer t0k'
    """

    user: str | None = None
    password: str | None = None
    token: str | None = None
    scheme: str = "basic"

    def header(self) -> str | None:
        """The ``Authorization`` header to send unasked (None for digest, which waits for a challenge)."""
        if self.scheme == "bearer" and self.token:
            return f"Bearer {self.token}"
        if self.scheme == "basic" and self.user is not None:
            raw = f"{self.user}:{self.password or ''}".encode()
            return "Basic " + base64.b64encode(raw).decode("ascii")
        return None


def query_form(sparql: str) -> str:
    """SELECT | ASK | CONSTRUCT | DESCRIBE: the form of a query (SELECT when it cannot be told).

    >>> query_form("PREFIX a: <urn:a#> CONSTRUCT { ?s a:p ?o } WHERE { ?s a:p ?o }")
    'CONSTRUCT'
    """
    for _, word in top_level_words(sparql):
        if word in ("SELECT", "ASK", "CONSTRUCT", "DESCRIBE"):
            return word
    return "SELECT"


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
    patch_aware = True  # DELETE DATA + INSERT DATA: SPARQL 1.1 Update

    def __init__(self, query_url: str, update_url: str | None = None, gsp_url: str | None = None,
                 timeout: float = 60.0, headers: Mapping[str, str] | None = None, *,
                 credentials: Credentials | None = None, union: str = "graphs",
                 max_update_triples: int | None = None):
        if union not in UNION_MODES:
            raise ValueError(f"unknown union mode {union!r}: one of {', '.join(UNION_MODES)}")
        self.query_url = query_url
        self.update_url = update_url or query_url
        self.gsp_url = gsp_url
        self.timeout = timeout
        self.headers = dict(headers or {})
        self.credentials = credentials
        self.union = union
        self.max_update_triples = max_update_triples
        self._digest: urllib.request.HTTPDigestAuthHandler | None = None
        self._challenge: dict[str, str] | None = None  # the server's last Digest challenge
        self._opener = self._build_opener(credentials)

    shared = True  # a server: a copy of this handle in another process (the SPARQL workers) reads the same data

    def __getstate__(self) -> dict[str, object]:
        """What a copy in another process needs (URLs, credentials, timeouts): not the opener, the
        Digest state or the write counter's source (the job queue, this process's own)."""
        state = dict(self.__dict__)
        for name in ("_opener", "_digest", "_challenge", "version_source"):
            state.pop(name, None)
        return state

    def __setstate__(self, state: dict[str, object]) -> None:
        self.__dict__.update(state)
        self._digest = None
        self._challenge = None
        self._opener = self._build_opener(self.credentials)

    def _build_opener(self, cred: Credentials | None) -> urllib.request.OpenerDirector:
        """urllib's opener, answering Digest challenges of the update and Graph Store endpoints."""
        if cred is None or cred.scheme != "digest" or cred.user is None:
            return urllib.request.build_opener()
        mgr = urllib.request.HTTPPasswordMgrWithDefaultRealm()
        for url in {self.update_url, self.gsp_url, self.query_url} - {None}:
            mgr.add_password(None, url, cred.user, cred.password or "")
        self._digest = urllib.request.HTTPDigestAuthHandler(mgr)
        return urllib.request.build_opener(self._digest)

    def _digest_header(self, req: urllib.request.Request) -> str | None:
        """A Digest ``Authorization`` for ``req`` from the server's last challenge (asked for once with an
        empty request): a large body sent unauthenticated is cut off by the 401 (a broken pipe)."""
        if self._challenge is None:
            probe = urllib.request.Request(req.full_url, data=b"" if req.data is not None else None,
                                           method=req.get_method())
            try:
                with urllib.request.build_opener().open(probe, timeout=self.timeout):
                    return None  # no challenge: the endpoint is open
            except urllib.error.HTTPError as exc:
                chal = exc.headers.get("WWW-Authenticate", "") if exc.headers else ""
                exc.close()
            except (urllib.error.URLError, OSError):
                return None
            if not chal.lower().startswith("digest "):
                return None
            self._challenge = urllib.request.parse_keqv_list(urllib.request.parse_http_list(chal[len("digest "):]))
        auth = self._digest.get_authorization(req, self._challenge)
        return f"Digest {auth}" if auth else None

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
        """The response, open (a 2xx) or as the HTTPError (its status and body); StoreError if unreachable.

        Requests to the update and Graph Store endpoints carry the credentials' header.
        """
        headers = dict(self.headers)
        if content_type:
            headers["Content-Type"] = content_type
        if accept:
            headers["Accept"] = accept
        auth = self.credentials.header() if self.credentials is not None else None
        if auth and url.split("?")[0] in (self.update_url, self.gsp_url) and "Authorization" not in headers:
            headers["Authorization"] = auth
        req = urllib.request.Request(url, data=body, method=method, headers=headers)
        if self._digest is not None and body and url.split("?")[0] in (self.update_url, self.gsp_url):
            digest = self._digest_header(req)
            if digest:
                req.add_unredirected_header("Authorization", digest)
        try:
            return self._opener.open(req, timeout=self.timeout)
        except urllib.error.HTTPError as exc:
            if exc.code == 401 and self._challenge is not None:
                self._challenge = None  # a stale nonce: ask again, once
                exc.close()
                req = urllib.request.Request(url, data=body, method=method, headers=headers)
                digest = self._digest_header(req)
                if digest:
                    req.add_unredirected_header("Authorization", digest)
                try:
                    return self._opener.open(req, timeout=self.timeout)
                except urllib.error.HTTPError as again:
                    return again
                except (urllib.error.URLError, TimeoutError, OSError) as err:
                    raise StoreError(f"{method} {url}: {getattr(err, 'reason', err)}") from err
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
        if status in (401, 403):
            raise StoreError(f"{what} refused: HTTP {status}: the server wants credentials for this endpoint "
                             f"(TASKKB_STORE_USER / TASKKB_STORE_PASSWORD, user:password@ in the URL, or "
                             f"TASKKB_STORE_TOKEN): {text[:300]}")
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
            if self.union == "oxigraph":
                return [("union-default-graph", "")]
            if self.union == "jena":
                return [("default-graph-uri", JENA_UNION)]
            if self.union == "native":
                return []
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
        accept = _ACCEPT_GRAPH if query_form(sparql) in ("CONSTRUCT", "DESCRIBE") else _ACCEPT
        resp = self._send(self.query_url, "POST", urllib.parse.urlencode(params).encode(), FORM, accept)
        try:
            if resp.status != 200:
                self._fail(resp.status, resp.read(), "query")
            cap = resp.headers.get("X-SPARQL-MaxRows")
            if cap:
                raise StoreError(f"the server cut the result at {cap} rows (Virtuoso: [SPARQL] ResultSetMaxRows); "
                                 "add a LIMIT or raise the server's limit")
            ctype = resp.headers.get("Content-Type", "")
            with _response_errors():
                results_format = ox.QueryResultsFormat.from_media_type(_mime(ctype))
                if results_format is not None:
                    native: object = ox.parse_query_results(self._results_body(resp), format=results_format)
                else:
                    rdf_format = ox.RdfFormat.from_media_type(_mime(ctype))
                    if rdf_format is None:
                        raise StoreError(f"unexpected query result type {ctype!r}")
                    native = ox.parse(resp, format=rdf_format)
        except BaseException:
            resp.close()
            raise
        return ResultStream(native, _response_errors, on_close=resp.close, query=sparql)

    def _results_body(self, resp: HTTPResponse | urllib.error.HTTPError) -> object:
        """What the results parser reads (a server profile may rewrite the server's terms)."""
        return resp

    def update(self, sparql: str, *, base_iri: str | None = None) -> None:
        """See :meth:`Store.update`."""
        status, _, body = self._request(self.update_url, "POST", self._text(sparql, base_iri=base_iri).encode("utf-8"),
                                        "application/sparql-update; charset=utf-8")
        if status not in (200, 204):
            self._fail(status, body, "update")

    def put_graphs(self, graphs: Mapping[str, Graph | NTriples], delete: Iterable[str] = (),
                   patches: Mapping[str, GraphPatch] | None = None) -> None:
        """See :meth:`Store.put_graphs`: one update request (several with ``max_update_triples``)."""
        if self.max_update_triples and sum(len(g) for g in graphs.values()) > self.max_update_triples:
            names = list(dict.fromkeys([*delete, *graphs]))
            # checked and serialised before anything is sent: bad data changes nothing
            batches = [b for g, data in graphs.items() for b in self._insert_batches(g, as_graph(data))]
            patch_text = replace_graphs_update({}, (), patches) if patches else ""
            self.update(" ;\n".join(f"DROP SILENT GRAPH {iri(g)}" for g in names))
            for text in batches:
                self.update(text)
            if patch_text:
                self.update(patch_text)
            return
        text = replace_graphs_update(graphs, delete, patches)
        if text:
            self.update(text)

    def _insert_batches(self, graph: str | None, data: Graph) -> list[str]:
        """``INSERT DATA`` requests of at most ``max_update_triples`` triples each (blank nodes kept together)."""
        size = self.max_update_triples or len(data) or 1
        plain = [t for t in data if not any(isinstance(x, BNode) for x in t)]
        with_bnodes = Graph()
        for t in data:
            if any(isinstance(x, BNode) for x in t):
                with_bnodes.add(t)
        out = []
        for k in range(0, len(plain), size):
            chunk = Graph()
            for t in plain[k:k + size]:
                chunk.add(t)
            out.append(graph_update(graph, chunk, replace=False))
        if len(with_bnodes):
            out.append(graph_update(graph, with_bnodes, replace=False))
        return out

    def merge_graph(self, graph: str | None, data: Graph) -> None:
        """See :meth:`Store.merge_graph` (batched with ``max_update_triples``)."""
        if self.max_update_triples and len(data) > self.max_update_triples:
            if graph is not None:
                iri(graph)
            for text in self._insert_batches(graph, data):
                self.update(text)
            return
        super().merge_graph(graph, data)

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

    def probe(self, write: bool = True) -> None:
        """Check that the endpoints are what they claim, or raise a StoreError naming the wrong one.

        The query endpoint must answer ``ASK {}`` with a SPARQL result; with ``write``, the update
        endpoint must accept ``CLEAR SILENT GRAPH`` on a probe graph, and the Graph Store endpoint
        (when there is one) must give back a triple PUT into the probe graph (a wrong URL that answers
        404 or an HTML page would otherwise read as empty graphs). The probe graph is removed after.
        """
        hint = "check TASKKB_STORE (a profile: oxigraph+http://, fuseki+http://host:3030/ds, virtuoso+http://, sparql+http://)"
        try:
            status, ctype, body = self._request(self.query_url, "POST", urllib.parse.urlencode({"query": "ASK {}"}).encode(),
                                                FORM, _ACCEPT)
        except StoreError as exc:
            raise StoreError(f"store probe: the query endpoint {self.query_url} is unreachable: {exc}") from exc
        if status != 200 or ox.QueryResultsFormat.from_media_type(_mime(ctype)) is None:
            raise StoreError(f"store probe: {self.query_url} is not a SPARQL query endpoint (HTTP {status}, "
                             f"{_mime(ctype) or 'no content type'}): {hint}")
        if not write:
            return
        try:
            self.update(f"CLEAR SILENT GRAPH {iri(PROBE_GRAPH)}")
        except (StoreError, QuerySyntaxError) as exc:
            raise StoreError(f"store probe: the update endpoint {self.update_url} refused an update: {exc}; {hint}, "
                             "TASKKB_STORE_UPDATE and the credentials") from exc
        if self.gsp_url is None:
            return
        probe = Graph()
        probe.add((URIRef(PROBE_GRAPH), URIRef(PROBE_GRAPH), URIRef(PROBE_GRAPH)))
        try:
            self.put_graph(PROBE_GRAPH, probe)
            back = self.get_graph(PROBE_GRAPH)
        except (StoreError, QuerySyntaxError) as exc:
            raise StoreError(f"store probe: the Graph Store endpoint {self.gsp_url} failed: {exc}; {hint} or "
                             "TASKKB_STORE_GSP (`none`: graphs through SPARQL)") from exc
        finally:
            self.update(f"DROP SILENT GRAPH {iri(PROBE_GRAPH)}")
        if len(back) != 1:
            raise StoreError(f"store probe: the Graph Store endpoint {self.gsp_url} did not give back the graph "
                             f"just written (read {len(back)} triples): {hint} or TASKKB_STORE_GSP")
