"""The accepted tracks/1 recordings, kept so that a task can be parsed again with new settings.

One file per recording under ``<data>/recordings/`` (:attr:`ontology.settings.DataDir.recordings`),
named by the content hash the store records for the demonstration (``tkb:contentHash``,
:func:`ingest.formats.content_hash`) and the upload's kind (``.json`` or ``.npz``): the upload's own
bytes, written atomically (a temporary file in the same folder, fsync'd, renamed). The ingest writer
keeps a recording once its demonstration is stored and removes it with the demonstration
(:class:`ingest.worker.WorkerPool`); ``POST /tasks/{task}/reparse`` reads them back.
"""

from __future__ import annotations

import os
import re

from ontology.arrays import write_atomic

__all__ = ["RecordingStore"]

_HASH = re.compile(r"^[0-9a-f]{16,128}$")


class RecordingStore:
    """Content-addressed recordings in one folder.

    Parameters
    ----------
    root : str
        The folder (created on the first write).

    Examples
    --------
    >>> import tempfile
    >>> rs = RecordingStore(tempfile.mkdtemp())
    >>> rs.put("ab" * 32, b'{"format": "tracks/1"}', "demo.json")
    >>> rs.get("ab" * 32)
    (b'{"format": "tracks/1"}', 'recording.json')
    >>> rs.delete("ab" * 32), rs.get("ab" * 32)
    (True, None)
    """

    def __init__(self, root: str):
        self.root = root

    def _paths(self, digest: str) -> list[str]:
        if not _HASH.match(digest):
            raise ValueError(f"not a content hash: {digest!r}")
        return [os.path.join(self.root, f"{digest}{ext}") for ext in (".json", ".npz")]

    def put(self, digest: str, payload: bytes, filename: str = "") -> None:
        """Keep ``payload`` (the upload's bytes) under ``digest``; ``filename`` ending ``.npz`` keeps the npz kind."""
        json_path, npz_path = self._paths(digest)
        path = npz_path if filename.lower().endswith(".npz") else json_path
        os.makedirs(self.root, exist_ok=True)
        write_atomic(path, payload)

    def get(self, digest: str) -> tuple[bytes, str] | None:
        """The recording's bytes and a file name for the parser (``recording.json`` / ``.npz``), or None."""
        for path in self._paths(digest):
            try:
                with open(path, "rb") as f:
                    return f.read(), "recording" + os.path.splitext(path)[1]
            except FileNotFoundError:
                continue
        return None

    def delete(self, digest: str) -> bool:
        """Remove the recording; False when there was none."""
        found = False
        for path in self._paths(digest):
            try:
                os.unlink(path)
                found = True
            except FileNotFoundError:
                pass
        return found
