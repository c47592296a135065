"""A flipped block in any table file of the on-disk store is found when the store is opened, before
any upload touches it; a damaged MANIFEST makes the open fail with what to do."""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import pytest

from ontology.backends.oxigraph import OxigraphStore
from ontology.backends.table_sums import sums_path
from ontology.store import StoreError


def _flip(path: Path, at: float = 0.5) -> None:
    with open(path, "r+b") as f:
        f.seek(int(path.stat().st_size * at))
        chunk = f.read(16)
        f.seek(int(path.stat().st_size * at))
        f.write(bytes(b ^ 0xFF for b in chunk))


@pytest.fixture(scope="module")
def written(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A data directory whose store has table files in every index, recorded by one checked open."""
    root = tmp_path_factory.mktemp("sums") / "data"
    root.mkdir()
    store = OxigraphStore(str(root / "store"))
    rows = " ".join(f"<http://ex.org/s{i}> <http://ex.org/p{i % 7}> \"value {i} {'x' * 40}\" ." for i in range(6000))
    store.update(f"INSERT DATA {{ GRAPH <http://ex.org/g1> {{ {rows} }} {rows} }}")
    store.close()
    OxigraphStore(str(root / "store"), check=True).close()  # the files' first sight: recorded
    return root


def _tables(root: Path) -> list[str]:
    return sorted(n for n in os.listdir(root / "store") if n.endswith(".sst"))


def test_an_undamaged_store_reports_nothing(written: Path, tmp_path: Path):
    copy = tmp_path / "data"
    shutil.copytree(written, copy)
    store = OxigraphStore(str(copy / "store"), check=True)
    try:
        assert store.verify() == []
    finally:
        store.close()


def test_a_flipped_block_in_any_table_file_is_found_at_opening(written: Path, tmp_path: Path):
    tables = _tables(written)
    assert len(tables) >= 10, tables  # the indexes' files, not one file
    recorded = Path(sums_path(str(written / "store"))).read_text()
    for name in tables:
        assert name in recorded
        copy = tmp_path / name / "data"
        shutil.copytree(written, copy)
        _flip(copy / "store" / name)
        try:
            store = OxigraphStore(str(copy / "store"), check=True)
        except StoreError as exc:  # a block RocksDB reads at opening (table properties): the open fails
            found = [str(exc)]
        else:
            try:
                found = store.verify()
            finally:
                try:
                    store.close()
                except StoreError:  # its last flush may meet the damaged block too
                    pass
        assert any(f"table file {name} does not read back" in f and "restore" in f for f in found), (name, found)
        shutil.rmtree(copy.parent)


def test_a_damaged_manifest_fails_the_open_with_what_to_do(written: Path, tmp_path: Path):
    copy = tmp_path / "data"
    shutil.copytree(written, copy)
    manifest = next((copy / "store").glob("MANIFEST-*"))
    _flip(manifest, 0.3)
    with pytest.raises(StoreError, match="files are damaged: stop the server and restore"):
        OxigraphStore(str(copy / "store"), check=True)


def test_the_check_is_a_setting(tmp_path: Path):
    from ontology.settings import Settings
    from ontology.store import open_store

    for on in (True, False):
        path = tmp_path / f"store-{on}"
        path.mkdir()
        (path / "000001.sst").write_bytes(b"a table file")  # what the check reads and records
        open_store(str(path), settings=Settings(store_check=on), check=True).close()
        assert Path(sums_path(str(path))).exists() is on


def _store_with_tables(root: Path) -> Path:
    path = root / "store"
    store = OxigraphStore(str(path))  # one flush: one table file per index, nothing for RocksDB to compact
    rows = " ".join(f"<http://ex.org/s{i}> <http://ex.org/p> \"{'v' * 30} {i}\" ." for i in range(6000))
    store.update(f"INSERT DATA {{ GRAPH <http://ex.org/g> {{ {rows} }} }}")
    store.close()
    return path


def _reads(monkeypatch: pytest.MonkeyPatch) -> list[str]:
    """The table files the check reads (checksums), by name, as it reads them."""
    from ontology.backends import table_sums

    read: list[str] = []
    real = table_sums.file_sum
    monkeypatch.setattr(table_sums, "file_sum", lambda p: (read.append(os.path.basename(p)), real(p))[1])
    return read


def test_after_a_clean_shutdown_only_new_changed_and_sampled_files_are_read(tmp_path: Path, monkeypatch):
    path = _store_with_tables(tmp_path)
    read = _reads(monkeypatch)
    OxigraphStore(str(path), check=True, check_sample_bytes=0).close()  # first sight: every file read, recorded
    tables = _tables(tmp_path)
    assert sorted(read) == tables
    read.clear()
    OxigraphStore(str(path), check=True, check_sample_bytes=0).close()  # clean before: nothing changed, none read
    assert read == []
    name = max(tables, key=lambda n: (path / n).stat().st_size)  # a data block: RocksDB opens the file without reading it
    _flip(path / name, 0.3)  # written behind RocksDB's back (its modification time changes)
    read.clear()
    store = OxigraphStore(str(path), check=True, check_sample_bytes=0)
    assert read == [name]
    assert any(f"table file {name} does not read back" in d for d in store.verify())
    store.close()


def test_after_an_unclean_shutdown_every_file_is_read(tmp_path: Path, monkeypatch):
    path = _store_with_tables(tmp_path)
    OxigraphStore(str(path), check=True).close()
    store = OxigraphStore(str(path), check=True)  # a start that never closes (a kill -9)
    del store._s
    read = _reads(monkeypatch)
    OxigraphStore(str(path), check=True, check_sample_bytes=0).close()
    assert sorted(read) == _tables(tmp_path)


def test_the_sample_rotates_so_rot_in_an_unchanged_file_is_found(tmp_path: Path, monkeypatch):
    path = _store_with_tables(tmp_path)
    OxigraphStore(str(path), check=True).close()
    tables = _tables(tmp_path)
    name = max(tables, key=lambda n: (path / n).stat().st_size)
    victim = path / name
    st = victim.stat()
    _flip(victim, 0.3)
    os.utime(victim, ns=(st.st_atime_ns, st.st_mtime_ns))  # bit rot: same size, same modification time
    read = _reads(monkeypatch)
    found: list[str] = []
    for _ in range(len(tables)):  # one file per start (a 1-byte budget): each read within len(tables) starts
        read.clear()
        store = OxigraphStore(str(path), check=True, check_sample_bytes=1)
        assert len(read) == 1
        found = store.damaged
        store.close()
        if found:
            break
    assert found and f"table file {name} does not read back" in found[0], found
