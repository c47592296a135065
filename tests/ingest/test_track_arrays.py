"""The msgspec reader of tracks/1 (``ingest.track_arrays``) against the pydantic model
(``ingest.formats.Tracks``), the format's source of truth: on every fixture it reads the same
document (fields and arrays, bit for bit); on broken and unusual documents it either reads what the
model reads or hands over (None), never accepting what the model refuses; and ``segment_json``
writes the bytes the model's encoder writes."""

from __future__ import annotations

import copy
import json
import random
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from testdata import BUNDLED, EXAMPLES, KTH_SAMPLE

from app.commands.segment import encode
from ingest.formats import FormatError, Tracks, parse_bytes
from ingest.input_limits import InputLimits
from ingest.parser.importers.kth import load_kth
from ingest.parser.rules import load_rules
from ingest.parser.segmentation import segment, segment_json
from ingest.parser.state_variables import ParserConfig
from ingest.track_arrays import PlainTracks, decode_tracks


def _fixtures() -> list[tuple[str, bytes]]:
    files = sorted(EXAMPLES.glob("*.tracks.json")) + sorted(BUNDLED.glob("*.tracks.json"))
    out = [(p.name, p.read_bytes()) for p in files]
    kth = load_kth(KTH_SAMPLE)
    out.append(("kth", kth.model_dump_json(exclude_none=True).encode()))
    return out


FIXTURES = _fixtures()


def _same(plain: PlainTracks, model: Tracks) -> None:
    """Every field the parser reads, equal; every array equal bit for bit (NaN where NaN)."""
    assert (plain.demo_id, plain.task, plain.fps, plain.source) == (model.demo_id, model.task, model.fps, model.source)
    assert {k: (a.role, a.kind) for k, a in plain.agents.items()} == {k: (a.role, a.kind) for k, a in model.agents.items()}
    assert list(plain.hands) == list(model.hands) and list(plain.objects) == list(model.objects)
    for k, h in model.hands.items():
        p = plain.hands[k]
        assert (p.agent, p.side, p.keypoints) == (h.agent, h.side, h.keypoints)
        assert np.array_equal(p.positions, h.positions, equal_nan=True)
    for k, o in model.objects.items():
        p = plain.objects[k]
        assert (p.type, p.role, p.shape, p.static) == (o.type, o.role, o.shape, o.static)
        assert np.array_equal(p.positions, np.asarray(o.positions, dtype=float))
    a, b = plain.arrays, model.arrays
    assert a.time.dtype == b.time.dtype and np.array_equal(a.time, b.time)
    for group in ("hands", "objects"):
        left, right = getattr(a, group), getattr(b, group)
        assert list(left) == list(right)
        for k in right:
            assert left[k].dtype == right[k].dtype and left[k].shape == right[k].shape
            assert np.array_equal(left[k], right[k], equal_nan=True)
    assert a.keypoints == b.keypoints


@pytest.mark.parametrize(("name", "data"), FIXTURES, ids=[n for n, _ in FIXTURES])
def test_every_fixture_reads_as_the_model_reads_it(name: str, data: bytes) -> None:
    plain = decode_tracks(data)
    assert plain is not None, f"{name}: a valid recording must be read here, not handed over"
    model = parse_bytes(data)
    assert isinstance(model, Tracks)
    _same(plain, model)


def _small(frames: int = 90) -> dict[str, Any]:
    """The first example recording, cut to its first ``frames`` frames."""
    doc = json.loads((EXAMPLES / "lack-example-101-00.tracks.json").read_text())
    doc["time"] = doc["time"][:frames]
    for group in ("hands", "objects"):
        for entry in doc[group].values():
            if not entry.get("static"):
                entry["positions"] = entry["positions"][:frames]
    return doc


def _variant(change: Any) -> bytes:
    doc = _small()
    change(doc)
    return json.dumps(doc).encode()


def _set(path: str, value: Any) -> Any:
    def change(doc: dict[str, Any]) -> None:
        *head, last = path.split("/")
        node: Any = doc
        for key in head:
            node = node[int(key)] if isinstance(node, list) else node[key]
        if isinstance(node, list):
            node[int(last)] = value
        else:
            node[last] = value
    return change


def _first(group: str) -> str:
    return next(iter(_small()[group]))


HAND, OBJECT = _first("hands"), _first("objects")
VARIANTS = {
    "unknown field": _set("parser", {}),
    "fps as a string": _set("fps", "30"),
    "fps zero": _set("fps", 0),
    "fps too high": _set("fps", 20000),
    "fps true": _set("fps", True),
    "demo_id with a final newline": _set("demo_id", "lack\n"),
    "demo_id ..": _set("demo_id", ".."),
    "demo_id too long": _set("demo_id", "x" * 81),
    "task empty": _set("task", ""),
    "no agents": _set("agents", {}),
    "role unknown": lambda d: d["agents"][next(iter(d["agents"]))].update(role="boss"),
    "kind unknown": lambda d: d["agents"][next(iter(d["agents"]))].update(kind="cyborg"),
    "agent field unknown": lambda d: d["agents"][next(iter(d["agents"]))].update(age=3),
    "hand of an unknown agent": _set(f"hands/{HAND}/agent", "nobody"),
    "side unknown": _set(f"hands/{HAND}/side", "middle"),
    "no keypoints": _set(f"hands/{HAND}/keypoints", []),
    "empty keypoint name": _set(f"hands/{HAND}/keypoints/0", ""),
    "a frame lost": _set(f"hands/{HAND}/positions/3", None),
    "a keypoint lost": _set(f"hands/{HAND}/positions/3/0", None),
    "a coordinate lost": _set(f"hands/{HAND}/positions/3/0/1", None),
    "a coordinate as a string": _set(f"hands/{HAND}/positions/3/0/1", "0.5"),
    "a coordinate true": _set(f"hands/{HAND}/positions/3/0/1", True),
    "a ragged frame": _set(f"hands/{HAND}/positions/3", [[0.0, 0.0]]),
    "a frame too deep": _set(f"hands/{HAND}/positions/3/0/1", [0.0]),
    "a frame short": lambda d: d["hands"][HAND]["positions"].pop(),
    "positions missing": lambda d: d["hands"][HAND].pop("positions"),
    "positions null": _set(f"hands/{HAND}/positions", None),
    "time decreasing": _set("time/2", -1.0),
    "time with a null": _set("time/2", None),
    "time of one frame": _set("time", [0.0]),
    "time as a string": _set("time/2", "0.1"),
    "object shape unknown": _set(f"objects/{OBJECT}/shape", "ball"),
    "object role unknown": _set(f"objects/{OBJECT}/role", "tool"),
    "object static as a string": _set(f"objects/{OBJECT}/static", "yes"),
    "object static as 1": _set(f"objects/{OBJECT}/static", 1),
    "object static, positions per frame": _set(f"objects/{OBJECT}/static", True),
    "object position null": _set(f"objects/{OBJECT}/positions/0", None),
    "object type with a space": _set(f"objects/{OBJECT}/type", "table leg"),
    "no objects": _set("objects", {}),
    "units that disagree": lambda d: d.update(units="mm", length_unit="cm"),
    "units that agree": lambda d: d.update(units="m", length_unit="m"),
    "the older units field": lambda d: d.update(units="m"),
    "units in centimetres": lambda d: (d.pop("units", None), d.update(length_unit="cm")),
    "units unknown": lambda d: (d.pop("units", None), d.update(length_unit="inch")),
    "metres read as millimetres": lambda d: (d.pop("units", None), d.update(length_unit="mm")),
    "the older units field in centimetres": lambda d: d.update(units="cm"),
    "time in milliseconds": lambda d: d.update(time_unit="ms"),
    "source of strings": lambda d: d.update(source={"importer": "x"}),
    "source with a number": lambda d: d.update(source={"importer": 1}),
    "source null": lambda d: d.update(source=None),
    "format unknown": _set("format", "tracks/2"),
}


@pytest.mark.parametrize("name", list(VARIANTS))
def test_a_variant_is_read_as_the_model_reads_it_or_handed_over(name: str) -> None:
    data = _variant(VARIANTS[name])
    try:
        model: Tracks | None = parse_bytes(data)  # type: ignore[assignment]
    except FormatError:
        model = None
    plain = decode_tracks(data)
    if model is None:
        assert plain is None, f"{name}: accepted here, refused by the model"
    elif plain is not None:
        _same(plain, model)


def test_random_changes_are_read_as_the_model_reads_them_or_handed_over() -> None:
    """300 documents with one value replaced by another JSON value (seeded): never accepted here
    when the model refuses them, and read as the model reads them when both accept them."""
    rng = random.Random(15)
    base = _small(12)
    values: list[Any] = [None, True, False, 0, -1, 1.5, 1e300, "", "x", "m", "main", [], [0.0, 0.0, 0.0], {}, {"a": 1}]
    accepted = refused = 0
    for _ in range(300):
        doc = copy.deepcopy(base)
        node: Any = doc
        path: list[Any] = []
        while isinstance(node, dict | list) and node and (not path or rng.random() < 0.75):
            key = rng.choice(list(node)) if isinstance(node, dict) else rng.randrange(len(node))
            path.append(key)
            parent, node = node, node[key]
        if not path:
            continue
        parent[path[-1]] = rng.choice(values)
        data = json.dumps(doc).encode()
        try:
            model = parse_bytes(data)
        except FormatError:
            model = None
        plain = decode_tracks(data)
        if model is None:
            refused += 1
            assert plain is None, f"{path}: accepted here, refused by the model"
        elif plain is not None:
            accepted += 1
            _same(plain, model)  # type: ignore[arg-type]
    assert accepted and refused  # both kinds were met


def test_over_the_caps_is_handed_over() -> None:
    data = (EXAMPLES / "lack-example-101-00.tracks.json").read_bytes()
    assert decode_tracks(data, InputLimits(frames=10)) is None
    assert decode_tracks(data, InputLimits(hands=1)) is None
    assert decode_tracks(data, InputLimits(objects=1)) is None
    with pytest.raises(FormatError, match="frames"):
        parse_bytes(data, caps=InputLimits(frames=10))


@pytest.mark.parametrize(("name", "data"), FIXTURES, ids=[n for n, _ in FIXTURES])
def test_segment_json_writes_the_models_bytes(name: str, data: bytes) -> None:
    model = parse_bytes(data)
    plain = decode_tracks(data)
    assert isinstance(model, Tracks) and plain is not None
    assert segment_json(plain) == encode(segment(model))


def test_segment_json_with_settings_and_a_rule_table() -> None:
    data = (EXAMPLES / "lack-example-101-01.tracks.json").read_bytes()
    plain, model = decode_tracks(data), parse_bytes(data)
    assert plain is not None and isinstance(model, Tracks)
    base = load_rules().model_dump()
    base["rules"] = [r for r in base["rules"] if r["motion"] != "handover"]
    table = type(load_rules()).model_validate(base)
    config = ParserConfig.from_dict({"min_duration": 1, "adapt_to_noise": "false"})
    assert segment_json(plain, config, table) == encode(segment(model, config, table))
    # a number msgspec writes otherwise than pydantic (1e+16): the model's encoder writes it
    big = ParserConfig.from_dict({"contact_max": 1e16})
    out = segment_json(plain, big)
    assert out == encode(segment(model, big)) and b'"contact_max": 1e+16' in out


def test_segment_json_refuses_what_the_model_refuses(tmp_path: Path) -> None:
    """Times before 0 make segments the model refuses (start >= 0): the same error either way."""
    doc = _small()
    doc["time"] = [t - 100.0 for t in doc["time"]]
    data = json.dumps(doc).encode()
    plain, model = decode_tracks(data), parse_bytes(data)
    assert plain is not None and isinstance(model, Tracks)
    with pytest.raises(ValueError) as ours:
        segment_json(plain)
    with pytest.raises(ValueError) as theirs:
        segment(model)
    assert str(ours.value) == str(theirs.value)
