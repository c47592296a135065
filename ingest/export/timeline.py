"""Per-hand action timelines (the Gantt chart of the paper's Figure 4), SVG or PNG via matplotlib (Agg).

One row per hand that acts (hands idle throughout are left out), labelled by the agent's role, main
operator first; bars coloured by motion and labelled with the object; with a ground truth, each hand
gets a truth row beside (above) its prediction row. O(segments).
"""

from __future__ import annotations

import io

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.patches import Patch  # noqa: E402

from ingest.formats import Segments  # noqa: E402

__all__ = ["COLOURS", "hand_rows", "timeline_svg", "timeline_png"]

#: Bar colour per motion of the LACK rule table; other motions take the next of ``_EXTRA``.
COLOURS = {"idle": "#d9d9d9", "grasp": "#4e79a7", "move": "#f28e2b", "handover": "#e15759",
           "screw": "#59a14f", "hold": "#b07aa1"}
_EXTRA = ["#76b7b2", "#edc948", "#ff9da7", "#9c755f", "#bab0ac"]


def _colour(motion: str, extra: dict[str, str]) -> str:
    """The bar colour of a motion; ``extra`` remembers the colours given to unknown motions."""
    if motion in COLOURS:
        return COLOURS[motion]
    return extra.setdefault(motion, _EXTRA[len(extra) % len(_EXTRA)])


_ROLE_ORDER = {"main": 0, "assistant": 1}


def hand_rows(pred: Segments, truth: Segments | None = None) -> list[tuple[str, str]]:
    """The rows of a timeline: (hand id, label), main operator's hands first, then the assistant's.

    A hand that is idle throughout (in the prediction and the truth) gets no row, unless every hand
    is; the label names the agent's role, the agent and the hand's side.

    Parameters
    ----------
    pred : Segments
        The segmentation drawn.
    truth : Segments, optional
        Its ground truth; a hand acting in either gets a row.

    Returns
    -------
    list of (str, str)
        Hand id and row label, in drawing order (top first).

    Notes
    -----
    O(segments log segments).

    Examples
    --------
    >>> from ingest.formats import parse_document
    >>> demo = parse_document({"format": "segments/1", "demo_id": "d1", "task": "lack",
    ...     "agents": {"a": {"role": "assistant"}, "m": {"role": "main"}},
    ...     "segments": [{"agent": "a", "hand": "a.right", "motion": "grasp", "object": "table_leg1", "start": 0, "end": 1},
    ...                  {"agent": "a", "hand": "a.left", "motion": "idle", "start": 0, "end": 1},
    ...                  {"agent": "m", "hand": "m.left", "motion": "hold", "object": "table_top", "start": 0, "end": 1}]})
    >>> hand_rows(demo)
    [('m.left', 'main m left'), ('a.right', 'assistant a right')]
    """
    docs = [pred] + ([truth] if truth is not None else [])
    agent: dict[str, str] = {}
    acting: set[str] = set()
    for doc in docs:
        for s in doc.segments:
            agent.setdefault(s.hand, s.agent)
            if s.motion != "idle":
                acting.add(s.hand)
    shown = acting or set(agent)

    def role(h: str) -> str:
        info = pred.agents.get(agent[h])
        return info.role if info is not None else "agent"

    def side(h: str) -> str:
        if pred.hands and h in pred.hands:
            return pred.hands[h].side
        tail = h.rsplit(".", 1)[-1] if "." in h else h
        return tail if tail in ("left", "right") else h

    hands = sorted(shown, key=lambda h: (_ROLE_ORDER.get(role(h), 2), agent[h], h))
    return [(h, f"{role(h)} {agent[h]} {side(h)}") for h in hands]


def _figure(pred: Segments, truth: Segments | None):  # noqa: ANN202 - matplotlib Figure
    """The Gantt chart as a matplotlib figure (the caller closes it)."""
    rows: list[tuple[str, str, Segments]] = []
    for h, label in hand_rows(pred, truth):
        if truth is not None:
            rows.append((h, f"{label} truth", truth))
        rows.append((h, label + (" pred" if truth is not None else ""), pred))
    end = max(s.end for s in pred.segments + (truth.segments if truth else []))
    height = 0.45 * len(rows) + 1.7
    fig, ax = plt.subplots(figsize=(max(8.0, min(30.0, end / 2)), height))
    extra: dict[str, str] = {}
    seen: dict[str, str] = {}
    for y, (hand, _label, doc) in enumerate(rows):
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
    ax.set_yticklabels([r[1] for r in reversed(rows)], fontsize=8)
    ax.set_xlim(0, end)
    ax.set_xlabel("time (s)")
    ax.set_title(f"{pred.demo_id}: actions per hand", fontsize=9)
    # The legend in a band of its own below the axis label (0.35 in), whatever the number of rows.
    fig.legend(handles=[Patch(color=c, label=m) for m, c in seen.items()], loc="lower center",
               ncol=len(seen), fontsize=7, frameon=False)
    fig.tight_layout(rect=(0, 0.35 / height, 1, 1))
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
