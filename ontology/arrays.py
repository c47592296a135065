"""The array store: trajectories (per-frame arrays) beside the RDF, the way KnowRob keeps tf data
beside its ontology. The ontology references each array by key (``tkb:arrayId``) with its metadata
(frames, rate, keypoint, frame of reference) as triples; the numbers live here.

Layout: ``<root>/<key>.npz`` holding ``data`` (the array) and ``meta`` (a JSON string), one file per
key, so the array and its metadata change together. Writes are atomic: a temporary file in the same
directory, fsync, ``os.replace``, fsync of the directory; a crash leaves the old file or the new.
Keys are ``/``-separated safe path components (``demo/<demo_id>/o3``); ``..``, absolute paths and
hidden components are rejected. Prefix operations match whole components: ``demo/d1`` covers
``demo/d1/o3`` but not ``demo/d10/o3``.

Writers store arrays before the RDF that references them and delete them after the RDF is gone, so
the RDF never points at a missing array (orphans are harmless and removed by ``delete_prefix``).
"""

from __future__ import annotations

import io
import json
import os
import re
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

_COMPONENT = re.compile(r"^[A-Za-z0-9_~%@+=,-][A-Za-z0-9._~%@+=,-]*$")
_SUFFIX = ".npz"


class ArrayKeyError(ValueError):
    """A key that is not a safe relative path of safe components."""


def check_key(key: str) -> list[str]:
    """The components of ``key``; raises ArrayKeyError for anything that could escape the root."""
    parts = key.split("/")
    if not key or any(not _COMPONENT.match(p) for p in parts):
        raise ArrayKeyError(f"invalid array key {key!r}: use '/'-separated components of [A-Za-z0-9._~%@+=,-], not starting with '.'")
    return parts


class ArrayStore:
    """Numpy arrays with JSON metadata under ``root``, addressed by key."""

    def __init__(self, root: str | os.PathLike[str]):
        self.root = Path(root)
        self.root.mkdir(parents=True, exist_ok=True)

    def _path(self, key: str) -> Path:
        return self.root.joinpath(*check_key(key)).with_name(check_key(key)[-1] + _SUFFIX)

    def put(self, key: str, arr: np.ndarray, meta: dict[str, Any]) -> None:
        """Store ``arr`` with ``meta`` (JSON-serialisable) under ``key``, replacing it atomically."""
        path = self._path(key)
        path.parent.mkdir(parents=True, exist_ok=True)
        buf = io.BytesIO()
        np.savez(buf, data=np.asarray(arr), meta=np.array(json.dumps(meta, sort_keys=True)))
        fd, tmp = tempfile.mkstemp(prefix=".tmp-", suffix=_SUFFIX, dir=path.parent)
        try:
            with os.fdopen(fd, "wb") as f:
                f.write(buf.getbuffer())
                f.flush()
                os.fsync(f.fileno())
            os.replace(tmp, path)
        except BaseException:
            if os.path.exists(tmp):
                os.unlink(tmp)
            raise
        _fsync_dir(path.parent)

    def get(self, key: str) -> tuple[np.ndarray, dict[str, Any]]:
        """The array and metadata under ``key``; KeyError if there is none."""
        path = self._path(key)
        try:
            with np.load(path, allow_pickle=False) as z:
                return z["data"], json.loads(str(z["meta"]))
        except FileNotFoundError:
            raise KeyError(key) from None

    def has(self, key: str) -> bool:
        return self._path(key).is_file()

    def keys(self, prefix: str = "") -> list[str]:
        """Sorted keys equal to ``prefix`` or under it (component-wise); all keys for ``""``."""
        base = self.root.joinpath(*check_key(prefix)) if prefix else self.root
        found: list[str] = []
        if prefix and base.with_name(base.name + _SUFFIX).is_file():
            found.append(prefix)
        if base.is_dir():
            for dirpath, dirnames, filenames in os.walk(base):
                dirnames[:] = [d for d in dirnames if not d.startswith(".")]
                rel = Path(dirpath).relative_to(self.root)
                for fn in filenames:
                    if fn.endswith(_SUFFIX) and not fn.startswith("."):
                        found.append((rel / fn[: -len(_SUFFIX)]).as_posix())
        return sorted(found)

    def delete(self, key: str) -> bool:
        path = self._path(key)
        try:
            path.unlink()
        except FileNotFoundError:
            return False
        _fsync_dir(path.parent)
        return True

    def delete_prefix(self, prefix: str) -> int:
        """Delete every key equal to or under ``prefix``; returns how many were deleted."""
        if not prefix:
            raise ArrayKeyError("refusing to delete every array: give a prefix")
        n = sum(self.delete(k) for k in self.keys(prefix))
        base = self.root.joinpath(*check_key(prefix))
        if base.is_dir():
            for dirpath, _, _ in sorted(os.walk(base), key=lambda t: -len(t[0])):
                try:
                    os.rmdir(dirpath)  # only empty directories go
                except OSError:
                    pass
        return n


def _fsync_dir(path: Path) -> None:
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)
