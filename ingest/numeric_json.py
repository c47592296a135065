"""JSON arrays of numbers decoded straight into numpy, without a Python float or list per element.

A ``tracks/1`` recording is mostly nested arrays of coordinates (N frames x K points x 3); the
standard decoder builds a Python object for every number and every list, and converting those to
numpy costs as much again. Here the JSON text of one array (located, and checked to be valid JSON,
by msgspec's ``Raw``) is scanned with numpy: bracket depth by a cumulative sum, items per list by a
``bincount``, the numbers by numpy's C number parser. ``null`` stands for a sub-array of NaN (a frame
or a keypoint the tracker lost). Anything else (a string, a boolean, a ragged or too-deep array, an
empty array) is not decided here: :func:`nested_array` returns None and the caller takes the slow,
precise path, which names the offending element.
"""

from __future__ import annotations

import numpy as np

__all__ = ["nested_array"]

_SPACE = b" \t\n\r"
_NUMBER = b"0123456789+-.eE"
_OPEN, _CLOSE, _COMMA = ord("["), ord("]"), ord(",")


def nested_array(raw: bytes | memoryview, ndim: int) -> np.ndarray | None:
    """A float array of the JSON text ``raw``: an array nested exactly ``ndim`` deep, NaN for ``null``.

    Parameters
    ----------
    raw : bytes or memoryview
        The JSON text of one value, syntactically valid (e.g. a ``msgspec.Raw``).
    ndim : int
        The nesting depth expected (3 for N x K x 3).

    Returns
    -------
    numpy.ndarray or None
        The array (float64, every list at a level of the same length; a ``null`` item is a sub-array
        of NaN of that level's shape), or None when ``raw`` is not such an array (strings, booleans,
        ragged or deeper lists, numbers above the last level, an empty list, a level of nulls only).

    Notes
    -----
    O(len(raw)) numpy work; numbers are parsed by numpy's text parser (correctly rounded, as
    Python's ``float``).

    Examples
    --------
    >>> nested_array(b"[[1, 2], null, [3, 4.5]]", 2)
    array([[1. , 2. ],
           [nan, nan],
           [3. , 4.5]])
    >>> nested_array(b"[[1, 2], [3]]", 2) is None  # ragged: the caller reports where
    True
    """
    s = bytes(raw).translate(None, _SPACE)
    # The skeleton: brackets, commas and nulls, each number an empty slot (a few bytes per point).
    skeleton = s.translate(None, _NUMBER)
    if skeleton.translate(None, b"[],nul"):  # a string, true/false, ...: not ours to decide
        return None
    has_null = b"n" in skeleton
    k = np.frombuffer(skeleton.replace(b"null", b"n") if has_null else skeleton, dtype=np.uint8)
    if k.size < 2 or k[0] != _OPEN:
        return None
    opens, closes, commas = k == _OPEN, k == _CLOSE, k == _COMMA
    depth = np.cumsum(opens, dtype=np.int32) - np.cumsum(closes, dtype=np.int32)  # after each byte
    if int(depth.max()) != ndim:
        return None
    # A slot begins after every '[' and ','; it is a list ('['), a null ('n') or a number (empty).
    slot = np.flatnonzero(opens | commas)
    after = k[np.minimum(slot + 1, k.size - 1)]
    sdepth = depth[slot]
    if ((sdepth < ndim) & (after != _OPEN) & (after != ord("n"))).any():  # a number (or nothing) above the last level
        return None
    if ((sdepth == ndim) & (after == _OPEN)).any():
        return None
    dims: list[int] = []
    open_at = np.flatnonzero(opens)
    list_depth = depth[open_at]
    comma_at = np.flatnonzero(commas)
    comma_depth = depth[comma_at]
    for level in range(1, ndim + 1):
        lists = open_at[list_depth == level]
        counts = 1 + np.bincount(np.searchsorted(lists, comma_at[comma_depth == level]) - 1, minlength=lists.size)
        if (counts != counts[0]).any():
            return None
        dims.append(int(counts[0]))
    token = after != _OPEN  # the slots that hold a value (number or null), in document order
    flat = s.translate(None, b"[]")
    if has_null:
        flat = flat.replace(b"null", b"nan")
    try:
        values = np.fromstring(flat, dtype=np.float64, sep=",")
    except ValueError:  # an empty list left ",," behind
        return None
    if values.size != int(token.sum()):  # an empty innermost list, or a short parse
        return None
    tdepth = sdepth[token]
    if (tdepth < ndim).any():  # nulls above the last level stand for whole sub-arrays
        sizes = np.cumprod([1, *dims[::-1]])[::-1]  # sizes[d]: elements under an item of a level-d list
        values = np.repeat(values, sizes[tdepth])
    if values.size != int(np.prod(dims)):
        return None
    return values.reshape(dims)
