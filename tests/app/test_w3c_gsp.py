"""The W3C SPARQL 1.1 Graph Store HTTP Protocol test suite against the live server, over the
store in memory, on disk and over the remote backend (every test of the manifests, listed or not)."""

from __future__ import annotations

import pytest
from live_server import TOKEN, Live
from testdata import W3C
from w3c_gsp import load_gsp_manifest, run_gsp_test

MANIFEST = W3C / "graph-store-protocol" / "manifest.ttl"
TESTS = load_gsp_manifest(MANIFEST)


def test_manifests_are_there():
    assert sum(t.listed for t in TESTS) == 13  # 4 direct + 9 indirect
    assert len(TESTS) == 14  # and head_non_existing_direct, defined but not listed
    assert {r for t in TESTS for r in t.requires} == {
        "DirectGraphIdentification", "IndirectGraphIdentification", "POSTGraphCreation"}


@pytest.mark.parametrize("case", TESTS, ids=[t.name for t in TESTS])
def test_w3c_graph_store_protocol(protocol_server: Live, case):
    with protocol_server.client() as client:
        run_gsp_test(client, case, TOKEN)
