"""The ``taskkb`` command line. Each subcommand lives in ``app/commands/<name>.py`` and exposes
``HELP`` (one line), ``add_arguments(parser)`` and ``run(args) -> int``. Errors go to stderr with
exit code 2 (bad input) via :class:`app.commands.CliError`.
"""

from __future__ import annotations

import argparse
import importlib
import sys

from app.commands import CliError

COMMANDS = ["serve", "worker", "ingest", "query", "export", "simulate", "convert", "segment", "evaluate", "timeline", "graph", "schemas"]


class _Version(argparse.Action):
    """``--version``: the installed package's version, looked up only when asked."""

    def __call__(self, parser: argparse.ArgumentParser, *_: object) -> None:
        from app import __version__

        print(f"taskkb {__version__}")  # stdout, as argparse's own "version" action
        parser.exit()


def build_parser() -> argparse.ArgumentParser:
    """The ``taskkb`` parser with one subparser per command module."""
    parser = argparse.ArgumentParser(prog="taskkb", description="Assembly task knowledge from human-human demonstrations.")
    parser.add_argument("--version", action=_Version, nargs=0, help="print the version and exit")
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
    """Run one command; its exit code (2 for a user error, 130 when interrupted)."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args._run(args) or 0)
    except CliError as exc:
        print(f"taskkb {args.command}: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130
    except Exception as exc:
        if not _is_validation_error(exc):
            raise
        # a bad TASKKB_* variable, met where a module reads the settings
        print(f"taskkb {args.command}: {exc}", file=sys.stderr)
        return 2


def _is_validation_error(exc: BaseException) -> bool:
    """Whether ``exc`` is pydantic's ValidationError, without importing pydantic to ask (a command
    that never imported it cannot have raised it)."""
    core = sys.modules.get("pydantic_core")
    return core is not None and isinstance(exc, core.ValidationError)


if __name__ == "__main__":
    sys.exit(main())
