"""The ``taskkb`` command line. Each subcommand lives in ``app/commands/<name>.py`` and exposes
``HELP`` (one line), ``add_arguments(parser)`` and ``run(args) -> int``. Errors go to stderr with
exit code 2 (bad input) via :class:`CliError`.
"""

from __future__ import annotations

import argparse
import importlib
import sys

from ingest.formats import Demonstration, FormatError, parse_file

COMMANDS = ["serve", "ingest", "query", "export", "simulate", "segment", "evaluate", "timeline", "graph", "schemas"]


class CliError(Exception):
    """A user error: printed to stderr, exit code 2."""


def read_demonstration(path: str) -> Demonstration:
    """A tracks/1 or segments/1 file, or a CliError naming the file, the field and the reason."""
    try:
        return parse_file(path)
    except FormatError as exc:
        raise CliError(f"{path}: {exc}") from None
    except OSError as exc:
        raise CliError(f"{path}: {exc.strerror or exc}") from None


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="taskkb", description="Assembly task knowledge from human-human demonstrations.")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name in COMMANDS:
        try:
            mod = importlib.import_module(f"app.commands.{name}")
        except ModuleNotFoundError as exc:
            if exc.name != f"app.commands.{name}":
                raise
            continue
        p = sub.add_parser(name, help=mod.HELP, description=mod.HELP)
        mod.add_arguments(p)
        p.set_defaults(_run=mod.run)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args._run(args) or 0)
    except CliError as exc:
        print(f"taskkb {args.command}: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130


if __name__ == "__main__":
    # Re-import so commands and this entry point share one CliError class (python -m app.cli).
    from app.cli import main as _main

    sys.exit(_main())
