"""Frame accuracy, confusion, edit score and F1@k."""

from __future__ import annotations

from ingest.formats import Segments
from ingest.parser.metrics import edit_score, evaluate, f1_counts, levenshtein


def _doc(segs: list[tuple[str, str | None, float, float]]) -> Segments:
    return Segments.model_validate({
        "format": "segments/1", "demo_id": "d", "task": "t", "agents": {"a": {"role": "main"}},
        "segments": [{"agent": "a", "hand": "a.right", "motion": m, "object": o, "start": s, "end": e} for m, o, s, e in segs],
    })


TRUTH = _doc([("idle", None, 0, 2), ("grasp", "leg", 2, 3), ("move", "leg", 3, 6), ("idle", None, 6, 8)])


def test_perfect_prediction() -> None:
    r = evaluate(TRUTH, TRUTH)
    assert r.accuracy == 1.0 and r.edit == 100.0 and all(v == 100.0 for v in r.f1.values())


def test_shifted_and_wrong_predictions() -> None:
    shifted = _doc([("idle", None, 0, 2.5), ("grasp", "leg", 2.5, 3), ("move", "leg", 3, 6), ("idle", None, 6, 8)])
    r = evaluate(shifted, TRUTH)
    assert abs(r.accuracy - (1 - 0.5 / 8)) < 0.01
    assert r.edit == 100.0 and r.f1["F1@50"] == 100.0  # grasp IoU 0.5 still counts at 50
    assert r.confusion["grasp"]["idle"] > 0
    wrong_obj = _doc([("idle", None, 0, 2), ("grasp", "top", 2, 3), ("move", "leg", 3, 6), ("idle", None, 6, 8)])
    r2 = evaluate(wrong_obj, TRUTH)
    assert abs(r2.accuracy - 7 / 8) < 0.01 and r2.edit < 100.0


def test_edit_and_f1_primitives() -> None:
    assert levenshtein(list("kitten"), list("sitting")) == 3
    assert edit_score(["a", "b"], ["a", "b", "c"]) == (1 - 1 / 3) * 100
    tp, fp, fn = f1_counts([("a", 0, 1), ("a", 1, 2)], [("a", 0, 2)], 0.5)
    assert (tp, fp, fn) == (1, 1, 0)
