"""The query cookbook (``queries/cookbook``, ``docs/queries.md``): every research question runs over
``/sparql`` on the bundled data and gives its expected answer, checked where possible against a
source the query does not use (the truth files, the skill library's own aggregates, the stored
model JSON)."""

from __future__ import annotations

import json
from collections import defaultdict

import pytest
from live_server import Live
from testdata import BUNDLED, ROOT

from queries.loader import COOKBOOK_DIR, cookbook

DEMOS = {f"lack-sim-0{i}" for i in range(1, 5)}


def run(live: Live, recipe_id: str) -> list[dict[str, str]]:
    recipe = next(r for r in cookbook() if r.id == recipe_id)
    with live.client() as c:
        r = c.post("/sparql", data={"query": recipe.text}, headers={"accept": "application/sparql-results+json"})
    assert r.status_code == 200, r.text
    doc = r.json()
    return [{k: v["value"] for k, v in b.items()} for b in doc["results"]["bindings"]]


def short(iri: str) -> str:
    return iri.rsplit("#", 1)[-1]


@pytest.fixture(scope="module")
def primitives(bundled_server: Live) -> dict[str, dict[str, str]]:
    """The skill library's own aggregates (written by ingest.semantic.skill_library), by name."""
    q = """PREFIX tkb: <https://taskkb.org/ont/taskkb#>
    SELECT ?name ?type ?count ?mean { ?p a tkb:ActionPrimitive ; tkb:name ?name ; tkb:actionType ?type ;
      tkb:occurrenceCount ?count ; tkb:meanDuration ?mean }"""
    with bundled_server.client() as c:
        r = c.get("/sparql", params={"query": q}, headers={"accept": "application/sparql-results+json"})
    return {b["name"]["value"]: {k: v["value"] for k, v in b.items()} for b in r.json()["results"]["bindings"]}


def test_skill_lookup(bundled_server: Live, primitives: dict) -> None:
    rows = run(bundled_server, "skill_lookup")
    assert [r["primitive"] for r in rows] == ["screw_table_leg1"]
    r = rows[0]
    assert r["type"] == "main action" and int(r["count"]) == len(DEMOS)
    assert float(r["min"]) <= float(r["mean"]) <= float(r["max"])


def test_assistive_actions(bundled_server: Live) -> None:
    rows = run(bundled_server, "assistive_actions")
    assert [(r["assistive"], short(r["constraint"]), r["allen"], int(r["support"])) for r in rows] == [
        ("grasp_table_leg1,move_table_leg1_by_assistant,handover_table_leg1", "prior", "before", 4),
        ("hold_table_top", "meantime", "finished_by", 4)]


def test_pairs(bundled_server: Live) -> None:
    rows = run(bundled_server, "pairs")
    got = {(r["main"], r["assistive"].split(",")[0], short(r["constraint"]), r["allen"]) for r in rows}
    assert got == {
        ("move_table_leg1", "grasp_table_leg1", "prior", "meets"), ("move_table_leg2", "grasp_table_leg2", "prior", "meets"),
        ("screw_table_leg1", "grasp_table_leg1", "prior", "before"), ("screw_table_leg2", "grasp_table_leg2", "prior", "before"),
        ("screw_table_leg1", "hold_table_top", "meantime", "finished_by"),
        ("screw_table_leg2", "hold_table_top", "meantime", "finished_by")}
    for r in rows:  # each pair: its support splits into prior + meantime, the constraint is the majority
        assert int(r["prior"]) + int(r["meantime"]) == int(r["support"]) == len(DEMOS)
        assert short(r["constraint"]) == ("prior" if int(r["prior"]) > int(r["meantime"]) else "meantime")


def test_allen_relations(bundled_server: Live) -> None:
    rows = run(bundled_server, "allen_relations")
    for r in rows:  # prior is exactly the relations where the assistive side ends before the main starts
        assert (short(r["constraint"]) == "prior") == (r["allen"] in ("before", "meets")), r
    # one observed pair per (main occurrence, assistive sequence): 2 per move, 2 per screw, 2 legs each
    assert sum(int(r["observed"]) for r in rows) == len(DEMOS) * 6
    observed = [int(r["observed"]) for r in rows]
    assert observed == sorted(observed, reverse=True)


def test_sustain_during_screw(bundled_server: Live, primitives: dict) -> None:
    rows = run(bundled_server, "sustain_during_screw")
    assert [(r["screw"], r["assistive"]) for r in rows] == [("screw_table_leg1", "hold_table_top"),
                                                             ("screw_table_leg2", "hold_table_top")]
    assert all(float(r["mean_duration"]) == float(primitives["hold_table_top"]["mean"]) for r in rows)


def test_mean_duration_per_demo(bundled_server: Live, primitives: dict) -> None:
    rows = run(bundled_server, "mean_duration_per_demo")
    assert {(r["demo"], r["primitive"]) for r in rows} == {(d, p) for d in DEMOS for p in primitives}
    total: dict[str, float] = defaultdict(float)
    count: dict[str, int] = defaultdict(int)
    for r in rows:
        total[r["primitive"]] += float(r["mean"]) * int(r["n"])
        count[r["primitive"]] += int(r["n"])
    for name, p in primitives.items():  # the per-demonstration means recombine into the library's own
        assert count[name] == int(p["count"]), name
        assert total[name] / count[name] == pytest.approx(float(p["mean"]), rel=1e-9), name


def test_primitive_demonstrations(bundled_server: Live, primitives: dict) -> None:
    rows = run(bundled_server, "primitive_demonstrations")
    assert {r["primitive"] for r in rows} == set(primitives)
    for r in rows:
        assert set(r["seen_in"].split(",")) == DEMOS and int(r["demos"]) == len(DEMOS)


def test_leg2_first_matches_the_truth_files(bundled_server: Live) -> None:
    rows = run(bundled_server, "leg2_first")
    truth = {json.loads(p.read_text())["demo_id"]: json.loads(p.read_text())["leg_order"]
             for p in BUNDLED.glob("*.truth.json")}
    assert {r["demo"] for r in rows} == {d for d, order in truth.items() if order[0] == "table_leg2"}
    assert len(rows) == 2 and all(float(r["leg2_start"]) < float(r["leg1_start"]) for r in rows)


def test_handover_to_screw(bundled_server: Live) -> None:
    rows = run(bundled_server, "handover_to_screw")
    assert {(r["demo"], r["leg"]) for r in rows} == {(d, leg) for d in DEMOS for leg in ("table_leg1", "table_leg2")}
    for r in rows:
        gap = float(r["gap"])
        assert gap == pytest.approx(float(r["screw_start"]) - float(r["handover_end"]))
        assert 0 < gap < 5, r  # the operator carries the leg to the top, then screws


def test_occurrences_per_role(bundled_server: Live, primitives: dict) -> None:
    rows = run(bundled_server, "occurrences_per_role")
    by_type: dict[str, int] = defaultdict(int)
    for p in primitives.values():
        by_type[p["type"]] += int(p["count"])
    want = {"main role": by_type["main action"], "assistant role": by_type["assistive action"],
            "joint role": by_type["joint action"]}
    assert {r["role"]: int(r["occurrences"]) for r in rows} == want == {"main role": 16, "assistant role": 24,
                                                                        "joint role": 8}
    assert all(float(r["seconds"]) > 0 for r in rows)


def test_episodes(bundled_server: Live) -> None:
    rows = run(bundled_server, "episodes")
    assert {r["demo"] for r in rows} == DEMOS
    assert all(r["task"] == "ikea_lack" and int(r["actions"]) == 12 and float(r["duration"]) > 20 for r in rows)


def test_action_classes(bundled_server: Live) -> None:
    rows = run(bundled_server, "action_classes")
    n = {short(r["class"]): int(r["instances"]) for r in rows}
    assert set(n) == {"ActionOccurrence", "Idling", "Grasping", "Moving", "HandingOver", "Screwing", "Holding"}
    # every occurrence is typed with exactly one defined class (the writer materialises them)
    assert n["ActionOccurrence"] == sum(v for k, v in n.items() if k != "ActionOccurrence") == 48
    assert n["Idling"] == 0 and n["Screwing"] == 2 * len(DEMOS)


def test_superclasses_of_screwing(bundled_server: Live) -> None:
    rows = run(bundled_server, "superclasses_of_screwing")
    assert {short(r["super"]) for r in rows} == {"ActionOccurrence", "Action", "Event", "Entity"}


def test_task_graph_edges_match_the_stored_model(bundled_server: Live) -> None:
    rows = run(bundled_server, "task_graph_edges")
    with bundled_server.client() as c:
        r = c.get("/tasks/ikea_lack/graph", params={"format": "json"})
    assert r.status_code == 200
    doc = r.json()
    edges = doc["edges"] if "edges" in doc else doc["graph"]["edges"]
    assert {(x["source"], x["target"], x.get("count", x.get("support"))) for x in edges} == {
        (r["source"], r["target"], int(r["support"])) for r in rows}
    assert len(rows) == 10 and all(r["task"] == "ikea_lack" for r in rows)


def test_every_recipe_is_indexed_tested_and_in_the_docs() -> None:
    ids = [r.id for r in cookbook()]
    assert len(ids) >= 12 and len(set(ids)) == len(ids)
    assert sorted(ids) == sorted(p.stem for p in COOKBOOK_DIR.glob("*.rq"))
    tests = {name.removeprefix("test_") for name in globals() if name.startswith("test_")}
    assert all(any(t.startswith(i) for t in tests) for i in ids), "a recipe without its test"
    docs = (ROOT / "docs" / "queries.md").read_text()
    for r in cookbook():
        assert r.text.strip() in docs, f"docs/queries.md does not show {r.id}.rq as it is"
