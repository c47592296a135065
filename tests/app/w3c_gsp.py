"""A runner for the W3C SPARQL 1.1 Graph Store HTTP Protocol test manifests (w3c/rdf-tests,
``sparql/sparql11/graph-store-protocol/``; a copy in ``tests/data/w3c/graph-store-protocol``).

The manifests have no runner of their own. ``manifest.ttl`` includes (``mf:include``)
``manifest-direct.ttl`` and ``manifest-indirect.ttl``; each ``mf:GraphStoreProtocolTest`` has one
``ht:Connection`` whose ``ht:requests`` run in order. A response expects one of the listed
``mf:expectedStatus`` (named codes: ``hts:Created`` = 201, ``hts:NoContent`` = 204, ...), may expect
a ``Location`` (``mf:expectedLocation "$LOCATION$"``: its value replaces the template in later
requests' paths and bodies), a ``content-type`` (``ht:headers``) and a body (``ht:body``), compared
by graph isomorphism. Paths start with ``/gsp``: the runner sends them to our ``/rdf-graphs``, so
``/gsp/person/1.ttl`` names the graph ``<BASE>person/1.ttl`` (direct identification) and
``/gsp?graph=<IRI>`` the graph ``<IRI>`` (indirect). Writes carry the bearer token.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from http import HTTPStatus
from pathlib import Path

import httpx
from rdflib import RDF, Graph
from rdflib.collection import Collection
from rdflib.compare import isomorphic
from w3c_protocol import HT, MF, RDF_TYPES, body_of, headers_of

HTS = "http://www.w3.org/2011/http-statusCodes#"
GSP_TEST = MF.GraphStoreProtocolTest


@dataclass
class GspRequest:
    method: str
    path: str
    headers: dict[str, str]
    body: bytes | None
    statuses: set[int]
    location_var: str | None = None
    response_headers: dict[str, str] = field(default_factory=dict)
    response_body: bytes | None = None


@dataclass
class GspTest:
    name: str
    label: str
    requires: list[str]
    listed: bool  # in a manifest's mf:entries (the others are defined but not listed)
    requests: list[GspRequest] = field(default_factory=list)


def status_code(iri: str) -> int:
    """``hts:NoContent`` -> 204 (the named codes of the HTTP vocabulary)."""
    name = iri.removeprefix(HTS)
    return HTTPStatus[re.sub(r"(?<=[a-z])(?=[A-Z])", "_", name).upper()].value


def load_gsp_manifest(path: Path) -> list[GspTest]:
    """Every Graph Store Protocol test of ``path`` and the manifests it includes, in entry order
    (tests defined but not listed in ``mf:entries`` come last, ``listed`` False)."""
    g = Graph()
    files = [path]
    top = Graph().parse(path, format="turtle")
    for inc in top.objects(None, MF.include):
        files += [path.parent / str(i).rsplit("/", 1)[-1] for i in Collection(top, inc)]
    listed: list = []
    for f in files:
        part = Graph().parse(f, format="turtle")
        for m in part.subjects(RDF.type, MF.Manifest):
            entries = part.value(m, MF.entries)
            if entries is not None:
                listed += list(Collection(part, entries))
        g += part
    unlisted = sorted(set(g.subjects(RDF.type, GSP_TEST)) - set(listed), key=str)
    tests = []
    for entry in [*listed, *unlisted]:
        t = GspTest(name=str(entry).rsplit("#", 1)[1], label=str(g.value(entry, MF.name)),
                    requires=sorted(str(r).rsplit("#", 1)[1] for r in g.objects(entry, MF.requires)),
                    listed=entry in listed)
        action = g.value(entry, MF.action)
        for req in Collection(g, g.value(action, HT.requests)):
            resp = g.value(req, HT.resp)
            loc = g.value(resp, MF.expectedLocation)
            t.requests.append(GspRequest(
                str(g.value(req, HT.methodName)), str(g.value(req, HT.absolutePath)), headers_of(g, req),
                body_of(g, req), {status_code(str(s)) for s in g.objects(resp, MF.expectedStatus)},
                str(loc) if loc is not None else None, headers_of(g, resp), body_of(g, resp)))
        tests.append(t)
    return tests


def _media(value: str | None) -> tuple[str, str | None]:
    parts = [p.strip() for p in (value or "").split(";")]
    charset = next((p.split("=", 1)[1].strip().lower() for p in parts[1:] if p.lower().startswith("charset=")), None)
    return parts[0].lower(), charset


def check_gsp_response(req: GspRequest, resp: httpx.Response) -> None:
    """Assert ``resp`` meets ``req``'s expectations: status, Location, content type, graph."""
    where = f"{req.method} {req.path}"
    assert resp.status_code in req.statuses, (
        f"{where}: status {resp.status_code}, expected one of {sorted(req.statuses)}: {resp.text[:300]}")
    if req.location_var:
        assert resp.headers.get("location"), f"{where}: no Location header"
    expected_type = {k.lower(): v for k, v in req.response_headers.items()}.get("content-type")
    if expected_type:
        got, want = _media(resp.headers.get("content-type")), _media(expected_type)
        assert got[0] == want[0] and (want[1] is None or got[1] == want[1]), (
            f"{where}: content-type {resp.headers.get('content-type')!r}, expected {expected_type!r}")
    if req.response_body is not None and req.method != "HEAD":
        fmt = RDF_TYPES[_media(expected_type or "text/turtle")[0]]
        expected = Graph().parse(data=req.response_body, format=fmt)
        got_graph = Graph().parse(data=resp.content, format=RDF_TYPES[_media(resp.headers.get("content-type"))[0]])
        assert isomorphic(got_graph, expected), (
            f"{where}: the graph differs from the expected one:\n{resp.text}")


def run_gsp_test(client: httpx.Client, t: GspTest, token: str, endpoint: str = "/rdf-graphs") -> None:
    """Empty the store through /sparql/update, then send the test's requests in order (``/gsp``
    replaced by ``endpoint``, ``$LOCATION$`` templates by the Location answered) and check each."""
    auth = {"Authorization": f"Bearer {token}"}
    r = client.post("/sparql/update", content=b"DROP ALL", headers={**auth, "content-type": "application/sparql-update"})
    assert r.status_code == 204, r.text
    variables: dict[str, str] = {}
    for req in t.requests:
        path, body = req.path, req.body
        for var, value in variables.items():
            path = path.replace(var, value)
            body = body.replace(var.encode(), value.encode()) if body is not None else None
        assert path.startswith("/gsp"), path
        resp = client.request(req.method, endpoint + path.removeprefix("/gsp"), content=body,
                              headers={**auth, **req.headers})
        check_gsp_response(req, resp)
        if req.location_var:
            variables[req.location_var] = resp.headers["location"]
