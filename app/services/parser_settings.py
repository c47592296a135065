"""A task's parser settings: read, validated and kept in the store (a per-task settings graph,
:mod:`ingest.task_settings`), which every ingest worker reads for every tracks/1 job of that task
(:meth:`ingest.worker.WorkerPool.parser_for`), whichever API process took the ``PUT``; and the
re-parse of a task's kept recordings with them (:func:`reparse`)."""

from __future__ import annotations

import os

import ingest.task_settings as task_settings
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
    """The directory where a deployment from before kept per-task settings files (read until a PUT)."""
    return os.path.join(data_root, "parser")


def get(store: Store, data_root: str, task: str) -> ParserSettings:
    """The settings a task's uploads are parsed with (the defaults when it has none of its own)."""
    stored = task_settings.read(store, task) or task_settings.read_legacy(settings_dir(data_root), task)
    if stored is None:
        return ParserSettings(task=task, custom=False, settings=ParserConfig().as_dict(),
                              rules=load_rules().model_dump(mode="json"))
    rules = stored.get("rules") or load_rules().model_dump(mode="json")
    return ParserSettings(task=task, custom=True, settings=ParserConfig.from_dict(stored.get("settings") or {}).as_dict(),
                          rules=rules)


def put(store: Store, data_root: str, task: str, body: ParserSettingsIn) -> ParserSettings:
    """Validate and store a task's settings (one graph replacement); a FormatError names the bad setting.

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
    task_settings.write(store, task, config.as_dict(), rules)
    legacy = task_settings.legacy_path(settings_dir(data_root), task)
    if os.path.exists(legacy):  # the graph replaces a file of a deployment from before
        os.unlink(legacy)
    return get(store, data_root, task)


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
