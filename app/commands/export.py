"""``taskkb export [--format trig|nquads] [-o FILE]``: the whole knowledge base, one named graph per
demonstration and per task, plus the TBox graph."""

from __future__ import annotations

import argparse
import os
import sys

from app.commands import CliError, add_store_arguments, open_for_reading

HELP = "export the whole knowledge base as TriG or N-Quads (named graphs kept)"


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The output format and file, and the store to read."""
    p.add_argument("--format", choices=["trig", "nquads"], default="trig", help="trig (default) or nquads")
    p.add_argument("-o", "--output", help="write to this file (atomically) instead of stdout")
    add_store_arguments(p)


def run(args: argparse.Namespace) -> int:
    """Write the whole knowledge base as TriG or N-Quads."""
    from ontology.store import StoreError

    store = open_for_reading(args)
    try:
        data = store.dump(args.format)
    except StoreError as exc:
        raise CliError(str(exc)) from exc
    finally:
        store.close()
    if not args.output:
        sys.stdout.buffer.write(data)
        sys.stdout.flush()
        return 0
    tmp = f"{args.output}.tmp-{os.getpid()}"
    try:
        with open(tmp, "wb") as f:
            f.write(data)
        os.replace(tmp, args.output)
    except OSError as exc:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise CliError(f"cannot write {args.output}: {exc.strerror}") from exc
    return 0
