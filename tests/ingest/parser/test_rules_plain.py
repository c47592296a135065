"""The default rule table as the parser reads it without pydantic (``default_table``) is the table
the pydantic model validates from the same file (``load_rules``), and both go through the same row
checks (``check_table``)."""

from __future__ import annotations

import re

import pytest
from pydantic import ValidationError

from ingest.parser.rules import PlainRule, RuleTable, check_table, default_table, load_rules
from ingest.parser.segmentation import parser_record
from ingest.parser.state_variables import ParserConfig

FIELDS = ("motion", "handmoving", "inhand", "hand2hand", "target")


def test_the_default_table_is_the_models() -> None:
    plain, model = default_table(), load_rules()
    assert (plain.format, plain.name, plain.description, plain.roles, plain.variables) == \
        (model.format, model.name, model.description, model.roles, model.variables)
    assert plain.motions == model.motions
    assert len(plain.rules) == len(model.rules)
    for a, b in zip(plain.rules, model.rules, strict=True):
        assert [getattr(a, f) for f in FIELDS] == [getattr(b, f) for f in FIELDS]
        assert a.model_extra == (b.model_extra or {})
    assert plain.model_dump() == model.model_dump(mode="json")
    config = ParserConfig()
    assert parser_record(config, config, plain, {}) == parser_record(config, config, model, {})


@pytest.mark.parametrize(("change", "message"), [
    ({"variables": ["speedy"]}, "unknown state variable 'speedy'"),
    ({"rules": [{"motion": "idle", "inhand": "q"}]}, "rules[0].inhand: expected none, any, '-' or a role letter"),
    ({"rules": [{"motion": "idle", "target": "q"}]}, "rules[0].target: 'q' is not a role letter"),
    ({"rules": [{"motion": "idle", "moving(l)": 3}]}, "rules[0].moving(l): expected true, false or '-'"),
    ({"rules": [{"motion": "idle", "intouch(l,q)": True}]}, "rules[0]: 'intouch(l,q)' is not one of the table's"),
])
def test_the_row_checks_are_the_models(change: dict, message: str) -> None:
    data = {**load_rules().model_dump(mode="json"), **change}
    with pytest.raises(ValidationError, match=re.escape(message)):
        RuleTable.model_validate(data)
    rows = [PlainRule(**{k: v for k, v in r.items() if k in FIELDS}, model_extra={k: v for k, v in r.items()
                                                                                 if k not in FIELDS})
            for r in data["rules"]]
    with pytest.raises(ValueError, match=re.escape(message)):
        check_table(data["roles"], data["variables"], rows)
