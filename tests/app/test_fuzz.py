"""Schemathesis over our OpenAPI against a live server holding the LACK examples: no generated request,
authorised or not, may get a 5xx. (A 503 would be a guard firing: the timeout here is generous.)"""

from __future__ import annotations

from collections.abc import Iterator

import httpx
import pytest
import schemathesis
from hypothesis import HealthCheck, given, settings
from live_server import TOKEN, Live, start_server
from live_server import settings as server_settings

pytestmark = pytest.mark.slow


@schemathesis.serializer("application/sparql-query", "application/sparql-update", "text/turtle",
                         "application/n-triples", "application/rdf+xml", "application/ld+json")
def _text(ctx, value) -> bytes:
    return value.encode() if isinstance(value, str) else str(value).encode()


@pytest.fixture(scope="module")
def fuzz_server(examples_dir) -> Iterator[Live]:
    live = start_server(server_settings(sparql_timeout=30.0, max_body_bytes=1_000_000))
    with live.client() as c:
        for path in sorted(examples_dir.glob("*.truth.json")):
            assert c.post("/demonstrations", params={"wait": "true"}, content=path.read_bytes(),
                          headers={**live.auth, "content-type": "application/json"}).status_code == 201
    yield live
    live.stop()


@pytest.fixture(scope="module")
def api_schema(fuzz_server: Live):
    schema = schemathesis.openapi.from_url(f"{fuzz_server.url}/openapi.json")
    schema.config.update(base_url=fuzz_server.url)
    return schema


def _check(case, headers: dict[str, str]) -> None:
    response = case.call(headers=headers, timeout=60)
    assert response.status_code < 500, (
        f"{case.method} {case.formatted_path} -> {response.status_code}: {response.text[:500]}\n"
        f"{case.as_curl_command()}")


# schemathesis.pytest.from_fixture does not run under pytest 9 (it reads Function._nodeid), so the
# operations are walked here, one hypothesis run per operation.
@pytest.mark.parametrize("authorised", [False, True], ids=["anonymous", "token"])
def test_no_server_errors(api_schema, authorised: bool):
    headers = {"Authorization": f"Bearer {TOKEN}"} if authorised else {}
    operations = [r.ok() for r in api_schema.get_all_operations()]
    assert len(operations) >= 20
    for op in operations:
        @given(case=op.as_strategy())
        @settings(max_examples=25, deadline=None, suppress_health_check=list(HealthCheck), database=None)
        def run(case) -> None:
            _check(case, headers)

        run()
    with httpx.Client(base_url=str(api_schema.config.base_url or ""), timeout=30) as c:
        text = c.get("/metrics").text
    sent = sum(float(line.rsplit(" ", 1)[1]) for line in text.splitlines()
               if line.startswith("taskkb_http_requests_total{"))
    assert sent >= 5 * len(operations), f"only {sent} requests reached the server"
