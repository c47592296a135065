"""Quality of a segmentation against the truth (paper section IV: frame-wise recognition accuracy),
plus the segmental metrics of the action-segmentation literature (MS-TCN, Farha & Gall 2019).

- frame accuracy: a hand's frame is right when motion and object both match the truth;
- per-motion confusion matrix over frames (rows truth, columns prediction);
- segmental edit score: 100 * (1 - Levenshtein(pred, truth) / max(len)) over each hand's sequence of
  (motion, object) segment labels, averaged over hands;
- F1@k: a predicted segment is a true positive when its IoU with an unmatched truth segment of the
  same label is >= k; precision/recall pooled over hands. Idle counts as a class like any other.

Frames are the recording's time stamps when given, otherwise a uniform 100 Hz grid.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ingest.formats import Segments

NONE = "-"  # label of a time no segment covers


def _hands(truth: Segments) -> list[str]:
    return sorted({s.hand for s in truth.segments})


def labels_at(doc: Segments, hand: str, times: np.ndarray) -> list[tuple[str, str]]:
    """(motion, object) of ``hand`` at each time (start <= t < end; the very last end is inclusive)."""
    out = [(NONE, NONE)] * len(times)
    segs = sorted((s for s in doc.segments if s.hand == hand), key=lambda s: s.start)
    if not segs:
        return out
    starts = np.array([s.start for s in segs])
    ends = np.array([s.end for s in segs])
    idx = np.searchsorted(starts, times, side="right") - 1
    last_end = ends.max()
    res = list(out)
    for i, j in enumerate(idx):
        if j >= 0 and (times[i] < ends[j] or (times[i] == last_end and ends[j] == last_end)):
            s = segs[j]
            res[i] = (s.motion, s.object or NONE)
    return res


def _grid(truth: Segments) -> np.ndarray:
    end = max(s.end for s in truth.segments)
    return np.arange(0.0, end, 0.01)


@dataclass
class Report:
    accuracy: float
    frames: int
    confusion: dict[str, dict[str, int]]
    edit: float
    f1: dict[str, float]
    per_hand: dict[str, float] = field(default_factory=dict)

    def as_dict(self) -> dict:
        return {"accuracy": self.accuracy, "frames": self.frames, "edit": self.edit, "f1": self.f1,
                "per_hand_accuracy": self.per_hand, "confusion": self.confusion}


def _segments_of(doc: Segments, hand: str) -> list[tuple[tuple[str, str], float, float]]:
    segs = sorted((s for s in doc.segments if s.hand == hand), key=lambda s: s.start)
    out: list[tuple[tuple[str, str], float, float]] = []
    for s in segs:
        lab = (s.motion, s.object or NONE)
        if out and out[-1][0] == lab and abs(out[-1][2] - s.start) < 1e-9:
            out[-1] = (lab, out[-1][1], s.end)
        else:
            out.append((lab, s.start, s.end))
    return out


def levenshtein(a: list, b: list) -> int:
    """Edit distance, O(len(a) * len(b))."""
    prev = list(range(len(b) + 1))
    for i, x in enumerate(a, 1):
        cur = [i] + [0] * len(b)
        for j, y in enumerate(b, 1):
            cur[j] = min(prev[j] + 1, cur[j - 1] + 1, prev[j - 1] + (x != y))
        prev = cur
    return prev[-1]


def edit_score(pred: list, truth: list) -> float:
    n = max(len(pred), len(truth))
    return 100.0 if n == 0 else (1.0 - levenshtein(pred, truth) / n) * 100.0


def f1_counts(pred: list, truth: list, overlap: float) -> tuple[int, int, int]:
    """(tp, fp, fn) of segments (label, start, end) at IoU threshold ``overlap`` (MS-TCN's f_score)."""
    used = [False] * len(truth)
    tp = fp = 0
    for lab, s, e in pred:
        best, best_j = 0.0, -1
        for j, (tl, ts, te) in enumerate(truth):
            if tl != lab:
                continue
            inter = min(e, te) - max(s, ts)
            if inter <= 0:
                continue
            iou = inter / (max(e, te) - min(s, ts))
            if iou > best:
                best, best_j = iou, j
        if best >= overlap and not used[best_j]:
            tp += 1
            used[best_j] = True
        else:
            fp += 1
    return tp, fp, len(truth) - sum(used)


def evaluate(pred: Segments, truth: Segments, times: np.ndarray | None = None,
             overlaps: tuple[float, ...] = (0.1, 0.25, 0.5)) -> Report:
    """All metrics of ``pred`` against ``truth`` (hands of the truth). O(F * H + S^2)."""
    grid = np.asarray(times, dtype=float) if times is not None else _grid(truth)
    right = total = 0
    confusion: dict[str, dict[str, int]] = {}
    per_hand: dict[str, float] = {}
    edits: list[float] = []
    counts = {k: [0, 0, 0] for k in overlaps}
    for hand in _hands(truth):
        tl = labels_at(truth, hand, grid)
        pl = labels_at(pred, hand, grid)
        covered = [i for i, lab in enumerate(tl) if lab[0] != NONE]
        ok = sum(tl[i] == pl[i] for i in covered)
        right += ok
        total += len(covered)
        per_hand[hand] = ok / len(covered) if covered else 1.0
        for i in covered:
            row = confusion.setdefault(tl[i][0], {})
            row[pl[i][0]] = row.get(pl[i][0], 0) + 1
        ps, ts = _segments_of(pred, hand), _segments_of(truth, hand)
        edits.append(edit_score([p[0] for p in ps], [t[0] for t in ts]))
        for k in overlaps:
            tp, fp, fn = f1_counts(ps, ts, k)
            counts[k][0] += tp
            counts[k][1] += fp
            counts[k][2] += fn
    f1: dict[str, float] = {}
    for k, (tp, fp, fn) in counts.items():
        prec = tp / (tp + fp) if tp + fp else 0.0
        rec = tp / (tp + fn) if tp + fn else 0.0
        f1[f"F1@{int(round(k * 100))}"] = 2 * prec * rec / (prec + rec) * 100 if prec + rec else 0.0
    return Report(right / total if total else 1.0, total, confusion, float(np.mean(edits)) if edits else 100.0, f1, per_hand)
