"""A copy of every queued upload outside the job database, so losing that file loses no accepted upload.

The job table (:mod:`ingest.jobs`) keeps each queued upload's bytes in its ``payloads`` table; this
spool keeps them once more, one file per job in a folder beside the database (``jobs-payloads/`` for
``jobs.sqlite``), written (a temporary file, renamed) inside the submitting transaction, before the
job's commit, and removed once the job is done or failed. If the database is deleted, zeroed,
truncated, or its write-ahead log damaged, the start-up repair (:mod:`ingest.job_repair`) puts every
spooled job that the database no longer holds back in the queue.

The spool file is not fsync'd: the job's durability is the database commit (fsync'd before the 202),
and the spool is the second copy against a later loss of that file; an fsync'd copy doubled the cost
of a submit (``bench/bench_startup_checks.py``). A power cut within the kernel's write-back delay
(seconds) can leave a spool file empty or short; the repair then reports it (set aside as
``<job>.damaged``), and a job the database also lost is counted in the write-ahead-log report.

A spool file is one header line (``taskkb-spool/1 `` and the job's row as JSON) followed by the
upload's bytes.
"""

from __future__ import annotations

import json
import os
import re
from typing import Any

from ontology.arrays import write_atomic

__all__ = ["PayloadSpool", "default_spool_dir", "SpoolError"]

_MAGIC = b"taskkb-spool/1 "
_JOB = re.compile(r"^[0-9a-f]{32}$")
_SUFFIX = ".upload"
#: The row fields a spool header keeps (enough to queue the job again).
FIELDS = ("job", "demo_id", "task", "content_hash", "filename", "replace", "reparse", "created", "upload_hash")


class SpoolError(ValueError):
    """A spool file that does not read back (not written by this module, or damaged)."""


def default_spool_dir(db_path: str) -> str:
    """The spool folder of a job database: ``<stem>-payloads`` beside it.

    >>> default_spool_dir("/srv/data/jobs.sqlite")
    '/srv/data/jobs-payloads'
    """
    folder, name = os.path.split(os.path.abspath(db_path))
    return os.path.join(folder, os.path.splitext(name)[0] + "-payloads")


class PayloadSpool:
    """One file per queued job in ``root``.

    Parameters
    ----------
    root : str
        The folder (created on the first write).

    Examples
    --------
    >>> import tempfile
    >>> sp = PayloadSpool(tempfile.mkdtemp())
    >>> row = {"job": "ab" * 16, "demo_id": "d1", "task": "ikea_lack", "content_hash": "cd" * 32,
    ...        "filename": "d1.json", "replace": False, "reparse": False, "created": 1.0}
    >>> sp.put(row, b'{"format": "segments/1"}')
    >>> sp.jobs()
    ['abababababababababababababababab']
    >>> meta, payload = sp.read("ab" * 16)
    >>> meta["demo_id"], payload
    ('d1', b'{"format": "segments/1"}')
    >>> sp.discard(["ab" * 16]); sp.jobs()
    []
    """

    def __init__(self, root: str):
        self.root = root

    def _path(self, job_id: str) -> str:
        if not _JOB.match(job_id):
            raise ValueError(f"not a job id: {job_id!r}")
        return os.path.join(self.root, job_id + _SUFFIX)

    def put(self, row: dict[str, Any], payload: bytes) -> None:
        """Keep ``payload`` under ``row["job"]`` with the row's :data:`FIELDS` (in the page cache on
        return, on disk within the kernel's write-back delay).

        Raises
        ------
        OSError
            The disk refused the write (full, read-only): the caller's transaction is rolled back.
        """
        header = json.dumps({k: row.get(k, "") for k in FIELDS}, separators=(",", ":")).encode()
        os.makedirs(self.root, exist_ok=True)
        # not fsync'd: the job is durable through the database commit; this is the second copy
        write_atomic(self._path(row["job"]), b"".join((_MAGIC, header, b"\n", payload)), suffix=_SUFFIX + ".tmp",
                     sync=False)

    def read(self, job_id: str) -> tuple[dict[str, Any], bytes] | None:
        """The job's row fields and upload bytes, or None when it is not spooled.

        Raises
        ------
        SpoolError
            The file is not a spool file (its header does not read back).
        """
        try:
            with open(self._path(job_id), "rb") as f:
                data = f.read()
        except FileNotFoundError:
            return None
        end = data.find(b"\n")
        if not data.startswith(_MAGIC) or end < 0:
            raise SpoolError(f"spool file of job {job_id} has no header")
        try:
            meta = json.loads(data[len(_MAGIC):end])
        except ValueError as exc:
            raise SpoolError(f"spool file of job {job_id} has a damaged header: {exc}") from None
        if not isinstance(meta, dict) or meta.get("job") != job_id or set(FIELDS) - set(meta) - {"upload_hash"}:
            raise SpoolError(f"spool file of job {job_id} has a header for another job or lacks fields")
        return meta, data[end + 1:]

    def jobs(self) -> list[str]:
        """The spooled job ids (in no particular order)."""
        try:
            names = os.listdir(self.root)
        except FileNotFoundError:
            return []
        return [n[:-len(_SUFFIX)] for n in names if n.endswith(_SUFFIX) and _JOB.match(n[:-len(_SUFFIX)])]

    def discard(self, job_ids: list[str]) -> None:
        """Remove the files of finished jobs (a missing one is fine; a failed removal is left for the
        next start-up, which removes the files of finished jobs)."""
        for job_id in job_ids:
            try:
                os.unlink(self._path(job_id))
            except OSError:
                pass

    def set_aside(self, job_id: str) -> str:
        """Rename a spool file that does not read back to ``<job>.damaged`` (kept, no longer listed).

        Returns
        -------
        str
            The new path.
        """
        path = self._path(job_id)
        aside = path[:-len(_SUFFIX)] + ".damaged"
        os.replace(path, aside)
        return aside
