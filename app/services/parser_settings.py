"""A task's parser settings: read, validated and stored as ``<data>/parser/<task>.json``, which the
ingest worker reads for every tracks/1 job of that task (:meth:`ingest.worker.WorkerPool.parser_for`);
and the re-parse of a task's kept recordings with them (:func:`reparse`)."""

from __future__ import annotations

import json
import os
import tempfile

from app.models.parser_settings import (
    NotReparsable,
    ParserSettings,
    ParserSettingsIn,
    ReparseAccepted,
    ReparseJob,
)
from ingest.formats import FormatError
from ingest.jobs import JobQueue
from ingest.parser.rules import RuleTable, load_rules
from ingest.parser.state_variables import ParserConfig
from ingest.worker import WorkerPool
from ontology.store import Store
from queries import loader

__all__ = ["settings_dir", "get", "put", "reparse"]


def settings_dir(data_root: str) -> str:
    """The directory of the per-task settings files under a data directory."""
    return os.path.join(data_root, "parser")


def _path(data_root: str, task: str) -> str:
    return os.path.join(settings_dir(data_root), f"{task}.json")


def get(data_root: str, task: str) -> ParserSettings:
    """The settings a task's uploads are parsed with (the defaults when it has none of its own)."""
    try:
        with open(_path(data_root, task)) as f:
            stored = json.load(f)
    except FileNotFoundError:
        return ParserSettings(task=task, custom=False, settings=ParserConfig().as_dict(),
                              rules=load_rules().model_dump(mode="json"))
    rules = stored.get("rules") or load_rules().model_dump(mode="json")
    return ParserSettings(task=task, custom=True, settings=ParserConfig.from_dict(stored.get("settings") or {}).as_dict(),
                          rules=rules)


def put(data_root: str, task: str, body: ParserSettingsIn) -> ParserSettings:
    """Validate and store a task's settings (atomically); a FormatError names the bad setting.

    Raises
    ------
    ingest.formats.FormatError
        ``settings.<name>`` for an unknown setting or a bad value, ``rules.<path>`` for a bad table.
    """
    try:
        config = ParserConfig.from_dict(body.settings)
    except ValueError as exc:
        msg = str(exc)
        name = msg.split(":", 1)[0].removeprefix("parser setting ").strip() if msg.startswith("parser setting ") else ""
        raise FormatError(f"settings.{name}" if name else "settings", msg) from None
    rules = None
    if body.rules is not None:
        from pydantic import ValidationError

        try:
            rules = RuleTable.model_validate(body.rules).model_dump(mode="json")
        except ValidationError as exc:
            err = exc.errors()[0]
            where = ".".join(str(x) for x in err.get("loc", ()))
            raise FormatError(f"rules.{where}" if where else "rules", err.get("msg", "invalid rule table")) from None
    os.makedirs(settings_dir(data_root), exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=settings_dir(data_root), suffix=".tmp")
    with os.fdopen(fd, "w") as f:
        json.dump({"settings": config.as_dict(), "rules": rules}, f, indent=1, sort_keys=True)
    os.replace(tmp, _path(data_root, task))
    return get(data_root, task)


def reparse(store: Store, jobs: JobQueue, workers: WorkerPool, task: str, max_bytes: int) -> ReparseAccepted | None:
    """Queue one re-parse job per stored demonstration of ``task`` whose tracks/1 recording is kept.

    Each job replaces its demonstration with the recording parsed by the task's current settings (the
    worker reads them when it takes the job); the others are listed with why they cannot be parsed
    again: uploaded as segments/1, or ingested before recordings were kept. None when the task has
    no demonstration.
    """
    rows = loader.run(store, "demonstrations", task=task).rows
    if not rows:
        return None
    queued: list[ReparseJob] = []
    skipped: list[NotReparsable] = []
    for r in rows:
        did, fmt, digest = str(r["demo_id"]), str(r["format"]), str(r["hash"])
        if fmt != "tracks/1":
            skipped.append(NotReparsable(demo_id=did, reason=f"uploaded as {fmt}: there is no recording to parse"))
            continue
        kept = workers.recordings.get(digest) if workers.recordings else None
        if kept is None:
            skipped.append(NotReparsable(demo_id=did, reason="ingested before recordings were kept: upload it "
                                         "again (?replace=true) to make it re-parsable"))
            continue
        job = jobs.submit(kept[0], kept[1], replace=True, max_bytes=max_bytes, reparse=True)
        queued.append(ReparseJob(job=job.job, demo_id=job.demo_id, state=job.state))
    workers.notify()
    return ReparseAccepted(task=task, jobs=queued, not_reparsable=skipped)
