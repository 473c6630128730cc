"""The vectorised fixed-point CSV formatter against Python's own formatting."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from pdmp_cli.core import native
from pdmp_cli.io.fastcsv import format_table


def parse(text: bytes) -> np.ndarray:
    return np.array(
        [[float(c) for c in line.split(",")] for line in text.decode().split("\n")[1:-1]]
    )


@settings(max_examples=200)
@given(arrays(np.float64, st.integers(1, 40), elements=st.floats(-1e6, 1e6)), st.integers(0, 9))
def test_values_print_as_python_rounds_them(values: np.ndarray, decimals: int) -> None:
    text = format_table([values], [decimals], "v")
    lines = text.decode().split("\n")[1:-1]
    for v, line in zip(values, lines, strict=True):
        expected = float(f"{abs(v):.{decimals}f}")
        # last-digit rounding only, plus the float spacing of the value itself
        assert abs(abs(float(line)) - expected) <= 10.0**-decimals + 8 * np.spacing(abs(v))
        assert not line.endswith(".") and (decimals == 0 or "." not in line or line[-1] != "0")
        if float(line) != 0:
            assert (float(line) < 0) == (v < 0)


def test_exact_cases_and_fallback() -> None:
    values = np.array([0.0, -0.0, 1.0, -1e-20, 123.5, -7.25, 10.0, 0.5, -0.05, 1e300, np.nan])
    text = format_table([values[:9]], [3], "v").decode().split("\n")
    assert text == ["v", "0", "0", "1", "0", "123.5", "-7.25", "10", "0.5", "-0.05", ""]
    # Out-of-range or non-finite columns are written with repr, exactly.
    text = format_table([values], [3], "v").decode().split("\n")[1:-1]
    assert [float(x) for x in text[:-1]] == list(values[:-1]) and text[-1] == "nan"


def test_unit_quaternions_keep_their_norm() -> None:
    q = np.random.default_rng(0).normal(size=(1000, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    back = parse(format_table(list(q.T), [15] * 4, "qw,qx,qy,qz"))
    assert np.abs(back - q).max() <= 5e-16 + 1e-16
    assert np.abs(np.linalg.norm(back, axis=1) - 1).max() < 2e-15


@settings(max_examples=150, deadline=None)
@given(
    arrays(
        np.float64,
        st.tuples(st.integers(1, 30), st.integers(1, 5)),
        elements=st.one_of(
            st.floats(-1e6, 1e6), st.sampled_from([0.0, -0.0, 5e-16, -5e-16, 0.5, -0.05, 1e-9])
        ),
    ),
    st.lists(st.integers(0, 15), min_size=5, max_size=5),
)
def test_compiled_formatter_writes_the_same_bytes(table: np.ndarray, decimals: list[int]) -> None:
    import os

    decimals = decimals[: table.shape[1]]
    # Keep |v| 10^d below 2^53: the range where both paths print exact fixed point.
    table = np.where(np.abs(table) * 10.0 ** np.array(decimals) < 2**52, table, 1.5)
    cols = list(table.T)
    compiled = format_table(cols, decimals, "h")
    os.environ["PDMP_KERNELS"] = "python"
    try:
        reference = format_table(cols, decimals, "h")
    finally:
        del os.environ["PDMP_KERNELS"]
    assert native.kernels() is not None, "pdmp_cli._kernels was not built"
    assert compiled == reference


def test_large_tables_split_over_threads_give_the_same_bytes() -> None:
    import os

    rng = np.random.default_rng(5)
    cols = [np.arange(250_001) * 1e-3, *rng.normal(size=(3, 250_001))]
    decimals = [9, 15, 15, 9]
    compiled = format_table(cols, decimals, "t,a,b,c")
    os.environ["PDMP_KERNELS"] = "python"
    try:
        reference = format_table(cols, decimals, "t,a,b,c")
    finally:
        del os.environ["PDMP_KERNELS"]
    assert native.kernels() is not None, "pdmp_cli._kernels was not built"
    assert compiled == reference
