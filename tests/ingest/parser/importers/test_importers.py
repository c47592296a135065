"""The importers on their fixtures: the real KTH OptiTrack recording, and C3D, ROS 1 / ROS 2 bags and
MediaPipe keypoints written by each format's own library from one simulated demonstration
(tests/data/importers/make_fixtures.py), read back and compared with it; mapping errors name the
missing stream; ``taskkb convert`` writes tracks/1 or exits 2 and writes nothing."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import numpy as np
import pytest
from testdata import DATA, KTH_SAMPLE

from app.cli import main
from ingest.formats import FormatError, Tracks, parse_document, parse_file
from ingest.parser.importers import MAPS, convert
from ingest.parser.importers.kth import load_kth
from ingest.parser.importers.mapping import load_mapping
from ingest.parser.metrics import evaluate
from ingest.parser.segmentation import segment

FIXTURES = DATA / "importers"
CASES = [("c3d", "sim.c3d", "sim_c3d.yaml"), ("rosbag", "sim_ros2", "sim_rosbag.yaml"),
         ("rosbag", "sim.bag", "sim_rosbag.yaml"), ("keypoints", "sim_mediapipe.json", "sim_keypoints.yaml")]


@pytest.fixture(scope="module")
def source() -> Tracks:
    spec = importlib.util.spec_from_file_location("make_fixtures", FIXTURES / "make_fixtures.py")
    assert spec and spec.loader
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    doc = parse_document(mod.source())
    assert isinstance(doc, Tracks)
    return doc


def test_optitrack_importer_is_the_kth_adapter() -> None:
    a = convert("optitrack", [KTH_SAMPLE], MAPS / "kth_handover.yaml")
    b = load_kth(KTH_SAMPLE)
    assert a.demo_id == "kth-handover-sample" and a.fps == 120.0 and set(a.agents) == {"giver", "taker"}
    assert np.array_equal(a.arrays.time, b.arrays.time)
    for h in b.hands:
        assert np.allclose(a.arrays.hands[h], b.arrays.hands[h], equal_nan=True)
    assert np.allclose(a.arrays.objects["baton"], b.arrays.objects["baton"])


@pytest.mark.parametrize("fmt,path,mapping", CASES, ids=[c[1] for c in CASES])
def test_fixture_reads_back_as_the_demonstration_it_was_written_from(source: Tracks, fmt: str, path: str,
                                                                    mapping: str) -> None:
    got = convert(fmt, [FIXTURES / path], FIXTURES / mapping)
    t = got.arrays.time
    assert got.length_unit == "m" and abs(t[-1] - source.arrays.time[-1]) < 0.05
    for hid in source.hands:  # the wrist, interpolated from the source at the converted frames
        want = np.stack([np.interp(t, source.arrays.time, source.arrays.hands[hid][:, 0, j]) for j in range(3)], axis=1)
        ok = np.isfinite(got.arrays.hands[hid][:, 0]).all(axis=1) & np.isfinite(want).all(axis=1)
        assert ok.mean() > 0.8, (fmt, hid, ok.mean())
        err = np.linalg.norm(got.arrays.hands[hid][ok, 0] - want[ok], axis=1)
        assert np.median(err) < 0.002, (fmt, hid, np.median(err))
    leg = np.stack([np.interp(t, source.arrays.time, source.arrays.objects["table_leg1"][:, 0, j]) for j in range(3)], 1)
    assert np.median(np.linalg.norm(got.arrays.objects["table_leg1"][:, 0] - leg, axis=1)) < 0.005
    # The parser finds the same actions in it as in the demonstration it came from.
    r = evaluate(segment(got), segment(source), t)
    assert r.accuracy >= 0.95, (fmt, r.accuracy, r.confusion)
    hands = {s.agent for s in segment(got).segments if s.motion == "handover"}
    assert hands == {"h1", "h2"}


def test_a_missing_stream_is_named_with_what_the_recording_has() -> None:
    m = load_mapping(FIXTURES / "sim_rosbag.yaml")
    bad = m.model_copy(update={"hands": {**m.hands, "h1.left": m.hands["h1.left"].model_copy(update={"source": "/h1/lft"})}})
    with pytest.raises(FormatError) as err:
        convert("rosbag", [FIXTURES / "sim_ros2"], bad)
    assert err.value.where == "hands.h1.left.source"
    assert "'/h1/lft'" in err.value.reason and "/h1/left" in err.value.reason
    m = load_mapping(FIXTURES / "sim_c3d.yaml")
    top = m.objects["table_top"].model_copy(update={"markers": ["table_top.0", "table_top.1", "table_top.2", "top.3"]})
    with pytest.raises(FormatError) as err:
        convert("c3d", [FIXTURES / "sim.c3d"], m.model_copy(update={"objects": {**m.objects, "table_top": top}}))
    assert err.value.where == "objects.table_top.markers" and "'top.3'" in err.value.reason


def test_mapping_file_errors(tmp_path: Path) -> None:
    p = tmp_path / "m.yaml"
    p.write_text("format: mapping/1\ndemo_id: d\ntask: t\nagents: {a: {role: main}}\nhands: {a.right: {agent: a, side: right}}\n"
                 "objects: {o: {type: o, role: part, shape: segment, markers: [x]}}\n")
    with pytest.raises(FormatError) as err:
        load_mapping(p)
    assert err.value.where.startswith("hands.a.right") and "source" in err.value.reason
    with pytest.raises(FormatError) as err:
        convert("vhs", [p], p)
    assert err.value.where == "from"


def test_convert_command_writes_tracks_or_exits_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "kth.tracks.json"
    assert main(["convert", "--from", "optitrack", str(KTH_SAMPLE), "--map", str(MAPS / "kth_handover.yaml"),
                 "-o", str(out)]) == 0
    doc = parse_file(str(out))
    assert isinstance(doc, Tracks) and doc.demo_id == "kth-handover-sample"
    assert main(["segment", str(out)]) == 0
    segs = json.loads(capsys.readouterr().out)
    assert {s["hand"] for s in segs["segments"] if s["motion"] == "handover"} == {"giver.right", "taker.right"}
    assert segs["parser"]["contact"]["giver.right"]["source"] == "own"
    bad = tmp_path / "bad.yaml"
    bad.write_text((MAPS / "kth_handover.yaml").read_text().replace("source: giver_RHand", "source: giver_RightHand"))
    again = tmp_path / "again.tracks.json"
    assert main(["convert", "--from", "optitrack", str(KTH_SAMPLE), "--map", str(bad), "-o", str(again)]) == 2
    err = capsys.readouterr().err
    assert "giver_RightHand" in err and "giver_RHand" in err and not again.exists()


def test_segment_settings_from_file_and_set(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "kth.tracks.json"
    out.write_text(load_kth(KTH_SAMPLE).model_dump_json())
    cfg = tmp_path / "parser.json"
    cfg.write_text(json.dumps({"calibrate_contact": False, "min_duration": 0.3}))
    assert main(["segment", str(out), "--config", str(cfg), "--set", "inhand_distance=0.06"]) == 0
    rec = json.loads(capsys.readouterr().out)["parser"]
    assert rec["settings"]["calibrate_contact"] is False and rec["settings"]["min_duration"] == 0.3
    assert rec["settings"]["inhand_distance"] == 0.06 and rec["contact"] == {}
    for bad in (["--set", "inhand_distance"], ["--set", "speed=1"], ["--set", "max_gap=-1"], ["--config", str(tmp_path)]):
        assert main(["segment", str(out), *bad]) == 2
        assert "taskkb segment" in capsys.readouterr().err
