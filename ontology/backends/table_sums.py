"""Checksums of an on-disk store's table files, so a damaged block is found at start-up, cheaply.

RocksDB (under pyoxigraph) never changes a table file (``*.sst``, ``*.blob``) once written; it
verifies a block's checksum only when a read touches that block, and pyoxigraph (0.5) has no call
that reads every block of every column family, nor a repair. So the checksum of every table file is
kept beside the store (``<store>.sums``, JSON) with the file's size and modification time, and at
each start-up **before the store is opened** (no file is being written then):

- a file new since the last start is read and recorded (its first sight);
- a recorded file whose size or modification time differs is read again and compared (something
  wrote to it: damaged unless it reads back as recorded);
- after a start that did not end in a clean shutdown (:func:`mark_clean` not called: a crash, a
  kill), every recorded file is read again;
- otherwise a recorded file that looks unchanged is trusted, except for a rotating sample of
  ``sample_bytes`` of them, the ones read longest ago first, so a block that rots without its file
  changing is still found within ``store size / sample_bytes`` starts;
- files RocksDB has since removed are dropped.

Cost of a start after a clean shutdown: O(new files + sample) bytes read, not O(store size).
"""

from __future__ import annotations

import json
import os
import zlib
from typing import Any

from ontology.arrays import write_atomic

__all__ = ["DEFAULT_SAMPLE_BYTES", "check_and_record", "file_sum", "mark_clean", "sums_path"]

TABLE_SUFFIXES = (".sst", ".blob")
_CHUNK = 4 * 2**20
#: Bytes of unchanged, recorded table files read back at each start (the rotating sample).
DEFAULT_SAMPLE_BYTES = 64 * 2**20


def sums_path(store_dir: str) -> str:
    """Where the checksums of ``store_dir`` are kept: ``<store_dir>.sums`` beside it.

    >>> sums_path("/srv/data/store/")
    '/srv/data/store.sums'
    """
    return os.path.normpath(store_dir) + ".sums"


def file_sum(path: str) -> str:
    """``<size>:<crc32>`` of a file's bytes (read in 4 MiB chunks).

    >>> import tempfile, os
    >>> p = os.path.join(tempfile.mkdtemp(), "000001.sst")
    >>> with open(p, "wb") as f: _ = f.write(b"abc")
    >>> file_sum(p)
    '3:352441c2'
    """
    crc = size = 0
    with open(path, "rb") as f:
        while chunk := f.read(_CHUNK):
            crc = zlib.crc32(chunk, crc)
            size += len(chunk)
    return f"{size}:{crc:08x}"


def _read_record(record: str) -> dict[str, Any]:
    try:
        with open(record) as f:
            data = json.load(f)
        return data if isinstance(data, dict) else {}
    except (OSError, ValueError):  # none yet, or a damaged record: start again (nothing to compare with)
        return {}


def _write_record(record: str, data: dict[str, Any]) -> None:
    try:
        write_atomic(record, json.dumps(data, indent=0, sort_keys=True).encode())
    except OSError:  # a read-only or full disk: checked again (in full) next time
        pass


def check_and_record(store_dir: str, sample_bytes: int = DEFAULT_SAMPLE_BYTES) -> list[str]:
    """Compare ``store_dir``'s table files with their recorded checksums (see the module for which
    are read), record the new ones, and mark the store open (unclean until :func:`mark_clean`).

    Call it only while no process has the store open (its files are then final).

    Parameters
    ----------
    store_dir : str
        The RocksDB directory.
    sample_bytes : int, optional
        Bytes of unchanged recorded files read back after a clean shutdown, whole files, the ones
        read longest ago first, until this much is read (0: none; negative: all of them).

    Returns
    -------
    list of str
        One line per damaged file (empty: every file read reads back as written). A damaged
        file keeps its recorded checksum, so it is reported again until it is replaced.

    Complexity: one ``stat`` per table file; bytes read = new and changed files, plus the sample
    (all files after an unclean shutdown).

    Examples
    --------
    >>> import tempfile, os
    >>> d = tempfile.mkdtemp()
    >>> with open(os.path.join(d, "000007.sst"), "wb") as f: _ = f.write(b"table bytes")
    >>> check_and_record(d)          # first sight: recorded
    []
    >>> with open(os.path.join(d, "000007.sst"), "r+b") as f: _ = f.write(b"T")
    >>> print(check_and_record(d)[0])
    table file 000007.sst does not read back as written (11:471131a2 recorded, 11:c18dbe75 now)
    """
    record = sums_path(store_dir)
    data = _read_record(record)
    known: dict[str, str] = data.get("files", {}) if isinstance(data.get("files"), dict) else {}
    seen: dict[str, list[int]] = data.get("seen", {}) if isinstance(data.get("seen"), dict) else {}
    clean = data.get("clean") is True
    start = int(data.get("starts", 0)) + 1
    try:
        names = sorted(n for n in os.listdir(store_dir) if n.endswith(TABLE_SUFFIXES))
    except FileNotFoundError:
        return []
    stats: dict[str, os.stat_result | None] = {}
    for name in names:
        try:
            stats[name] = os.stat(os.path.join(store_dir, name))
        except OSError:
            stats[name] = None

    def unchanged(name: str) -> bool:
        st, was = stats[name], seen.get(name)
        return (clean and st is not None and name in known and isinstance(was, list) and len(was) == 3
                and was[0] == st.st_size and was[1] == st.st_mtime_ns)

    trusted = {n for n in names if unchanged(n)}
    budget = sample_bytes
    for name in sorted(trusted, key=lambda n: (seen[n][2], n)):  # the ones read longest ago first
        if 0 <= sample_bytes and budget <= 0:
            break
        trusted.discard(name)
        budget -= seen[name][0]
    damaged: list[str] = []
    now: dict[str, str] = {}
    now_seen: dict[str, list[int]] = {}
    for name in names:
        st = stats[name]
        if name in trusted:
            now[name], now_seen[name] = known[name], seen[name]
            continue
        try:
            got = file_sum(os.path.join(store_dir, name))
        except OSError as exc:
            damaged.append(f"table file {name} cannot be read ({exc.strerror})")
            now[name] = known.get(name, "")
            continue
        if name in known and known[name] != got:
            damaged.append(f"table file {name} does not read back as written ({known[name]} recorded, {got} now)")
            now[name] = known[name]  # no "seen": read again at every start until replaced
        else:
            now[name] = got
            if st is not None:
                now_seen[name] = [st.st_size, st.st_mtime_ns, start]
    _write_record(record, {"files": now, "seen": now_seen, "clean": False, "starts": start})
    return damaged


def mark_clean(store_dir: str) -> None:
    """Record that the store was closed cleanly (its files final): the next
    :func:`check_and_record` may trust files that look unchanged. Call it after the store's last
    flush, once it is released. A store never checked (no record) is left alone.

    >>> import tempfile, os, json
    >>> d = tempfile.mkdtemp()
    >>> check_and_record(d); mark_clean(d)
    []
    >>> json.load(open(sums_path(d)))["clean"]
    True
    """
    record = sums_path(store_dir)
    data = _read_record(record)
    if not data:
        return
    data["clean"] = True
    _write_record(record, data)
