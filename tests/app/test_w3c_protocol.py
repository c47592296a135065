"""The W3C SPARQL 1.1 Protocol test suite against the live server (every manifest entry: the query
tests the issue requires, and the update tests too, sent to /sparql with a token), over each
backend (memory, disk, remote)."""

from __future__ import annotations

import pytest
from live_server import TOKEN, Live
from testdata import W3C
from w3c_protocol import load_manifest, run_test

MANIFEST = W3C / "protocol" / "manifest.ttl"
TESTS = load_manifest(MANIFEST)


def test_manifest_is_there():
    assert len(TESTS) == 34
    assert sum(len(t.requests) for t in TESTS) >= 34


@pytest.mark.parametrize("case", TESTS, ids=[t.name for t in TESTS])
def test_w3c_protocol(protocol_server: Live, case):
    with protocol_server.client() as client:
        run_test(client, case, MANIFEST.parent, TOKEN)
