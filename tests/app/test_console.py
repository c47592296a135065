"""The console's and the docs' files over HTTP (``app/routes/console.py``, ``app/routes/docs.py``):
everything a page loads is ours and is there; the OpenAPI document has the Bearer scheme; the
pictures the console links to (timeline.png, the graph by ``Accept``) answer. The pages in a real
browser: ``tests/app/console/``."""

from __future__ import annotations

import re
from html.parser import HTMLParser

import pytest
from live_server import Live

from app.web import STATIC, VENDOR

# Addresses of other hosts in our own files (the vendored dists are checked by the browser tests);
# XML namespace names (www.w3.org) are names, not requests.
_FOREIGN = re.compile(r"""["'(`]\s*(?:https?:)?//(?!127\.0\.0\.1|localhost|www\.w3\.org/2000/svg)[\w.-]+""")


class _Assets(HTMLParser):
    def __init__(self) -> None:
        super().__init__()
        self.urls: list[str] = []

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        for k, v in attrs:
            if v and ((tag == "script" and k == "src") or (tag == "link" and k == "href")):
                self.urls.append(v)


def _assets(html: str) -> list[str]:
    p = _Assets()
    p.feed(html)
    return p.urls


@pytest.mark.parametrize("page", ["/", "/docs", "/redoc"])
def test_page_loads_only_our_own_assets_and_they_exist(lack_server: Live, page: str) -> None:
    with lack_server.client() as c:
        r = c.get(page)
        assert r.status_code == 200 and r.headers["content-type"].startswith("text/html")
        urls = _assets(r.text)
        assert urls, "the page loads no script or style"
        for url in urls:
            assert url.startswith("/static/"), f"{page} loads {url} from elsewhere"
            got = c.get(url)
            assert got.status_code == 200 and got.content, url
        assert "cdn." not in r.text and "fonts.googleapis" not in r.text


def test_console_files_name_no_other_host() -> None:
    for path in [*STATIC.glob("*.html"), *STATIC.glob("*.js"), *STATIC.glob("*.css")]:
        assert not _FOREIGN.search(path.read_text()), f"{path.name} refers to another host"


def test_every_vendored_folder_is_listed_with_version_and_licence() -> None:
    listed = (STATIC.parent / "VENDORED.md").read_text()
    for folder in sorted(p for p in VENDOR.iterdir() if p.is_dir()):
        row = next((line for line in listed.splitlines() if f"`static/vendor/{folder.name}/`" in line), None)
        assert row is not None, f"{folder.name} is not in VENDORED.md"
        assert re.search(r"\| \d+\.\d+\.\d+ \|", row), f"{folder.name}: no version"
        assert any(f.name.startswith("LICENSE") for f in folder.iterdir()), f"{folder.name}: no licence file"


def test_openapi_has_a_bearer_scheme_on_the_writes_only(lack_server: Live) -> None:
    with lack_server.client() as c:
        doc = c.get("/openapi.json").json()
    scheme = doc["components"]["securitySchemes"]["bearerAuth"]
    assert scheme == {**scheme, "type": "http", "scheme": "bearer"}
    paths = doc["paths"]
    assert paths["/demonstrations"]["post"]["security"] == [{"bearerAuth": []}]
    assert paths["/demonstrations/{demo_id}"]["delete"]["security"] == [{"bearerAuth": []}]
    assert paths["/sparql/update"]["post"]["security"] == [{"bearerAuth": []}]
    assert {} in paths["/sparql"]["get"]["security"]  # queries stay open
    assert "security" not in paths["/primitives"]["get"] and "security" not in paths["/demonstrations"]["get"]
    assert "/" not in paths and "/docs" not in paths  # the pages are not API operations


def test_timeline_png_and_svg(lack_server: Live) -> None:
    with lack_server.client() as c:
        demo = c.get("/demonstrations").json()["items"][0]["demo_id"]
        png = c.get(f"/demonstrations/{demo}/timeline.png")
        assert png.status_code == 200 and png.headers["content-type"] == "image/png" and png.content[:4] == b"\x89PNG"
        svg = c.get(f"/demonstrations/{demo}/timeline.svg")
        assert svg.headers["content-type"].startswith("image/svg+xml") and "<svg" in svg.text
        detail = c.get(f"/demonstrations/{demo}").json()
        for role in {a["role"] for a in detail["agents"].values()}:
            assert f"{role} " in svg.text  # rows are labelled by role
        missing = c.get("/demonstrations/nope/timeline.png")
        assert missing.status_code == 404 and "nope" in missing.json()["error"]


@pytest.mark.parametrize(("accept", "media", "magic"), [
    ("image/svg+xml", "image/svg+xml", b"<?xml"),
    ("image/png", "image/png", b"\x89PNG"),
    ("application/graphml+xml", "application/graphml+xml", b"<?xml"),
    ("text/vnd.graphviz", "text/vnd.graphviz", b"digraph"),
    ("application/json", "application/json", b"{"),
    ("text/html,*/*;q=0.8", "application/json", b"{"),
])
def test_graph_follows_accept_without_format(lack_server: Live, accept: str, media: str, magic: bytes) -> None:
    with lack_server.client() as c:
        r = c.get("/tasks/ikea_lack/graph", headers={"Accept": accept})
    assert r.status_code == 200 and r.headers["content-type"].startswith(media)
    assert r.content.lstrip()[:len(magic)] == magic
    assert "accept" in r.headers.get("vary", "").lower()


def test_graph_format_wins_over_accept_and_picture_chooses_the_drawing(lack_server: Live) -> None:
    with lack_server.client() as c:
        r = c.get("/tasks/ikea_lack/graph?format=json", headers={"Accept": "image/svg+xml"})
        assert r.headers["content-type"].startswith("application/json")
        both = c.get("/tasks/ikea_lack/graph?format=svg").text
        graph = c.get("/tasks/ikea_lack/graph?format=svg&picture=graph").text
        tree = c.get("/tasks/ikea_lack/graph?format=svg&picture=tree").text
        assert 'class="task-graph"' in both and 'class="htn"' in both
        assert 'class="task-graph"' in graph and 'class="htn"' not in graph
        assert 'class="htn"' in tree and 'class="task-graph"' not in tree
        assert all('class="legend"' in doc for doc in (both, graph, tree))
        bad = c.get("/tasks/ikea_lack/graph?format=svg&picture=pie")
        assert bad.status_code == 422 and bad.json()["where"] == "query.picture"


def test_sparql_examples_are_ours_then_the_cookbook_and_each_runs(lack_server: Live) -> None:
    from queries.loader import cookbook

    with lack_server.client() as c:
        doc = c.get("/console/examples.json").json()
        menu = doc["examples"]
        assert [e["id"] for e in menu if e["group"] == "cookbook"] == [r.id for r in cookbook()]
        prefixes = "".join(f"PREFIX {p}: <{iri}>\n" for p, iri in doc["prefixes"].items())
        for e in menu:  # each one is valid SPARQL our endpoint runs (as the page sends it)
            query = e["query"] if e["group"] == "cookbook" else prefixes + e["query"]
            r = c.post("/sparql", data={"query": query}, headers={"Accept": "application/sparql-results+json"})
            assert r.status_code == 200, (e["name"], r.text)
