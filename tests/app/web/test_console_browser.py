"""The web console in a real browser (headless Chromium via Playwright) against a real server with
the bundled LACK demonstrations, the network cut to anything but that server: every page loads
without console errors, uploads go through the file input until "done", what the pages show equals
what the JSON API answers, and the API docs render offline."""

from __future__ import annotations

import csv as csvlib
import io
import json
from collections import Counter
from datetime import datetime, timedelta
from pathlib import Path

import httpx
import pytest
from live_server import TOKEN, Live, settings, start_server

from ingest.parser.simulate import simulate

PAGES = {  # page -> (fragment, its readiness mark)
    "demos": "/#/", "demo": "/#/demo/lack-sim-01", "task": "/#/task/ikea_lack",
    "skills": "/#/skills/ikea_lack", "sparql": "/#/sparql",
}
WAIT = 60_000  # ms: the first page of a session also waits for the bundled data


def _open(ctx, url: str):  # noqa: ANN001, ANN202 - playwright objects
    """A new page on ``url`` that records console errors and uncaught exceptions."""
    page = ctx.new_page()
    page.errors = []
    page.on("console", lambda m: page.errors.append(f"console.{m.type}: {m.text}") if m.type == "error" else None)
    page.on("pageerror", lambda e: page.errors.append(f"pageerror: {e}"))
    page.goto(url)
    return page


def _ready(page, name: str) -> float:  # noqa: ANN001
    page.wait_for_selector(f"body[data-ready={name}]", timeout=WAIT)
    return float(page.evaluate("window.taskkbReady.ms"))


@pytest.mark.parametrize("name", list(PAGES))
def test_console_page_loads_offline_without_errors(context, console_server: Live, timings, artefact, name: str) -> None:
    ctx, outside = context
    page = _open(ctx, console_server.url + PAGES[name])
    timings.ms[name] = _ready(page, name)
    page.wait_for_load_state("networkidle")
    artefact(page, name)
    assert page.errors == [] and outside.urls == []
    assert page.locator("#banner").is_hidden()
    assert page.locator("main h1").inner_text().strip()


@pytest.mark.parametrize(("path", "content"), [("/docs", ".swagger-ui .opblock"), ("/redoc", ".api-content h2")])
def test_api_docs_render_offline(context, console_server: Live, timings, artefact, path: str, content: str) -> None:
    ctx, outside = context
    page = _open(ctx, console_server.url + path)
    page.wait_for_selector(content, timeout=WAIT)
    timings.ms[path] = float(page.evaluate("performance.now()"))
    page.wait_for_load_state("networkidle")
    artefact(page, path.strip("/"))
    assert page.errors == [] and outside.urls == []
    if path == "/docs":  # "Authorize" offers the Bearer scheme of the OpenAPI document
        page.click("button.authorize")
        page.wait_for_selector(".auth-container")
        assert "bearerAuth" in page.locator(".auth-container").first.inner_text()
        artefact(page, "docs-authorize")


def test_the_list_shows_when_each_demonstration_was_ingested(context, console_server: Live,
                                                             timezone_offset_min: int) -> None:
    ctx, outside = context
    page = _open(ctx, console_server.url + "/#/")
    _ready(page, "demos")
    with httpx.Client(base_url=console_server.url) as c:
        items = c.get("/demonstrations", params={"limit": 20}).json()["items"]  # the list's first page
    assert items and "ingested" in page.locator("table#demos thead th").all_inner_texts()
    assert page.evaluate("new Date().getTimezoneOffset()") == -timezone_offset_min  # the context's zone took
    for d in items:
        cell = page.locator(f'tr[data-demo="{d["demo_id"]}"] td.ingested time')
        assert d["ingested"] and cell.get_attribute("datetime") == d["ingested"]
        local = datetime.fromisoformat(d["ingested"]) + timedelta(minutes=timezone_offset_min)
        assert cell.inner_text() == local.strftime("%Y-%m-%d %H:%M"), (d, cell.inner_text())
    page.click(f'tr[data-demo="{items[0]["demo_id"]}"] a')  # the demonstration's page says it too
    _ready(page, "demo")
    assert page.locator("#demo-ingested time").get_attribute("datetime") == items[0]["ingested"]
    assert page.errors == [] and outside.urls == []


def test_upload_by_file_input_until_done_then_delete(context, console_server: Live, tmp_path: Path, artefact) -> None:
    ctx, outside = context
    doc, _ = simulate(11, legs=2, demo_id="console-upload")
    good = tmp_path / "console-upload.tracks.json"
    good.write_text(json.dumps(doc))
    bad = tmp_path / "bad.segments.json"
    bad.write_text(json.dumps({"format": "segments/1", "demo_id": "bad", "task": "ikea_lack", "agents": {"h1": {"role": "main"}},
                               "segments": [{"agent": "h1", "hand": "h1.right", "motion": "grasp", "object": "table_leg1",
                                             "start": 2.0, "end": 1.0}]}))
    page = _open(ctx, console_server.url + "/#/")
    _ready(page, "demos")
    page.fill("#token", TOKEN)
    page.click("#token-form button[type=submit]")
    page.set_input_files("#upload-file", [str(good), str(bad)])
    page.wait_for_selector(f'li[data-file="{good.name}"][data-state=done]', timeout=180_000)
    failed = page.wait_for_selector(f'li[data-file="{bad.name}"][data-state=failed]', timeout=WAIT)
    text = failed.inner_text()
    assert "422" in text and "segments[0].end" in text  # the API's error, field by field
    artefact(page, "upload")
    with httpx.Client(base_url=console_server.url) as c:
        assert c.get("/demonstrations/console-upload").status_code == 200
        assert c.get("/demonstrations/bad").status_code == 404
    page.wait_for_selector('tr[data-demo="console-upload"]', timeout=WAIT)  # the list was refreshed
    page.on("dialog", lambda d: d.accept())  # "Delete demonstration ...?"
    page.click('tr[data-demo="console-upload"] button.danger')
    page.wait_for_selector('tr[data-demo="console-upload"]', state="detached", timeout=WAIT)
    with httpx.Client(base_url=console_server.url) as c:
        assert c.get("/demonstrations/console-upload").status_code == 404
    # the one error is Chromium's note of the refused upload's 422, which the page showed
    assert [e for e in page.errors if "status of 422" not in e] == [] and outside.urls == []


def test_upload_in_an_importer_format_with_its_mapping(context, console_server: Live, tmp_path: Path) -> None:
    """The upload form offers the importers' formats: the recording's file plus its mapping is one upload,
    converted by the worker; a mapping naming a marker the recording lacks shows the job's 422 naming it."""
    from testdata import DATA

    ctx, outside = context
    fixtures = DATA / "importers"
    mapping = tmp_path / "sim_c3d.yaml"
    mapping.write_text((fixtures / "sim_c3d.yaml").read_text().replace("demo_id: sim-c3d", "demo_id: console-c3d"))
    bad = tmp_path / "bad_c3d.yaml"
    bad.write_text(mapping.read_text().replace("demo_id: console-c3d", "demo_id: console-c3d-bad")
                   .replace("h1.left.wrist,", "h1.left.wristband,"))
    page = _open(ctx, console_server.url + "/#/")
    _ready(page, "demos")
    page.fill("#token", TOKEN)
    page.click("#token-form button[type=submit]")
    page.select_option("#upload-format", "c3d")
    assert page.is_visible("#upload-mapping")
    page.set_input_files("#upload-mapping", str(mapping))
    page.set_input_files("#upload-file", str(fixtures / "sim.c3d"))
    page.wait_for_selector('li[data-file="sim.c3d"][data-state=done]', timeout=180_000)
    with httpx.Client(base_url=console_server.url) as c:
        assert c.get("/demonstrations/console-c3d").json()["format"] == "tracks/1"
    page.set_input_files("#upload-mapping", str(bad))
    page.set_input_files("#upload-file", str(fixtures / "sim.c3d"))
    failed = page.wait_for_selector('li[data-file="sim.c3d"][data-state=failed]', timeout=180_000)
    text = failed.inner_text()
    assert "422" in text and "hands.h1.left.keypoints" in text and "h1.left.wristband" in text, text
    with httpx.Client(base_url=console_server.url) as c:
        assert c.get("/demonstrations/console-c3d-bad").status_code == 404
        assert c.delete("/demonstrations/console-c3d", headers={"authorization": f"Bearer {TOKEN}"}).status_code == 200
    assert page.errors == [] and outside.urls == []


def test_set_aside_and_restore_from_the_list(context, console_server: Live) -> None:
    ctx, outside = context
    page = _open(ctx, console_server.url + "/#/")
    _ready(page, "demos")
    page.fill("#token", TOKEN)
    page.click("#token-form button[type=submit]")
    row = 'tr[data-demo="lack-sim-04"]'
    assert page.locator(f"{row} .model-state").inner_text() == "in the model"
    with httpx.Client(base_url=console_server.url, timeout=60) as c:
        for state, aside in (("set aside", True), ("in the model", False)):
            page.click(f"{row} button.aside")
            page.wait_for_selector(f'{row} .model-state >> text="{state}"', timeout=WAIT)
            assert page.locator(f"{row} button.aside").inner_text() == ("restore" if aside else "set aside")
            model = c.get("/tasks/ikea_lack/graph").json()
            assert ("lack-sim-04" in model.get("excluded", [])) is aside
            assert ("lack-sim-04" in model["demo_ids"]) is not aside
    assert page.errors == [] and outside.urls == []


def test_a_page_still_loading_does_not_draw_over_the_next(context, console_server: Live) -> None:
    ctx, _ = context
    page = ctx.new_page()
    held = []  # the list's request, answered only after the next page has drawn
    page.route(lambda url: "/demonstrations?" in url, held.append)
    page.goto(console_server.url + "/#/")
    for _ in range(600):  # bounded: 30 s
        if held:
            break
        page.wait_for_timeout(50)
    assert held, "the list was never asked for"
    page.evaluate("location.hash = '#/demo/lack-sim-01'")
    _ready(page, "demo")
    for route in held:
        route.continue_()
    page.wait_for_load_state("networkidle")
    assert page.locator("main h1").inner_text() == "Demonstration lack-sim-01"
    assert page.evaluate("document.body.dataset.ready") == "demo"


def test_timeline_rows_and_segments_equal_the_api(context, console_server: Live) -> None:
    ctx, _ = context
    with httpx.Client(base_url=console_server.url) as c:
        ids = [d["demo_id"] for d in c.get("/demonstrations").json()["items"]]
        details = {i: c.get(f"/demonstrations/{i}").json() for i in ids}
    assert len(ids) >= 4
    page = _open(ctx, console_server.url + "/#/")
    for demo_id, demo in details.items():  # each demonstration on its own
        page.evaluate(f"location.hash = {json.dumps('#/demo/' + demo_id)}")
        page.wait_for_selector(f'body[data-ready=demo] svg.timeline[aria-label="timeline of {demo_id}"]', timeout=WAIT)
        per_hand = Counter(s["hand"] for s in demo["segments"])
        acting = {s["hand"] for s in demo["segments"] if s["motion"] != "idle"}
        rows = page.eval_on_selector_all("g.hand-row", "gs => gs.map(g => [g.dataset.hand, g.dataset.role, "
                                         "g.querySelectorAll('rect.seg').length, g.querySelector('.row-label').textContent])")
        assert {h for h, *_ in rows} == acting, demo_id  # one row per acting hand, idle-only hands left out
        for hand, role, count, label in rows:
            agent = next(s["agent"] for s in demo["segments"] if s["hand"] == hand)
            assert count == per_hand[hand], (demo_id, hand)
            assert role == demo["agents"][agent]["role"] and label.startswith(role), (demo_id, hand)
        assert rows[0][1] == "main"  # the main operator's hands come first
        drawn = page.eval_on_selector_all("g.hand-row rect.seg", "rs => rs.map(r => [r.closest('g').dataset.hand, "
                                          "r.dataset.motion, Number(r.dataset.start), Number(r.dataset.end)])")
        expected = [[s["hand"], s["motion"], s["start"], s["end"]] for s in demo["segments"] if s["hand"] in acting]
        assert sorted(map(tuple, drawn)) == sorted(map(tuple, expected)), demo_id
        assert page.locator("#occurrences tbody tr").count() == len(demo["occurrences"]), demo_id
    assert page.errors == []


def test_clicking_a_graph_node_shows_its_primitive_and_assistive_actions(context, console_server: Live, artefact) -> None:
    ctx, _ = context
    with httpx.Client(base_url=console_server.url) as c:
        nodes = c.get("/tasks/ikea_lack/graph").json()["nodes"]
        assistive = {n["id"]: c.get(f"/actions/{n['primitive']}/assistive", params={"task": "ikea_lack"}).json()
                     for n in nodes if n["role"] == "main"}
    page = _open(ctx, console_server.url + "/#/task/ikea_lack")
    _ready(page, "task")
    assert page.locator("#task-graph g.node").count() == len(nodes)
    for n in nodes:  # every node, each on its own
        page.click(f'#task-graph g.node[data-node="{n["id"]}"]')
        page.wait_for_selector(f'#node-panel[data-node="{n["id"]}"] #primitive', timeout=WAIT)
        panel = page.locator("#node-panel")
        assert n["primitive"] in panel.locator("#primitive").inner_text()
        if n["role"] == "main":
            shown = page.eval_on_selector_all("#assistive tbody tr", "rs => rs.map(r => r.dataset.assistive)")
            assert shown == [a["action"] for a in assistive[n["id"]]["assistive"]], n["id"]
            assert shown, n["id"]  # every main action of LACK has assistive actions
        else:
            assert panel.locator("#assistive-note").count() == 1, n["id"]
        assert panel.locator("#trajectory polyline").count() == 2, n["id"]  # learned from tracks: a trajectory
    page.click('#task-graph g.node[data-node="screw_table_leg1"]')
    page.wait_for_selector('#node-panel[data-node="screw_table_leg1"] #assistive')
    artefact(page, "task-node")
    assert page.errors == []


def test_next_step_through_reaches_the_end(context, console_server: Live) -> None:
    ctx, _ = context
    page = _open(ctx, console_server.url + "/#/task/ikea_lack")
    _ready(page, "task")
    with httpx.Client(base_url=console_server.url) as c:
        total = len(c.get("/tasks/ikea_lack/graph").json()["nodes"])
        done: list[str] = []
        running: list[str] = []
        for _ in range(2 * total + 1):  # bounded: at most a start and a done per node
            page.wait_for_selector(f"#steps-state >> text=done ({len(done)})", timeout=WAIT)
            api = c.get("/tasks/ikea_lack/next", params={"done": ",".join(done), "running": ",".join(running)}).json()
            shown = page.eval_on_selector_all("#next-nodes li", "ls => ls.map(l => [l.dataset.node, l.dataset.ready])")
            assert shown == [[n["id"], str(n["ready"]).lower()] for n in api], (done, running)
            if not api:
                break
            step = next(n for n in api if n["ready"])
            page.click(f'#next-nodes li[data-node="{step["id"]}"] button')
            if step["sustains"] and step["id"] not in running:  # a hold is started, then runs
                running.append(step["id"])
                page.wait_for_selector(f"#steps-running >> text={step['id']}", timeout=WAIT)
            else:
                done.append(step["id"])
                running = [r for r in running if r != step["id"]]
    assert len(done) + len(running) == total
    assert page.locator("#steps-complete").is_visible()
    assert page.errors == []


def test_sparql_examples_in_yasgui_return_the_api_rows(context, console_server: Live, artefact) -> None:
    ctx, outside = context
    page = _open(ctx, console_server.url + "/#/sparql")
    _ready(page, "sparql")
    with httpx.Client(base_url=console_server.url, timeout=60) as c:
        menu = c.get("/console/examples.json").json()["examples"]
        groups = Counter(e["group"] for e in menu)
        assert groups["worked"] >= 5 and groups["cookbook"] >= 10  # ours and queries/cookbook
        for i, example in enumerate(menu):  # each example query on its own
            answers = page.evaluate("window.taskkbAnswers")
            if example["group"] == "worked":
                page.click(f'#examples button[data-example="{i}"]')
            else:
                page.select_option("#cookbook", str(i))
            query = page.evaluate("window.taskkbYasgui.getTab().getQuery()")
            assert example["query"] in query
            api = c.post("/sparql", data={"query": query}, headers={"Accept": "application/sparql-results+json"}).json()
            rows = api["results"]["bindings"]
            assert rows, f"example {example['name']!r} answers nothing on the bundled data"
            page.wait_for_function("n => window.taskkbAnswers > n", arg=answers, timeout=WAIT)  # this query's answer
            got = page.evaluate("window.taskkbYasgui.getTab().getYasr().results.getBindings()")
            assert [{k: v["value"] for k, v in r.items()} for r in got] == [{k: v["value"] for k, v in r.items()} for r in rows]
            # the table drawn from this answer: YASR's first page of rows, and the total it reports
            page.wait_for_function("([shown, total]) => document.querySelectorAll('.yasr table tbody tr').length === shown "
                                   "&& document.querySelector('.yasr').innerText.includes(`of ${total} entr`)",
                                   arg=[min(len(rows), 50), len(rows)], timeout=WAIT)
            cells = page.locator(".yasr table tbody").inner_text()
            first = api["head"]["vars"][0]
            assert all(r[first]["value"].rsplit("#", 1)[-1] in cells for r in rows[:50] if first in r)
    artefact(page, "sparql-results")
    with page.expect_download() as got:  # the result bar's download: the last answer as CSV
        page.click(".yasr_downloadIcon")
    table = list(csvlib.reader(io.StringIO(Path(got.value.path()).read_text())))
    assert table[0] == api["head"]["vars"] and len(table) == len(rows) + 1
    assert page.errors == [] and outside.urls == []


def test_pages_say_so_when_the_server_is_gone(browser) -> None:
    live = start_server(settings())
    ctx = browser.new_context()
    try:
        page = _open(ctx, live.url + "/#/")
        _ready(page, "demos")
        live.stop()
        page.evaluate("location.hash = '#/demo/any'")  # a view that must ask the server
        page.wait_for_selector("#banner:not([hidden])", timeout=WAIT)
        assert "cannot be reached" in page.locator("#banner").inner_text()
        assert page.locator("body[data-ready=error]").count() == 1
    finally:
        ctx.close()
