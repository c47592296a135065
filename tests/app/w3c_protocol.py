"""A runner for the W3C SPARQL 1.1 Protocol test manifest (w3c/rdf-tests,
``sparql/sparql11/protocol/manifest.ttl``; a copy in ``tests/data/w3c/protocol``).

The manifest has no runner of its own. Each ``mf:ProtocolTest`` lists ``ut:graphData`` (N-Triples files
to load into named graphs, the graph IRI in ``rdfs:label``) and ``ht:Request``s to send in order, each
with the expected status class and, for results, the expected format (boolean | tabular | RDF) and the
expected boolean. Paths start with ``/sparql/``: the runner sends them to our ``/sparql`` (which takes
queries and, by POST, updates), with the bearer token of an authorised researcher.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from xml.etree import ElementTree

import httpx
from rdflib import RDF, RDFS, Graph, Namespace
from rdflib.collection import Collection
from rdflib.term import Node

MF = Namespace("http://www.w3.org/2001/sw/DataAccess/tests/test-manifest#")
HT = Namespace("http://www.w3.org/2011/http#")
CNT = Namespace("http://www.w3.org/2011/content#")
UT = Namespace("http://www.w3.org/2009/sparql/tests/test-update#")
HTS = "http://www.w3.org/2011/http-statusCodes#StatusCode"

TABULAR = ("application/sparql-results+json", "application/sparql-results+xml", "text/csv", "text/tab-separated-values")
BOOLEAN = ("application/sparql-results+json", "application/sparql-results+xml")
RDF_TYPES = {"text/turtle": "turtle", "application/n-triples": "nt", "application/rdf+xml": "xml",
             "application/ld+json": "json-ld"}


@dataclass
class Request:
    method: str
    path: str
    headers: dict[str, str]
    body: bytes | None
    status_classes: set[int]
    expected_format: str | None
    expected_boolean: bool | None


@dataclass
class ProtocolTest:
    name: str
    label: str
    graph_data: list[tuple[Path, str]] = field(default_factory=list)
    requests: list[Request] = field(default_factory=list)


def headers_of(g: Graph, node: Node) -> dict[str, str]:
    """The ``ht:headers`` of a request or response node, as a dict."""
    headers: dict[str, str] = {}
    hl = g.value(node, HT.headers)
    if hl is not None:
        for h in Collection(g, hl):
            headers[str(g.value(h, HT.fieldName))] = str(g.value(h, HT.fieldValue))
    return headers


def body_of(g: Graph, node: Node) -> bytes | None:
    """The ``ht:body`` (``cnt:chars`` in its ``cnt:characterEncoding``) of a request or response node."""
    b = g.value(node, HT.body)
    if b is None:
        return None
    enc = str(g.value(b, CNT.characterEncoding) or "UTF-8")
    return str(g.value(b, CNT.chars)).encode(enc)


def load_manifest(path: Path) -> list[ProtocolTest]:
    g = Graph().parse(path, format="turtle")
    manifest = next(g.subjects(RDF.type, MF.Manifest))
    tests = []
    for entry in Collection(g, g.value(manifest, MF.entries)):
        t = ProtocolTest(name=str(entry).rsplit("#", 1)[1], label=str(g.value(entry, MF.name)))
        for gd in g.objects(entry, UT.graphData):
            t.graph_data.append((Path(str(g.value(gd, UT.graph)).removeprefix("file://")), str(g.value(gd, RDFS.label))))
        action = g.value(entry, MF.action)
        for req in Collection(g, g.value(action, HT.requests)):
            headers = headers_of(g, req)
            body = body_of(g, req)
            resp = g.value(req, HT.resp)
            classes = {int(str(s).removeprefix(HTS)[0]) for s in g.objects(resp, MF.expectedStatus)}
            fmt = g.value(resp, MF.expectedFormat)
            boolean = g.value(resp, MF.expectedBoolean)
            t.requests.append(Request(str(g.value(req, HT.methodName)), str(g.value(req, HT.absolutePath)), headers, body,
                                      classes, str(fmt) if fmt is not None else None,
                                      boolean.toPython() if boolean is not None else None))
        tests.append(t)
    return tests


def _boolean_of(resp: httpx.Response) -> bool:
    ctype = resp.headers.get("content-type", "").split(";")[0]
    if ctype == "application/sparql-results+xml":
        el = ElementTree.fromstring(resp.content).find("{http://www.w3.org/2005/sparql-results#}boolean")
        assert el is not None, "no <boolean> in the XML result"
        return el.text == "true"
    return bool(json.loads(resp.content)["boolean"])


def check_response(req: Request, resp: httpx.Response) -> None:
    """Assert ``resp`` meets ``req``'s expectations (status class, format, boolean)."""
    assert resp.status_code // 100 in req.status_classes, (
        f"{req.method} {req.path}: status {resp.status_code}, expected {sorted(req.status_classes)}xx: {resp.text[:300]}")
    ctype = resp.headers.get("content-type", "").split(";")[0].strip()
    if req.expected_format == "boolean":
        assert ctype in BOOLEAN, f"boolean result as {ctype}"
        value = _boolean_of(resp)
        if req.expected_boolean is not None:
            assert value is req.expected_boolean, f"expected {req.expected_boolean}, got {value}"
    elif req.expected_format == "tabular":
        assert ctype in TABULAR, f"tabular result as {ctype}"
        if ctype == "application/sparql-results+json":
            assert "results" in json.loads(resp.content)
    elif req.expected_format == "RDF":
        assert ctype in RDF_TYPES, f"RDF result as {ctype}"
        Graph().parse(data=resp.content, format=RDF_TYPES[ctype])


def run_test(client: httpx.Client, t: ProtocolTest, base_dir: Path, token: str, endpoint: str = "/sparql") -> None:
    """Reset the store through the endpoint, load the test's graphs by the Graph Store Protocol, send
    the requests in order and check every response."""
    auth = {"Authorization": f"Bearer {token}"}
    r = client.post("/sparql/update", content=b"DROP ALL", headers={**auth, "content-type": "application/sparql-update"})
    assert r.status_code == 204, r.text
    for file, iri in t.graph_data:
        data = (base_dir / file.name).read_bytes()
        r = client.put("/rdf-graphs", params={"graph": iri}, content=data,
                       headers={**auth, "content-type": "application/n-triples"})
        assert r.status_code in (201, 204), r.text
    for req in t.requests:
        rest = req.path.removeprefix("/sparql/")
        path = endpoint + (rest if not rest or rest.startswith("?") else "/" + rest)
        resp = client.request(req.method, path, content=req.body, headers={**auth, **req.headers})
        check_response(req, resp)
