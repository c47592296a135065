"""The W3C SPARQL 1.1 Graph Store HTTP Protocol test suite against the live server, over the
embedded store and over the remote backend (every test of the manifests, listed or not)."""

from __future__ import annotations

import pytest
from live_server import TOKEN, Live
from testdata import W3C
from w3c_gsp import load_gsp_manifest, run_gsp_test

MANIFEST = W3C / "graph-store-protocol" / "manifest.ttl"
TESTS = load_gsp_manifest(MANIFEST)


@pytest.fixture(scope="module", params=["embedded", "remote"])
def server(request: pytest.FixtureRequest) -> Live:
    """The server under test: over the embedded store, or over ``oxigraph serve``."""
    return request.getfixturevalue("sparql_server" if request.param == "embedded" else "remote_sparql_server")


def test_manifests_are_there():
    assert sum(t.listed for t in TESTS) == 13  # 4 direct + 9 indirect
    assert len(TESTS) == 14  # and head_non_existing_direct, defined but not listed
    assert {r for t in TESTS for r in t.requires} == {
        "DirectGraphIdentification", "IndirectGraphIdentification", "POSTGraphCreation"}


@pytest.mark.parametrize("case", TESTS, ids=[t.name for t in TESTS])
def test_w3c_graph_store_protocol(server: Live, case):
    with server.client() as client:
        run_gsp_test(client, case, TOKEN)
