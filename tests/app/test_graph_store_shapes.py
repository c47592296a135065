"""Graph Store writes into demonstration and task graphs must conform to ``ontology/shapes.ttl``:
a violating PUT or POST is refused with 422 and the SHACL report, and the graph is left as it was."""

from __future__ import annotations

from collections.abc import Iterator

import pytest
from live_server import Live, settings, start_server
from rdflib import Graph, Literal
from rdflib.compare import isomorphic
from rdflib.namespace import RDF, XSD

from ontology.vocab import TKB

TTL = {"content-type": "text/turtle"}


@pytest.fixture(scope="module")
def live() -> Iterator[Live]:
    server = start_server(settings(load_bundled=True))
    yield server
    server.stop()


def _get(live: Live, path: str) -> Graph:
    with live.client() as c:
        r = c.get(f"/rdf-graphs/{path}", headers={"accept": "text/turtle"})
    assert r.status_code == 200, r.text
    return Graph().parse(data=r.text, format="turtle")


def test_a_broken_demonstration_graph_is_refused_with_the_report(live: Live) -> None:
    before = _get(live, "demo/lack-sim-01")
    broken = Graph() + before
    occ = next(o for o in broken.subjects(TKB.motion, TKB.screw) if (o, RDF.type, TKB.ActionOccurrence) in broken)
    broken.set((occ, TKB.endTime, Literal(float(broken.value(occ, TKB.startTime)) - 1, datatype=XSD.double)))
    with live.client() as c:
        r = c.put("/rdf-graphs/demo/lack-sim-01", content=broken.serialize(format="turtle"), headers={**live.auth, **TTL})
        assert r.status_code == 422
        body = r.json()
        assert "violates the shapes" in body["error"] and "starts before it ends" in body["error"]
        assert str(occ) in body["error"] and "nothing was written" in body["error"]
        # a merge that gives an occurrence a second motion is refused too
        extra = f"<{occ}> <{TKB.motion}> <{TKB.hold}> ."
        r = c.post("/rdf-graphs/demo/lack-sim-01", content=extra, headers={**live.auth, "content-type": "application/n-triples"})
        assert r.status_code == 422 and "exactly one motion" in r.json()["error"]
    assert isomorphic(_get(live, "demo/lack-sim-01"), before)
    with live.client() as c:  # the graph as it was conforms: the same PUT of it is accepted
        r = c.put("/rdf-graphs/demo/lack-sim-01", content=before.serialize(format="turtle"), headers={**live.auth, **TTL})
        assert r.status_code == 204, r.text


def test_a_broken_task_graph_is_refused(live: Live) -> None:
    before = _get(live, "task/ikea_lack")
    broken = Graph() + before
    prim = next(broken.subjects(RDF.type, TKB.ActionPrimitive))
    broken.remove((prim, TKB.motion, None))
    with live.client() as c:
        r = c.put("/rdf-graphs/task/ikea_lack", content=broken.serialize(format="turtle"), headers={**live.auth, **TTL})
    assert r.status_code == 422 and "a primitive has exactly one motion" in r.json()["error"]
    assert isomorphic(_get(live, "task/ikea_lack"), before)


def test_other_graphs_take_any_data(live: Live) -> None:
    g = Graph()
    g.add((TKB.x, RDF.type, TKB.ActionOccurrence))  # would violate the shapes in a demonstration graph
    with live.client() as c:
        r = c.put("/rdf-graphs/scratch/notes", content=g.serialize(format="turtle"), headers={**live.auth, **TTL})
    assert r.status_code == 201, r.text
