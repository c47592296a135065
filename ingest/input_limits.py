"""What one upload may hold, checked before the expensive work: JSON nesting depth (before any
decoder recurses), frames, hands, objects, segments, and an ``.npz``'s decompressed size (before
its arrays are inflated: compressed zeros amplify a thousandfold within the body limit).

The caps are settings (``ontology.settings.Settings``: ``max_frames``, ``max_hands``,
``max_objects``, ``max_segments``, ``max_inflated_bytes``, ``max_json_depth``; ``TASKKB_MAX_FRAMES``
and so on, ``taskkb serve --limits FILE``), carried to the parser processes as one
:class:`InputLimits`. The defaults are far above a real recording (a LACK demonstration has a few
thousand frames at 120 Hz, four hands, a dozen objects, a few hundred segments) and far below what
costs the server seconds.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

import ontology.limits as _defaults

__all__ = ["MAX_BYTES", "MAX_DEPTH", "MAX_FRAMES", "MAX_HANDS", "MAX_OBJECTS", "MAX_SEGMENTS", "MAX_DECOMPRESSED", "InputLimits",
           "json_depth"]

MAX_BYTES = 200 * 1024 * 1024  # the largest upload file a reader takes (``parse_bytes``' max_bytes)
MAX_DEPTH = _defaults.DEFAULT_MAX_DEPTH
MAX_FRAMES = _defaults.DEFAULT_MAX_FRAMES
MAX_HANDS = _defaults.DEFAULT_MAX_HANDS
MAX_OBJECTS = _defaults.DEFAULT_MAX_OBJECTS
MAX_SEGMENTS = _defaults.DEFAULT_MAX_SEGMENTS
MAX_DECOMPRESSED = _defaults.DEFAULT_MAX_INFLATED


@dataclass(frozen=True)
class InputLimits:
    """The caps of one upload (picklable: it travels to the parser processes with each job).

    Attributes
    ----------
    frames, hands, objects, segments : int
        Most frames (tracks/1), hands, objects and segments (segments/1) one upload may hold.
    inflated : int
        Most bytes an ``.npz`` may inflate to.
    depth : int
        Deepest JSON nesting.

    Examples
    --------
    >>> InputLimits().frames
    100000
    >>> InputLimits.from_settings({"max_frames": 500}).frames
    500
    """

    frames: int = MAX_FRAMES
    hands: int = MAX_HANDS
    objects: int = MAX_OBJECTS
    segments: int = MAX_SEGMENTS
    inflated: int = MAX_DECOMPRESSED
    depth: int = MAX_DEPTH

    @classmethod
    def from_settings(cls, settings: Any) -> InputLimits:
        """The caps of a :class:`ontology.settings.Settings` (or a mapping with its field names)."""
        get = settings.get if isinstance(settings, dict) else (lambda k, d: getattr(settings, k, d))
        d = cls()
        return cls(frames=int(get("max_frames", d.frames)), hands=int(get("max_hands", d.hands)),
                   objects=int(get("max_objects", d.objects)), segments=int(get("max_segments", d.segments)),
                   inflated=int(get("max_inflated_bytes", d.inflated)), depth=int(get("max_json_depth", d.depth)))


_QUOTE = 34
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
    backslashes in pairs from the left), everything but quotes and brackets is dropped, a bracket
    with an even number of quotes before it is outside strings, and the depth is the running sum
    of the brackets outside.

    Examples
    --------
    >>> json_depth(b'{"a": [1, [2, "[[["], {"b": "\\\\"]"}]}')
    3
    >>> json_depth(b"[" * 100000)
    100000
    """
    if b"\\" in data:  # escapes: an escaped backslash first, then an escaped quote, is no delimiter
        data = data.replace(b"\\\\", b"").replace(b'\\"', b"")
    a = np.frombuffer(data.translate(None, _NOT_STRUCTURE), dtype=np.uint8)
    quote = a == _QUOTE
    outside = ~quote & (np.cumsum(quote) % 2 == 0)  # an even number of quotes before: not in a string
    b = a[outside]
    if not b.size:
        return 0
    levels = np.cumsum(np.where((b == _OPEN[0]) | (b == _OPEN[1]), 1, -1), dtype=np.int64)
    return max(int(levels.max()), 0)
