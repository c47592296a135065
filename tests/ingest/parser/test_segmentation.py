"""The parser on recordings it did not make (tests/data/examples), on its simulator and on the real
KTH handover (the online parser: test_online.py)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from testdata import KTH_SAMPLE

from ingest.formats import Segments, parse_document, parse_file
from ingest.parser.importers.kth import grip_forces, load_kth
from ingest.parser.metrics import evaluate
from ingest.parser.rules import RuleTable, load_rules
from ingest.parser.segmentation import segment
from ingest.parser.simulate import simulate


def test_examples_accuracy_and_f1(example_pairs: list[tuple[Path, Path]]) -> None:
    pairs = [(parse_file(str(t)), parse_file(str(s))) for t, s in example_pairs]
    for tr, truth in pairs:
        r = evaluate(segment(tr), truth, tr.arrays.time)
        assert r.accuracy >= 0.97, (tr.demo_id, r.accuracy)
        assert r.f1["F1@50"] >= 95.0, (tr.demo_id, r.f1)


#: The issue's conditions (name -> simulate() arguments); the bench prints the same table on more seeds.
CONDITIONS = {
    "4 legs, flip, 10 mm": {"legs": 4, "noise_mm": 10.0, "flip": True},
    "8% tracker dropout": {"legs": 4, "noise_mm": 3.0, "lost_fraction": 0.08},
    "2 legs, 12 mm": {"legs": 2, "noise_mm": 12.0},
    "2 legs, 1 mm": {"legs": 2, "noise_mm": 1.0},
    "4 legs, 6 mm": {"legs": 4, "noise_mm": 6.0},
}


@pytest.mark.parametrize("condition", list(CONDITIONS))
def test_simulator_quality_per_demonstration(condition: str) -> None:
    """Every demonstration on its own: frame accuracy >= 0.965 and F1@50 >= 93; pooled accuracy >= 0.975."""
    right = total = 0
    for seed in range(20, 26):
        tr_doc, truth_doc = simulate(seed, **CONDITIONS[condition])
        tr, truth = parse_document(tr_doc), parse_document(truth_doc)
        r = evaluate(segment(tr), truth, tr.arrays.time)
        assert r.accuracy >= 0.965, (condition, seed, r.accuracy)
        assert r.f1["F1@50"] >= 93.0, (condition, seed, r.f1)
        right += r.accuracy * r.frames
        total += r.frames
    assert right / total >= 0.975, (condition, right / total)


def test_output_references_and_screw_targets(example_pairs: list[tuple[Path, Path]]) -> None:
    tr = parse_file(str(example_pairs[0][0]))
    out = segment(tr)
    assert (out.demo_id, out.task, set(out.agents)) == (tr.demo_id, tr.task, set(tr.agents))
    assert set(out.hands or {}) == set(tr.hands) and set(out.objects or {}) == set(tr.objects)
    again = Segments.model_validate(out.model_dump())  # references checked by the model
    screws = [s for s in again.segments if s.motion == "screw"]
    assert screws and all(s.target == "table_top" for s in screws)
    for hand in tr.hands:  # each hand's segments tile its timeline in order
        segs = [s for s in out.segments if s.hand == hand]
        assert all(a.end <= b.start + 1e-9 for a, b in zip(segs, segs[1:], strict=False))


def test_long_dropout_leaves_a_gap_unless_bridged() -> None:
    tr_doc, _ = simulate(3, noise_mm=2.0, dropouts=False)
    n = len(tr_doc["time"])
    hand = "h1.left" if all(s is not None for s in tr_doc["hands"]["h1.left"]["positions"]) else "h1.right"
    for i in range(n // 2, n // 2 + 40):  # 1.3 s lost, longer than max_gap
        tr_doc["hands"][hand]["positions"][i] = None
    tr = parse_document(tr_doc)
    segs = [s for s in segment(tr).segments if s.hand == hand]
    t = tr.arrays.time
    lost = (t[n // 2], t[n // 2 + 39])
    covered = any(s.start <= lost[0] and s.end > lost[1] for s in segs)
    before = [s for s in segs if s.start <= lost[0] - 0.5 < s.end]
    after = [s for s in segs if s.start <= lost[1] + 0.5 < s.end]
    same = before and after and (before[0].motion, before[0].object) == (after[0].motion, after[0].object)
    assert covered == bool(same)


def test_a_user_rule_table(example_pairs: list[tuple[Path, Path]]) -> None:
    base = load_rules().model_dump()
    # A table without handover: the same recording gets no handover segment
    base["rules"] = [r for r in base["rules"] if r["motion"] != "handover"]
    table = RuleTable.model_validate(base)
    out = segment(parse_file(str(example_pairs[0][0])), rules=table)
    assert not [s for s in out.segments if s.motion == "handover"]
    with pytest.raises(ValueError):
        RuleTable.model_validate({**base, "variables": ["speedy"]})


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """Inclusive (first, last) frame of each run of True."""
    edges = np.diff(np.r_[0, mask.astype(int), 0])
    return list(zip(np.flatnonzero(edges == 1), np.flatnonzero(edges == -1) - 1, strict=True))


def _iou(a: tuple[float, float], b: tuple[float, float]) -> float:
    inter = max(0.0, min(a[1], b[1]) - max(a[0], b[0]))
    return inter / (max(a[1], b[1]) - min(a[0], b[0]))


def test_kth_handover_with_default_settings_matches_the_grip_forces() -> None:
    """The real OptiTrack handover, default settings: the handover of giver and taker overlaps the
    window where both grip forces are >= 1 N (IoU >= 0.3 each), and the giver holds the baton from
    its grasp to the handover (no idle while it carries)."""
    tr = load_kth(KTH_SAMPLE)
    forces = grip_forces(KTH_SAMPLE)
    t = tr.arrays.time
    both = max(_runs((forces["giver"] >= 1.0) & (forces["taker"] >= 1.0)), key=lambda r: r[1] - r[0])
    window = (float(t[both[0]]), float(t[both[1] + 1]))
    out = segment(tr)
    for who in ("giver.right", "taker.right"):
        mine = [s for s in out.segments if s.hand == who and s.motion == "handover"]
        assert mine, f"no handover for {who}"
        best = max(_iou((s.start, s.end), window) for s in mine)
        assert best >= 0.3, (who, [(s.start, s.end) for s in mine], window)
    # The giver's last grip before the handover (force >= 1 N) is one hold: no idle inside it.
    giver_holds = [r for r in _runs(forces["giver"] >= 1.0) if t[r[0]] < window[0]]
    onset = float(t[giver_holds[-1][0]])
    handover = min(s.start for s in out.segments if s.hand == "giver.right" and s.motion == "handover")
    inside = [s for s in out.segments if s.hand == "giver.right" and s.end > onset + 0.2 and s.start < handover]
    assert inside and all(s.motion != "idle" and s.object == "baton" for s in inside), inside
    # ... and it starts with the grasp of that grip: grasp, then move, up to the handover.
    assert [s.motion for s in inside] == ["grasp", "move"] and abs(inside[0].start - onset) < 0.3, inside
    # The calibrated contact distances are recorded with the segments, each from the hand's own carrying.
    contact = (out.parser or {})["contact"]
    for who in ("giver.right", "taker.right"):
        assert contact[who]["source"] == "own" and 0.03 < contact[who]["offset"] < 0.07, contact[who]
