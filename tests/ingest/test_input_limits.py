"""json_depth: the nesting depth of any JSON document, brackets and escapes inside strings ignored."""

from __future__ import annotations

import json

from hypothesis import given, settings
from hypothesis import strategies as st

from ingest.input_limits import json_depth

TRICKY = st.sampled_from(['"', "\\", "[", "]", "{", "}", '\\"', "\\\\", "\\[", "x", "é", "\n"])
STRINGS = st.lists(TRICKY, max_size=6).map("".join)
VALUES = st.recursive(st.none() | st.booleans() | st.integers() | st.floats(allow_nan=False) | STRINGS,
                      lambda inner: st.lists(inner, max_size=4) | st.dictionaries(STRINGS, inner, max_size=4),
                      max_leaves=30)


def _depth(x: object) -> int:
    if isinstance(x, list):
        return 1 + max((_depth(v) for v in x), default=0)
    if isinstance(x, dict):
        return 1 + max((_depth(v) for v in x.values()), default=0)
    return 0


@settings(max_examples=300, deadline=None)
@given(VALUES, st.booleans())
def test_depth_of_any_document(x: object, ascii_only: bool) -> None:
    assert json_depth(json.dumps(x, ensure_ascii=ascii_only).encode()) == _depth(x)


def test_a_deep_document_costs_one_pass() -> None:
    assert json_depth(b"[" * 1_000_000) == 1_000_000
    assert json_depth(b'{"a": "' + b"[" * 1000 + b'"}') == 1
