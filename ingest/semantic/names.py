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

Key = tuple[str, str, str]  # (role, motion, object)


def base_name(motion: str, obj: str) -> str:
    return f"{motion}_{obj}"


def primitive_names(keys: Iterable[Key]) -> dict[Key, str]:
    """Map every (role, motion, object) key to its unique primitive name. O(k log k)."""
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
