"""Action classification rules (Table II, paper section III.A) as data, and their evaluation.

A rule table (``rules/1`` JSON, default ``ingest/parser/tables/lack.json``) has one row per motion over the
state variables of Table I. Objects are referred to by role letter (``roles``: l = part, b = base,
f = support in the LACK table):

- ``handmoving``, ``hand2hand``: ``true`` / ``false`` / ``"-"`` (does not matter);
- ``inhand``: ``"none"``, ``"any"``, or a role letter (the held object has that role);
- ``intouch(l,X)``: the held object touches some object of role X (``true`` / ``false`` / ``"-"``);
- ``moving(l)`` (beyond the paper): the held object's centre moves faster than ``moving_speed``.

The object of the motion is the held object; ``target`` (a role letter) names the touched object of
that role that a segment also reports (a screw's base). Rows are tried in order and the first match
wins; a frame matching no row gets :data:`NO_MATCH`, and the segmenter keeps the previous action there.

Examples
--------
>>> table = load_rules()  # the LACK table
>>> table.roles
{'l': 'part', 'b': 'base', 'f': 'support'}
>>> table.motions
['idle', 'handover', 'grasp', 'move', 'screw', 'hold']
"""

from __future__ import annotations

import functools
import json
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal

import numpy as np

from ingest.format_error import FormatError
from ingest.parser.state_variables import Scene, StateVariables

if TYPE_CHECKING:
    from ingest.parser.rule_models import Rule, RuleTable

__all__ = ["DEFAULT_RULES", "NO_MATCH", "UNKNOWN", "Rule", "RuleTable", "PlainRule", "PlainRuleTable", "check_table",
           "default_table", "touch_pairs", "load_rules", "classify"]

#: The LACK table (Table II with a ``moving(l)`` column); ``tables/lack-paper.json`` is Table II as printed.
DEFAULT_RULES = Path(__file__).with_name("tables") / "lack.json"
#: Motion code of a frame that matches no row.
NO_MATCH = -1
#: Motion code of a frame where the hand is unknown (a dropout longer than ``max_gap``).
UNKNOWN = -2
_INTOUCH = re.compile(r"^intouch\(l,\s*([A-Za-z]\w*)\)$")

Tri = bool | Literal["-"]


def check_table(roles: dict[str, str], variables: list[str], rules: list) -> None:  # noqa: ANN001
    """ValueError unless the table's rows use only its variables, with true, false or ``"-"``, and
    its role letters (what :class:`RuleTable` checks after the field types).

    Parameters
    ----------
    roles : dict of str to str
        Role letter -> object role.
    variables : list of str
        The table's columns.
    rules : list of Rule or PlainRule
        The rows (``inhand``, ``target``, ``model_extra``: the other columns).

    Raises
    ------
    ValueError
        The first problem, naming the row (``rules[i]``).

    Notes
    -----
    O(R * V) for R rows of V columns.

    Examples
    --------
    >>> check_table({"l": "part"}, ["moving(l)"], [PlainRule("move", inhand="b")])
    Traceback (most recent call last):
    ...
    ValueError: rules[0].inhand: expected none, any, '-' or a role letter, got 'b'
    """
    for v in variables:
        m = _INTOUCH.match(v)
        if v not in ("handmoving", "inhand", "hand2hand", "moving(l)") and not (m and m.group(1) in roles):
            raise ValueError(f"unknown state variable {v!r}; use handmoving, inhand, hand2hand, moving(l), "
                             "intouch(l,X) with X in roles")
    for i, r in enumerate(rules):
        extra = r.model_extra or {}
        for key, val in extra.items():
            if key not in variables:
                raise ValueError(f"rules[{i}]: {key!r} is not one of the table's variables {variables}")
            if val not in (True, False, "-"):
                raise ValueError(f"rules[{i}].{key}: expected true, false or '-', got {val!r}")
        if r.inhand not in ("-", "none", "any", *roles):
            raise ValueError(f"rules[{i}].inhand: expected none, any, '-' or a role letter, got {r.inhand!r}")
        if r.target is not None and r.target not in roles:
            raise ValueError(f"rules[{i}].target: {r.target!r} is not a role letter of {sorted(roles)}")


@dataclass(frozen=True, eq=False)
class PlainRule:
    """A row of the default table as :func:`default_table` reads it: the attributes of :class:`Rule`
    (``model_extra``: the other columns, as pydantic keeps them)."""

    motion: str
    handmoving: Tri = "-"
    inhand: str = "-"
    hand2hand: Tri = "-"
    target: str | None = None
    model_extra: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True, eq=False)
class PlainRuleTable:
    """The default table as :func:`default_table` reads it: the attributes of :class:`RuleTable`
    that the parser reads, and its :meth:`model_dump` (what the parser's record hashes)."""

    format: str
    name: str
    description: str
    roles: dict[str, str]
    variables: list[str]
    rules: list[PlainRule]

    @property
    def motions(self) -> list[str]:
        """Distinct motions in row order."""
        return list(dict.fromkeys(r.motion for r in self.rules))

    def model_dump(self, mode: str = "python") -> dict[str, Any]:
        """The table as :meth:`RuleTable.model_dump` gives it (either mode: all JSON values)."""
        rows = [{"motion": r.motion, "handmoving": r.handmoving, "inhand": r.inhand, "hand2hand": r.hand2hand,
                 "target": r.target, **r.model_extra} for r in self.rules]
        return {"format": self.format, "name": self.name, "description": self.description, "roles": dict(self.roles),
                "variables": list(self.variables), "rules": rows}


_ROW_FIELDS = ("motion", "handmoving", "inhand", "hand2hand", "target")


@functools.cache
def default_table() -> PlainRuleTable:
    """The default table (:data:`DEFAULT_RULES`), read once, without pydantic: our own file, which
    ``tests/ingest/parser/test_rules_plain.py`` validates with :class:`RuleTable` and compares with
    this, attribute by attribute; the same row checks run here (:func:`check_table`).

    Returns
    -------
    PlainRuleTable

    Examples
    --------
    >>> default_table().motions == load_rules().motions
    True
    """
    import msgspec

    data = msgspec.json.decode(DEFAULT_RULES.read_bytes())
    rows = [PlainRule(**{k: v for k, v in r.items() if k in _ROW_FIELDS},
                      model_extra={k: v for k, v in r.items() if k not in _ROW_FIELDS}) for r in data["rules"]]
    table = PlainRuleTable(data.get("format", "rules/1"), data["name"], data.get("description", ""), data["roles"],
                           data["variables"], rows)
    check_table(table.roles, table.variables, table.rules)
    return table


def __getattr__(name: str) -> Any:
    # Rule and RuleTable: the pydantic models, built on first use (ingest.parser.rule_models)
    if name in ("Rule", "RuleTable"):
        from ingest.parser import rule_models

        return getattr(rule_models, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def touch_pairs(table: RuleTable, roles: list[str]) -> set[tuple[int, int]]:
    """The object pairs whose ``intouch`` some rule can read.

    A rule that tests ``intouch(l,X)`` (or names X as its ``target``) reads it for a held object
    allowed by the rule's ``inhand`` (never a support, never with ``inhand: none``) and any object
    of role X.

    Parameters
    ----------
    table : RuleTable
    roles : list of str
        Each object's role (``Scene.object_roles``).

    Returns
    -------
    set of (int, int)
        Object index pairs ``(a, b)`` with ``a < b``, for :func:`ingest.parser.state_variables.compute`.

    Notes
    -----
    O(R * O^2) for R rules and O objects. Most pairs of a scene (leg-leg in the LACK task) are read by
    no rule, and ``intouch`` is the costly variable.

    Examples
    --------
    >>> sorted(touch_pairs(load_rules(), ["part", "base", "support"]))  # leg-top, leg-platform
    [(0, 1), (0, 2)]
    >>> sorted(touch_pairs(load_rules(), ["part", "part", "base"]))  # no rule reads leg-leg
    [(0, 2), (1, 2)]
    """
    out: set[tuple[int, int]] = set()
    for rule in table.rules:
        letters = {m.group(1) for k, v in (rule.model_extra or {}).items() if (m := _INTOUCH.match(k)) and v != "-"}
        if rule.target is not None:
            letters.add(rule.target)
        if not letters or rule.inhand == "none":
            continue
        held_ok = (lambda r: True) if rule.inhand in ("-", "any") else (lambda r, want=table.roles[rule.inhand]: r == want)
        wanted = {table.roles[x] for x in letters}
        others = [b for b, rb in enumerate(roles) if rb in wanted]  # the objects of a role X, once per rule
        for a, ra in enumerate(roles):
            if ra == "support" or not held_ok(ra):
                continue
            out.update((min(a, b), max(a, b)) for b in others if b != a)
    return out


def load_rules(path: str | Path | None = None) -> RuleTable:
    """Read and validate a ``rules/1`` table.

    Parameters
    ----------
    path : str or Path, optional
        A JSON file; :data:`DEFAULT_RULES` (the LACK table) by default.

    Returns
    -------
    RuleTable

    Raises
    ------
    ingest.formats.FormatError
        If the file cannot be read or parsed, or is not a valid table (``where`` is the JSON path of
        the first error).

    Examples
    --------
    >>> load_rules().name
    'lack'
    >>> load_rules("/nonexistent/rules.json")
    Traceback (most recent call last):
        ...
    ingest.format_error.FormatError: cannot read rule table /nonexistent/rules.json: ...
    """
    from pydantic import ValidationError

    from ingest.parser.rule_models import RuleTable

    p = Path(path) if path is not None else DEFAULT_RULES
    try:
        data = json.loads(p.read_text())
    except (OSError, json.JSONDecodeError) as exc:
        raise FormatError("", f"cannot read rule table {p}: {exc}") from None
    try:
        return RuleTable.model_validate(data)
    except ValidationError as exc:
        err = exc.errors()[0]
        where = ".".join(str(x) for x in err.get("loc", ()))
        raise FormatError(where, err.get("msg", "invalid rule table")) from None


def classify(scene: Scene, sv: StateVariables, inhand: np.ndarray, hand2hand: np.ndarray,
             table: RuleTable) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Apply the rule table to every hand and frame: the motion, its object and its target.

    Each (frame, hand) gets the motion of the first row whose every column matches the state
    variables: ``handmoving``, ``hand2hand``, ``inhand`` (the held object's role), ``intouch(l,X)``
    (the held object touches some object of role X) and ``moving(l)`` (the held object moves).

    Parameters
    ----------
    scene : Scene
        Gives the objects' roles.
    sv : StateVariables
        From :func:`ingest.parser.state_variables.compute`.
    inhand, hand2hand : ndarray, shape (N, H)
        The Table I variables that depend on the grip model
        (:func:`ingest.parser.state_variables.grip`, :func:`ingest.parser.state_variables.hand2hand`).
    table : RuleTable

    Returns
    -------
    motion : ndarray of int, shape (N, H)
        An index into ``table.motions``, :data:`NO_MATCH`, or :data:`UNKNOWN` (hand not tracked).
    obj : ndarray of int, shape (N, H)
        The held object's index where a row matched, else -1.
    target : ndarray of int, shape (N, H)
        For rows with a ``target`` letter, the touched object of that role (the first by index), else -1.

    Notes
    -----
    O(N * H * (R + O)) for R rules. Paper III.A: "the physical knowledge of action is designed as
    rules to classify the action" (the action classification rules, Table II).

    Examples
    --------
    A still hand holding a leg that lies on the platform: a grasp (``intouch(l,f)``) of object 0.

    >>> import numpy as np
    >>> from ingest.parser.state_variables import ParserConfig, Scene, compute, grip, hand2hand
    >>> table = load_rules()
    >>> n = 30
    >>> wrist = np.tile([0.0, 0.02, 0.0], (n, 1, 1))
    >>> leg = np.tile([[-0.2, 0.0, 0.0], [0.2, 0.0, 0.0]], (n, 1, 1))
    >>> platform = np.tile([[-1.0, -1, -0.01], [1, -1, -0.01], [1, 1, -0.01], [-1, 1, -0.01]], (n, 1, 1))
    >>> scene = Scene(np.arange(n) / 30, ["a.right"], ["a"], [wrist], ["leg", "platform"],
    ...               ["part", "support"], ["segment", "rectangle"], [leg, platform])
    >>> config = ParserConfig()
    >>> sv = compute(scene, config, touch_pairs(table, scene.object_roles))
    >>> inhand, _ = grip(sv.near, sv.handmoving, sv.known)
    >>> motion, obj, target = classify(scene, sv, inhand, hand2hand(sv, inhand, scene.hand_agents, config), table)
    >>> table.motions[motion[0, 0]], int(obj[0, 0]), int(target[0, 0])
    ('grasp', 0, -1)
    """
    n, nh = inhand.shape
    roles = np.array(scene.object_roles + ["none"])  # index -1 -> "none"
    held = inhand
    held_role = roles[held]
    has = held >= 0
    touch_role: dict[str, np.ndarray] = {}  # letter -> (N, H) bool, and the touched object index
    touch_obj: dict[str, np.ndarray] = {}
    for letter, role in table.roles.items():
        cols = [o for o, r in enumerate(scene.object_roles) if r == role]
        if not cols:
            touch_role[letter] = np.zeros((n, nh), bool)
            touch_obj[letter] = np.full((n, nh), -1)
            continue
        # intouch of the held object with each object of that role: (N, H, len(cols))
        rows = sv.intouch[np.arange(n)[:, None], np.clip(held, 0, None)][..., cols] & has[..., None]
        touch_role[letter] = rows.any(axis=2)
        touch_obj[letter] = np.where(touch_role[letter], np.array(cols)[rows.argmax(axis=2)], -1)

    held_moving = np.take_along_axis(sv.object_moving, np.clip(held, 0, None), axis=1) & has
    motion_names = table.motions
    motion = np.full((n, nh), NO_MATCH)
    target = np.full((n, nh), -1)
    undecided = np.ones((n, nh), bool)
    for rule in table.rules:
        ok = undecided.copy()
        if rule.handmoving != "-":
            ok &= sv.handmoving == rule.handmoving
        if rule.hand2hand != "-":
            ok &= hand2hand == rule.hand2hand
        if rule.inhand == "none":
            ok &= ~has
        elif rule.inhand == "any":
            ok &= has
        elif rule.inhand != "-":
            ok &= held_role == table.roles[rule.inhand]
        for key, val in (rule.model_extra or {}).items():
            m = _INTOUCH.match(key)
            if m and val != "-":
                ok &= touch_role[m.group(1)] == val
            elif key == "moving(l)" and val != "-":
                ok &= has & (held_moving == val)
        motion[ok] = motion_names.index(rule.motion)
        if rule.target is not None:
            target[ok] = touch_obj[rule.target][ok]
        undecided &= ~ok
    obj = np.where(motion >= 0, held, -1)
    motion = np.where(sv.known, motion, UNKNOWN)
    return motion, obj, target
