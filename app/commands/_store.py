"""Shared by ``taskkb query`` and ``taskkb export``: ``--data`` / ``TASKKB_DATA`` / ``TASKKB_STORE``."""

from __future__ import annotations

import argparse
import os

from ontology.store import Store, StoreError, open_store


def add_store_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--data", default=os.environ.get("TASKKB_DATA", "./data"),
                   help="data directory whose store/ is read; default $TASKKB_DATA or ./data")
    p.add_argument("--store", default=os.environ.get("TASKKB_STORE") or None,
                   help="a SPARQL endpoint URL (remote store), `memory` or a store directory; default $TASKKB_STORE, else DATA/store")


def open_for_reading(args: argparse.Namespace) -> Store:
    """The store named by the arguments, opened read-only where that applies (the server may be running)."""
    from app.cli import CliError

    spec = args.store
    if spec is None:
        path = os.path.join(args.data, "store")
        if not os.path.isdir(path):
            raise CliError(f"no knowledge base at {path} (ingest something first, or set --data / TASKKB_STORE)")
    try:
        return open_store(spec, args.data, read_only=True)
    except StoreError as exc:
        raise CliError(str(exc)) from exc
