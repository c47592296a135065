"""Per-hand action timelines (the Gantt chart of the paper's Figure 4), SVG or PNG via matplotlib (Agg).

One row per hand, bars coloured by motion and labelled with the object; with a ground truth, each hand
gets a truth row beside (above) its prediction row. O(segments).
"""

from __future__ import annotations

import io

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.patches import Patch  # noqa: E402

from ingest.formats import Segments  # noqa: E402

__all__ = ["COLOURS", "timeline_svg", "timeline_png"]

#: Bar colour per motion of the LACK rule table; other motions take the next of ``_EXTRA``.
COLOURS = {"idle": "#d9d9d9", "grasp": "#4e79a7", "move": "#f28e2b", "handover": "#e15759",
           "screw": "#59a14f", "hold": "#b07aa1"}
_EXTRA = ["#76b7b2", "#edc948", "#ff9da7", "#9c755f", "#bab0ac"]


def _colour(motion: str, extra: dict[str, str]) -> str:
    """The bar colour of a motion; ``extra`` remembers the colours given to unknown motions."""
    if motion in COLOURS:
        return COLOURS[motion]
    return extra.setdefault(motion, _EXTRA[len(extra) % len(_EXTRA)])


def _figure(pred: Segments, truth: Segments | None):  # noqa: ANN202 - matplotlib Figure
    """The Gantt chart as a matplotlib figure (the caller closes it)."""
    hands = sorted({s.hand for s in pred.segments} | ({s.hand for s in truth.segments} if truth else set()))
    rows: list[tuple[str, Segments]] = []
    for h in hands:
        if truth is not None:
            rows.append((f"{h} truth", truth))
        rows.append((f"{h}" + (" pred" if truth is not None else ""), pred))
    end = max(s.end for s in pred.segments + (truth.segments if truth else []))
    fig, ax = plt.subplots(figsize=(max(8.0, min(30.0, end / 2)), 0.45 * len(rows) + 1.4))
    extra: dict[str, str] = {}
    seen: dict[str, str] = {}
    for y, (label, doc) in enumerate(rows):
        hand = label.split(" ")[0]
        for s in doc.segments:
            if s.hand != hand:
                continue
            c = _colour(s.motion, extra)
            seen[s.motion] = c
            ax.barh(len(rows) - 1 - y, s.end - s.start, left=s.start, height=0.8, color=c, edgecolor="white", linewidth=0.5)
            if s.object and s.end - s.start > end / 40:
                ax.text((s.start + s.end) / 2, len(rows) - 1 - y, s.object.replace("table_", ""), ha="center",
                        va="center", fontsize=6, clip_on=True)
    ax.set_yticks(range(len(rows)))
    ax.set_yticklabels([r[0] for r in reversed(rows)], fontsize=8)
    ax.set_xlim(0, end)
    ax.set_xlabel("time (s)")
    ax.set_title(f"{pred.demo_id}: actions per hand", fontsize=9)
    ax.legend(handles=[Patch(color=c, label=m) for m, c in seen.items()], loc="upper center",
              bbox_to_anchor=(0.5, -0.25), ncol=len(seen), fontsize=7, frameon=False)
    fig.tight_layout()
    return fig


def timeline_svg(pred: Segments, truth: Segments | None = None) -> str:
    """Per-hand action timeline of a demonstration as an SVG document (paper Figure 4).

    Parameters
    ----------
    pred : Segments
        The segmentation to draw.
    truth : Segments, optional
        A ground truth of the same demonstration; each hand then gets a truth row above its
        prediction row.

    Returns
    -------
    str
        SVG text, one row per hand (and truth), bars coloured by motion, labelled with the object.

    Notes
    -----
    O(segments), drawn with matplotlib (Agg).

    Examples
    --------
    >>> from ingest.formats import parse_document
    >>> demo = parse_document({"format": "segments/1", "demo_id": "d1", "task": "lack",
    ...     "agents": {"m": {"role": "main"}},
    ...     "segments": [{"agent": "m", "hand": "m_r", "motion": "grasp", "object": "table_leg1",
    ...                   "start": 0, "end": 1}]})
    >>> "<svg" in timeline_svg(demo)
    True
    """
    fig = _figure(pred, truth)
    buf = io.StringIO()
    fig.savefig(buf, format="svg")
    plt.close(fig)
    return buf.getvalue()


def timeline_png(pred: Segments, truth: Segments | None = None, dpi: int = 120) -> bytes:
    """Per-hand action timeline of a demonstration as PNG bytes (see :func:`timeline_svg`).

    Parameters
    ----------
    pred : Segments
        The segmentation to draw.
    truth : Segments, optional
        A ground truth, drawn above each hand's prediction row.
    dpi : int, default 120
        Pixels per inch.

    Returns
    -------
    bytes
        A PNG file.

    Notes
    -----
    O(segments), drawn with matplotlib (Agg).

    Examples
    --------
    >>> from ingest.formats import parse_document
    >>> demo = parse_document({"format": "segments/1", "demo_id": "d1", "task": "lack",
    ...     "agents": {"m": {"role": "main"}},
    ...     "segments": [{"agent": "m", "hand": "m_r", "motion": "grasp", "object": "table_leg1",
    ...                   "start": 0, "end": 1}]})
    >>> timeline_png(demo, dpi=40)[1:4]  # the PNG signature
    b'PNG'
    """
    fig = _figure(pred, truth)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    plt.close(fig)
    return buf.getvalue()
