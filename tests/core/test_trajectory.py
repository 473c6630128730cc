"""Validation of raw samples into a Trajectory."""

from __future__ import annotations

import numpy as np
import pytest

from pdmp_cli.core.errors import InputError
from pdmp_cli.core.rotations import quaternion as quat
from pdmp_cli.core.trajectory import is_uniform, resample_uniform, trajectory_from_samples


def samples(n: int = 20):
    t = np.arange(n) * 0.01
    q = quat.exp(np.column_stack([0.1 * np.sin(t), 0.05 * t, 0 * t]))
    return t, q


def test_int64_nanoseconds_keep_precision() -> None:
    t0 = 1_700_000_000_123_456_789
    t = t0 + np.arange(10, dtype=np.int64) * 1_000_001
    q = np.tile(quat.IDENTITY, (10, 1))
    traj = trajectory_from_samples(t, q)
    # float64(t0) alone would be off by up to 128 ns; subtracting first keeps every nanosecond.
    np.testing.assert_allclose(traj.t_s, np.arange(10) * 1.000001e-3, rtol=0, atol=1e-15)


@pytest.mark.parametrize(
    ("mutate", "match"),
    [
        (lambda t, q: q.__setitem__((3, 1), np.nan), "NaN"),
        (lambda t, q: q.__setitem__((4, slice(None)), 0.0), "zero-norm"),
        (lambda t, q: q.__setitem__((5, slice(None)), q[5] * 2.0), "norm farther"),
        (lambda t, q: t.__setitem__(6, t[5]), "duplicate"),
        (lambda t, q: t.__setitem__(7, t[3]), "non-monotonic"),
        (lambda t, q: t.__setitem__(2, np.inf), "infinite"),
    ],
)
def test_bad_rows_are_refused_then_dropped(mutate, match) -> None:
    t, q = samples()
    mutate(t, q)
    with pytest.raises(InputError, match=match) as err:
        trajectory_from_samples(t, q, row_offset=2)
    assert "use drop_invalid=True to drop them" in str(err.value)
    traj = trajectory_from_samples(t, q, drop_invalid=True)
    assert len(traj) == 19
    assert any("dropped 1 row" in n for n in traj.notes)


def test_rows_are_named_in_file_lines() -> None:
    t, q = samples()
    q[[3, 9]] = np.nan
    with pytest.raises(InputError, match=r"2 row\(s\).*row 5, 11"):
        trajectory_from_samples(t, q, row_offset=2)


def test_near_unit_norms_are_normalised_with_a_note() -> None:
    t, q = samples()
    q[2] *= 1.005
    traj = trajectory_from_samples(t, q)
    np.testing.assert_allclose(np.linalg.norm(traj.q_wxyz, axis=1), 1.0, atol=1e-15)
    assert any("normalised 1" in n for n in traj.notes)


@pytest.mark.parametrize("n", [0, 1, 7])
def test_too_few_samples(n: int) -> None:
    t, q = samples(max(n, 1))
    with pytest.raises(InputError, match=r"no samples|too few"):
        trajectory_from_samples(t[:n], q[:n])


def test_resample_uniform_grid() -> None:
    t = np.array([0.0, 0.01, 0.021, 0.029, 0.04, 0.05, 0.061, 0.07, 0.08])
    q = quat.exp(np.column_stack([t, 0 * t, 0 * t]))
    traj = trajectory_from_samples(t, q)
    assert not is_uniform(traj.t_s)
    out = resample_uniform(traj)
    assert is_uniform(out.t_s)
    np.testing.assert_allclose(quat.log(out.q_wxyz)[:, 0], out.t_s, atol=1e-15)
