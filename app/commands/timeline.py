"""``taskkb timeline FILE [--truth TRUTH] -o timeline.svg|png``: the Gantt chart of Figure 4."""

from __future__ import annotations

import argparse

from app.commands import CliError, read_demonstration

HELP = "draw per-hand action timelines (SVG or PNG), truth beside prediction when given"


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The demonstration, its ground truth and the output file."""
    p.add_argument("file", help="segments/1, or tracks/1 (segmented first)")
    p.add_argument("--truth", help="ground truth segments/1 to draw beside the prediction")
    p.add_argument("-o", "--output", required=True, help="output file, .svg or .png")


def run(args: argparse.Namespace) -> int:
    """Draw a demonstration's segments per hand over time (SVG or PNG)."""
    from ingest.export.timeline import timeline_png, timeline_svg  # matplotlib
    from ingest.formats import Segments, Tracks
    from ingest.parser.segmentation import segment

    if not args.output.endswith((".svg", ".png")):
        raise CliError("--output must end in .svg or .png")
    pred = read_demonstration(args.file)
    if isinstance(pred, Tracks):
        pred = segment(pred)
    truth = read_demonstration(args.truth) if args.truth else None
    if truth is not None and not isinstance(truth, Segments):
        raise CliError(f"{args.truth}: ground truth must be segments/1")
    if args.output.endswith(".svg"):
        with open(args.output, "w") as f:
            f.write(timeline_svg(pred, truth))
    else:
        with open(args.output, "wb") as f:
            f.write(timeline_png(pred, truth))
    return 0
