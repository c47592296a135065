"""``taskkb segment FILE [--online] [--config SETTINGS] [--set NAME=VALUE ...] [--rules RULES.json]``:
segments/1 JSON of a tracks/1 file on stdout, with the settings used in its ``parser`` record."""

from __future__ import annotations

import argparse
import sys
from typing import TYPE_CHECKING

from app.commands import CliError, add_parser_arguments, parser_settings

if TYPE_CHECKING:
    from ingest.formats import Segments, Tracks

HELP = "segment a tracks/1 recording into per-hand actions (segments/1 JSON on stdout)"


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The recording and the parser to run."""
    p.add_argument("file", help="tracks/1 file (.json or .npz)")
    p.add_argument("--online", action="store_true", help="replay through the causal frame-by-frame parser (its final pass: the same result)")
    add_parser_arguments(p)


def run(args: argparse.Namespace) -> int:
    """Segment a tracks/1 recording and print its segments/1 document.

    A plainly valid JSON recording is read by :func:`ingest.track_arrays.read_tracks` and its
    segments written by :func:`ingest.parser.segmentation.segment_json` (msgspec; no pydantic model
    built); anything else (an ``.npz``, a file with something wrong) by the models of
    :mod:`ingest.formats`, whose errors name the field. Either way the same bytes.
    """
    from ingest.format_error import FormatError
    from ingest.parser.rules import load_rules
    from ingest.track_arrays import read_tracks

    config = parser_settings(args.config, args.sets)
    try:
        doc = read_tracks(args.file) if not args.online else None
        if doc is None:
            doc = _read_model(args.file)
        rules = load_rules(args.rules) if args.rules else None
    except FormatError as exc:
        raise CliError(f"{args.file if not args.rules else args.rules}: {exc}") from None
    except OSError as exc:
        raise CliError(str(exc)) from None
    try:
        if args.online:  # the online parser's module only when asked for
            from ingest.parser.online import segment_online

            out = encode(segment_online(doc, config, rules).segments)
        else:
            from ingest.parser.segmentation import segment_json

            out = segment_json(doc, config, rules)
    except ValueError as exc:
        raise CliError(f"{args.file}: {exc}") from None
    sys.stdout.buffer.write(out)
    sys.stdout.flush()
    return 0


def _read_model(path: str) -> Tracks:
    """The recording validated by the pydantic model (:func:`ingest.formats.parse_file`)."""
    from ingest.formats import Tracks, parse_file

    doc = parse_file(path)
    if not isinstance(doc, Tracks):
        raise CliError(f"{path}: expected a tracks/1 recording, got {doc.format}")
    return doc


def encode(result: Segments) -> bytes:
    """The segments/1 document as JSON bytes (pydantic's compiled encoder; indent 1, newline-terminated)."""
    return result.model_dump_json(exclude_none=True, indent=1).encode() + b"\n"
