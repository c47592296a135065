"""``taskkb evaluate PRED TRUTH... [--tracks T]``: frame accuracy, confusion, edit score, F1@{10,25,50}."""

from __future__ import annotations

import argparse
import json
import sys

from app.commands import CliError, read_demonstration

HELP = "compare predicted segments (or tracks, segmented first) with ground-truth segments"


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The predicted and the ground-truth files."""
    p.add_argument("pred", help="predicted segments/1, or a tracks/1 file to segment")
    p.add_argument("truth", nargs="+", help="ground truth segments/1 (the one with the same demo_id is used)")


def run(args: argparse.Namespace) -> int:
    """Print the segmentation scores of the prediction against its ground truth."""
    from ingest.formats import Segments, Tracks
    from ingest.parser.metrics import evaluate
    from ingest.parser.segmentation import segment

    pred = read_demonstration(args.pred)
    times = None
    if isinstance(pred, Tracks):
        times = pred.arrays.time
        pred = segment(pred)
    truths = [read_demonstration(p) for p in args.truth]
    for path, t in zip(args.truth, truths, strict=True):
        if not isinstance(t, Segments):
            raise CliError(f"{path}: ground truth must be segments/1")
    match = [t for t in truths if t.demo_id == pred.demo_id] or (truths if len(truths) == 1 else [])
    if not match:
        raise CliError(f"no truth has demo_id {pred.demo_id!r}")
    report = evaluate(pred, match[0], times)
    json.dump({"demo_id": pred.demo_id, **report.as_dict()}, sys.stdout, indent=1)
    sys.stdout.write("\n")
    return 0
