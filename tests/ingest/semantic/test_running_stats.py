"""Exact running sums: whatever was added and taken away, the mean is that of the values left."""

from __future__ import annotations

from fractions import Fraction

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ingest.semantic.running_stats import ExactMoments, ExactSum, Extremes

finite = st.floats(min_value=-1e6, max_value=1e6, allow_nan=False, allow_infinity=False) | st.floats(
    min_value=1e-12, max_value=1e-3)


@settings(max_examples=200, deadline=None)
@given(st.lists(finite, min_size=1, max_size=30), st.data())
def test_exact_sum_is_the_correctly_rounded_mean_of_what_is_left(values: list[float], data: st.DataObject) -> None:
    gone = data.draw(st.lists(st.sampled_from(range(len(values))), unique=True, max_size=len(values) - 1))
    s, m = ExactSum(), ExactMoments()
    for v in values:
        s.add(v)
        m.add(np.array([v]))
    for k in gone:  # taken away in another order than they came
        s.add(values[k], -1)
        m.add(np.array([values[k]]), -1)
    left = [v for k, v in enumerate(values) if k not in set(gone)]
    want = float(sum(map(Fraction, left)) / len(left))
    assert s.count == m.count == len(left)
    assert s.mean() == want == float(m.mean())


def test_exact_sum_refuses_what_is_not_finite() -> None:
    s = ExactSum()
    for bad in (float("nan"), float("inf")):
        try:
            s.add(bad)
        except ValueError:
            continue
        raise AssertionError(f"{bad} accepted")
    assert np.isnan(s.mean())


@settings(max_examples=100, deadline=None)
@given(st.lists(st.sampled_from([0.5, 1.0, 1.5, 2.0, 2.5]), min_size=1, max_size=40), st.data())
def test_extremes_in_bulk_equal_one_at_a_time(values: list[float], data: st.DataObject) -> None:
    gone = data.draw(st.lists(st.sampled_from(range(len(values))), unique=True, max_size=len(values) - 1))
    one, bulk = Extremes(), Extremes()
    for v in values:
        one.add(v)
    bulk.add_many(values)
    for k in gone:
        one.remove(values[k])
    bulk.add_many([values[k] for k in gone], -1)
    assert (one.min(), one.max(), len(one)) == (bulk.min(), bulk.max(), len(bulk))
    with pytest.raises(KeyError):
        bulk.add_many([9.0], -1)
    assert len(bulk) == len(one)
