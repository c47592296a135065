"""Names of action primitives (the skill library's entries), paper section IV.C.

A primitive is one (role, motion, object) over all demonstrations of a task. Its name is the paper's
``motion_object`` (``hold_table_top``, ``screw_table_leg1``). Where the same motion and object occur
in more than one role of a task (the assistant moves a leg to the handover, the main operator moves
it to the table top), the main operator's primitive keeps the plain name and every other role's gets
``_by_<role>`` (``move_table_leg1_by_assistant``). The rule depends only on the set of keys, so the
same demonstrations always give the same names.
"""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Iterable

__all__ = ["Key", "base_name", "primitive_names"]

Key = tuple[str, str, str]  # (role, motion, object)


def base_name(motion: str, obj: str) -> str:
    """The paper's primitive name ``motion_object``, before any role suffix.

    Parameters
    ----------
    motion : str
        The motion (``hold``, ``screw``, ...).
    obj : str
        The object id (``table_top``, ...).

    Returns
    -------
    str

    Examples
    --------
    >>> base_name("hold", "table_top")
    'hold_table_top'
    """
    return f"{motion}_{obj}"


def primitive_names(keys: Iterable[Key]) -> dict[Key, str]:
    """Map every (role, motion, object) key of a task to its unique primitive name.

    The name is :func:`base_name` (``motion_object``). Where several roles share a motion and
    object, the ``main`` role keeps the plain name (without ``main`` among them, the
    alphabetically first role does) and every other role gets ``_by_<role>``.

    Parameters
    ----------
    keys : iterable of Key
        (role, motion, object) triples, repeats allowed: usually every occurrence of every
        demonstration of the task.

    Returns
    -------
    dict
        Key -> name, in sorted key order.

    Notes
    -----
    O(k log k) for k keys. The names depend on the set of keys only, so the same demonstrations
    always give the same names; a new demonstration that adds a role can rename a primitive,
    which is why names are task-level facts. Names are distinct as long as ``motion_object`` is
    unambiguous: ``move`` + ``x_y`` and ``move_x`` + ``y`` would share one (the shipped rule
    tables' motions contain no underscore). The paper names primitives ``motion_object``
    (section IV.C, e.g. ``hold_table_top``) without saying how to tell roles apart.

    Examples
    --------
    >>> primitive_names([("assistant", "move", "table_leg1"), ("main", "move", "table_leg1"),
    ...                  ("assistant", "hold", "table_top")])  # doctest: +NORMALIZE_WHITESPACE
    {('assistant', 'hold', 'table_top'): 'hold_table_top',
     ('assistant', 'move', 'table_leg1'): 'move_table_leg1_by_assistant',
     ('main', 'move', 'table_leg1'): 'move_table_leg1'}
    """
    by_base: dict[str, set[str]] = defaultdict(set)
    keys = sorted(set(keys))
    for role, motion, obj in keys:
        by_base[base_name(motion, obj)].add(role)
    names: dict[Key, str] = {}
    for role, motion, obj in keys:
        base = base_name(motion, obj)
        roles = by_base[base]
        plain = role == "main" or len(roles) == 1 or ("main" not in roles and role == min(roles))
        names[(role, motion, obj)] = base if plain else f"{base}_by_{role}"
    return names
