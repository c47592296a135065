"""``np.percentile`` (its default, linear method) and ``np.median``, the same bits, without numpy's
dispatch: both import ``numpy.ma`` on their first call (to ask whether the array is masked), which
costs a command like ``taskkb segment`` more than the percentiles and medians themselves.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["median", "percentile", "percentile_sorted"]


def _lerp(a: float, b: float, g: float) -> float:
    # numpy's _lerp: from the nearer end, so that g = 1 gives b exactly
    return b - (b - a) * (1 - g) if g >= 0.5 else a + (b - a) * g


def percentile(x: np.ndarray, q: float) -> float:
    """``float(np.percentile(x, q))`` of a non-empty 1-d float array, bit for bit.

    Parameters
    ----------
    x : ndarray, shape (n,)
        The values (not modified); NaN anywhere gives NaN, as numpy does.
    q : float
        The percentile, 0 to 100.

    Returns
    -------
    float

    Notes
    -----
    O(n): one ``np.partition`` at the two order statistics around ``(n - 1) q / 100`` (and the
    last, where a NaN would sort), then numpy's linear interpolation between them.

    Examples
    --------
    >>> x = np.array([3.0, 1.0, 4.0, 1.5, 9.0, 2.6])
    >>> percentile(x, 90) == float(np.percentile(x, 90)), percentile(x, 90)
    (True, 6.5)
    """
    n = x.size
    pos = (n - 1) * (q / 100)
    lo = int(math.floor(pos))
    if lo + 1 >= n:
        return float(x.max())
    part = np.partition(x, [lo, lo + 1, n - 1])
    if math.isnan(part[-1]):
        return math.nan
    return _lerp(float(part[lo]), float(part[lo + 1]), pos - lo)


def percentile_sorted(x: np.ndarray, q: float) -> float:
    """``float(np.percentile(x, q))`` of an already sorted, non-empty 1-d array without NaN, bit for bit.

    Parameters
    ----------
    x : ndarray, shape (n,)
        Sorted values.
    q : float
        The percentile, 0 to 100.

    Returns
    -------
    float

    Notes
    -----
    O(1) (the online parser asks at every push).

    Examples
    --------
    >>> percentile_sorted(np.array([1.0, 2.0, 4.0]), 75)
    3.0
    """
    pos = q / 100 * (x.size - 1)
    lo = int(math.floor(pos))
    if lo + 1 >= x.size:
        return float(x[-1])
    return _lerp(float(x[lo]), float(x[lo + 1]), pos - lo)


def median(x: np.ndarray, axis: int | None = None) -> float | np.ndarray:
    """``np.median(x)`` of a non-empty 1-d array (a float), or ``np.median(x, axis=0)`` of a 2-d
    one (an array), bit for bit.

    Parameters
    ----------
    x : ndarray, shape (n,) or (n, m)
        The values (not modified); NaN gives NaN (in its column), as numpy does.
    axis : None or 0
        None for a 1-d ``x``, 0 for the medians of a 2-d ``x``'s columns.

    Returns
    -------
    float or ndarray, shape (m,)

    Notes
    -----
    O(n) (per column): one ``np.partition`` at the middle order statistics and the last; for an
    even n the mean of the two middle values, ``(a + b) / 2``, as numpy's ``mean`` computes it.

    Examples
    --------
    >>> x = np.array([[3.0, 1.0], [1.0, 2.0], [4.0, 8.0], [1.5, np.nan]])
    >>> median(x[:, 0]) == float(np.median(x[:, 0])), median(x[:, 0])
    (True, 2.25)
    >>> median(x, axis=0).tolist()
    [2.25, nan]
    """
    n = x.shape[0]
    h = n // 2
    kth = [h, n - 1] if n % 2 else [h - 1, h, n - 1]
    part = np.partition(x, kth, axis=0)
    mid = part[h] if n % 2 else (part[h - 1] + part[h]) / 2
    if axis is None:
        return math.nan if math.isnan(part[-1]) else float(mid)
    return np.where(np.isnan(part[-1]), np.nan, mid)
