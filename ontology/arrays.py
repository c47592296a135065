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

Examples
--------
>>> import tempfile
>>> import numpy as np
>>> with tempfile.TemporaryDirectory() as root:
...     store = ArrayStore(root)
...     store.put("demo/d1/o3", np.arange(6.0).reshape(2, 3), {"frames": 2, "rate": 30.0})
...     arr, meta = store.get("demo/d1/o3")
...     print(arr.shape, meta["rate"], store.keys("demo/d1"), store.keys("demo/d"))
(2, 3) 30.0 ['demo/d1/o3'] []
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
    """A key that is not a safe relative path of safe components (a ``ValueError``)."""


def check_key(key: str) -> list[str]:
    """The components of an array key, checked to stay inside the store's root.

    Parameters
    ----------
    key : str
        ``/``-separated components, each of ``[A-Za-z0-9._~%@+=,-]`` and not starting with ``.``
        (so no ``..``, no hidden files, no empty component, no absolute path).

    Returns
    -------
    list of str

    Raises
    ------
    ArrayKeyError
        If ``key`` is empty or a component is not safe.

    Examples
    --------
    >>> check_key("demo/d1/o3")
    ['demo', 'd1', 'o3']
    >>> check_key("demo/../etc")
    Traceback (most recent call last):
        ...
    ontology.arrays.ArrayKeyError: invalid array key 'demo/../etc': use '/'-separated components of [A-Za-z0-9._~%@+=,-], not starting with '.'
    """
    parts = key.split("/")
    if not key or any(not _COMPONENT.match(p) for p in parts):
        raise ArrayKeyError(f"invalid array key {key!r}: use '/'-separated components of [A-Za-z0-9._~%@+=,-], not starting with '.'")
    return parts


class ArrayStore:
    """Numpy arrays with JSON metadata under ``root``, addressed by key.

    Parameters
    ----------
    root : str or path-like
        The directory; created if missing. Key ``a/b/c`` is the file ``<root>/a/b/c.npz``.

    Notes
    -----
    Not a cache: each call reads or writes the file system. Writes are atomic per key and durable
    (file and directory fsynced); there is no cross-key transaction, which the write order of
    the module docstring makes unnecessary.
    """

    def __init__(self, root: str | os.PathLike[str]):
        self.root = Path(root)
        self.root.mkdir(parents=True, exist_ok=True)

    def _path(self, key: str) -> Path:
        return self.root.joinpath(*check_key(key)).with_name(check_key(key)[-1] + _SUFFIX)

    def put(self, key: str, arr: np.ndarray, meta: dict[str, Any]) -> None:
        """Store ``arr`` with ``meta`` under ``key``, replacing any previous value atomically.

        Parameters
        ----------
        key : str
            See :func:`check_key`.
        arr : array_like
            Stored with ``np.savez`` (uncompressed); object arrays cannot be read back.
        meta : dict
            JSON-serialisable metadata, stored with sorted keys.

        Raises
        ------
        ArrayKeyError
            If ``key`` is not safe.
        TypeError
            If ``meta`` is not JSON-serialisable.
        OSError
            If the file cannot be written (the previous value is then intact).

        Notes
        -----
        O(size of ``arr``), plus two fsyncs.
        """
        self.put_many([(key, arr, meta)])

    def put_many(self, items: list[tuple[str, np.ndarray, dict[str, Any]]]) -> None:
        """:meth:`put` of several arrays: each file written and synced, then each directory synced
        once (not once per file); a value equal to the stored one is not rewritten.

        Parameters
        ----------
        items : list of (str, array_like, dict)
            Key, array and metadata of each, as for :meth:`put`.

        Raises
        ------
        ArrayKeyError, TypeError, OSError
            As :meth:`put`; the values already replaced stay replaced (each one atomically).

        Notes
        -----
        O(total size), one fsync per file written plus one per directory.
        """
        dirs: dict[Path, None] = {}
        for key, arr, meta in items:
            path = self._path(key)
            path.parent.mkdir(parents=True, exist_ok=True)
            buf = io.BytesIO()
            np.savez(buf, data=np.asarray(arr), meta=np.array(json.dumps(meta, sort_keys=True)))
            data = buf.getbuffer()
            if _same_content(path, data):
                continue
            write_atomic(path, data, suffix=_SUFFIX)
            dirs[path.parent] = None
        for d in dirs:
            _fsync_dir(d)

    def get(self, key: str) -> tuple[np.ndarray, dict[str, Any]]:
        """The array and metadata under ``key``.

        Returns
        -------
        (ndarray, dict)

        Raises
        ------
        KeyError
            If there is no array under ``key``.
        ArrayKeyError
            If ``key`` is not safe.
        """
        path = self._path(key)
        try:
            with np.load(path, allow_pickle=False) as z:
                return z["data"], json.loads(str(z["meta"]))
        except FileNotFoundError:
            raise KeyError(key) from None

    def has(self, key: str) -> bool:
        """Whether an array is stored under ``key`` (ArrayKeyError if the key is not safe)."""
        return self._path(key).is_file()

    def keys(self, prefix: str = "") -> list[str]:
        """Sorted keys equal to ``prefix`` or under it, component-wise; every key for ``""``.

        ``demo/d1`` covers ``demo/d1`` and ``demo/d1/o3`` but not ``demo/d10/o3``; temporary and
        hidden files are not keys.

        Raises
        ------
        ArrayKeyError
            If ``prefix`` is not empty and not a safe key.

        Notes
        -----
        O(files under the prefix's directory).
        """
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
        """Delete the array under ``key``; whether there was one (the directory is fsynced)."""
        path = self._path(key)
        try:
            path.unlink()
        except FileNotFoundError:
            return False
        _fsync_dir(path.parent)
        return True

    def delete_prefix(self, prefix: str) -> int:
        """Delete every key equal to or under ``prefix``, and the directories left empty.

        Returns
        -------
        int
            How many arrays were deleted.

        Raises
        ------
        ArrayKeyError
            If ``prefix`` is empty (deleting everything is refused) or not a safe key.

        Notes
        -----
        O(files under the prefix's directory).
        """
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


def write_atomic(path: str | os.PathLike[str], data: bytes | memoryview, suffix: str = "") -> None:
    """Write ``data`` to ``path`` all or nothing: a synced temporary file in the same directory, renamed.

    A reader sees the old content or the new, never part of it; a failure leaves no temporary file.
    The directory entry itself is not synced (callers that batch writes sync each directory once).

    >>> import tempfile, pathlib
    >>> p = pathlib.Path(tempfile.mkdtemp()) / "x.bin"
    >>> write_atomic(p, b"abc"); p.read_bytes()
    b'abc'
    """
    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=".tmp-", suffix=suffix, dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def _same_content(path: Path, data: memoryview) -> bool:
    """Whether the file at ``path`` holds exactly ``data`` (a missing file does not)."""
    try:
        if path.stat().st_size != len(data):
            return False
        return path.read_bytes() == data
    except OSError:
        return False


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
