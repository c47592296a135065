"""Checksums of an on-disk store's table files, so a damaged block is found at start-up.

RocksDB (under pyoxigraph) never changes a table file (``*.sst``, ``*.blob``) once written; it
verifies a block's checksum only when a read touches that block, and pyoxigraph (0.5) has no call
that reads every block of every column family, nor a repair. So the checksum of every table file is
kept beside the store (``<store>.sums``, JSON) and, at each start-up **before the store is opened**
(no file is being written then), every file already recorded is read again and compared: a file
that differs is damaged. Files new since the last start are recorded then (their first sight), files
RocksDB has since removed are dropped. A read of every table byte: O(store size), sequential.
"""

from __future__ import annotations

import json
import os
import zlib

from ontology.arrays import write_atomic

__all__ = ["check_and_record", "file_sum", "sums_path"]

TABLE_SUFFIXES = (".sst", ".blob")
_CHUNK = 4 * 2**20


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


def check_and_record(store_dir: str) -> list[str]:
    """Compare ``store_dir``'s table files with their recorded checksums, then record the new ones.

    Call it only while no process has the store open (its files are then final).

    Parameters
    ----------
    store_dir : str
        The RocksDB directory.

    Returns
    -------
    list of str
        One line per damaged file (empty: every recorded file reads back as written). A damaged
        file keeps its recorded checksum, so it is reported again until it is replaced.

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
    try:
        with open(record) as f:
            known: dict[str, str] = json.load(f).get("files", {})
    except FileNotFoundError:
        known = {}
    except (OSError, ValueError):  # a damaged record: start again (nothing to compare with)
        known = {}
    try:
        names = sorted(n for n in os.listdir(store_dir) if n.endswith(TABLE_SUFFIXES))
    except FileNotFoundError:
        return []
    damaged: list[str] = []
    now: dict[str, str] = {}
    for name in names:
        try:
            got = file_sum(os.path.join(store_dir, name))
        except OSError as exc:
            damaged.append(f"table file {name} cannot be read ({exc.strerror})")
            now[name] = known.get(name, "")
            continue
        if name in known and known[name] != got:
            damaged.append(f"table file {name} does not read back as written ({known[name]} recorded, {got} now)")
            now[name] = known[name]
        else:
            now[name] = got
    if now != known:
        try:
            write_atomic(record, json.dumps({"files": now}, indent=0).encode())
        except OSError:  # a read-only or full disk: checked again next time
            pass
    return damaged
