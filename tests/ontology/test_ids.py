"""One rule for client-given names: ``ontology.ids.is_id`` (array-store keys, Graph Store paths), the
input schema's ``Id`` (pydantic) and the msgspec reader of tracks/1 agree on every value."""

from __future__ import annotations

import msgspec
import pytest
from pydantic import TypeAdapter, ValidationError

from ingest.formats import Id
from ingest.track_arrays import _Id
from ontology.ids import check_id, is_id

VALUES = ["lack-sim-01", "table_leg1", "kth:p1.take2", "a.b", "x" * 80, "x" * 81, "", ".", "..", "-", "a..b",
          "a.", "abc\n", "\nabc", "a\nb", "abc\r", "a b", "a/b", "é", "abc\t"]


def _pydantic(value: str) -> bool:
    try:
        TypeAdapter(Id).validate_python(value)
    except ValidationError:
        return False
    return True


def _msgspec(value: str) -> bool:
    try:
        msgspec.json.decode(msgspec.json.encode(value), type=_Id)
    except msgspec.ValidationError:
        return False
    return True


@pytest.mark.parametrize("value", VALUES, ids=repr)
def test_the_three_checks_of_a_name_agree(value: str) -> None:
    assert is_id(value) == _pydantic(value) == _msgspec(value)


def test_a_trailing_newline_is_not_a_name() -> None:
    """Python's ``$`` matches before a final newline: ``"abc\\n"`` passed ``is_id`` (a file name with
    a newline in the array store) while the schema refused it."""
    assert not is_id("abc\n")
    with pytest.raises(ValueError, match="not a valid name"):
        check_id("abc\n", "task")
