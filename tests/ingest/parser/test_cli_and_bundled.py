"""The parser's CLI commands, the timeline, and the bundled demonstrations."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from testdata import BUNDLED

from app.cli import main
from ingest.export.timeline import hand_rows, timeline_png, timeline_svg
from ingest.formats import Segments, parse_document, parse_file
from ingest.parser.segmentation import segment
from ingest.parser.simulate import simulate


def test_segment_prints_segments_json(example_pairs: list[tuple[Path, Path]], capsys: pytest.CaptureFixture[str]) -> None:
    tracks = str(example_pairs[0][0])
    for extra in ([], ["--online"]):
        assert main(["segment", tracks, *extra]) == 0
        out = parse_document(json.loads(capsys.readouterr().out))
        assert isinstance(out, Segments) and out.demo_id == "lack-example-101-00"


def test_segment_bad_input_exits_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    for content in (b"", b"{not json", json.dumps({"format": "tracks/1"}).encode()):
        p = tmp_path / "bad.json"
        p.write_bytes(content)
        assert main(["segment", str(p)]) == 2
        err = capsys.readouterr().err
        assert "taskkb segment" in err and len(err.strip()) > 20
    assert main(["segment", str(tmp_path / "missing.json")]) == 2


def test_simulate_evaluate_timeline(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["simulate", str(tmp_path), "--count", "2", "--seed", "4", "--legs", "4", "--noise", "2"]) == 0
    tracks = sorted(tmp_path.glob("*.tracks.json"))
    truths = sorted(tmp_path.glob("*.truth.json"))
    assert [p.name for p in tracks] == ["lack-sim-04.tracks.json", "lack-sim-05.tracks.json"]
    capsys.readouterr()
    assert main(["evaluate", str(tracks[1]), *map(str, truths)]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["demo_id"] == "lack-sim-05" and report["accuracy"] > 0.9
    assert set(report["f1"]) == {"F1@10", "F1@25", "F1@50"} and "screw" in report["confusion"]
    svg, png = tmp_path / "t.svg", tmp_path / "t.png"
    assert main(["timeline", str(tracks[0]), "--truth", str(truths[0]), "-o", str(svg)]) == 0
    assert main(["timeline", str(tracks[0]), "-o", str(png)]) == 0
    assert svg.read_text().lstrip().startswith("<?xml") and png.read_bytes()[:4] == b"\x89PNG"
    assert main(["timeline", str(tracks[0]), "-o", str(tmp_path / "t.gif")]) == 2
    assert main(["simulate", str(tmp_path), "--count", "0"]) == 2


def test_timeline_has_a_row_per_hand_and_truth(example_pairs: list[tuple[Path, Path]]) -> None:
    tr, truth = parse_file(str(example_pairs[0][0])), parse_file(str(example_pairs[0][1]))
    pred = segment(tr)
    svg = timeline_svg(pred, truth)
    rows = hand_rows(pred, truth)
    acting = {s.hand for d in (pred, truth) for s in d.segments if s.motion != "idle"}
    assert [h for h, _ in rows] and {h for h, _ in rows} == acting  # hands idle throughout get no row
    first = next(s.agent for s in truth.segments + pred.segments if s.hand == rows[0][0])
    assert truth.agents[first].role == "main"  # the main operator's hands come first
    for hand, label in rows:
        assert label.split()[0] in ("main", "assistant") and hand.split(".")[-1] in label
        assert f"{label} truth" in svg and f"{label} pred" in svg
    assert timeline_png(pred)[:4] == b"\x89PNG"


def test_bundled_demonstrations_are_reproducible() -> None:
    tracks = sorted(BUNDLED.glob("lack-sim-*.tracks.json"))
    assert len(tracks) == 4
    assert sum(p.stat().st_size for p in BUNDLED.iterdir()) < 4 * 1024 * 1024
    orders = set()
    for k, p in enumerate(tracks):
        truth = json.loads(p.with_name(p.name.replace(".tracks.", ".truth.")).read_text())
        orders.add(tuple(truth["leg_order"]))
        parse_document(truth)
        if k == 0:  # the documented command regenerates the same content
            order = [0, 1]
            doc, tr_truth = simulate(1, legs=2, noise_mm=3.0, demo_id="lack-sim-01", leg_order=order)
            assert json.loads(p.read_text()) == json.loads(json.dumps(doc)) and truth == json.loads(json.dumps(tr_truth))
    assert orders == {("table_leg1", "table_leg2"), ("table_leg2", "table_leg1")}
