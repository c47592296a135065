"""What one upload may hold, checked before the expensive work: JSON nesting depth (before any
decoder recurses), frames, hands, objects, segments, and an ``.npz``'s decompressed size (before
its arrays are inflated: compressed zeros amplify a thousandfold within the body limit).

The caps are far above a real recording (a LACK demonstration has a few thousand frames at 120 Hz,
four hands, a dozen objects, a few hundred segments) and far below what costs the server seconds.
"""

from __future__ import annotations

import numpy as np

__all__ = ["MAX_DEPTH", "MAX_FRAMES", "MAX_HANDS", "MAX_OBJECTS", "MAX_SEGMENTS", "MAX_DECOMPRESSED", "json_depth"]

MAX_DEPTH = 32  # tracks/1 needs 5 (document, hands, hand, frames, keypoints, xyz)
MAX_FRAMES = 100_000  # 14 minutes at 120 Hz
MAX_HANDS = 16
MAX_OBJECTS = 64
MAX_SEGMENTS = 20_000
MAX_DECOMPRESSED = 512 * 2**20  # bytes of an .npz's arrays once inflated

_OPEN = (91, 123)  # [ {
#: Every byte but a quote and the four brackets: what the depth scan drops.
_NOT_STRUCTURE = bytes(b for b in range(256) if b not in b'"[]{}')


def json_depth(data: bytes) -> int:
    """The deepest nesting of ``[`` / ``{`` in JSON text, brackets inside strings not counted.

    Scans without decoding, so a document nested a million levels deep costs one pass, not a
    recursion error.

    Parameters
    ----------
    data : bytes
        JSON text (need not be valid: only quotes, backslashes and brackets are looked at).

    Returns
    -------
    int
        The maximum depth (0 for a scalar).

    Notes
    -----
    O(len(data)) in compiled byte operations and a few numpy calls (a small document costs
    microseconds): escaped backslashes, then escaped quotes are removed (JSON reads a run of
    backslashes in pairs from the left), everything but quotes and brackets is dropped, the
    pieces between quotes alternate outside and inside strings, and the depth is the running sum
    of the brackets outside.

    Examples
    --------
    >>> json_depth(b'{"a": [1, [2, "[[["], {"b": "\\\\"]"}]}')
    3
    >>> json_depth(b"[" * 100000)
    100000
    """
    text = data.replace(b"\\\\", b"").replace(b'\\"', b"").translate(None, _NOT_STRUCTURE)
    outside = b"".join(text.split(b'"')[::2])  # the pieces outside strings
    if not outside:
        return 0
    a = np.frombuffer(outside, dtype=np.uint8)
    levels = np.cumsum(np.where((a == _OPEN[0]) | (a == _OPEN[1]), 1, -1), dtype=np.int64)
    return max(int(levels.max()), 0)
