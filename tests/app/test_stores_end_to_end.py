"""The planner API end to end on each store: embedded (memory), the Oxigraph server (``oxigraph+http://``,
native union) and Virtuoso (``virtuoso+http://``, Digest credentials): the same uploads over HTTP,
the same answers, endpoint by endpoint and item by item (doubles compared with a tolerance where
Virtuoso rounds them to 6 significant digits)."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from answers import answers as _answers
from answers import same as _same
from answers import upload_all as _upload_all
from live_server import Live, settings, start_server


@pytest.fixture(scope="module")
def uploads(examples_dir: Path) -> list[Path]:
    return sorted(examples_dir.glob("*.truth.json"))


@pytest.fixture(scope="module")
def embedded_answers(uploads: list[Path]) -> dict[str, Any]:
    live = start_server(settings())
    try:
        _upload_all(live, uploads)
        return _answers(live)
    finally:
        live.stop()


@pytest.fixture(params=["oxigraph-server", "virtuoso"])
def remote_live(request: pytest.FixtureRequest) -> Iterator[Live]:
    if request.param == "oxigraph-server":
        server = request.getfixturevalue("oxigraph_server")
        spec = f"oxigraph+{server.url}"
        from ontology.backends.profiles import open_remote

        open_remote(spec).update("DROP ALL")
    else:
        virt = request.getfixturevalue("virtuoso_server")
        spec = virt.store_url
        from ontology.backends.profiles import open_remote
        from ontology.backends.virtuoso import DEFAULT_GRAPH

        s = open_remote(spec)
        for g in [*s.graphs(), DEFAULT_GRAPH]:
            s.update(f"DROP SILENT GRAPH <{g}>")
    live = start_server(settings(store=spec))
    yield live
    live.stop()


@pytest.mark.slow
def test_answers_equal_the_embedded_store(remote_live: Live, uploads: list[Path],
                                          embedded_answers: dict[str, Any]) -> None:
    _upload_all(remote_live, uploads)
    got = _answers(remote_live)
    assert sorted(got) == sorted(embedded_answers)
    for url, want in embedded_answers.items():
        _same(want, got[url], url)


def test_a_wrong_endpoint_fails_at_start_up(oxigraph_server) -> None:
    """No silent empty graphs: a Graph Store URL that is not one stops the server from starting."""
    from ontology.store import StoreError

    with pytest.raises(StoreError, match="Graph Store endpoint"):
        start_server(settings(store=f"oxigraph+{oxigraph_server.url}", store_gsp=f"{oxigraph_server.url}/nothing"))
    with pytest.raises(StoreError, match="query endpoint"):
        start_server(settings(store=f"sparql+{oxigraph_server.url}/store"))


def test_virtuoso_refuses_writes_without_credentials(virtuoso_server) -> None:
    """The anonymous endpoint has no update grant: the probe says so instead of a later 500."""
    from ontology.store import StoreError

    with pytest.raises(StoreError, match="update endpoint"):
        start_server(settings(store=f"virtuoso+{virtuoso_server.url}"))
