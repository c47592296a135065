"""The trajectory array store: round trip, atomic replace, key safety, prefix operations."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest
from testdata import ROOT

from ontology.arrays import ArrayKeyError, ArrayStore


def test_put_get_round_trip(tmp_path: Path) -> None:
    s = ArrayStore(tmp_path)
    arr = np.random.default_rng(0).normal(size=(120, 3))
    meta = {"frames": 120, "rate": 30.0, "keypoint": "wrist", "frame": "table_top"}
    s.put("demo/d1/o3", arr, meta)
    got, m = s.get("demo/d1/o3")
    np.testing.assert_array_equal(got, arr)
    assert m == meta
    assert s.has("demo/d1/o3") and not s.has("demo/d1/o4")


def test_replace_and_missing(tmp_path: Path) -> None:
    s = ArrayStore(tmp_path)
    s.put("demo/d1/o1", np.zeros(3), {"v": 1})
    s.put("demo/d1/o1", np.ones(5), {"v": 2})
    arr, meta = s.get("demo/d1/o1")
    assert arr.tolist() == [1.0] * 5 and meta == {"v": 2}
    with pytest.raises(KeyError):
        s.get("demo/d1/nope")
    assert not [p for p in tmp_path.rglob(".tmp-*")]


@pytest.mark.parametrize("key", ["../x", "demo/../../etc/passwd", "/abs", "demo//o1", "demo/.hidden", "", "a/b c", "demo/./x"])
def test_unsafe_keys_are_rejected(tmp_path: Path, key: str) -> None:
    s = ArrayStore(tmp_path / "root")
    with pytest.raises(ArrayKeyError):
        s.put(key, np.zeros(1), {})
    assert not (tmp_path / "x").exists() and not any((tmp_path / "root").iterdir())


def test_keys_and_delete_prefix_match_whole_components(tmp_path: Path) -> None:
    s = ArrayStore(tmp_path)
    for k in ["demo/d1/o1", "demo/d1/o2", "demo/d10/o1", "task/t/primitive-x"]:
        s.put(k, np.zeros(2), {})
    assert s.keys("demo/d1") == ["demo/d1/o1", "demo/d1/o2"]
    assert s.keys() == sorted(["demo/d1/o1", "demo/d1/o2", "demo/d10/o1", "task/t/primitive-x"])
    assert s.delete_prefix("demo/d1") == 2
    assert s.keys("demo") == ["demo/d10/o1"]
    assert not (tmp_path / "demo" / "d1").exists()
    with pytest.raises(ArrayKeyError):
        s.delete_prefix("")


@pytest.mark.slow
def test_killed_writer_leaves_old_or_new(tmp_path: Path) -> None:
    """SIGKILL a process that keeps replacing one big array: the file is always one complete version."""
    s = ArrayStore(tmp_path)
    s.put("demo/d1/o1", np.full(1_000_000, 0.0), {"version": 0})
    code = textwrap.dedent(f"""
        import numpy as np, sys
        sys.path.insert(0, {str(ROOT)!r})
        from ontology.arrays import ArrayStore
        s = ArrayStore({str(tmp_path)!r})
        print("ready", flush=True)
        v = 1
        while True:
            s.put("demo/d1/o1", np.full(1_000_000, float(v)), {{"version": v}})
            v += 1
    """)
    p = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE)
    assert p.stdout is not None and p.stdout.readline().strip() == b"ready"
    import time

    time.sleep(1.0)
    os.kill(p.pid, signal.SIGKILL)
    p.wait()
    arr, meta = ArrayStore(tmp_path).get("demo/d1/o1")
    assert arr.shape == (1_000_000,)
    assert np.all(arr == float(meta["version"]))


def test_put_many_writes_each_and_skips_what_is_unchanged(tmp_path: Path) -> None:
    store = ArrayStore(tmp_path)
    items = [(f"task/t/p{k}", np.full((2, 3), float(k)), {"k": k}) for k in range(3)]
    store.put_many(items)
    for key, arr, meta in items:
        got, got_meta = store.get(key)
        assert np.array_equal(got, arr) and got_meta["k"] == meta["k"]
    path = store._path("task/t/p1")
    inode = path.stat().st_ino
    store.put_many([("task/t/p1", np.full((2, 3), 1.0), {"k": 1}), ("task/t/p2", np.zeros((2, 3)), {"k": 2})])
    assert path.stat().st_ino == inode  # the same value: the file was not replaced
    assert np.array_equal(store.get("task/t/p2")[0], np.zeros((2, 3)))


def test_a_group_is_one_file_whose_keys_read_list_and_delete_like_the_others(tmp_path: Path) -> None:
    store = ArrayStore(tmp_path)
    items = [("task/t/p1/trajectory", np.full((2, 3), 1.0), {"k": 1}),
             ("task/t/p2/trajectory", np.full((2, 3), 2.0), {"k": 2}),
             ("task/t/p10/trajectory", np.full((2, 3), 3.0), {"k": 3})]
    store.put_group("task/t", items)
    assert [p.name for p in tmp_path.rglob("*.npz")] == ["t#group.npz"]
    for key, arr, meta in items:
        got, got_meta = store.get(key)
        assert np.array_equal(got, arr) and got_meta == meta and store.has(key)
    assert store.keys() == store.keys("task") == store.keys("task/t") == sorted(k for k, _, _ in items)
    assert store.keys("task/t/p1") == ["task/t/p1/trajectory"]  # whole components, through the group
    assert not store.has("task/t/p3/trajectory") and store.keys("task/t/p3") == []
    with pytest.raises(KeyError):
        store.get("task/t/p3/trajectory")
    assert store.delete("task/t/p2/trajectory") and not store.has("task/t/p2/trajectory")
    assert store.keys("task/t") == ["task/t/p1/trajectory", "task/t/p10/trajectory"]
    assert store.delete_prefix("task/t/p1") == 1 and store.keys("task") == ["task/t/p10/trajectory"]
    assert store.delete_prefix("task") == 1 and store.keys() == [] and not list(tmp_path.rglob("*.npz"))


def test_a_group_replaces_what_its_prefix_held_and_an_unchanged_group_is_not_rewritten(tmp_path: Path) -> None:
    store = ArrayStore(tmp_path)
    store.put_many([("demo/d1/h/o1", np.zeros(2), {}), ("demo/d1/h/o2", np.zeros(2), {}), ("demo/d10/h/o1", np.zeros(2), {})])
    items = [("demo/d1/h/o1", np.ones(2), {"v": 2}), ("demo/d1/h/o3", np.ones(3), {"v": 3})]
    store.put_group("demo/d1/h", items)
    assert store.keys("demo/d1") == ["demo/d1/h/o1", "demo/d1/h/o3"]  # o2 went with the single files
    assert store.get("demo/d1/h/o1")[1] == {"v": 2} and store.keys("demo/d10") == ["demo/d10/h/o1"]
    path = tmp_path / "demo" / "d1" / "h#group.npz"
    inode = path.stat().st_ino
    store.put_group("demo/d1/h", items)
    assert path.stat().st_ino == inode
    with pytest.raises(ArrayKeyError):
        store.put_group("demo/d1/h", [("demo/d1/hx/o1", np.zeros(1), {})])
    with pytest.raises(ArrayKeyError):
        store.put_group("demo/d1/h", [("demo/d1/h", np.zeros(1), {})])
    assert store.keys("demo/d1") == ["demo/d1/h/o1", "demo/d1/h/o3"]


def test_delete_many_rewrites_each_group_once_and_counts_what_was_there(tmp_path: Path) -> None:
    store = ArrayStore(tmp_path)
    store.put_group("task/t", [(f"task/t/p{k}/trajectory", np.full(2, float(k)), {"k": k}) for k in range(4)])
    store.put("task/u/p0/trajectory", np.zeros(2), {})
    gone = ["task/t/p1/trajectory", "task/t/p3/trajectory", "task/u/p0/trajectory", "task/t/nope/trajectory"]
    assert store.delete_many(gone) == 3
    assert store.keys("task") == ["task/t/p0/trajectory", "task/t/p2/trajectory"]
    assert store.get("task/t/p2/trajectory")[1] == {"k": 2}


def test_a_staged_group_is_read_only_once_promoted_and_a_discarded_one_never(tmp_path: Path) -> None:
    store = ArrayStore(tmp_path)
    old = [("task/t/p/trajectory", np.zeros(2), {"v": 0})]
    store.put_group("task/t", old)
    store.put_group("task/t", [("task/t/p/trajectory", np.ones(2), {"v": 1})], staged=True)
    assert store.get("task/t/p/trajectory")[1] == {"v": 0} and store.keys() == ["task/t/p/trajectory"]
    store.discard_group("task/t")
    assert not store.promote_group("task/t") and store.get("task/t/p/trajectory")[1] == {"v": 0}
    store.put_group("task/t", [("task/t/p/trajectory", np.ones(2), {"v": 1})], staged=True)
    assert store.promote_group("task/t") and store.get("task/t/p/trajectory")[1] == {"v": 1}
    store.put_group("task/t", [("task/t/p/trajectory", np.full(2, 2.0), {"v": 2})], staged=True)
    store.put_group("task/t", [("task/t/p/trajectory", np.ones(2), {"v": 1})], staged=True)  # = the current one
    assert not store.promote_group("task/t")  # the older staged content went: it is never promoted
    assert store.get("task/t/p/trajectory")[1] == {"v": 1}
    assert [p.name for p in tmp_path.rglob("*") if p.is_file()] == ["t#group.npz"]
