"""The fast array decoder gives exactly the numbers of the standard decoder, or declines (None) so
that the slow path names the problem; and a tracks/1 upload decoded fast equals the same document
decoded by ``json.loads`` and validated."""

from __future__ import annotations

import json
import re

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from testdata import BUNDLED, EXAMPLES

from ingest.formats import FormatError, content_hash, decode_json, parse_bytes, parse_document
from ingest.input_limits import MAX_DEPTH
from ingest.numeric_json import nested_array

FLOATS = st.floats(allow_nan=False, allow_infinity=False, width=64)


def _reference(x: object, ndim: int) -> np.ndarray | None:
    """What nested_array must return for the decoded value x: the NaN-filled array, or None."""
    shape: list[int] = []

    def dims(v: object, d: int) -> bool:
        if v is None:
            return d > 0
        if d == ndim:
            return isinstance(v, float | int) and not isinstance(v, bool)
        if not isinstance(v, list) or not v:
            return False
        if len(shape) <= d:
            shape.append(len(v))
        return len(v) == shape[d] and all(dims(c, d + 1) for c in v)

    if not dims(x, 0) or x is None or len(shape) != ndim:
        return None

    def fill(v: object, d: int) -> object:
        if v is None:
            return np.full(shape[d:], np.nan).tolist() if d < ndim else np.nan
        return [fill(c, d + 1) for c in v] if d < ndim else float(v)  # type: ignore[union-attr]

    return np.array(fill(x, 0), dtype=float)


@st.composite
def arrays(draw: st.DrawFn) -> tuple[object, int]:
    ndim = draw(st.integers(1, 3))
    dims = draw(st.lists(st.integers(1, 4), min_size=ndim, max_size=ndim))

    def build(d: int) -> object:
        if d == ndim:
            return draw(st.one_of(FLOATS, st.integers(-10**6, 10**6), st.none()) if draw(st.booleans())
                        else FLOATS)
        if d > 0 and draw(st.integers(0, 9)) == 0:
            return None
        n = dims[d] if draw(st.integers(0, 9)) else draw(st.integers(0, 5))  # sometimes ragged
        return [build(d + 1) for _ in range(n)]

    x = build(0)
    if draw(st.integers(0, 9)) == 0:  # sometimes too deep or with a foreign value
        x = [x, draw(st.sampled_from([[[1.0]], "a", True, {"k": 1}]))]
    return x, ndim


@settings(max_examples=400, deadline=None)
@given(arrays(), st.sampled_from(["", " ", "\n  "]))
def test_fast_array_equals_the_standard_decoder_or_declines(case: tuple[object, int], space: str) -> None:
    x, ndim = case
    text = json.dumps(x, indent=len(space) or None) if space else json.dumps(x, separators=(",", ":"))
    got = nested_array(text.encode(), ndim)
    want = _reference(json.loads(text), ndim)
    if want is None:
        assert got is None
    else:
        assert got is not None and got.shape == want.shape
        assert np.array_equal(got, want, equal_nan=True)
        assert np.array_equal(np.signbit(got), np.signbit(want))  # -0.0 stays -0.0


@pytest.mark.parametrize("path", [BUNDLED / "lack-sim-01.tracks.json", *sorted(EXAMPLES.glob("*.tracks.json"))],
                         ids=lambda p: p.name)
def test_fast_tracks_upload_equals_the_standard_decoder(path) -> None:
    data = path.read_bytes()
    fast = parse_bytes(data)
    slow = parse_document(json.loads(data))
    assert isinstance(decode_json(data)["time"], np.ndarray)
    a, b = fast.arrays, slow.arrays
    assert np.array_equal(a.time, b.time)
    assert a.hands.keys() == b.hands.keys() and a.objects.keys() == b.objects.keys()
    for k in a.hands:
        assert np.array_equal(a.hands[k], b.hands[k], equal_nan=True)
    for k in a.objects:
        assert np.array_equal(a.objects[k], b.objects[k])
    assert content_hash(fast) == content_hash(slow)
    assert fast.model_dump(mode="json") == parse_document(fast.model_dump(mode="json")).model_dump(mode="json")


def test_a_bad_array_still_names_its_element() -> None:
    doc = json.loads((BUNDLED / "lack-sim-01.tracks.json").read_bytes())
    hand = next(iter(doc["hands"]))
    doc["hands"][hand]["positions"][5] = [[0.1, 0.2, "x"]] * len(doc["hands"][hand]["keypoints"])
    with pytest.raises(ValueError) as err:
        parse_bytes(json.dumps(doc).encode())
    assert f"hands.{hand}.positions[5]" in str(err.value)


@pytest.mark.parametrize("path", [*sorted(EXAMPLES.glob("*.truth.json")), *sorted(BUNDLED.glob("*.truth.json"))],
                         ids=lambda p: p.name)
def test_fast_segments_upload_equals_the_standard_decoder(path) -> None:
    data = path.read_bytes()
    assert parse_bytes(data) == parse_document(json.loads(data))


def _hand_json() -> tuple[dict, str]:
    doc = json.loads((BUNDLED / "lack-sim-01.tracks.json").read_bytes())
    return doc, next(iter(doc["hands"]))


def test_lost_frames_and_keypoints_are_nan_as_the_standard_decoder_says() -> None:
    doc, hand = _hand_json()
    pos = doc["hands"][hand]["positions"]
    k = len(doc["hands"][hand]["keypoints"])
    for i in (0, 1, 7, len(pos) - 1):  # whole frames lost, at both ends too
        pos[i] = None
    text = json.dumps(pos).encode()
    got = nested_array(text, 3)
    assert got is not None and got.shape == (len(pos), k, 3)
    assert np.array_equal(got, _reference(json.loads(text), 3), equal_nan=True)
    pos[3] = [None] * k  # keypoints lost one by one inside a frame
    pos[4][1] = None
    text = json.dumps(pos).encode()
    assert np.array_equal(nested_array(text, 3), _reference(json.loads(text), 3), equal_nan=True)


def _deep(levels: int) -> object:
    return json.loads("[" * levels + "]" * levels)


@pytest.mark.parametrize("where", ["top", "hand field", "positions", "past msgspec's recursion"])
def test_too_deep_anywhere_in_a_tracks_document_is_refused(where: str) -> None:
    doc, hand = _hand_json()
    if where == "top":
        doc["extra"] = _deep(40)
    elif where == "hand field":
        doc["hands"][hand]["keypoints"] = _deep(30)  # 3 levels down: 33 in all
    elif where == "positions":
        doc["hands"][hand]["positions"][2] = _deep(30)
    data = json.dumps(doc).encode()
    if where == "past msgspec's recursion":
        data = data[:-1] + b', "extra": ' + b"[" * 5000 + b"]" * 5000 + b"}"
    with pytest.raises(FormatError) as err:
        parse_bytes(data)
    assert "levels deep" in str(err.value)


def test_the_deepest_document_allowed_still_decodes() -> None:
    doc, hand = _hand_json()
    doc["hands"][hand]["extra"] = _deep(MAX_DEPTH - 3)  # 3 levels down: exactly the limit
    with pytest.raises(FormatError) as err:  # refused by the model (unknown field), not by depth
        parse_bytes(json.dumps(doc).encode())
    assert "levels deep" not in str(err.value) and "extra" in err.value.where


@pytest.mark.parametrize("field", ["fps", "time", "positions"])
def test_a_number_past_float_range_is_a_format_error(field: str) -> None:
    doc, hand = _hand_json()
    text = json.dumps(doc)
    if field == "fps":
        text = text.replace(f'"fps": {json.dumps(doc["fps"])}', '"fps": 1e400', 1)
    elif field == "time":
        text = text.replace('"time": [', '"time": [1e400, ', 1)
    else:
        text = re.sub(r'"positions": \[\[\[[-0-9.e]+', '"positions": [[[1e400', text, count=1)
    assert "1e400" in text
    with pytest.raises(FormatError):
        parse_bytes(text.encode())
