"""pdmp's median and quantile equal numpy's, bit for bit, on 1-D float arrays."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from pdmp_cli.core import stats

FLOATS = hnp.arrays(
    np.float64,
    st.integers(1, 60),
    elements=st.floats(-1e6, 1e6, allow_nan=False) | st.sampled_from([0.0, 1.0, -1.0, 1e-300]),
)


@settings(max_examples=500, deadline=None)
@given(x=FLOATS)
def test_median_is_numpy_s(x: np.ndarray) -> None:
    assert stats.median(x) == float(np.median(x))


@settings(max_examples=500, deadline=None)
@given(x=FLOATS, q=st.floats(0.0, 1.0) | st.sampled_from([0.0, 0.05, 0.5, 0.9, 0.95, 1.0]))
def test_quantile_is_numpy_s(x: np.ndarray, q: float) -> None:
    assert stats.quantile(x, q) == float(np.quantile(x, q))


@pytest.mark.parametrize("fn", [stats.median, lambda x: stats.quantile(x, 0.3)])
def test_nan_in_nan_out(fn) -> None:
    assert np.isnan(fn(np.array([1.0, np.nan, 3.0])))
    assert np.isnan(fn(np.array([np.nan, 2.0])))


def test_empty_is_nan_and_out_of_range_is_refused() -> None:
    assert np.isnan(stats.median(np.array([])))
    assert np.isnan(stats.quantile(np.array([]), 0.5))
    with pytest.raises(ValueError, match=r"\[0, 1\]"):
        stats.quantile(np.array([1.0]), 1.5)
