"""JSON arrays of numbers decoded straight into numpy, without a Python float or list per element.

A ``tracks/1`` recording is mostly nested arrays of coordinates (N frames x K points x 3); the
standard decoder builds a Python object for every number and every list, and converting those to
numpy costs as much again. Here the JSON text of one array (located, and checked to be valid JSON,
by msgspec's ``Raw``) has its structure checked on its skeleton (the text without its numbers), and
its numbers, brackets removed, parsed by msgspec as one flat list into one array. ``null`` stands for a sub-array of NaN (a frame
or a keypoint the tracker lost). Anything else (a string, a boolean, a ragged or too-deep array, an
empty array) is not decided here: :func:`nested_array` returns None and the caller takes the slow,
precise path, which names the offending element.
"""

from __future__ import annotations

import msgspec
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
    O(len(raw)). The structure is checked on the skeleton (the text without its numbers): a
    regular array whose nulls, if any, are whole top-level items (a lost frame) by comparing it
    with the repetition of its first item, level by level (``bytes`` operations); any other
    array by bracket depths (a cumulative sum) and items per list (a ``bincount``). The numbers,
    brackets removed, are parsed in one pass by msgspec's correctly rounded parser (as Python's
    ``float``) into one flat list, then one numpy array.

    Examples
    --------
    >>> nested_array(b"[[1, 2], null, [3, 4.5]]", 2)
    array([[1. , 2. ],
           [nan, nan],
           [3. , 4.5]])
    >>> nested_array(b"[[1, 2], [3]]", 2) is None  # ragged: the caller reports where
    True
    """
    s = bytes(raw)
    # The skeleton: brackets, commas and nulls, each number an empty slot (a few bytes per point).
    skeleton = s.translate(None, _SPACE + _NUMBER)
    if skeleton.translate(None, b"[],nul"):  # a string, true/false, ...: not ours to decide
        return None
    if b"n" in skeleton:
        skeleton = skeleton.replace(b"null", b"n")
    regular = _regular(skeleton, ndim)
    if regular is None:
        return _irregular(s, skeleton, ndim)
    dims, lost = regular
    values = _numbers(s)
    if values is None:
        return None
    if lost is None:
        return values.reshape(dims) if values.size == int(np.prod(dims)) else None
    # the only nulls are whole top-level items: every NaN is one of them
    out = np.full(dims, np.nan)
    kept = values[~np.isnan(values)]
    if kept.size != int(np.prod(dims[1:])) * int((~lost).sum()) or values.size - kept.size != int(lost.sum()):
        return None
    out[~lost] = kept.reshape(-1, *dims[1:])
    return out


def _numbers(s: bytes) -> np.ndarray | None:
    """The numbers (and nulls, as NaN) of JSON text, brackets dropped, as one flat float array."""
    flat = s.translate(None, b"[]")
    try:
        return np.array(_FLAT.decode(b"[" + flat + b"]"), dtype=np.float64)
    except (msgspec.ValidationError, msgspec.DecodeError):  # past float range (JSON allows 1e400) or ",,"
        pass
    try:
        return np.fromstring(flat.translate(None, _SPACE).replace(b"null", b"nan"), dtype=np.float64, sep=",")
    except ValueError:
        return None


_FLAT = msgspec.json.Decoder(list[float | None])  # numbers or nulls, one level


def _regular(k: bytes, ndim: int) -> tuple[list[int], np.ndarray | None] | None:
    """(dims, which top-level items are null or None) when the skeleton ``k`` is a regular array
    whose nulls, if any, are whole top-level items (or numbers, for ``ndim`` 1); else None."""
    if len(k) < 2 or k[0] != _OPEN or k[-1] != _CLOSE:
        return None
    body = k[1:-1]
    if ndim == 1:
        return None if b"[" in body or b"]" in body else ([body.count(b",") + 1], None)
    j = body.find(b"[")  # the first item that is not null
    if j < 0 or body[:j] != b"n," * (j // 2) or body[j : j + ndim - 1] != b"[" * (ndim - 1):
        return None
    # the innermost list of that item, then each level up: the repetition of the level below
    close = body.find(b"]", j)
    item = body[j + ndim - 2 : close + 1]
    if item.count(b",") != len(item) - 2:  # a null or a list inside the innermost list
        return None
    dims = [item.count(b",") + 1]
    for level in range(2, ndim):  # levels below the top, innermost first
        end = body.find(b"]" * level, j)
        if end < 0:
            return None
        actual = body[j + ndim - 1 - level : end + level]
        count = (len(actual) - 1) // (len(item) + 1)
        item = b"[" + b",".join([item] * count) + b"]"
        if actual != item:
            return None
        dims.insert(0, count)
    items = body.replace(item, b"v")  # each top-level item is now v (the item) or n (null)
    if len(items) % 2 != 1 or items[1::2] != b"," * (len(items) // 2) or items[::2].translate(None, b"vn"):
        return None
    tokens = np.frombuffer(items[::2], dtype=np.uint8)
    lost = tokens == ord("n")
    if lost.all():
        return None
    return [tokens.size, *dims], (lost if lost.any() else None)


def _irregular(s: bytes, skeleton: bytes, ndim: int) -> np.ndarray | None:
    """:func:`nested_array` of an array with nulls inside its items, or of what is not an array
    of ``ndim`` levels: bracket depths by a cumulative sum, items per list by a ``bincount``."""
    k = np.frombuffer(skeleton, dtype=np.uint8)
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
    values = _numbers(s)
    if values is None or values.size != int(token.sum()):  # an empty innermost list, or a short parse
        return None
    tdepth = sdepth[token]
    if (tdepth < ndim).any():  # nulls above the last level stand for whole sub-arrays
        sizes = np.cumprod([1, *dims[::-1]])[::-1]  # sizes[d]: elements under an item of a level-d list
        values = np.repeat(values, sizes[tdepth])
    if values.size != int(np.prod(dims)):
        return None
    return values.reshape(dims)
