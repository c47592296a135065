"""The online planner's endpoint, /tasks/{task}/next, over a real server: a model learned from simulated
demonstrations with the legs in different orders (parallel branches), walked to the end, every step
checked against the temporal constraints."""

from __future__ import annotations

import json
from collections.abc import Iterator

import numpy as np
import pytest
from live_server import Live, settings, start_server

from ingest.parser.simulate import simulate

#: (task, legs, leg orders): the legs of each task are mounted in different orders.
TASKS = {"lack_two": (2, [[0, 1], [1, 0], [0, 1]]), "lack_four": (4, [[0, 1, 2, 3], [3, 2, 1, 0], [2, 0, 3, 1]])}


@pytest.fixture(scope="module")
def sim_server() -> Iterator[Live]:
    live = start_server(settings())
    with live.client() as c:
        for task, (legs, orders) in TASKS.items():
            for k, order in enumerate(orders):
                truth = simulate(seed=10 + k, legs=legs, leg_order=order, demo_id=f"{task}-{k}")[1]
                truth["task"] = task
                r = c.post("/demonstrations", params={"wait": "true"}, content=json.dumps(truth),
                           headers={**live.auth, "content-type": "application/json"})
                assert r.status_code == 201, r.text
    yield live
    live.stop()


def _walk(c, task: str, rng: np.random.Generator) -> tuple[dict[str, tuple[int, int]], list[list[dict]]]:  # noqa: ANN001
    """An online planner: ask /next, start one ready action (a hold stays running until its screw is
    done), repeat. Returns each node's (start step, end step) and every answer."""
    done: list[str] = []
    running: list[str] = []
    when: dict[str, list[int]] = {}
    answers = []
    step = 0
    while True:
        r = c.get(f"/tasks/{task}/next", params={"done": ",".join(done), "running": ",".join(running)})
        assert r.status_code == 200, r.text
        items = r.json()
        answers.append(items)
        if not items:
            assert not running, f"nothing offered while {running} run"
            break
        ready = [i for i in items if i["ready"]]
        assert ready, f"nothing ready after {done} with {running} running: {items}"
        for i in ready:  # a running hold keeps the assistant: only main actions are ready meanwhile
            assert not (running and "assistant" in i["agents"]), (i["id"], running)
        pick = ready[int(rng.integers(len(ready)))]
        step += 1
        if pick["sustains"] is not None:  # a hold: starts now, ends after its screw
            running.append(pick["id"])
            when[pick["id"]] = [step]
            continue
        when[pick["id"]] = [step, step]
        done.append(pick["id"])
        for h in [h for h in running if h in pick["sustain"]]:
            step += 1
            running.remove(h)
            done.append(h)
            when[h].append(step)
    return {v: (s[0], s[-1]) for v, s in when.items()}, answers


@pytest.mark.parametrize("task", list(TASKS))
def test_planner_loop_walks_next_to_the_end_keeping_every_temporal_constraint(sim_server: Live, task: str) -> None:
    legs = TASKS[task][0]
    with sim_server.client() as c:
        model = c.get(f"/tasks/{task}/graph").json()
        assert model["htn"]["type"] == "parallel" and len(model["htn"]["children"]) == legs  # not a chain
        nodes = {n["id"] for n in model["nodes"]}
        orders = []
        for seed in range(5):
            when, answers = _walk(c, task, np.random.default_rng(seed))
            assert set(when) == nodes
            for con in model["temporal"]["constraints"]:
                (s1, e1), (s2, e2) = when[con["source"]], when[con["target"]]
                if con["kind"] == "meantime":
                    assert s1 < s2 and e2 < e1, con
                else:
                    assert e1 < s2, con
            screws = [i for items in answers for i in items if i["motion"] == "screw"]
            assert screws and all(i["sustain"] == [f"hold_table_top@{i['id']}"] for i in screws)
            for items in answers:
                for i in items:
                    assert i["id"] in nodes and set(i) >= {"id", "role", "prepare", "sustain", "ready"}
            orders.append([v for v, _ in sorted(when.items(), key=lambda kv: kv[1])
                           if v.startswith("screw")])
        assert len(set(map(tuple, orders))) > 1, "the walks mount the legs in different orders"


def test_prepare_lists_the_prior_actions_not_yet_done_in_order(sim_server: Live) -> None:
    with sim_server.client() as c:
        items = {i["id"]: i for i in c.get("/tasks/lack_two/next").json()}
        move = items["move_table_leg1"]
        assert move["ready"] is False and move["role"] == "main"
        assert move["prepare"] == ["grasp_table_leg1", "move_table_leg1_by_assistant", "handover_table_leg1"]
        assert items["grasp_table_leg1"]["ready"] is True and items["grasp_table_leg1"]["role"] == "assistant"
        items = {i["id"]: i for i in c.get("/tasks/lack_two/next", params={"done": "grasp_table_leg1"}).json()}
        assert items["move_table_leg1"]["prepare"] == ["move_table_leg1_by_assistant", "handover_table_leg1"]
        # the assistant is busy with leg 1: leg 2's grasp is offered, not ready
        items = {i["id"]: i for i in c.get("/tasks/lack_two/next", params={"running": "grasp_table_leg1"}).json()}
        assert items["grasp_table_leg2"]["ready"] is False and "grasp_table_leg1" not in items


def test_a_done_set_that_breaks_the_order_is_409_naming_the_missing_predecessors(sim_server: Live) -> None:
    with sim_server.client() as c:
        r = c.get("/tasks/lack_two/next", params={"done": "screw_table_leg1"})
        assert r.status_code == 409
        body = r.json()
        assert "move_table_leg1" in body["error"] and "hold_table_top@screw_table_leg1" in body["error"]
        r = c.get("/tasks/lack_two/next", params={"done": "grasp_table_leg1,move_table_leg1_by_assistant,"
                                                  "handover_table_leg1,move_table_leg1,hold_table_top@screw_table_leg1"})
        assert r.status_code == 409 and "ended before screw_table_leg1" in r.json()["error"]
        r = c.get("/tasks/lack_two/next", params={"done": "grasp_table_leg1", "running": "grasp_table_leg1"})
        assert r.status_code == 422 and "both done and running" in r.json()["error"]
        r = c.get("/tasks/lack_two/next", params={"running": "fly_to_the_moon"})
        assert r.status_code == 422 and r.json()["where"] == "running"


def _upload(live: Live, c, doc: dict) -> None:  # noqa: ANN001
    r = c.post("/demonstrations", params={"wait": "true"}, content=json.dumps(doc),
               headers={**live.auth, "content-type": "application/json"})
    assert r.status_code == 201, r.text


def test_one_four_leg_demonstration_beside_four_two_leg_ones_is_a_second_variant() -> None:
    live = start_server(settings())
    try:
        with live.client() as c:
            for k, order in enumerate([[0, 1], [1, 0], [0, 1], [1, 0]]):
                _upload(live, c, simulate(seed=20 + k, leg_order=order, demo_id=f"two-{k}")[1])
            states = [{}, {"done": "grasp_table_leg2,move_table_leg2_by_assistant,handover_table_leg2,move_table_leg2"},
                      {"done": "grasp_table_leg2,move_table_leg2_by_assistant,handover_table_leg2,move_table_leg2",
                       "running": "hold_table_top@screw_table_leg2"}]
            before = [c.get("/tasks/ikea_lack/next", params=s).json() for s in states]
            graph_before = c.get("/tasks/ikea_lack/graph").json()
            assert len(c.get("/tasks/ikea_lack/variants").json()) == 1
            _upload(live, c, simulate(seed=30, legs=4, leg_order=[3, 1, 0, 2], demo_id="four-0")[1])
            after = [c.get("/tasks/ikea_lack/next", params=s).json() for s in states]
            assert after == before  # the 2-leg planner sees the same task
            graph = c.get("/tasks/ikea_lack/graph").json()
            assert [n["id"] for n in graph["nodes"]] == [n["id"] for n in graph_before["nodes"]]
            assert graph["edges"] == graph_before["edges"] and graph["demonstrations"] == 4
            variants = c.get("/tasks/ikea_lack/variants").json()
            assert [(v["id"], v["demonstrations"], v["primary"]) for v in variants] == [
                ("table_leg1+table_leg2", 4, True), ("table_leg1+table_leg2+table_leg3+table_leg4", 1, False)]
            four = variants[1]
            assert four["demo_ids"] == ["four-0"] and len(four["model"]["temporal"]["meantime"]) == 4
            first = c.get("/tasks/ikea_lack/next", params={"variant": four["id"]}).json()
            assert [i["id"] for i in first if i["ready"]] == ["grasp_table_leg4"]  # that demonstration's order
            r = c.get("/tasks/ikea_lack/graph", params={"variant": four["id"], "format": "pddl21", "part": "domain"})
            assert r.status_code == 200 and "a_screw_table_leg4" in r.text
            r = c.get("/tasks/ikea_lack/next", params={"variant": "table_leg9"})
            assert r.status_code == 404 and "table_leg1+table_leg2" in r.json()["error"]
            assert c.get("/tasks/ikea_lack/graph", params={"variant": "nope"}).status_code == 404
    finally:
        live.stop()


def test_a_node_seen_in_few_demonstrations_is_reported_not_planned() -> None:
    live = start_server(settings())
    try:
        with live.client() as c:
            for k, order in enumerate([[0, 1], [1, 0], [0, 1]]):
                doc = simulate(seed=40 + k, leg_order=order, demo_id=f"d{k}")[1]
                if k == 2:  # an odd extra: the main operator turns the top over at the end
                    end = max(s["end"] for s in doc["segments"])
                    hand = next(s["hand"] for s in doc["segments"] if s["motion"] == "screw")
                    doc["segments"].append({"agent": hand.split(".")[0], "hand": hand, "motion": "move",
                                            "object": "table_top", "start": end, "end": end + 2.0})
                _upload(live, c, doc)
            graph = c.get("/tasks/ikea_lack/graph").json()
            assert "move_table_top" not in {n["id"] for n in graph["nodes"]}
            assert graph["rare_nodes"] == [{"id": "move_table_top", "support": 1}]
            everything = c.get("/tasks/ikea_lack/graph", params={"min_node_support": 0}).json()
            assert "move_table_top" in {n["id"] for n in everything["nodes"]} and everything["rare_nodes"] == []
            r = c.get("/tasks/ikea_lack/next", params={"done": "move_table_top"})
            assert r.status_code == 422
    finally:
        live.stop()


def test_a_demonstration_set_aside_and_restored_recomputes_the_task() -> None:
    live = start_server(settings())
    try:
        with live.client() as c:
            for k, order in enumerate([[0, 1], [0, 1], [1, 0]]):
                _upload(live, c, simulate(seed=50 + k, leg_order=order, demo_id=f"d{k}")[1])
            assert c.get("/tasks/ikea_lack/graph").json()["htn"]["type"] == "parallel"
            r = c.patch("/demonstrations/d2", json={"excluded": True}, headers=live.auth)
            assert r.status_code == 200, r.text
            assert r.json() == {"demo_id": "d2", "task": "ikea_lack", "excluded": True, "excluded_in_task": ["d2"]}
            graph = c.get("/tasks/ikea_lack/graph").json()
            assert graph["htn"]["type"] == "sequential" and graph["demo_ids"] == ["d0", "d1"]
            assert graph["excluded"] == ["d2"]
            assert [i["id"] for i in c.get("/tasks/ikea_lack/next").json() if i["ready"]] == ["grasp_table_leg1"]
            relearned = c.get("/tasks/ikea_lack/graph", params={"min_node_support": 0}).json()
            assert relearned["demo_ids"] == ["d0", "d1"] and relearned["excluded"] == ["d2"]
            assert c.get("/demonstrations/d2").status_code == 200  # set aside, still stored
            r = c.patch("/demonstrations/d2", json={"excluded": False}, headers=live.auth)
            assert r.status_code == 200 and r.json()["excluded_in_task"] == []
            assert c.get("/tasks/ikea_lack/graph").json()["htn"]["type"] == "parallel"
            assert c.patch("/demonstrations/d2", json={"excluded": True}).status_code == 401
            assert c.patch("/demonstrations/nope", json={"excluded": True}, headers=live.auth).status_code == 404
            assert c.patch("/demonstrations/d2", json={"excluded": "maybe"}, headers=live.auth).status_code == 422
            assert c.patch("/demonstrations/d2", json={"hidden": True}, headers=live.auth).status_code == 422
            for d in ("d0", "d1"):
                assert c.patch(f"/demonstrations/{d}", json={"excluded": True}, headers=live.auth).status_code == 200
            r = c.patch("/demonstrations/d2", json={"excluded": True}, headers=live.auth)
            assert r.status_code == 409 and "last demonstration" in r.json()["error"]
            assert c.get("/tasks/ikea_lack/graph").json()["demo_ids"] == ["d2"]
    finally:
        live.stop()
