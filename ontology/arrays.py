"""The array store: trajectories (per-frame arrays) beside the RDF, the way KnowRob keeps tf data
beside its ontology. The ontology references each array by key (``tkb:arrayId``) with its metadata
(frames, rate, keypoint, frame of reference) as triples; the numbers live here.

Layout: ``<root>/<key>.npz`` holding ``data`` (the array) and ``meta`` (a JSON string), one file per
key, so the array and its metadata change together; or a *group*: every array under one prefix in
one file ``<root>/<prefix>#group.npz`` (one entry per key below the prefix and one JSON ``.meta``
entry), written by :meth:`ArrayStore.put_group` so that the arrays one write produces together (a
demonstration's trajectories, a task's primitives) cost one durable file, not one each. ``#`` is not
a key character, so a group file never collides with a key's file. Writes are atomic: a temporary
file in the same directory, fsync, ``os.replace``, fsync of the directory; a crash leaves the old
file or the new.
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
...     store.put_group("demo/d2", [("demo/d2/o1", np.zeros(2), {}), ("demo/d2/o2", np.ones(3), {"k": 2})])
...     print(store.keys("demo/d2"), store.get("demo/d2/o2")[0].tolist(), store.delete_prefix("demo/d2"))
(2, 3) 30.0 ['demo/d1/o3'] []
['demo/d2/o1', 'demo/d2/o2'] [1.0, 1.0, 1.0] 2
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
_GROUP = "#group.npz"  # '#' is not a key character: a group file is never a key's file
_META = ".meta"  # the group entry holding every member's metadata ('.' cannot start a key)
_STAGED = ".staged"  # a staged group (put_group(staged=True)): not a ".npz" name, so never read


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
    Not a cache: each call reads or writes the file system. Writes are atomic per key (per group
    for :meth:`put_group`) and durable (file and directory fsynced); there is no cross-key
    transaction, which the write order of the module docstring makes unnecessary. A key held both
    in its own file and in a group reads from its own file (the later :meth:`put`).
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

    def put_group(self, prefix: str, items: list[tuple[str, np.ndarray, dict[str, Any]]], *,
                  staged: bool = False) -> None:
        """Replace every array under ``prefix`` by ``items``, all in ONE file (one fsync, not one per key).

        Afterwards the keys under ``prefix`` are exactly those of ``items`` (arrays stored there one
        by one are removed, after the group file is durable). An unchanged group is not rewritten.

        Parameters
        ----------
        prefix : str
            The group's prefix (see :func:`check_key`).
        items : list of (str, array_like, dict)
            Key (below ``prefix``, component-wise), array and metadata of each, as for :meth:`put`.
        staged : bool, optional
            Write the new group durably beside the current one, invisible to reads, until
            :meth:`promote_group` puts it in place (:meth:`discard_group` drops it): so a writer
            can prepare arrays before a commit elsewhere and keep the old ones if that commit fails.

        Raises
        ------
        ArrayKeyError
            If ``prefix`` or a key is not safe, or a key is not below ``prefix``.
        TypeError, OSError
            As :meth:`put`; the previous values are then intact.

        Notes
        -----
        O(total size), two fsyncs (the file and its directory).
        """
        self.put_groups([(prefix, items)], staged=staged)

    def promote_group(self, prefix: str) -> bool:
        """Put the group :meth:`put_group` staged under ``prefix`` in place (atomically); whether
        there was one (none: the staged content was the current one, or nothing was staged)."""
        path = self._group_path(prefix)
        staged = path.with_name(path.name + _STAGED)
        try:
            os.replace(staged, path)
        except FileNotFoundError:
            return False
        _fsync_dir(path.parent)
        self._supersede(prefix)
        return True

    def discard_group(self, prefix: str) -> None:
        """Drop the group staged under ``prefix``, if any (the current one stays)."""
        path = self._group_path(prefix)
        path.with_name(path.name + _STAGED).unlink(missing_ok=True)

    def put_groups(self, groups: list[tuple[str, list[tuple[str, np.ndarray, dict[str, Any]]]]], *,
                   staged: bool = False) -> None:
        """:meth:`put_group` of several groups: each file synced, each directory synced once.

        Parameters
        ----------
        groups : list of (str, list of (str, array_like, dict))
            Each group's prefix and items.
        staged : bool, optional
            See :meth:`put_group`.

        Raises
        ------
        ArrayKeyError, TypeError, OSError
            As :meth:`put_group`; the groups already replaced stay replaced (each one atomically).

        Notes
        -----
        O(total size), one fsync per group written plus one per directory.
        """
        dirs: dict[Path, None] = {}
        written: list[str] = []
        for prefix, items in groups:
            path = self._group_path(prefix)
            members = {_member(prefix, key): (np.asarray(arr), meta) for key, arr, meta in items}
            buf = io.BytesIO()
            metas = json.dumps({m: meta for m, (_, meta) in sorted(members.items())}, sort_keys=True)
            np.savez(buf, **{m: arr for m, (arr, _) in sorted(members.items())}, **{_META: np.array(metas)})
            data = buf.getbuffer()
            target = path.with_name(path.name + _STAGED) if staged else path
            if _same_content(path, data):
                if staged:
                    target.unlink(missing_ok=True)  # an older staged content must not be promoted
                else:
                    written.append(prefix)
                continue
            path.parent.mkdir(parents=True, exist_ok=True)
            write_atomic(target, data, suffix=_SUFFIX)
            dirs[path.parent] = None
            written.append(prefix)
        if staged:
            return  # promote_group syncs the directory and supersedes the single files
        for d in dirs:
            _fsync_dir(d)
        for prefix in written:
            self._supersede(prefix)

    def _supersede(self, prefix: str) -> None:
        """Remove what the (durable) group at ``prefix`` replaces: the single files and the groups
        under ``prefix``."""
        old = [self._path(k) for k in self._single_keys(prefix)]
        old += [self._group_path(g) for g in self._groups_under(prefix) if g != prefix]
        for single in old:
            single.unlink(missing_ok=True)
            _fsync_dir(single.parent)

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
            pass
        for prefix, member in _ancestors(key):
            try:
                with np.load(self._group_path(prefix), allow_pickle=False) as z:
                    if member in z.files:
                        return z[member], json.loads(str(z[_META]))[member]
            except FileNotFoundError:
                continue
        raise KeyError(key)

    def has(self, key: str) -> bool:
        """Whether an array is stored under ``key`` (ArrayKeyError if the key is not safe)."""
        if self._path(key).is_file():
            return True
        return any(member in self._members(prefix) for prefix, member in _ancestors(key))

    def keys(self, prefix: str = "") -> list[str]:
        """Sorted keys equal to ``prefix`` or under it, component-wise; every key for ``""``.

        ``demo/d1`` covers ``demo/d1`` and ``demo/d1/o3`` but not ``demo/d10/o3``; temporary and
        hidden files are not keys. Keys held in groups are listed like the others.

        Raises
        ------
        ArrayKeyError
            If ``prefix`` is not empty and not a safe key.

        Notes
        -----
        O(files under the prefix's directory), plus one read of each group's member list.
        """
        found = set(self._single_keys(prefix))
        for group in self._groups_under(prefix):
            found.update(f"{group}/{m}" for m in self._members(group))
        if prefix:
            for group, member in _ancestors(prefix):  # a group above the prefix holding keys under it
                found.update(f"{group}/{m}" for m in self._members(group) if m == member or m.startswith(member + "/"))
        return sorted(found)

    def delete(self, key: str) -> bool:
        """Delete the array under ``key``; whether there was one (the directory is fsynced).

        A key held in a group rewrites the group without it (an emptied group file goes away).
        """
        path = self._path(key)
        found = False
        try:
            path.unlink()
            found = True
            _fsync_dir(path.parent)
        except FileNotFoundError:
            pass
        for prefix, member in _ancestors(key):
            if member in (members := self._members(prefix)):
                self._drop_members(prefix, {member}, members)
                found = True
        return found

    def delete_many(self, keys: list[str]) -> int:
        """:meth:`delete` of several keys: each group holding some of them rewritten once.

        Returns
        -------
        int
            How many of ``keys`` had an array.
        """
        found: set[str] = set()
        drop: dict[str, set[str]] = {}
        for key in keys:
            path = self._path(key)
            if path.is_file():
                path.unlink(missing_ok=True)
                _fsync_dir(path.parent)
                found.add(key)
            for prefix, member in _ancestors(key):
                drop.setdefault(prefix, set()).add(member)
        for prefix, members in drop.items():
            held = self._members(prefix)
            if gone := members & set(held):
                self._drop_members(prefix, gone, held)
                found.update(f"{prefix}/{m}" for m in gone)
        return len(found)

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
        n = 0
        for key in self._single_keys(prefix):
            path = self._path(key)
            path.unlink(missing_ok=True)
            _fsync_dir(path.parent)
            n += 1
        for group in self._groups_under(prefix):
            path = self._group_path(group)
            n += len(self._members(group))
            path.unlink(missing_ok=True)
            _fsync_dir(path.parent)
        for group, member in _ancestors(prefix):
            members = self._members(group)
            drop = {m for m in members if m == member or m.startswith(member + "/")}
            if drop:
                self._drop_members(group, drop, members)
                n += len(drop)
        base = self.root.joinpath(*check_key(prefix))
        if base.is_dir():
            for dirpath, _, _ in sorted(os.walk(base), key=lambda t: -len(t[0])):
                try:
                    os.rmdir(dirpath)  # only empty directories go
                except OSError:
                    pass
        return n

    # -- groups ----------------------------------------------------------------------------

    def _group_path(self, prefix: str) -> Path:
        parts = check_key(prefix)
        return self.root.joinpath(*parts).with_name(parts[-1] + _GROUP)

    def _members(self, prefix: str) -> list[str]:
        """The member keys (relative to ``prefix``) of the group at ``prefix``; [] if none."""
        try:
            with np.load(self._group_path(prefix), allow_pickle=False) as z:
                return [f for f in z.files if f != _META]
        except FileNotFoundError:
            return []

    def _drop_members(self, prefix: str, drop: set[str], members: list[str]) -> None:
        path = self._group_path(prefix)
        keep = [m for m in members if m not in drop]
        if not keep:
            path.unlink(missing_ok=True)
            _fsync_dir(path.parent)
            return
        with np.load(path, allow_pickle=False) as z:
            metas = json.loads(str(z[_META]))
            items = [(f"{prefix}/{m}", z[m], metas[m]) for m in keep]
        self.put_group(prefix, items)

    def _single_keys(self, prefix: str) -> list[str]:
        """Keys stored in their own file, equal to or under ``prefix``."""
        base = self.root.joinpath(*check_key(prefix)) if prefix else self.root
        found: list[str] = []
        if prefix and base.with_name(base.name + _SUFFIX).is_file():
            found.append(prefix)
        for rel, fn in self._files_under(base):
            if not fn.endswith(_GROUP):
                found.append((rel / fn[: -len(_SUFFIX)]).as_posix())
        return found

    def _groups_under(self, prefix: str) -> list[str]:
        """The prefixes of the groups equal to or under ``prefix``."""
        base = self.root.joinpath(*check_key(prefix)) if prefix else self.root
        found = [prefix] if prefix and base.with_name(base.name + _GROUP).is_file() else []
        found += [(rel / fn[: -len(_GROUP)]).as_posix() for rel, fn in self._files_under(base) if fn.endswith(_GROUP)]
        return found

    def _files_under(self, base: Path) -> list[tuple[Path, str]]:
        out = []
        if base.is_dir():
            for dirpath, dirnames, filenames in os.walk(base):
                dirnames[:] = [d for d in dirnames if not d.startswith(".")]
                rel = Path(dirpath).relative_to(self.root)
                out += [(rel, fn) for fn in filenames if fn.endswith(_SUFFIX) and not fn.startswith(".")]
        return out


def _ancestors(key: str) -> list[tuple[str, str]]:
    """Each strict prefix of ``key`` that could hold it as a group, with the rest: nearest first."""
    parts = check_key(key)
    return [("/".join(parts[:k]), "/".join(parts[k:])) for k in range(len(parts) - 1, 0, -1)]


def _member(prefix: str, key: str) -> str:
    """``key`` relative to ``prefix`` (ArrayKeyError unless strictly below it)."""
    check_key(key)
    if not key.startswith(prefix + "/"):
        raise ArrayKeyError(f"array key {key!r} is not under its group's prefix {prefix!r}")
    return key[len(prefix) + 1:]


def write_atomic(path: str | os.PathLike[str], data: bytes | memoryview, suffix: str = "",
                 sync: bool = True) -> None:
    """Write ``data`` to ``path`` all or nothing: a synced temporary file in the same directory, renamed.

    A reader sees the old content or the new, never part of it; a failure leaves no temporary file.
    The directory entry itself is not synced (callers that batch writes sync each directory once).
    ``sync=False`` skips the fsync, for a copy whose durability lies elsewhere (the job spool).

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
            if sync:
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
