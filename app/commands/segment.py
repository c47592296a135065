"""``taskkb segment FILE [--online] [--config SETTINGS] [--set NAME=VALUE ...] [--rules RULES.json]``:
segments/1 JSON of a tracks/1 file on stdout, with the settings used in its ``parser`` record."""

from __future__ import annotations

import argparse
import sys
from typing import TYPE_CHECKING

from app.commands import CliError, add_parser_arguments, parser_settings

if TYPE_CHECKING:
    from ingest.formats import Segments

HELP = "segment a tracks/1 recording into per-hand actions (segments/1 JSON on stdout)"


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The recording and the parser to run."""
    p.add_argument("file", help="tracks/1 file (.json or .npz)")
    p.add_argument("--online", action="store_true", help="replay through the causal frame-by-frame parser (its final pass: the same result)")
    add_parser_arguments(p)


def run(args: argparse.Namespace) -> int:
    """Segment a tracks/1 recording and print its segments/1 document."""
    from ingest.formats import FormatError, Tracks, parse_file
    from ingest.parser.rules import load_rules
    from ingest.parser.segmentation import segment

    config = parser_settings(args.config, args.sets)
    try:
        doc = parse_file(args.file)
        rules = load_rules(args.rules) if args.rules else None
    except FormatError as exc:
        raise CliError(f"{args.file if not args.rules else args.rules}: {exc}") from None
    except OSError as exc:
        raise CliError(str(exc)) from None
    if not isinstance(doc, Tracks):
        raise CliError(f"{args.file}: expected a tracks/1 recording, got {doc.format}")
    try:
        if args.online:  # the online parser's module only when asked for
            from ingest.parser.online import segment_online

            result = segment_online(doc, config, rules).segments
        else:
            result = segment(doc, config, rules)
    except ValueError as exc:
        raise CliError(f"{args.file}: {exc}") from None
    sys.stdout.buffer.write(encode(result))
    sys.stdout.flush()
    return 0


def encode(result: Segments) -> bytes:
    """The segments/1 document as JSON bytes (pydantic's compiled encoder; indent 1, newline-terminated)."""
    return result.model_dump_json(exclude_none=True, indent=1).encode() + b"\n"
