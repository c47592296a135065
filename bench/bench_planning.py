"""Temporal plans of learned task models against the demonstrations they were learned from.

For each model (the bundled LACK recordings ``make serve`` loads, segmented by the parser; the example
truth files; simulated 2-leg and 4-leg demonstrations with the legs in different orders) this learns the task model, writes its PDDL 2.1 export
(``ingest.export.durative``), solves it with Aries (unified-planning + up-aries) and prints the plan's
makespan next to the demonstrations' mean duration (first non-idle start to last end), with the
solve time. Usage: ``python bench/bench_planning.py [--demos 5]``.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from ingest.export import planning_files  # noqa: E402
from ingest.export.durative import UNIT  # noqa: E402
from ingest.formats import Segments, parse_document, parse_file  # noqa: E402
from ingest.parser.segmentation import segment  # noqa: E402
from ingest.parser.simulate import simulate  # noqa: E402
from ingest.taskgraph.model import learn  # noqa: E402


def duration(demo: Segments) -> float:
    """First non-idle start to last non-idle end, seconds."""
    segs = [s for s in demo.segments if s.motion != "idle"]
    return max(s.end for s in segs) - min(s.start for s in segs)


def solve(model: dict) -> tuple[float, float]:
    """(makespan in seconds, solve seconds) of Aries on the model's PDDL 2.1 export."""
    from unified_planning.io import PDDLReader
    from unified_planning.shortcuts import OneshotPlanner, get_environment

    get_environment().credits_stream = None
    with tempfile.TemporaryDirectory() as tmp:
        for name, text in planning_files(model, "pddl21").items():
            (Path(tmp) / name).write_text(text)
        prob = PDDLReader().parse_problem(f"{tmp}/domain.pddl", f"{tmp}/problem.pddl")
        t0 = time.perf_counter()
        with OneshotPlanner(name="aries") as planner:
            result = planner.solve(prob)
        elapsed = time.perf_counter() - t0
    assert result.plan is not None, result.status
    end = max(float(s) + float(d) for s, _, d in result.plan.timed_actions)
    return end * UNIT, elapsed


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--demos", type=int, default=5, help="simulated demonstrations per model")
    args = ap.parse_args()
    rng = np.random.default_rng(0)
    cases = {"bundled LACK (4 tracks, parsed)": [segment(parse_file(str(p)))
                                                 for p in sorted((ROOT / "ingest/bundled").glob("*.tracks.json"))],
             "example truth (2, one leg order)": [parse_document(json.loads(p.read_text()))
                                                  for p in sorted((ROOT / "tests/data/examples").glob("*.truth.json"))]}
    for legs in (2, 4):
        cases[f"simulated {legs} legs ({args.demos} demos)"] = [
            parse_document(simulate(seed=k, legs=legs, leg_order=list(rng.permutation(legs)))[1])
            for k in range(args.demos)]
    print(f"{'model':34} {'demo mean s':>11} {'demo min-max s':>15} {'plan makespan s':>15} {'plan/demo':>9} {'solve s':>7}")
    for name, demos in cases.items():
        model = learn(demos).to_json()
        d = [duration(x) for x in demos]
        makespan, elapsed = solve(model)
        print(f"{name:34} {np.mean(d):11.1f} {min(d):7.1f}-{max(d):<7.1f} {makespan:15.1f} "
              f"{makespan / np.mean(d):9.2f} {elapsed:7.2f}")


if __name__ == "__main__":
    main()
