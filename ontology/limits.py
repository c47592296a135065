"""The default caps of one upload, with no imports: ``ontology.settings`` offers them as settings
(``max_frames`` ...), ``ingest.input_limits`` checks them. On their own so that reading an upload
(``taskkb segment``, a parser process) does not import the settings machinery (pydantic-settings)
to learn six numbers.

They are far above a real recording (a LACK demonstration has a few thousand frames at 120 Hz,
four hands, a dozen objects, a few hundred segments) and far below what costs the server seconds.

>>> DEFAULT_MAX_FRAMES, DEFAULT_MAX_DEPTH
(100000, 32)
"""

from __future__ import annotations

__all__ = ["DEFAULT_MAX_DEPTH", "DEFAULT_MAX_FRAMES", "DEFAULT_MAX_HANDS", "DEFAULT_MAX_INFLATED",
           "DEFAULT_MAX_OBJECTS", "DEFAULT_MAX_SEGMENTS"]

DEFAULT_MAX_FRAMES = 100_000  # 14 minutes at 120 Hz
DEFAULT_MAX_HANDS = 16
DEFAULT_MAX_OBJECTS = 64
DEFAULT_MAX_SEGMENTS = 20_000
DEFAULT_MAX_INFLATED = 512 * 2**20  # bytes of an .npz's arrays once inflated
DEFAULT_MAX_DEPTH = 32  # JSON nesting; tracks/1 needs 5 (document, hands, hand, frames, keypoints, xyz)
