"""``taskkb ingest FILE... [--data DIR] [--replace] [--config SETTINGS] [--set NAME=VALUE ...] [--rules R.json]``:
ingest demonstrations offline, with a progress bar; tracks/1 files are parsed with the settings given.

The same path as an upload: every file is validated and recorded as a durable job in
``DIR/jobs.sqlite``, then a worker pool (parsing in processes, one writer) puts them into the store
under ``DIR``. A bad file is reported as ``file: where: reason`` and nothing of it is written; the
others still go in; the exit code is 2 if any file was bad or failed.
"""

from __future__ import annotations

import argparse
import os
import sys
import time

from app.commands import CliError, add_data_argument, add_parser_arguments, data_dir, parser_settings

HELP = "ingest tracks/1 or segments/1 demonstrations (.json, .npz) into the store"


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The files, the data directory, replacement and the parser processes."""
    p.add_argument("files", nargs="+", metavar="FILE", help="demonstration files")
    add_data_argument(p, "store, arrays, jobs")
    p.add_argument("--replace", action="store_true", help="overwrite a demonstration id that has different content")
    p.add_argument("--processes", type=int, default=max(1, min(4, (os.cpu_count() or 2) - 1)),
                   help="parser processes")
    p.add_argument("--max-bytes", type=int, default=None,
                   help="size limit of one demonstration (default: ingest.formats.DEFAULT_MAX_BYTES)")
    add_parser_arguments(p)


def run(args: argparse.Namespace) -> int:
    """Queue every file as a durable job, run the workers until all are done; 2 if any file was bad or failed."""
    from tqdm import tqdm

    from ingest.formats import DEFAULT_MAX_BYTES, FormatError
    from ingest.jobs import Conflict
    from ingest.worker import open_pool
    from ontology.store import StoreError
    from ontology.tbox import ensure_tbox

    if args.max_bytes is None:
        args.max_bytes = DEFAULT_MAX_BYTES
    parser = None
    if args.config or args.sets or args.rules:
        from ingest.parser.rules import load_rules

        config = parser_settings(args.config, args.sets)
        try:
            rules = load_rules(args.rules).model_dump(mode="json") if args.rules else None
        except FormatError as exc:
            raise CliError(f"{args.rules}: {exc}") from None
        parser = {"settings": config.as_dict(), "rules": rules}
    args.data = data_dir(args.data)
    pool = open_pool(args.data, processes=args.processes if len(args.files) > 1 else 0, parser=parser)
    bad: list[str] = []
    jobs: dict[str, str] = {}
    for path in args.files:
        try:
            with open(path, "rb") as f:
                data = f.read(args.max_bytes + 1)
            job = pool.queue.submit(data, filename=os.path.basename(path), replace=args.replace,
                                    max_bytes=args.max_bytes)
        except OSError as exc:
            bad.append(f"{path}: {exc.strerror or exc}")
            continue
        except FormatError as exc:
            bad.append(f"{path}: {exc.where or '(document)'}: {exc.reason}")
            continue
        except Conflict as exc:
            bad.append(f"{path}: demo_id: {exc} (use --replace)")
            continue
        jobs[job.job] = path
    for line in bad:
        print(line, file=sys.stderr)
    try:
        ensure_tbox(pool.ingestor.store)  # so class questions work with `taskkb query` before any `serve`
    except StoreError as exc:
        pool.ingestor.store.close()
        raise CliError(f"cannot write the TBox graph: {exc}") from exc
    pool.start()
    try:
        pending = set(jobs)
        with tqdm(total=len(jobs), unit="demo", desc="ingest", disable=not jobs) as bar:
            while pending:
                for jid in list(pending):
                    job = pool.queue.get(jid)
                    if job is not None and job.state in ("done", "failed"):
                        pending.discard(jid)
                        bar.update(1)
                        if job.state == "failed":
                            line = f"{jobs[jid]}: {_failure(job)}"
                            bad.append(line)
                            tqdm.write(line, file=sys.stderr)
                if pending:
                    time.sleep(0.05)
    finally:
        pool.stop()
        pool.ingestor.store.close()
    done = len(jobs) - sum(1 for j in jobs if pool.queue.get(j).state != "done")  # type: ignore[union-attr]
    print(f"{done} of {len(args.files)} demonstration(s) in {args.data}", file=sys.stderr)
    return 2 if bad else 0


def _failure(job: object) -> str:
    """A failed job's error as this command prints bad input: ``where: reason`` (and the hint for a conflict)."""
    problem = getattr(job, "problem", None)
    if problem is None:
        return str(getattr(job, "error", ""))
    if problem.status == 409:
        return f"demo_id: {getattr(job, 'error', '')} (use --replace)"
    return f"{problem.where or '(document)'}: {problem.reason}"
