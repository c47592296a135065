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

import json
import re
from pathlib import Path
from typing import Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from ingest.format_error import FormatError
from ingest.parser.state_variables import Scene, StateVariables

__all__ = ["DEFAULT_RULES", "NO_MATCH", "UNKNOWN", "Rule", "RuleTable", "touch_pairs", "load_rules", "classify"]

#: The LACK table (Table II with a ``moving(l)`` column); ``tables/lack-paper.json`` is Table II as printed.
DEFAULT_RULES = Path(__file__).with_name("tables") / "lack.json"
#: Motion code of a frame that matches no row.
NO_MATCH = -1
#: Motion code of a frame where the hand is unknown (a dropout longer than ``max_gap``).
UNKNOWN = -2
_INTOUCH = re.compile(r"^intouch\(l,\s*([A-Za-z]\w*)\)$")

Tri = bool | Literal["-"]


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
        for v in self.variables:
            m = _INTOUCH.match(v)
            if v not in ("handmoving", "inhand", "hand2hand", "moving(l)") and not (m and m.group(1) in self.roles):
                raise ValueError(f"unknown state variable {v!r}; use handmoving, inhand, hand2hand, moving(l), "
                                 "intouch(l,X) with X in roles")
        for i, r in enumerate(self.rules):
            extra = r.model_extra or {}
            for key, val in extra.items():
                if key not in self.variables:
                    raise ValueError(f"rules[{i}]: {key!r} is not one of the table's variables {self.variables}")
                if val not in (True, False, "-"):
                    raise ValueError(f"rules[{i}].{key}: expected true, false or '-', got {val!r}")
            if r.inhand not in ("-", "none", "any", *self.roles):
                raise ValueError(f"rules[{i}].inhand: expected none, any, '-' or a role letter, got {r.inhand!r}")
            if r.target is not None and r.target not in self.roles:
                raise ValueError(f"rules[{i}].target: {r.target!r} is not a role letter of {sorted(self.roles)}")
        return self

    @property
    def motions(self) -> list[str]:
        """Distinct motions in row order."""
        return list(dict.fromkeys(r.motion for r in self.rules))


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
