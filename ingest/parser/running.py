"""Causal estimates for the online parser: the keypoint noise and each hand's contact distance from
the frames seen so far, updated as frames arrive, in bounded memory.

The offline parser measures both on the whole recording: the noise (``keypoint_noise``, a median of
the wrists' second differences) sets the speed window (``adapted``), and the co-motion episodes set
the contact distances (``calibrate_contact``, a 90th percentile). A live stream has only its past.
Here both statistics are kept as fixed-size histograms, so an update is O(values) and a query
O(bins), whatever the stream's length:

- :class:`RunningNoise`: the median of ``|w_{i+1} - 2 w_i + w_{i-1}|`` over log-spaced bins (1 %
  wide), so the noise estimate is within about 1 % of the exact one over what was seen;
- :class:`RunningContact`: per hand, the co-motion distances over 0.5 mm bins up to ``contact_max``
  (co-motion needs the hand within it), the 90th percentile interpolated within its bin, then the
  same rule as offline (:func:`~ingest.parser.comotion.contact_rule`: own episodes, else pooled, else
  the paper's ``inhand_distance``).

Early in a stream the estimates rest on little data (the noise needs 10 values, a hand its first 10
co-motion frames); the online parser's labels of those frames are provisional, and its final pass
re-segments the whole recording with the whole recording's estimates (:mod:`ingest.parser.online`).

Examples
--------
>>> import numpy as np
>>> rng = np.random.default_rng(0)
>>> wrist = rng.normal(0, 0.004, (600, 3))  # 4 mm of keypoint noise on a still wrist
>>> noise = RunningNoise()
>>> noise.add(np.abs(wrist[2:] - 2 * wrist[1:-1] + wrist[:-2]))
>>> from ingest.parser.state_variables import keypoint_noise  # offline, exact: 0.00385
>>> round(noise.sigma(), 4), round(keypoint_noise(np.arange(600) / 30, [wrist[:, None]]), 4)
(0.0038, 0.0039)
"""

from __future__ import annotations

import math

import numpy as np

from ingest.parser.comotion import contact_rule

__all__ = ["RunningNoise", "RunningContact", "histogram_quantile"]


def histogram_quantile(counts: np.ndarray, edges: np.ndarray, q: float) -> float | None:
    """The ``q`` quantile of values binned as ``counts`` over ``edges``, linear within the bin.

    Parameters
    ----------
    counts : ndarray of int, shape (B,)
    edges : ndarray, shape (B + 1,)
        Increasing bin edges; bin b holds the values in ``[edges[b], edges[b + 1])``.
    q : float
        In [0, 1].

    Returns
    -------
    float or None
        None when ``counts`` is all zero.

    Notes
    -----
    O(B). Off by at most one bin width from the exact quantile of the values.

    Examples
    --------
    >>> import numpy as np
    >>> histogram_quantile(np.array([0, 10, 0, 10]), np.arange(5.0), 0.5)  # half of the mass by the end of bin 1
    2.0
    >>> histogram_quantile(np.zeros(3, int), np.arange(4.0), 0.9) is None
    True
    """
    total = int(counts.sum())
    if total == 0:
        return None
    target = q * total
    cum = np.cumsum(counts)
    b = int(np.searchsorted(cum, target - 1e-9, side="left"))
    below = float(cum[b - 1]) if b else 0.0
    frac = (target - below) / counts[b] if counts[b] else 0.0
    return float(edges[b] + frac * (edges[b + 1] - edges[b]))


class RunningNoise:
    """Causal :func:`~ingest.parser.state_variables.keypoint_noise`: the median absolute second
    difference of the wrists seen so far, from a histogram of 1 %-wide log bins (1 um to 10 m).

    ``sigma = 1.4826 * median / sqrt(6)`` as offline; 0.0 until 10 values were added.

    Notes
    -----
    :meth:`add` is O(values), :meth:`sigma` O(bins) (1,621 bins, 13 kB). The median is the bin's
    geometric centre: within about 1 % of the exact median of the values added.

    Examples
    --------
    >>> import numpy as np
    >>> n = RunningNoise()
    >>> n.sigma()
    0.0
    >>> n.add(np.full(30, 0.006))  # |second differences| of 6 mm: sigma = 1.4826 * 0.006 / sqrt(6)
    >>> round(n.sigma(), 4)
    0.0036
    """

    LOW = 1e-6
    RATIO = 1.01
    BINS = int(math.ceil(math.log(1e7) / math.log(1.01)))

    def __init__(self) -> None:
        self.counts = np.zeros(self.BINS + 1, np.int64)  # bin 0: below LOW (a still, exact tracker)

    def add(self, values: np.ndarray) -> None:
        """Add absolute second differences (any shape; NaN and inf are left out)."""
        v = np.asarray(values, dtype=float).ravel()
        v = v[np.isfinite(v)]
        if v.size == 0:
            return
        k = np.zeros(v.size, np.int64)
        pos = v >= self.LOW
        k[pos] = 1 + np.floor(np.log(v[pos] / self.LOW) / math.log(self.RATIO)).astype(np.int64)
        self.counts += np.bincount(np.clip(k, 0, self.BINS), minlength=self.BINS + 1)

    def sigma(self) -> float:
        """The noise estimate, m (0.0 with fewer than 10 values)."""
        total = int(self.counts.sum())
        if total < 10:
            return 0.0
        b = int(np.searchsorted(np.cumsum(self.counts), total / 2.0, side="left"))
        median = 0.0 if b == 0 else self.LOW * self.RATIO ** (b - 0.5)
        return float(1.4826 * median / math.sqrt(6.0))


class RunningContact:
    """Causal :func:`~ingest.parser.comotion.calibrate_contact`: each hand's contact distance from the
    co-motion episodes seen so far.

    Parameters
    ----------
    hand_ids : list of str
    inhand_distance, margin, contact_max : float
        As for :func:`~ingest.parser.comotion.calibrate_contact`.
    min_frames : int
        Co-motion frames a hand needs for its own estimate.
    resolution : float
        Bin width, m.

    Notes
    -----
    :meth:`add` is O(N * H * O) for N frames, :meth:`estimate` O(H * contact_max / resolution).

    Examples
    --------
    A hand 4.5 cm off an object it carries for 30 frames, a second hand that never carries:

    >>> import numpy as np
    >>> rc = RunningContact(["a", "b"], inhand_distance=0.05, margin=0.015, contact_max=0.12)
    >>> rc.estimate()[1]["a"]["source"]
    'default'
    >>> d = np.full((30, 2, 1), 0.045)
    >>> co = np.zeros_like(d, bool); co[:, 0] = True
    >>> rc.add(d, co)
    >>> contact, report = rc.estimate()
    >>> contact.round(3).tolist(), report["b"]["source"]
    ([0.06, 0.06], 'recording')
    """

    def __init__(self, hand_ids: list[str], inhand_distance: float, margin: float, contact_max: float,
                 min_frames: int = 10, resolution: float = 0.0005):
        self.hand_ids = list(hand_ids)
        self.inhand_distance, self.margin, self.contact_max = inhand_distance, margin, contact_max
        self.min_frames = min_frames
        bins = max(1, int(math.ceil(max(contact_max, resolution) / resolution)))
        self.edges = np.arange(bins + 1) * resolution
        self.counts = np.zeros((len(self.hand_ids), bins), np.int64)

    def add(self, hand_object: np.ndarray, comoving: np.ndarray) -> None:
        """Add frames: hand-object distances (N, H, O), m, and their co-motion mask (N, H, O)."""
        bins = self.counts.shape[1]
        for h in range(len(self.hand_ids)):
            d = hand_object[:, h][comoving[:, h]]
            d = d[np.isfinite(d)]
            if d.size:
                k = np.clip((d / (self.edges[1] - self.edges[0])).astype(np.int64), 0, bins - 1)
                self.counts[h] += np.bincount(k, minlength=bins)

    def estimate(self) -> tuple[np.ndarray, dict]:
        """Per hand, the contact distance (m) and the report of :func:`~ingest.parser.comotion.contact_rule`."""
        offsets = [histogram_quantile(c, self.edges, 0.9) for c in self.counts]
        pooled = self.counts.sum(axis=0)
        return contact_rule(offsets, [int(c.sum()) for c in self.counts], histogram_quantile(pooled, self.edges, 0.9),
                            int(pooled.sum()), self.hand_ids, self.inhand_distance, self.margin, self.contact_max,
                            self.min_frames)
