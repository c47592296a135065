"""The one rule for names a client gives: demonstration ids, task names, agent, hand and object ids,
and the path of a direct Graph Store URL.

They become IRIs, array-store keys (file names, ``:`` escaped as ``%3A``) and URL paths, so a name
is 1 to :data:`MAX_LENGTH` characters of ``[A-Za-z0-9_:.-]``, starting with a letter or digit, with
no empty or ``..`` part between dots: never ``.``, ``..`` or ``-``, never a path step, and short
enough that its escaped form fits a file name. The input schema (``ingest.formats.Id``), the
array store's keys and the Graph Store's direct URLs all check this rule.
"""

from __future__ import annotations

import re

__all__ = ["ID_PATTERN", "MAX_LENGTH", "check_id", "check_path", "is_id"]

MAX_LENGTH = 80  # escaped (':' -> '%3A') at most 240 bytes: a file name holds 255
#: The rule as a regular expression (no look-around, so JSON Schema and pydantic's engine take it).
ID_PATTERN = r"^[A-Za-z0-9][A-Za-z0-9_:\-]*(\.[A-Za-z0-9_:\-]+)*$"
_ID = re.compile(ID_PATTERN)
RULE = (f"1-{MAX_LENGTH} characters of letters, digits, '_', ':', '-' and '.', starting with a letter or digit, "
        "no '..' and no trailing '.'")


def is_id(value: str) -> bool:
    """Whether ``value`` follows the rule.

    >>> [is_id(v) for v in ("lack-sim-01", "table_leg1", "kth:p1.take2", "..", ".", "-", "a..b", "x" * 81, "abc\\n")]
    [True, True, True, False, False, False, False, False, False]
    """
    # fullmatch: Python's ``$`` also matches before a final newline (pydantic's engine does not)
    return 0 < len(value) <= MAX_LENGTH and _ID.fullmatch(value) is not None


def check_id(value: str, what: str = "id") -> str:
    """``value`` if it follows the rule, else ValueError naming ``what`` and the rule.

    >>> check_id("ikea_lack", "task")
    'ikea_lack'
    """
    if not is_id(value):
        raise ValueError(f"{what} {value[:100]!r} is not a valid name: {RULE}")
    return value


def check_path(path: str, what: str = "path") -> str:
    """``path`` if each of its ``/``-separated parts follows the rule, else ValueError.

    >>> check_path("demo/lack-01")
    'demo/lack-01'
    >>> check_path("demo/../x")
    Traceback (most recent call last):
    ...
    ValueError: path part '..' is not a valid name: 1-80 characters of letters, digits, '_', ':', '-' and '.', starting with a letter or digit, no '..' and no trailing '.'
    """
    for part in path.split("/"):
        check_id(part, f"{what} part")
    return path
