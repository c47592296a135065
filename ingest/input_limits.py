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

_QUOTE, _BACKSLASH = 34, 92
_OPEN = (91, 123)  # [ {
_CLOSE = (93, 125)  # ] }


def json_depth(data: bytes, limit: int = MAX_DEPTH, chunk: int = 1 << 22) -> int:
    """The deepest nesting of ``[`` / ``{`` in JSON text, brackets inside strings not counted.

    Scans without decoding, so a document nested a million levels deep costs one pass, not a
    recursion error; the scan stops at the first chunk that goes past ``limit``.

    Parameters
    ----------
    data : bytes
        JSON text (need not be valid: only quotes, backslashes and brackets are looked at).
    limit : int, optional
        Past this depth the scan stops and returns the depth reached (greater than ``limit``).
    chunk : int, optional
        Bytes scanned per numpy pass (bounds the scan's memory).

    Returns
    -------
    int
        The maximum depth (0 for a scalar), or a value above ``limit``.

    Notes
    -----
    O(len(data)), vectorised per chunk: a quote counts unless an odd run of backslashes precedes
    it (runs that cross a chunk boundary are carried); a bracket counts when an even number of
    counted quotes precedes it.

    Examples
    --------
    >>> json_depth(b'{"a": [1, [2, "[[["], {"b": "\\\\"]"}]}')
    3
    >>> json_depth(b"[" * 100000, limit=32) > 32
    True
    """
    depth = deepest = 0
    in_string = 0
    carried = 0  # backslashes ending the previous chunk
    n = len(data)
    for start in range(0, n, chunk):
        a = np.frombuffer(data, np.uint8, count=min(chunk, n - start), offset=start)
        quotes = np.flatnonzero(a == _QUOTE)
        plain = np.flatnonzero(a != _BACKSLASH)
        if quotes.size:
            k = np.searchsorted(plain, quotes) - 1  # the last non-backslash before each quote
            prev = np.where(k >= 0, plain[np.maximum(k, 0)], -1)
            run = quotes - prev - 1 + np.where(prev < 0, carried, 0)
            quotes = quotes[run % 2 == 0]
        brackets = np.flatnonzero(np.isin(a, _OPEN + _CLOSE))
        if brackets.size:
            outside = (np.searchsorted(quotes, brackets) + in_string) % 2 == 0
            b = brackets[outside]
            steps = np.where(np.isin(a[b], _OPEN), 1, -1)
            levels = depth + np.cumsum(steps)
            if levels.size:
                deepest = max(deepest, int(levels.max()))
                depth = int(levels[-1])
            if deepest > limit:
                return deepest
        in_string = (in_string + int(quotes.size)) % 2
        tail = a.size - 1 - (int(plain[-1]) if plain.size else -1)
        carried = tail + (carried if tail == a.size else 0)
    return deepest
