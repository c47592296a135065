"""Running statistics that values can be added to and taken from and still equal, bit for bit,
the same statistics computed from scratch (incremental learning of the skill library, paper
section III.C.2: a primitive's duration statistics and its representative trajectory).

Floating-point sums depend on the order of their terms, so a running sum that has seen uploads,
replaces and deletes would drift from the sum of the demonstrations that are left. Here every
float is taken as the integer it is times a power of two (exact for every finite float64),
summed in Python integers (exact, so in any order), and turned into a float once, by a correctly
rounded integer division (CPython's ``int / int``). The mean is the correctly rounded
mean of the values; the standard deviation the square root of the correctly rounded population
variance ``(k S2 - S1^2) / k^2``. :class:`Extremes` keeps min and max under removals (heaps with
lazy deletion).

Both are what the full computation uses too (:func:`ingest.semantic.trajectories.mean_and_std`,
:func:`ingest.semantic.skill_library.skill_library`), so the incremental and the full result
are the same numbers by construction.
"""

from __future__ import annotations

import heapq
import math
from collections import Counter

import numpy as np

__all__ = ["ExactMoments", "ExactSum", "Extremes", "exact_ints"]

def exact_ints(x: np.ndarray) -> tuple[np.ndarray, int]:
    """The finite floats ``x`` as exact Python integers times a common power of two.

    Parameters
    ----------
    x : array_like of float
        Finite values, any shape.

    Returns
    -------
    ints : numpy.ndarray
        dtype object, the same shape, Python ints with ``x == ints * 2**exponent`` exactly.
    exponent : int
        The largest exponent that makes every value an integer (0 when all are zero).

    Raises
    ------
    ValueError
        If a value is NaN or infinite.

    Notes
    -----
    O(size) Python integer shifts; the integers have about 53 bits plus the spread of the
    values' binary exponents.

    Examples
    --------
    >>> ints, e = exact_ints(np.array([3.0, -0.5]))
    >>> ints.tolist(), e
    ([6, -1], -1)
    """
    x = np.asarray(x, dtype=float)
    if not np.isfinite(x).all():
        raise ValueError("exact sums take finite values only")
    m, e = np.frexp(x)  # x = m * 2**e with 0.5 <= |m| < 1 (or 0)
    mant = (m * 2.0 ** 53).astype(np.int64)  # exact: 53-bit integers
    low = e.astype(np.int64) - 53
    nonzero = mant != 0
    if not nonzero.any():
        return np.zeros(x.shape, dtype=np.int64).astype(object), 0
    # drop the trailing zero bits so the common exponent is as large as it can be
    tz = np.zeros(mant.shape, dtype=np.int64)
    v = np.abs(mant[nonzero])
    tz[nonzero] = np.log2(v & -v).round().astype(np.int64)
    mant, low = mant >> tz, low + tz  # exact: those bits are zero
    exponent = int(low[nonzero].min())
    shift = np.where(nonzero, low - exponent, 0)
    return np.left_shift(mant.astype(object), shift.astype(object)), exponent


def _scaled(ints: np.ndarray, by: int) -> np.ndarray:
    """``ints * 2**by`` for ``by >= 0``."""
    return ints if by == 0 else np.left_shift(ints, by)


class ExactMoments:
    """Count, sum and sum of squares of equally shaped float arrays, kept exactly.

    The sums are Python integers in units of ``2**e`` (``2**2e`` for the squares), ``e`` the
    smallest exponent any value needed; a value that needs a smaller one rescales the sums.

    Parameters
    ----------
    shape : tuple of int, default ()
        The shape of one value (``()`` for scalars).

    Attributes
    ----------
    count : int
        Values added minus values removed.

    Examples
    --------
    >>> m = ExactMoments()
    >>> m.add(np.array([0.1, 0.2, 0.3]))
    >>> m.add(np.array([0.2]), -1)
    >>> m.count, float(m.mean()), float(m.std())
    (2, 0.2, 0.09999999999999999)
    """

    __slots__ = ("count", "_s1", "_s2", "_e", "_shape")

    def __init__(self, shape: tuple[int, ...] = ()) -> None:
        self.count = 0
        self._shape = tuple(shape)
        size = int(np.prod(self._shape, dtype=np.int64))
        self._s1 = np.zeros(size, dtype=np.int64).astype(object)  # flat: numpy keeps 0-d object sums as C longs
        self._s2 = np.zeros(size, dtype=np.int64).astype(object)
        self._e: int | None = None

    def add(self, values: np.ndarray, times: int = 1) -> None:
        """Add ``times`` copies of each of ``values`` (negative: take them away).

        Parameters
        ----------
        values : numpy.ndarray
            ``(k, *shape)``: k values.
        times : int, default 1
            Multiplicity; -1 removes values added before.

        Notes
        -----
        O(k size) Python integer operations.
        """
        values = np.asarray(values, dtype=float).reshape((-1, self._s1.size))
        if not len(values):
            return
        ints, e = exact_ints(values)
        if self._e is None:
            self._e = e
        if e < self._e:  # finer than the sums so far: rescale them
            self._s1 = _scaled(self._s1, self._e - e)
            self._s2 = _scaled(self._s2, 2 * (self._e - e))
            self._e = e
        ints = _scaled(ints, e - self._e)
        self.count += times * len(values)
        self._s1 = self._s1 + times * ints.sum(axis=0)
        self._s2 = self._s2 + times * (ints * ints).sum(axis=0)

    def _ratio(self, num: np.ndarray, den: int, twice: bool) -> np.ndarray:
        """``num * 2**(e or 2e) / den`` correctly rounded, as floats."""
        e = 0 if self._e is None else self._e * (2 if twice else 1)
        out = num / (den << -e) if e < 0 else _scaled(num, e) / den
        return np.asarray(out, dtype=object).astype(float).reshape(self._shape)

    def mean(self) -> np.ndarray:
        """The correctly rounded mean of the values (float array of ``shape``; NaN for none)."""
        if self.count <= 0:
            return np.full(self._shape, np.nan)
        return self._ratio(self._s1, self.count, twice=False)

    def std(self) -> np.ndarray:
        """The square root of the correctly rounded population variance (``ddof=0``; NaN for none)."""
        if self.count <= 0:
            return np.full(self._shape, np.nan)
        k = self.count
        return np.sqrt(self._ratio(k * self._s2 - self._s1 * self._s1, k * k, twice=True))


class ExactSum:
    """Count and exact sum of scalar floats added and taken away; the mean correctly rounded.

    The scalar case of :class:`ExactMoments` (the same mean, bit for bit: both are the correctly
    rounded quotient of the same exact rational) in plain Python integers, for callers that add one
    value at a time (a node's duration per demonstration): O(1) integer operations per value
    instead of a dozen numpy calls.

    Examples
    --------
    >>> s = ExactSum()
    >>> for v in (0.1, 0.2, 0.3):
    ...     s.add(v)
    >>> s.add(0.2, -1)
    >>> s.count, s.mean()
    (2, 0.2)
    """

    __slots__ = ("count", "_sum", "_e")

    def __init__(self) -> None:
        self.count = 0
        self._sum = 0  # in units of 2**_e
        self._e = 0

    def add(self, value: float, times: int = 1) -> None:
        """Add ``times`` copies of the finite ``value`` (negative: take them away). ValueError on NaN / inf."""
        if not math.isfinite(value):
            raise ValueError("exact sums take finite values only")
        num, den = value.as_integer_ratio()  # den a power of two
        e = 1 - den.bit_length()  # value == num * 2**e
        if e < self._e:
            self._sum <<= self._e - e
            self._e = e
        self._sum += times * (num << (e - self._e))
        self.count += times

    def add_array(self, values: np.ndarray, times: int = 1) -> None:
        """Add ``times`` copies of each of the 1-d ``values``: the same as :meth:`add` per value, in
        O(1) numpy calls and one C-level sum of Python integers (:func:`exact_ints`)."""
        if not len(values):
            return
        ints, e = exact_ints(values)
        if e < self._e:
            self._sum <<= self._e - e
            self._e = e
        self._sum += times * (int(ints.sum()) << (e - self._e))
        self.count += times * len(values)

    def mean(self) -> float:
        """The correctly rounded mean (NaN for none)."""
        if self.count <= 0:
            return math.nan
        return self._sum / (self.count << -self._e) if self._e < 0 else (self._sum << self._e) / self.count


class Extremes:
    """The minimum and maximum of a multiset of floats that values are added to and taken from.

    Examples
    --------
    >>> e = Extremes()
    >>> for v in (3.0, 1.0, 2.0, 1.0):
    ...     e.add(v)
    >>> e.remove(1.0); e.remove(3.0)
    >>> e.min(), e.max(), len(e)
    (1.0, 2.0, 2)
    """

    __slots__ = ("_live", "_low", "_high", "_n")

    def __init__(self) -> None:
        self._live: Counter[float] = Counter()
        self._low: list[float] = []
        self._high: list[float] = []
        self._n = 0

    def __len__(self) -> int:
        return self._n

    def add(self, value: float) -> None:
        """Add one value. O(log size)."""
        value = float(value)
        if not self._live[value]:  # one heap entry per distinct value
            heapq.heappush(self._low, value)
            heapq.heappush(self._high, -value)
        self._live[value] += 1
        self._n += 1

    def add_many(self, values: list[float], times: int = 1) -> None:
        """Add (``times`` > 0) or take away (``times`` < 0) ``|times|`` copies of each of ``values``:
        the same as :meth:`add` / :meth:`remove` per value; the heaps rebuilt once (O(size)) when
        many values are new. KeyError when taking away what is not there (nothing changed)."""
        counts = Counter(map(float, values))
        if times < 0:
            if any(self._live[v] < k * -times for v, k in counts.items()):
                raise KeyError("a value taken away was not added")
            for v, k in counts.items():
                self._live[v] += k * times
                if not self._live[v]:
                    del self._live[v]
            self._n += times * len(values)
            return
        new = [v for v in counts if not self._live[v]]
        if len(new) > 8:
            self._low.extend(new)
            self._high.extend(-v for v in new)
            heapq.heapify(self._low)
            heapq.heapify(self._high)
        else:
            for v in new:
                heapq.heappush(self._low, v)
                heapq.heappush(self._high, -v)
        for v, k in counts.items():
            self._live[v] += k * times
        self._n += times * len(values)

    def remove(self, value: float) -> None:
        """Take away one value added before (KeyError otherwise). O(1); the heaps are cleaned
        when their top is asked for."""
        value = float(value)
        if self._live[value] <= 0:
            raise KeyError(value)
        self._live[value] -= 1
        if not self._live[value]:
            del self._live[value]
        self._n -= 1

    def min(self) -> float:
        """The smallest value (ValueError when empty). Amortised O(log size)."""
        while self._low and self._low[0] not in self._live:
            heapq.heappop(self._low)
        if not self._low:
            raise ValueError("no values")
        return self._low[0]

    def max(self) -> float:
        """The largest value (ValueError when empty). Amortised O(log size)."""
        while self._high and -self._high[0] not in self._live:
            heapq.heappop(self._high)
        if not self._high:
            raise ValueError("no values")
        return -self._high[0]

