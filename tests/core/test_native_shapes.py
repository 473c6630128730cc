"""The compiled kernels' wrappers refuse, naming themselves, arrays the C code would read out
of bounds (a wrong width, a wrong count, strided components, another dtype): a ValueError,
never a crash or a result read from beyond the array."""

from __future__ import annotations

import numpy as np
import pytest

from pdmp_cli.core import native

pytestmark = pytest.mark.kernels

Q = np.tile([1.0, 0.0, 0.0, 0.0], (5, 1))
ODD = np.zeros(5, dtype=[("q", "f8", 4), ("flag", "u1")])["q"]  # rows 33 bytes apart


def fast() -> native.Kernels:
    k = native.kernels()
    assert k is not None, "pdmp_cli._kernels was not built"
    return k


CASES = [
    ("quat_multiply", lambda k: k.quat_multiply(Q, Q[:3])),
    ("quat_multiply", lambda k: k.quat_multiply(Q[:, :3], Q)),
    ("geodesic", lambda k: k.geodesic(Q, np.ones((5, 3)))),
    ("quat_log", lambda k: k.quat_log(Q[:, :3])),
    ("quat_log", lambda k: k.quat_log(Q.astype(np.float32))),
    ("quat_log", lambda k: k.quat_log(np.zeros((5, 8))[:, ::2])),
    ("quat_exp", lambda k: k.quat_exp(np.zeros((5, 4)))),
    ("quat_exp", lambda k: k.quat_exp(np.zeros((5, 3)), mu=np.ones(3))),
    ("slerp", lambda k: k.slerp(np.arange(5.0), Q[:4], np.arange(3.0))),
    ("slerp", lambda k: k.slerp(np.arange(0.0), Q[:0], np.arange(3.0))),
    ("slerp", lambda k: k.slerp(np.zeros(1), Q[:1], np.arange(3.0))),
    ("quat_multiply", lambda k: k.quat_multiply(ODD, Q[0])),
    ("geodesic", lambda k: k.geodesic(ODD, Q[0])),
    ("quat_log", lambda k: k.quat_log(ODD)),
    ("karcher_steps", lambda k: k.karcher_steps(ODD, Q[0], True, 1e-12, 10)),
    ("fourier_design", lambda k: k.fourier_design(np.zeros((3, 2)), 4)),
    ("fourier_design", lambda k: k.fourier_design(np.zeros(3), -1)),
    ("karcher_steps", lambda k: k.karcher_steps(Q[:, :3], Q[0], True, 1e-12, 10)),
    ("karcher_steps", lambda k: k.karcher_steps(Q, Q[0, :3], True, 1e-12, 10)),
    ("tangent_output", lambda k: k.tangent_output(np.zeros((5, 3)), np.zeros((4, 3)), Q[0], 1.0)),
    (
        "tangent_output",
        lambda k: k.tangent_output(np.zeros((5, 3)), np.zeros((5, 3)), Q[0, :3], 1.0),
    ),
    (
        "hold_recurrence",
        lambda k: k.hold_recurrence(
            np.eye(2), (np.ones(2),) * 3, np.zeros((2, 3)), np.zeros((4, 3))
        ),
    ),
    (
        "hold_recurrence",
        lambda k: k.hold_recurrence(
            np.eye(3), (np.ones(2),) * 3, np.zeros((2, 3)), np.zeros((5, 3))
        ),
    ),
    (
        "hold_recurrence",
        lambda k: k.hold_recurrence(
            np.eye(2), (np.ones(2),) * 3, np.zeros((2, 2)), np.zeros((5, 3))
        ),
    ),
    (
        "hold_recurrence",
        lambda k: k.hold_recurrence(
            np.eye(2), (np.ones(3),) * 3, np.zeros((2, 3)), np.zeros((5, 3))
        ),
    ),
    ("forcing_steps", lambda k: k.forcing_steps(0, -1, 0.1, np.ones((5, 3)), 2.0, np.ones(3))),
    ("forcing_steps", lambda k: k.forcing_steps(0, 3, 0.1, np.ones(5), 2.0, np.ones(3))),
    ("parse_columns", lambda k: k.parse_columns(b"1,2\n", 0, ",", [0, 1], [True])),
    ("parse_columns", lambda k: k.parse_columns(b"1,2\n", 0, ",", [0, -1], [True, True])),
]


@pytest.mark.parametrize(
    ("name", "call"), CASES, ids=[f"{n}-{i}" for i, (n, _) in enumerate(CASES)]
)
def test_a_wrapper_refuses_what_its_kernel_would_misread(name: str, call) -> None:
    with pytest.raises(ValueError, match=f"^{name}: "):
        call(fast())


def test_the_shapes_the_wrappers_take_still_pass() -> None:
    """The checks refuse only what is wrong: strided rows of adjacent components and a single
    quaternion for every row are what callers give."""
    k = fast()
    rows = np.tile(Q, (1, 2))[:, 4:]  # rows strided by 8 doubles, components adjacent
    np.testing.assert_array_equal(k.quat_multiply(rows, Q[0]), Q)
    np.testing.assert_array_equal(k.geodesic(Q[0], rows), np.zeros(5))
    np.testing.assert_array_equal(k.quat_log(rows), np.zeros((5, 3)))
