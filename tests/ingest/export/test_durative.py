"""The temporal planning export (PDDL 2.1 durative actions) solved by Aries, with the plans checked
against the learned temporal constraints; the HDDL export of the same models too."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from plans import aries, check_hddl_plan, check_temporal_plan, schedule
from testdata import BUNDLED

from app.cli import main as cli
from ingest import export
from ingest.formats import Segments, parse_document, parse_file
from ingest.parser.segmentation import segment
from ingest.parser.simulate import simulate
from ingest.taskgraph.model import learn


def examples(examples_dir: Path) -> list[Segments]:
    """The example truth files (both legs in one order: a chain)."""
    return [parse_document(json.loads(p.read_text())) for p in sorted(examples_dir.glob("*.truth.json"))]


def bundled() -> list[Segments]:
    """The bundled LACK recordings `make serve` loads, segmented by the parser."""
    return [segment(parse_file(str(p))) for p in sorted(BUNDLED.glob("*.tracks.json"))]


def four_legs() -> list[Segments]:
    """Simulated 4-leg demonstrations, legs in different orders (the legs are parallel branches)."""
    orders = [[0, 1, 2, 3], [3, 2, 1, 0], [1, 3, 0, 2]]
    return [parse_document(simulate(seed=k, legs=4, leg_order=o)[1]) for k, o in enumerate(orders)]


@pytest.fixture(scope="module", params=["bundled_lack", "example_truth", "four_legs"])
def model(request: pytest.FixtureRequest, examples_dir: Path) -> dict:
    demos = {"bundled_lack": bundled, "example_truth": lambda: examples(examples_dir), "four_legs": four_legs}
    return learn(demos[request.param]()).to_json()


def test_aries_solves_the_temporal_export_and_the_plan_keeps_every_constraint(model: dict, tmp_path: Path) -> None:
    files = export.planning_files(model, "pddl21")
    assert "tenths of a second" in files["domain.pddl"]
    plan = schedule(model, aries(files, tmp_path))
    check_temporal_plan(model, plan)
    holds = [c for c in model["temporal"]["constraints"] if c["kind"] == "meantime"]
    assert all(c["held"] == c["observed"] == model["demonstrations"] for c in model["temporal"]["constraints"])
    legs = len([n for n in model["nodes"] if n["motion"] == "screw"])
    assert legs in (2, 4) and len(holds) == legs and all(c["source"].startswith("hold_table_top@screw_") for c in holds)


def test_aries_solves_the_hddl_export_with_each_hold_around_its_screw(model: dict, tmp_path: Path) -> None:
    plan = aries(export.planning_files(model, "hddl"), tmp_path)
    check_hddl_plan(model, [a.action.name for a in plan.action_plan.actions])


def test_the_temporal_model_says_what_the_demonstrations_show() -> None:
    m = learn(four_legs()).to_json()
    t = m["temporal"]
    assert t["meantime"] == {f"hold_table_top@screw_table_leg{k}": f"screw_table_leg{k}" for k in (1, 2, 3, 4)}
    for c in t["constraints"]:
        assert c["observed"] == 3 and c["held"] == 3, c  # simulated demonstrations keep every constraint
    kinds = {(c["source"], c["target"]): c["kind"] for c in t["constraints"]}
    assert kinds[("handover_table_leg1", "move_table_leg1")] == "prior"
    assert kinds[("move_table_leg1", "screw_table_leg1")] == "precedence"
    # the hold is not ordered after the move (it starts while the leg is still moving): only its screw
    assert not any(c["source"] != "hold_table_top@screw_table_leg1" and c["target"] == "hold_table_top@screw_table_leg1"
                   for c in t["constraints"])
    durations = {n["id"]: n["duration"] for n in t["nodes"]}
    for k in (1, 2, 3, 4):
        h, s = durations[f"hold_table_top@screw_table_leg{k}"], durations[f"screw_table_leg{k}"]
        assert h["min"] <= h["mean"] <= h["max"] and h["mean"] > s["mean"]


def test_cli_writes_the_temporal_export_of_each_variant_to_a_directory(tmp_path: Path) -> None:
    two = [parse_document(simulate(seed=k, leg_order=o)[1]) for k, o in enumerate([[0, 1], [1, 0], [0, 1]])]
    paths = []
    for k, d in enumerate(two + four_legs()[:2]):
        paths.append(str(tmp_path / f"d{k}.json"))
        Path(paths[-1]).write_text(d.model_dump_json())
    assert cli(["graph", *paths, "--format", "temporal", "-o", str(tmp_path / "out")]) == 0
    assert (tmp_path / "out" / "domain.pddl").read_text().count("(:durative-action") == 12  # the 2-leg primary
    assert "(:goal" in (tmp_path / "out" / "problem.pddl").read_text()
    four = "table_leg1+table_leg2+table_leg3+table_leg4"
    assert cli(["graph", *paths, "--format", "temporal", "--variant", four, "-o", str(tmp_path / "four")]) == 0
    assert (tmp_path / "four" / "domain.pddl").read_text().count("(:durative-action") == 24
    assert cli(["graph", *paths, "--format", "temporal"]) == 2  # no -o
    assert cli(["graph", *paths, "--variant", "table_leg9", "-o", str(tmp_path / "x.json")]) == 2
    assert cli(["graph", *paths, "--min-node-support", "1.5", "-o", str(tmp_path / "x.json")]) == 2
