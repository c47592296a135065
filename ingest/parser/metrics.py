"""Quality of a segmentation against the truth (paper section IV: frame-wise recognition accuracy),
plus the segmental metrics of the action-segmentation literature.

- frame accuracy: a hand's frame is right when motion and object both match the truth;
- per-motion confusion matrix over frames (rows truth, columns prediction);
- segmental edit score (Lea et al., ECCV 2016): 100 * (1 - Levenshtein(pred, truth) / max(len)) over
  each hand's sequence of (motion, object) segment labels, averaged over hands;
- F1@k (Lea et al., CVPR 2017): a predicted segment is a true positive when its IoU with an unmatched
  truth segment of the same label is >= k; precision/recall pooled over hands. Idle counts as a class
  like any other (the reference implementation leaves a background class out).

Both segmental metrics follow the evaluation script of MS-TCN (Farha & Gall, CVPR 2019), itself
adapted from Lea's; here segments are intervals of time from ``segments/1`` documents rather than runs
of frame labels, and adjacent segments with the same label count as one.

Frames are the recording's time stamps when given, otherwise a uniform 100 Hz grid.

References
----------
C. Lea, A. Reiter, R. Vidal, G. D. Hager, "Segmental spatiotemporal CNNs for fine-grained action
segmentation", ECCV 2016. C. Lea, M. D. Flynn, R. Vidal, A. Reiter, G. D. Hager, "Temporal
convolutional networks for action segmentation and detection", CVPR 2017. Y. Abu Farha, J. Gall,
"MS-TCN: Multi-stage temporal convolutional network for action segmentation", CVPR 2019.
V. I. Levenshtein, "Binary codes capable of correcting deletions, insertions, and reversals",
Soviet Physics Doklady 10(8), 1966.

Examples
--------
A prediction whose grasp starts 0.2 s late: 90 % of the frames are right, the segments all match.

>>> from ingest.formats import Segments
>>> def doc(segs):
...     return Segments.model_validate({"format": "segments/1", "demo_id": "d", "task": "t",
...         "agents": {"a": {"role": "main"}}, "segments": [
...             {"agent": "a", "hand": "a.right", "motion": m, "object": o, "start": s, "end": e}
...             for m, o, s, e in segs]})
>>> truth = doc([("idle", None, 0, 1), ("grasp", "leg", 1, 2)])
>>> pred = doc([("idle", None, 0, 1.2), ("grasp", "leg", 1.2, 2)])
>>> r = evaluate(pred, truth)
>>> round(r.accuracy, 3), r.frames, round(r.edit, 1), r.f1
(0.9, 200, 100.0, {'F1@10': 100.0, 'F1@25': 100.0, 'F1@50': 100.0})
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ingest.formats import Segments

__all__ = ["NONE", "Report", "labels_at", "levenshtein", "edit_score", "f1_counts", "evaluate"]

#: The motion and object label of a time no segment covers (and the object label of idle).
NONE = "-"


def _hands(truth: Segments) -> list[str]:
    return sorted({s.hand for s in truth.segments})


def labels_at(doc: Segments, hand: str, times: np.ndarray) -> list[tuple[str, str]]:
    """The (motion, object) label of one hand at each of the given times.

    A time t is in a segment when ``start <= t < end``; the hand's very last end is inclusive (the
    last frame of the recording belongs to the last segment).

    Parameters
    ----------
    doc : ingest.formats.Segments
    hand : str
        The hand's id.
    times : ndarray, shape (F,)
        Seconds.

    Returns
    -------
    list of (str, str)
        ``(motion, object)`` per time; the object is :data:`NONE` for idle, and both are :data:`NONE`
        where no segment of the hand covers the time.

    Notes
    -----
    O(S log S + F log S): a sort of the hand's segments and a binary search per time.

    Examples
    --------
    >>> import numpy as np
    >>> from ingest.formats import Segments
    >>> doc = Segments.model_validate({"format": "segments/1", "demo_id": "d", "task": "t",
    ...     "agents": {"a": {"role": "main"}}, "segments": [
    ...         {"agent": "a", "hand": "a.right", "motion": "idle", "start": 0, "end": 1},
    ...         {"agent": "a", "hand": "a.right", "motion": "grasp", "object": "leg", "start": 1, "end": 2}]})
    >>> labels_at(doc, "a.right", np.array([0.5, 1.0, 2.0, 3.0]))
    [('idle', '-'), ('grasp', 'leg'), ('grasp', 'leg'), ('-', '-')]
    """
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
    """The metrics of one prediction against the truth (:func:`evaluate`).

    Attributes
    ----------
    accuracy : float
        Fraction (0-1) of the truth-covered frames, over all hands, where motion and object match.
    frames : int
        How many (frame, hand) pairs that fraction is over.
    confusion : dict of str to dict of str to int
        ``confusion[truth motion][predicted motion]`` = frames (the predicted motion is :data:`NONE`
        where no predicted segment covers the frame).
    edit : float
        Segmental edit score, 0-100, averaged over hands.
    f1 : dict of str to float
        ``"F1@10"`` etc. -> F1 score, 0-100, pooled over hands.
    per_hand : dict of str to float
        Frame accuracy of each hand of the truth.
    """

    accuracy: float
    frames: int
    confusion: dict[str, dict[str, int]]
    edit: float
    f1: dict[str, float]
    per_hand: dict[str, float] = field(default_factory=dict)

    def as_dict(self) -> dict:
        """The report as JSON-ready data (``per_hand`` is named ``per_hand_accuracy``)."""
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
    """Levenshtein distance: the fewest insertions, deletions and substitutions turning ``a`` into ``b``.

    Parameters
    ----------
    a, b : sequence
        Sequences of comparable items (segment labels, characters).

    Returns
    -------
    int

    Notes
    -----
    O(len(a) * len(b)) time, O(len(b)) memory: the Wagner-Fischer dynamic programme (JACM 1974),
    two rows at a time. Levenshtein, Soviet Physics Doklady 10(8), 1966.

    Examples
    --------
    >>> levenshtein("kitten", "sitting")
    3
    >>> levenshtein(["idle", "grasp", "move"], ["idle", "move"])
    1
    """
    prev = list(range(len(b) + 1))
    for i, x in enumerate(a, 1):
        cur = [i] + [0] * len(b)
        for j, y in enumerate(b, 1):
            cur[j] = min(prev[j] + 1, cur[j - 1] + 1, prev[j - 1] + (x != y))
        prev = cur
    return prev[-1]


def edit_score(pred: list, truth: list) -> float:
    """Segmental edit score: ``100 * (1 - levenshtein(pred, truth) / max(len(pred), len(truth)))``.

    Parameters
    ----------
    pred, truth : list
        The segment labels in time order (one label per segment, adjacent equal labels merged).

    Returns
    -------
    float
        0-100; 100 when both are empty. Penalises over-segmentation and wrong order, not boundaries.

    Notes
    -----
    O(len(pred) * len(truth)). Lea et al., ECCV 2016; normalised as in MS-TCN's ``edit_score``.

    Examples
    --------
    >>> round(edit_score(["idle", "grasp", "move"], ["idle", "move"]), 3)  # one extra segment
    66.667
    """
    n = max(len(pred), len(truth))
    return 100.0 if n == 0 else (1.0 - levenshtein(pred, truth) / n) * 100.0


def f1_counts(pred: list, truth: list, overlap: float) -> tuple[int, int, int]:
    """True positives, false positives and false negatives of segments at an IoU threshold.

    Each predicted segment, in order, is matched to the truth segment of the same label with the
    highest IoU (intersection over union of the time intervals); it is a true positive when that IoU
    is ``>= overlap`` and that truth segment is not matched yet, else a false positive. Truth
    segments left unmatched are false negatives. F1 = 2 tp / (2 tp + fp + fn).

    Parameters
    ----------
    pred, truth : list of (label, float, float)
        Segments ``(label, start, end)``.
    overlap : float
        The IoU threshold k of F1@k, in (0, 1].

    Returns
    -------
    (int, int, int)
        ``(tp, fp, fn)``.

    Notes
    -----
    O(len(pred) * len(truth)). Lea et al., CVPR 2017 (F1@k); MS-TCN's ``f_score``. With
    ``overlap <= 0`` a segment without any same-label overlap would count as a match; use a
    positive threshold.

    Examples
    --------
    >>> pred = [("idle", 0.0, 1.0), ("grasp", 1.0, 3.0)]
    >>> truth = [("idle", 0.0, 1.2), ("grasp", 1.2, 3.0)]  # IoUs 0.833 and 0.9
    >>> f1_counts(pred, truth, 0.5)
    (2, 0, 0)
    >>> f1_counts(pred, truth, 0.9)
    (1, 1, 1)
    """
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
    """All metrics of a predicted segmentation against the truth.

    Per hand of the truth (a predicted hand the truth lacks is ignored): the frame labels of both
    (:func:`labels_at`) at the truth-covered frames give the accuracy and the confusion matrix;
    each hand's merged segment sequences give the edit score (:func:`edit_score`) and the F1 counts
    (:func:`f1_counts`).

    Parameters
    ----------
    pred, truth : ingest.formats.Segments
    times : ndarray, shape (F,), optional
        The frame times (the recording's time stamps); a 100 Hz grid from 0 to the truth's last end
        by default.
    overlaps : tuple of float
        The IoU thresholds of the F1 scores (F1@10, F1@25, F1@50 by default).

    Returns
    -------
    Report
        Accuracy 1.0 when no frame is covered by the truth; edit 100 when the truth has no hand.

    Notes
    -----
    O(F * H * log S + S^2) for F frames, H hands and S segments. The frame accuracy is the paper's
    measure (section IV: each frame's label compared with the manual labels; 91 % over its 18
    demonstrations); edit and F1@k are the segmental metrics of Lea et al. (2016, 2017).

    Examples
    --------
    >>> import numpy as np
    >>> from ingest.formats import Segments
    >>> def doc(segs):
    ...     return Segments.model_validate({"format": "segments/1", "demo_id": "d", "task": "t",
    ...         "agents": {"a": {"role": "main"}}, "segments": [
    ...             {"agent": "a", "hand": "a.right", "motion": m, "object": o, "start": s, "end": e}
    ...             for m, o, s, e in segs]})
    >>> truth = doc([("idle", None, 0, 1), ("grasp", "leg", 1, 2), ("move", "leg", 2, 3)])
    >>> pred = doc([("idle", None, 0, 1), ("move", "leg", 1, 3)])  # the grasp is missed
    >>> r = evaluate(pred, truth, times=np.arange(0, 3, 0.1))
    >>> round(r.accuracy, 3), round(r.edit, 3), r.f1["F1@50"]
    (0.667, 66.667, 80.0)
    >>> r.confusion["grasp"]
    {'move': 10}
    """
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
