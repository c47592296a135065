"""Planner endpoints over the LACK task learned from the example truth files (real server, httpx)."""

from __future__ import annotations

import io
import zipfile

import networkx as nx
from live_server import Live
from plans import aries, check_hddl_plan, check_temporal_plan, schedule

TASK = "ikea_lack"


def _graph(c) -> nx.DiGraph:
    model = c.get(f"/tasks/{TASK}/graph", params={"format": "json"}).json()
    g = nx.DiGraph()
    g.add_nodes_from(n["id"] for n in model["nodes"])
    g.add_edges_from((e["source"], e["target"]) for e in model["edges"])
    return g


def test_planner_loop_walks_the_task_graph_in_order(lack_server: Live):
    """An online planner on the bundled LACK task: ask /next, check /assistive for main actions, start
    one ready action (a hold runs until its screw is done), repeat."""
    with lack_server.client() as c:
        g = _graph(c)
        assert g.number_of_nodes() > 0 and g.number_of_edges() > 0
        info = {n["id"]: n for n in c.get(f"/tasks/{TASK}/graph").json()["nodes"]}
        done: list[str] = []
        running: list[str] = []
        while len(done) < g.number_of_nodes():
            r = c.get(f"/tasks/{TASK}/next", params={"done": ",".join(done), "running": ",".join(running)})
            assert r.status_code == 200, r.text
            offered = [o for o in r.json() if o["ready"]]
            assert offered, f"nothing ready after {done}"
            step = offered[0]
            assert step["id"] not in done and info[step["id"]]["primitive"] == step["primitive"]
            if step["role"] == "main":
                a = c.get(f"/actions/{step['primitive']}/assistive", params={"task": TASK})
                assert a.status_code == 200
                body = a.json()
                assert body["action"] == {"name": step["primitive"], "type": "main action"}
                known = {x for p in body["assistive"] for x in p["action"].split(",")}
                assert {info[h]["primitive"] for h in step["sustain"]} <= known
            if step["sustains"] is not None:
                running.append(step["id"])
                continue
            done.append(step["id"])
            for h in step["sustain"]:
                running.remove(h)
                done.append(h)
        assert c.get(f"/tasks/{TASK}/next", params={"done": ",".join(done)}).json() == []
    order = {v: i for i, v in enumerate(done)}
    assert all(order[a] < order[b] for a, b in g.edges if not a.startswith("hold_table_top@"))


def test_next_with_an_unknown_node_is_422_and_unknown_task_404(lack_server: Live):
    with lack_server.client() as c:
        r = c.get(f"/tasks/{TASK}/next", params={"done": "fly_to_the_moon"})
        assert r.status_code == 422 and "fly_to_the_moon" in r.json()["error"]
        assert c.get("/tasks/no_such_task/next").status_code == 404


def test_primitives_in_the_papers_shape(lack_server: Live):
    with lack_server.client() as c:
        r = c.get("/primitives", params={"motion": "hold", "object": "table_top"})
        assert r.status_code == 200
        items = r.json()
        assert items, "hold table_top is in both examples"
        for p in items:
            assert p["action"]["name"] == "hold_table_top"
            assert p["action"]["type"] == "assistive action"
            assert p["motion"] == {"name": "hold"} and p["object"] == {"name": "table_top"}
            assert isinstance(p["trajectory"], list) and p["task"] == TASK and p["count"] >= 2
        assert c.get("/primitives", params={"motion": "hold", "object": "table_top", "task": "other"}).json() == []
        assert c.get("/primitives", params={"motion": "hold"}).status_code == 422


def test_assistive_actions_of_screwing_a_leg(lack_server: Live):
    with lack_server.client() as c:
        body = c.get("/actions/screw_table_leg1/assistive").json()
        assert body["action"] == {"name": "screw_table_leg1", "type": "main action"}
        assert body["motion"] == {"name": "screw"} and body["object"] == {"name": "table_leg1"}
        assert body["assistiveType"] == {"type": "meantime"}
        assert body["assistiveAction"] == {"action": "hold_table_top"}
        for pair in body["assistive"]:
            assert pair["constraint"] in ("prior", "meantime") and pair["support"] >= 1 and pair["allen"]
        r = c.get("/actions/screw_table_leg9/assistive")
        assert r.status_code == 404 and "screw_table_leg9" in r.json()["error"]


def test_injection_through_a_lookup_parameter_is_an_unknown_motion(lack_server: Live):
    evil = 'hold" } ; DROP ALL ; #'
    with lack_server.client() as c:
        before = c.get("/sparql", params={"query": "SELECT (COUNT(*) AS ?n) { GRAPH ?g { ?s ?p ?o } }"}).json()
        for params in ({"motion": evil, "object": "table_top"}, {"motion": "hold", "object": evil},
                       {"motion": "hold", "object": "table_top", "task": evil}):
            r = c.get("/primitives", params=params)
            assert r.status_code == 200 and r.json() == []
        assert c.get(f"/actions/{evil}/assistive").status_code == 404
        assert c.get(f"/tasks/{evil}/next").status_code == 404
        after = c.get("/sparql", params={"query": "SELECT (COUNT(*) AS ?n) { GRAPH ?g { ?s ?p ?o } }"}).json()
        assert before == after and int(after["results"]["bindings"][0]["n"]["value"]) > 0
        assert len(c.get("/primitives", params={"motion": "hold", "object": "table_top"}).json()) >= 1


def test_planning_formats_are_zips_of_domain_and_problem_and_aries_solves_the_hddl(lack_server: Live, tmp_path):
    with lack_server.client() as c:
        model = c.get(f"/tasks/{TASK}/graph").json()
        for fmt, ext in (("hddl", "hddl"), ("pddl21", "pddl")):
            r = c.get(f"/tasks/{TASK}/graph", params={"format": fmt})
            files = zipfile.ZipFile(io.BytesIO(r.content))
            assert files.namelist() == [f"domain.{ext}", f"problem.{ext}"]
            for part in ("domain", "problem"):
                one = c.get(f"/tasks/{TASK}/graph", params={"format": fmt, "part": part})
                assert one.headers["content-type"].startswith("text/plain")
                assert one.text == files.read(f"{part}.{ext}").decode()
            texts = {n: files.read(n).decode() for n in files.namelist()}
            plan = aries(texts, tmp_path)
            if fmt == "hddl":
                check_hddl_plan(model, [a.action.name for a in plan.action_plan.actions])
            else:
                check_temporal_plan(model, schedule(model, plan))


def test_task_graph_formats(lack_server: Live):
    with lack_server.client() as c:
        expect = {"json": "application/json", "graphml": "application/graphml+xml", "dot": "text/vnd.graphviz",
                  "svg": "image/svg+xml", "png": "image/png", "hddl": "application/zip", "pddl21": "application/zip"}
        for fmt, media in expect.items():
            r = c.get(f"/tasks/{TASK}/graph", params={"format": fmt})
            assert r.status_code == 200 and r.headers["content-type"].startswith(media), fmt
        assert c.get(f"/tasks/{TASK}/graph", params={"format": "png"}).content[:8] == b"\x89PNG\r\n\x1a\n"
        assert "<svg" in c.get(f"/tasks/{TASK}/graph", params={"format": "svg"}).text
        assert c.get(f"/tasks/{TASK}/graph", params={"format": "gif"}).status_code == 422
        r = c.get(f"/tasks/{TASK}/graph", params={"format": "svg", "part": "domain"})
        assert r.status_code == 422 and r.json()["where"] == "part"
        assert c.get(f"/tasks/{TASK}/graph", params={"format": "hddl", "part": "goal"}).status_code == 422
        assert c.get(f"/tasks/{TASK}/graph", params={"min_support": 0.3}).status_code == 422
        relearned = c.get(f"/tasks/{TASK}/graph", params={"min_support": 0.9}).json()
        assert relearned["min_support"] == 0.9 and relearned["demonstrations"] == 2


def test_min_support_values_are_few_and_cached_by_value(lack_server: Live):
    """Relearning costs seconds per value on a large store: only multiples of 0.05, one cache entry
    per value however it is spelled, a clear 422 for the rest."""
    cache = lack_server.app.state.runtime.cache
    with lack_server.client() as c:
        r = c.get(f"/tasks/{TASK}/graph", params={"min_support": "0.6000001"})
        assert r.status_code == 422 and "0.55, 0.6" in r.json()["error"] and r.json()["where"] == "query.min_support"
        r = c.get(f"/tasks/{TASK}/graph", params={"min_support": "0.5000000000000001"})  # > 0.5, yet 0.5 once rounded
        assert r.status_code == 422, r.text
        a = c.get(f"/tasks/{TASK}/graph", params={"min_support": "0.6"})
        entries = len(cache._entries)
        b = c.get(f"/tasks/{TASK}/graph", params={"min_support": "0.60"})
        assert a.status_code == b.status_code == 200 and a.content == b.content
        assert len(cache._entries) == entries
        htn = c.get(f"/tasks/{TASK}/htn").json()
        prm = c.get(f"/tasks/{TASK}/prm").json()
        assert "type" in htn and len(prm["labels"]) == len(prm["matrix"])
        assert [t["task"] for t in c.get("/tasks").json()] == [TASK]
