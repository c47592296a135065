"""The pydantic models of ``rules/1`` (:class:`Rule`, :class:`RuleTable`): the format's source of
truth for a table a user gives (``--rules``, ``PUT /tasks/{task}/parser``) and its error messages.

Their own module so that the parser does not build them (nor import pydantic) to segment with the
default table (:func:`ingest.parser.rules.default_table`); ``ingest.parser.rules.Rule`` and
``ingest.parser.rules.RuleTable`` are these classes, imported on first use.
"""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

from ingest.parser.rules import Tri, check_table

__all__ = ["Rule", "RuleTable"]


class Rule(BaseModel):
    """One row of a rule table: the values of the state variables under which a frame is ``motion``.

    Attributes
    ----------
    motion : str
        The motion the row gives (several rows may give the same motion).
    handmoving, hand2hand : bool or "-"
        Required value of the Table I variable; ``"-"`` (the default) does not matter.
    inhand : str
        ``"none"`` (no object held), ``"any"``, a role letter of the table (the held object has that
        role), or ``"-"`` (the default, does not matter).
    target : str, optional
        A role letter: the touched object of that role that the segment reports (a screw's base).

    Any other field is a column of the table (``intouch(l,X)``, ``moving(l)``) with value ``true``,
    ``false`` or ``"-"``; :class:`RuleTable` checks them against its ``variables``.

    Examples
    --------
    >>> r = Rule.model_validate({"motion": "move", "handmoving": True, "inhand": "l", "intouch(l,b)": False})
    >>> r.handmoving, r.hand2hand, r.model_extra
    (True, '-', {'intouch(l,b)': False})
    """

    model_config = ConfigDict(extra="allow")

    motion: str = Field(min_length=1, pattern=r"^[A-Za-z0-9_]+$")
    handmoving: Tri = "-"
    inhand: str = "-"
    hand2hand: Tri = "-"
    target: str | None = None


class RuleTable(BaseModel):
    """``rules/1``: the rows of Table II (or another task's table), validated.

    Attributes
    ----------
    format : "rules/1"
    name : str
    description : str
    roles : dict of str to {"part", "base", "support"}
        Role letters (the paper's l, b, f) and the object roles they stand for.
    variables : list of str
        The table's columns: ``handmoving``, ``inhand``, ``hand2hand``, ``moving(l)`` and
        ``intouch(l,X)`` with X a role letter.
    rules : list of Rule
        The rows, tried in order; the first match wins.

    Raises
    ------
    pydantic.ValidationError
        On an unknown variable, a row column not in ``variables``, a value other than true, false
        or ``"-"``, or an ``inhand`` / ``target`` that is not a role letter.

    Notes
    -----
    Paper III.A, the action classification rules (Table II in this project; the LACK table is
    ``tables/lack.json``).

    Examples
    --------
    >>> t = RuleTable.model_validate({"name": "reach", "roles": {"l": "part"}, "variables": ["handmoving", "inhand"],
    ...                               "rules": [{"motion": "reach", "handmoving": True, "inhand": "none"},
    ...                                         {"motion": "idle"}]})
    >>> t.motions
    ['reach', 'idle']
    >>> from pydantic import ValidationError
    >>> try:  # no role b
    ...     RuleTable.model_validate({"name": "x", "roles": {"l": "part"}, "variables": ["intouch(l,b)"],
    ...                               "rules": [{"motion": "idle"}]})
    ... except ValidationError as exc:
    ...     print(exc.errors()[0]["msg"])
    Value error, unknown state variable 'intouch(l,b)'; use handmoving, inhand, hand2hand, moving(l), intouch(l,X) with X in roles
    """

    model_config = ConfigDict(extra="forbid")

    format: Literal["rules/1"] = "rules/1"
    name: str = Field(min_length=1)
    description: str = ""
    roles: dict[str, Literal["part", "base", "support"]]
    variables: list[str]
    rules: list[Rule] = Field(min_length=1)

    @model_validator(mode="after")
    def _check(self) -> RuleTable:
        check_table(self.roles, self.variables, self.rules)
        return self

    @property
    def motions(self) -> list[str]:
        """Distinct motions in row order."""
        return list(dict.fromkeys(r.motion for r in self.rules))
