"""The subcommands of ``taskkb``, one module each (``HELP``, ``add_arguments(parser)``, ``run(args)``),
and what several of them share: the user-error exception, reading a demonstration file, and the
data-directory / store arguments of the commands that read the knowledge base.

Defaults come from :class:`ontology.settings.Settings` (``TASKKB_*``); the offline commands use
``./data`` when neither ``--data`` nor ``TASKKB_DATA`` names a data directory.
"""

from __future__ import annotations

import argparse
import os
from typing import TYPE_CHECKING

# Nothing heavy at import time: ``taskkb --help`` imports every command module, and each command
# imports what it uses inside ``run`` (pydantic, numpy, the RDF stack, matplotlib, FastAPI).
if TYPE_CHECKING:
    from ingest.formats import Demonstration
    from ontology.settings import Settings
    from ontology.store import Store

#: The data directory of the offline commands (ingest, query, export) when none is given.
DEFAULT_DATA = "./data"


class CliError(Exception):
    """A user error: printed to stderr, exit code 2."""


def read_demonstration(path: str) -> Demonstration:
    """A tracks/1 or segments/1 file, or a CliError naming the file, the field and the reason."""
    from ingest.formats import FormatError, parse_file

    try:
        return parse_file(path)
    except FormatError as exc:
        raise CliError(f"{path}: {exc}") from None
    except OSError as exc:
        raise CliError(f"{path}: {exc.strerror or exc}") from None


def settings(**flags: object) -> Settings:
    """The settings: the flags given (those not None) over ``TASKKB_*`` over the defaults; a bad
    value is a CliError."""
    import sys

    from ontology.settings import Settings

    if os.environ.get("TASKKB_WORKERS") and not os.environ.get("TASKKB_PARSERS"):
        print("taskkb: TASKKB_WORKERS is deprecated: it still sets the ingest parser processes, under its new name "
              "TASKKB_PARSERS (`taskkb serve --workers N` now means N API processes)", file=sys.stderr, flush=True)
    try:
        return Settings.from_env(**flags)
    except ValueError as exc:  # pydantic's ValidationError
        raise CliError(str(exc)) from exc


def data_dir(flag: str | None) -> str:
    """The offline commands' data directory: ``--data``, else ``TASKKB_DATA``, else ``./data``."""
    return settings(data_dir=flag).data_dir or DEFAULT_DATA


def add_data_argument(p: argparse.ArgumentParser, what: str) -> None:
    """``--data DIR`` of an offline command; ``what`` says what it holds."""
    p.add_argument("--data", default=None, help=f"data directory ({what}); default $TASKKB_DATA or {DEFAULT_DATA}")


def add_store_arguments(p: argparse.ArgumentParser) -> None:
    """``--data`` and ``--store`` of the commands that read the knowledge base (query, export)."""
    add_data_argument(p, "whose store/ is read")
    p.add_argument("--store", default=None,
                   help="a SPARQL endpoint URL (remote store), `memory` or a store directory; default $TASKKB_STORE, else DATA/store")


def open_for_reading(args: argparse.Namespace) -> Store:
    """The store named by the arguments, opened read-only where that applies (the server may be running)."""
    from ontology.settings import DataDir
    from ontology.store import StoreError, open_store

    given = settings(data_dir=args.data, store=args.store)
    data = given.data_dir or DEFAULT_DATA
    if given.store is None:
        path = DataDir(data).store
        if not os.path.isdir(path):
            raise CliError(f"no knowledge base at {path} (ingest something first, or set --data / TASKKB_STORE)")
    try:
        return open_store(given.store, data, read_only=True, settings=given)
    except StoreError as exc:
        raise CliError(str(exc)) from exc


#: The settings that cap one upload (``ontology.settings.Settings``; ``ingest.input_limits``).
LIMIT_NAMES = ("max_frames", "max_hands", "max_objects", "max_segments", "max_inflated_bytes", "max_json_depth")


def add_limit_arguments(p: argparse.ArgumentParser) -> None:
    """``--limits FILE`` and ``--set-limit NAME=VALUE``: what one upload may hold."""
    p.add_argument("--limits", metavar="FILE", default=None,
                   help=f"upload caps file (JSON or YAML of {', '.join(LIMIT_NAMES)}; env TASKKB_MAX_FRAMES ...)")
    p.add_argument("--set-limit", dest="set_limits", action="append", default=[], metavar="NAME=VALUE",
                   help="one upload cap, over --limits (repeatable), e.g. --set-limit max_frames=200000")


def _file_and_sets(path: str | None, sets: list[str], *, what: str, shape: str, flag: str,
                   example: str) -> dict:
    """The names and values of a settings file (JSON or YAML object) overridden by ``NAME=VALUE``
    flags, or a CliError naming the unreadable file, a file that is no object, or a malformed flag."""
    import json

    data: dict = {}
    if path:
        try:
            with open(path) as f:
                text = f.read()
            if path.endswith((".yaml", ".yml")):
                import yaml

                loaded = yaml.safe_load(text)
            else:
                loaded = json.loads(text)
        except (OSError, ValueError) as exc:
            raise CliError(f"{path}: cannot read {what}: {exc}") from None
        if not isinstance(loaded, dict):
            raise CliError(f"{path}: {shape}")
        data.update(loaded)
    for item in sets:
        name, eq, value = item.partition("=")
        if not eq or not name.strip():
            raise CliError(f"{flag} {item!r}: expected NAME=VALUE, e.g. {flag} {example}")
        data[name.strip()] = value.strip()
    return data


def limit_flags(path: str | None, sets: list[str]) -> dict[str, str]:
    """The caps of ``--limits`` and ``--set-limit`` as settings overrides (validated by the settings
    class), or a CliError naming the unknown cap or the unreadable file."""
    data = _file_and_sets(path, sets, what="the upload caps",
                          shape=f"upload caps are an object of names ({', '.join(LIMIT_NAMES)}) to numbers",
                          flag="--set-limit", example="max_frames=200000")
    unknown = sorted(set(data) - set(LIMIT_NAMES))
    if unknown:
        raise CliError(f"{path or '--set-limit'}: unknown upload cap {unknown[0]!r}; the caps are {', '.join(LIMIT_NAMES)}")
    return data


def add_parser_arguments(p: argparse.ArgumentParser) -> None:
    """``--config FILE``, ``--set NAME=VALUE`` and ``--rules RULES.json`` of the commands that parse tracks."""
    p.add_argument("--config", metavar="FILE",
                   help="parser settings file (JSON or YAML; schemas/parser-settings.schema.json)")
    p.add_argument("--set", dest="sets", action="append", default=[], metavar="NAME=VALUE",
                   help="one parser setting, over --config (repeatable), e.g. --set inhand_distance=0.06")
    p.add_argument("--rules", help="rule table (rules/1 JSON); default: the LACK table")


def parser_settings(config: str | None, sets: list[str]):  # noqa: ANN201 - ParserConfig (kept import-light)
    """The parser settings of ``--config`` and ``--set`` (the defaults when neither is given), or a CliError."""
    from ingest.parser.state_variables import ParserConfig

    data = _file_and_sets(config, sets, what="parser settings",
                          shape="parser settings are an object of setting names to values",
                          flag="--set", example="inhand_distance=0.06")
    try:
        return ParserConfig.from_dict(data)
    except ValueError as exc:
        raise CliError(f"{config or '--set'}: {exc}") from None
