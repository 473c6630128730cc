"""Quaternion kernels against scipy's Rotation, and their properties (hypothesis)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from scipy.spatial.transform import Rotation

from pdmp_cli.core.rotations import quaternion as quat


def wxyz_to_xyzw(q: np.ndarray) -> np.ndarray:
    return np.roll(q, -1, axis=-1)


def xyzw_to_wxyz(q: np.ndarray) -> np.ndarray:
    return np.roll(q, 1, axis=-1)


@pytest.fixture
def random_q() -> np.ndarray:
    return xyzw_to_wxyz(Rotation.random(500, random_state=1).as_quat())


finite = st.floats(-1.0, 1.0, allow_nan=False, allow_infinity=False)
unit_quaternions = (
    arrays(np.float64, 4, elements=finite)
    .filter(lambda v: np.linalg.norm(v) > 1e-3)
    .map(lambda v: v / np.linalg.norm(v))
)
tangents = arrays(np.float64, 3, elements=st.floats(-1.5, 1.5, allow_nan=False)).filter(
    lambda v: np.linalg.norm(v) < np.pi - 1e-6
)


def test_convention_is_wxyz_hamilton() -> None:
    # i * j = k in the Hamilton convention, scalar first.
    i = np.array([0.0, 1.0, 0.0, 0.0])
    j = np.array([0.0, 0.0, 1.0, 0.0])
    np.testing.assert_array_equal(quat.multiply(i, j), [0.0, 0.0, 0.0, 1.0])
    # Exp(zeta) rotates by 2 |zeta|: zeta = (pi/4) z is a quarter turn about z.
    q = quat.exp(np.array([0.0, 0.0, np.pi / 4]))
    rot = Rotation.from_quat(wxyz_to_xyzw(q))
    np.testing.assert_allclose(rot.apply([1.0, 0.0, 0.0]), [0.0, 1.0, 0.0], atol=1e-15)


def test_product_matches_scipy(random_q: np.ndarray) -> None:
    p, q = random_q[:250], random_q[250:]
    expected = (Rotation.from_quat(wxyz_to_xyzw(p)) * Rotation.from_quat(wxyz_to_xyzw(q))).as_quat()
    got = quat.multiply(p, q)
    # Same rotation, possibly opposite sign.
    assert np.allclose(np.abs(np.sum(got * xyzw_to_wxyz(expected), axis=1)), 1.0, atol=1e-14)


def test_conjugate_is_scipy_inverse(random_q: np.ndarray) -> None:
    inv = xyzw_to_wxyz(Rotation.from_quat(wxyz_to_xyzw(random_q)).inv().as_quat())
    got = quat.conjugate(random_q)
    assert np.allclose(np.abs(np.sum(got * inv, axis=1)), 1.0, atol=1e-14)


def test_log_is_half_rotation_vector(random_q: np.ndarray) -> None:
    q = np.where(random_q[:, :1] < 0, -random_q, random_q)  # w >= 0: shortest rotation vector
    rotvec = Rotation.from_quat(wxyz_to_xyzw(q)).as_rotvec()
    np.testing.assert_allclose(2.0 * quat.log(q), rotvec, atol=1e-13)


def test_exp_matches_scipy_rotvec() -> None:
    rotvec = np.random.default_rng(2).normal(size=(300, 3))
    rotvec *= (np.pi * 0.999) / np.maximum(np.linalg.norm(rotvec, axis=1, keepdims=True), np.pi)
    expected = xyzw_to_wxyz(Rotation.from_rotvec(rotvec).as_quat())
    got = quat.exp(0.5 * rotvec)
    assert np.allclose(np.abs(np.sum(got * expected, axis=1)), 1.0, atol=1e-14)


def test_geodesic_distance_matches_scipy(random_q: np.ndarray) -> None:
    p, q = random_q[:250], random_q[250:]
    rp, rq = Rotation.from_quat(wxyz_to_xyzw(p)), Rotation.from_quat(wxyz_to_xyzw(q))
    expected = (rp * rq.inv()).magnitude()
    np.testing.assert_allclose(quat.geodesic_distance(p, q), expected, atol=1e-12)


@pytest.mark.parametrize("angle", [1e-12, 1e-9, 1e-6, 1e-3])
def test_small_angles_keep_precision(angle: float) -> None:
    axis = np.array([0.6, -0.8, 0.0])
    q = quat.exp(0.5 * angle * axis)
    np.testing.assert_allclose(quat.log(q), 0.5 * angle * axis, rtol=1e-12)
    np.testing.assert_allclose(quat.geodesic_distance(q, quat.IDENTITY), angle, rtol=1e-12)
    # Composed with a base orientation the components carry ~1e-17 rounding, so the angle is
    # good to ~1e-16 absolute; 2 arccos(|<p, q>|) loses everything below ~1e-8.
    base = quat.exp(np.array([0.3, 0.2, -0.1]))
    p = quat.multiply(q, base)
    assert abs(quat.geodesic_distance(p, base) - angle) < 1e-15
    if angle <= 1e-9:
        naive = 2.0 * np.arccos(min(1.0, abs(float(p @ base))))
        assert abs(naive - angle) > 1e3 * abs(quat.geodesic_distance(p, base) - angle)


def test_log_near_pi_is_precise() -> None:
    half = np.pi / 2 - 1e-9  # rotation of pi - 2e-9 rad
    axis = np.array([0.0, 0.0, 1.0])
    q = quat.exp(half * axis)
    np.testing.assert_allclose(quat.log(q), half * axis, rtol=1e-14)


def test_identity_and_antipode_logs_are_zero() -> None:
    np.testing.assert_array_equal(quat.log(quat.IDENTITY), np.zeros(3))
    np.testing.assert_array_equal(quat.exp(np.zeros(3)), quat.IDENTITY)


@given(tangents)
def test_log_inverts_exp_inside_domain(zeta: np.ndarray) -> None:
    np.testing.assert_allclose(quat.log(quat.exp(zeta)), zeta, atol=1e-12)


@given(unit_quaternions.filter(lambda q: np.linalg.norm(q[1:]) > 0 or q[0] > 0))
def test_exp_inverts_log(q: np.ndarray) -> None:
    # Log's domain is S^3 without -1 (Assumption 2).
    np.testing.assert_allclose(quat.exp(quat.log(q)), q, atol=1e-12)


@given(tangents, unit_quaternions)
def test_exp_mu_log_mu_round_trip_and_unit_norm(zeta: np.ndarray, mu: np.ndarray) -> None:
    q = quat.exp_mu(zeta, mu)
    assert abs(np.linalg.norm(q) - 1.0) < 1e-14
    np.testing.assert_allclose(quat.log_mu(q, mu), zeta, atol=1e-11)


@given(unit_quaternions, unit_quaternions)
def test_distance_is_sign_invariant_and_symmetric(p: np.ndarray, q: np.ndarray) -> None:
    d = quat.geodesic_distance(p, q)
    assert 0.0 <= d <= np.pi + 1e-15
    np.testing.assert_allclose(quat.geodesic_distance(-p, q), d, atol=1e-12)
    np.testing.assert_allclose(quat.geodesic_distance(p, -q), d, atol=1e-12)
    np.testing.assert_allclose(quat.geodesic_distance(q, p), d, atol=1e-12)


@settings(max_examples=50)
@given(st.integers(0, 2**32 - 1))
def test_make_continuous_flips_to_antipode_not_conjugate(seed: int) -> None:
    rng = np.random.default_rng(seed)
    q = quat.exp(np.cumsum(rng.normal(scale=0.05, size=(50, 3)), axis=0))
    signs = np.where(rng.random(50) < 0.3, -1.0, 1.0)
    fixed = quat.make_continuous(q * signs[:, None])
    assert np.all(np.einsum("ij,ij->i", fixed[1:], fixed[:-1]) >= 0)
    # Each row is +-(the original), so every rotation is preserved.
    np.testing.assert_allclose(np.abs(np.sum(fixed * q, axis=1)), 1.0, atol=1e-14)
    np.testing.assert_allclose(fixed[0], q[0] * signs[0])


def test_karcher_mean_of_symmetric_set_is_centre() -> None:
    centre = quat.exp(np.array([0.4, -0.2, 1.2]))
    offsets = 0.3 * np.array(
        [[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1.0]]
    )
    q = quat.exp_mu(offsets, centre)
    q[::2] *= -1  # the mean ignores signs
    mu = quat.karcher_mean(q)
    assert quat.geodesic_distance(mu, centre) < 1e-12
    # It is a true Riemannian mean: tangent coordinates at it average to zero.
    aligned = quat.make_continuous(np.vstack([mu, q]))[1:]
    assert np.linalg.norm(quat.log_mu(aligned, mu).mean(axis=0)) < 1e-12


def test_karcher_mean_differs_from_chordal_mean() -> None:
    q = quat.exp(np.array([[0.0, 0.0, 0.0], [1.2, 0.0, 0.0], [0.0, 1.2, 0.0]]))
    mu = quat.karcher_mean(q)
    assert np.linalg.norm(quat.log_mu(q, mu).mean(axis=0)) < 1e-12
    chordal = quat.normalize(q.mean(axis=0))
    assert np.linalg.norm(quat.log_mu(q, chordal).mean(axis=0)) > 1e-3


def test_slerp_resample_hits_nodes_and_midpoints() -> None:
    t = np.array([0.0, 1.0, 3.0])
    q = quat.exp(np.array([[0.0, 0.0, 0.0], [0.2, 0.0, 0.0], [0.2, 0.4, 0.0]]))
    out = quat.slerp_resample(t, q, np.array([0.0, 0.5, 1.0, 3.0]))
    np.testing.assert_allclose(out[[0, 2, 3]], q, atol=1e-15)
    np.testing.assert_allclose(out[1], quat.exp(np.array([0.1, 0.0, 0.0])), atol=1e-15)


def test_angular_velocity_from_tangent_matches_finite_differences() -> None:
    t = np.linspace(0.0, 1.0, 20001)
    zeta = np.column_stack([0.8 * np.sin(3 * t), 0.5 * np.cos(2 * t), 0.3 * t])
    zeta_dot = np.column_stack([2.4 * np.cos(3 * t), -1.0 * np.sin(2 * t), 0.3 + 0 * t])
    mu = quat.exp(np.array([0.3, -0.6, 0.2]))
    q = quat.exp_mu(zeta, mu)
    numeric = quat.angular_velocity(t, q)
    analytic = quat.angular_velocity_from_tangent(zeta, zeta_dot)
    np.testing.assert_allclose(numeric[1:-1], analytic[1:-1], atol=1e-6)
    # Exact world-frame check with scipy: R(t+h) R(t)^T ~ exp(omega h).
    r = Rotation.from_quat(wxyz_to_xyzw(q))
    rel = (r[2:] * r[:-2].inv()).as_rotvec() / (t[2:] - t[:-2])[:, None]
    np.testing.assert_allclose(rel, analytic[1:-1], atol=1e-6)


def test_rotate_vectors_matches_scipy(random_q: np.ndarray) -> None:
    v = np.random.default_rng(3).normal(size=(500, 3))
    expected = Rotation.from_quat(wxyz_to_xyzw(random_q)).apply(v)
    np.testing.assert_allclose(quat.rotate_vectors(random_q, v), expected, atol=1e-14)


@pytest.mark.parametrize("faults", ["boundaries", "values"])
def test_checker_over_pieces_equals_one_check(faults: str) -> None:
    from pdmp_cli.core.rotations.checks import TrajectoryChecker, check_trajectory

    rng = np.random.default_rng(8)
    q = quat.make_continuous(quat.normalize(rng.normal(size=(500, 4))))
    t = np.arange(500) * 0.01
    if faults == "boundaries":
        q[250] *= -1.0  # a sign flip exactly at a piece boundary
        t[100] = t[99]  # a repeated stamp at another
        expected = {"sign continuity": 250, "monotonic time": 100}
    else:
        q[377, 1] = np.nan
        q[420] *= 1.1
        expected = {"finite": 377, "unit norm": 377}
    whole = check_trajectory(t, q, tol=1e-9)
    checker = TrajectoryChecker(tol=1e-9)
    for a, b in ((0, 100), (100, 250), (250, 251), (251, 500)):
        checker.feed(t[a:b], q[a:b])
    assert checker.report() == whole
    failed = {r.name: r.worst_row for r in whole.results if not r.ok}
    assert {k: failed.get(k) for k in expected} == expected


def test_scalar_last_conversions_match_scipy_and_invert() -> None:
    from scipy.spatial.transform import Rotation

    from pdmp_cli.core.rotations.quaternion import wxyz_from_xyzw, xyzw_from_wxyz

    xyzw = Rotation.random(20, random_state=4).as_quat()  # scipy is scalar last
    wxyz = wxyz_from_xyzw(xyzw)
    np.testing.assert_array_equal(wxyz[:, 0], xyzw[:, 3])
    np.testing.assert_array_equal(xyzw_from_wxyz(wxyz), xyzw)
    assert wxyz_from_xyzw(xyzw[0]).shape == (4,)


@pytest.mark.kernels
def test_compiled_hamilton_product_has_the_bits_of_the_numpy_one(monkeypatch) -> None:
    """Many rows go through the compiled loop; it must give the reference's bits exactly
    (strided rows and one quaternion against many included)."""
    from pdmp_cli.core import native

    assert native.kernels() is not None, "pdmp_cli._kernels was not built"
    rng = np.random.default_rng(12)
    wide = rng.normal(size=(6000, 8))
    rows = rng.normal(size=(3000, 4))
    one = rng.normal(size=4)
    cases = [(wide[::2, 2:6], rows), (rows, one), (one, rows), (rows[1:], rows[:-1])]
    fast = [quat.multiply(p, q) for p, q in cases]
    monkeypatch.setenv("PDMP_KERNELS", "python")
    for (p, q), got in zip(cases, fast, strict=True):
        np.testing.assert_array_equal(got, quat.multiply(p, q))


@pytest.mark.kernels
def test_compiled_log_and_distance_are_numpys_to_an_ulp(monkeypatch) -> None:
    """Log and the geodesic distance of many rows run compiled with the C library's atan2,
    which may differ from NumPy's in the last bit and nowhere else; scipy is the oracle of both."""
    from pdmp_cli.core import native

    assert native.kernels() is not None, "pdmp_cli._kernels was not built"
    rng = np.random.default_rng(13)
    a = rng.normal(size=(5000, 4))
    a /= np.linalg.norm(a, axis=1, keepdims=True)
    a[7] = [1.0, 0.0, 0.0, 0.0]  # the identity: Log 0
    b = a + 1e-7 * rng.normal(size=a.shape)  # small angles keep their precision
    b /= np.linalg.norm(b, axis=1, keepdims=True)
    far = b[::-1].copy()  # (contiguous: a reversed view would take the NumPy path)
    fast_log = quat.log(a)
    fast_near, fast_far = quat.geodesic_distance(a, b), quat.geodesic_distance(a, far)
    monkeypatch.setenv("PDMP_KERNELS", "python")
    np.testing.assert_allclose(fast_log, quat.log(a), rtol=0, atol=1e-15)
    np.testing.assert_allclose(fast_near, quat.geodesic_distance(a, b), rtol=1e-15, atol=0)
    np.testing.assert_allclose(fast_far, quat.geodesic_distance(a, far), rtol=0, atol=1e-15)
    assert np.all(fast_log[7] == 0.0)
    angles = Rotation.from_quat(quat.xyzw_from_wxyz(a)).inv() * Rotation.from_quat(
        quat.xyzw_from_wxyz(far)
    )
    np.testing.assert_allclose(fast_far, angles.magnitude(), atol=1e-12)


@pytest.mark.kernels
def test_compiled_karcher_steps_are_the_numpy_loops(monkeypatch) -> None:
    """The path mean and the Karcher mean iterate in C for 64+ rows: the same means as the NumPy
    loop to rounding (blocked sums), the same warning when they cannot converge, and scipy's
    mean for a concentrated set of rotations."""
    import warnings

    from pdmp_cli.core import native

    assert native.kernels() is not None, "pdmp_cli._kernels was not built"
    rng = np.random.default_rng(14)
    turn = quat.make_continuous(quat.exp(np.outer(np.sin(np.linspace(0, 6, 3000)), [1.9, 0, 0.4])))
    cloud = quat.exp(0.1 * rng.normal(size=(5000, 3)))
    flipped = cloud * rng.choice([-1.0, 1.0], size=(len(cloud), 1))
    wide = quat.make_continuous(quat.exp(0.9 * rng.normal(size=(2000, 3))))

    def means() -> list:
        quat._path_mean_memo.clear()
        out = [quat.path_mean(turn), quat.path_mean(cloud), quat.karcher_mean(flipped)]
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            out.append(quat.path_mean(wide, max_iter=3))
        return [*out, [str(w.message) for w in caught]]

    fast = means()
    monkeypatch.setenv("PDMP_KERNELS", "python")
    slow = means()
    for got, want in zip(fast[:4], slow[:4], strict=True):
        np.testing.assert_allclose(got, want, rtol=0, atol=2e-15)
    assert fast[4] == slow[4] == ["the path mean did not converge in 3 iterations"]
    oracle = Rotation.from_quat(quat.xyzw_from_wxyz(flipped)).mean().as_quat()
    assert float(quat.geodesic_distance(fast[2], quat.wxyz_from_xyzw(oracle))) < 1e-4


def test_matrix_from_quaternion_is_scipys_and_rotates_as_the_product() -> None:
    rng = np.random.default_rng(15)
    q = rng.normal(size=(500, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    r = quat.matrix_from_quaternion(q)
    oracle = Rotation.from_quat(quat.xyzw_from_wxyz(q)).as_matrix()
    np.testing.assert_allclose(r, oracle, rtol=0, atol=4e-15)
    np.testing.assert_array_equal(r, quat.matrix_from_quaternion(-q))
    v = rng.normal(size=(500, 3))
    np.testing.assert_allclose(np.einsum("nij,nj->ni", r, v), quat.rotate_vectors(q, v), atol=1e-14)
    assert quat.matrix_from_quaternion(q[0]).shape == (3, 3)


@pytest.mark.kernels
def test_compiled_exp_and_slerp_are_numpys_to_ulps(monkeypatch) -> None:
    """Exp, Exp times a centre, and slerp at new times run compiled for 64+ rows (the C
    library's sin, cos and atan2); NumPy's paths agree to a few ulps, zero vectors included,
    and scipy's Slerp is the oracle of the interpolation."""
    from scipy.spatial.transform import Slerp

    from pdmp_cli.core import native

    assert native.kernels() is not None, "pdmp_cli._kernels was not built"
    rng = np.random.default_rng(16)
    zeta = rng.normal(size=(3000, 3)) * np.logspace(-12, 0.4, 3000)[:, None]
    zeta[5] = 0.0
    strided = rng.normal(size=(2000, 5))[:, 1:4]
    mu = quat.exp(np.array([0.3, -0.2, 0.9]))
    t = np.cumsum(rng.uniform(0.5, 1.5, 500))
    q = quat.make_continuous(quat.exp(np.cumsum(0.05 * rng.normal(size=(500, 3)), axis=0)))
    t_new = np.concatenate([[t[0], t[-1]], rng.uniform(t[0], t[-1], 700), t[10:20]])
    fast = [
        quat.exp(zeta),
        quat.exp(strided),
        quat.exp_mu(zeta, mu),
        quat.slerp_resample(t, q, t_new),
    ]
    monkeypatch.setenv("PDMP_KERNELS", "python")
    slow = [
        quat.exp(zeta),
        quat.exp(strided),
        quat.exp_mu(zeta, mu),
        quat.slerp_resample(t, q, t_new),
    ]
    for got, want in zip(fast, slow, strict=True):
        np.testing.assert_allclose(got, want, rtol=0, atol=2e-15)
    np.testing.assert_array_equal(fast[0][5], [1.0, 0.0, 0.0, 0.0])
    np.testing.assert_array_equal(fast[3][-10:], q[10:20])  # at the samples themselves
    oracle = Slerp(t, Rotation.from_quat(quat.xyzw_from_wxyz(q)))(t_new)
    angle = quat.geodesic_distance(fast[3], quat.wxyz_from_xyzw(oracle.as_quat()))
    assert float(np.max(angle)) < 1e-12


@pytest.mark.parametrize("rows", [1, 100])
def test_log_near_minus_one_with_a_vanishing_vector_part(rows: int) -> None:
    """Near -1, Log is pi in the direction of the vector part, however small: squares below the
    normal range (|u| < 1e-154) must not lose that direction or its length (hypothesis found
    [-1, 2.7e-161, 2.7e-161, 2.7e-161] mapping 2e-3 away from itself); compiled rows too."""
    for tiny in (2.71018693e-161, 1e-200, 5e-324):
        q = np.tile([-1.0, tiny, tiny, 0.0], (rows, 1))
        got = quat.log(q)
        np.testing.assert_allclose(got, np.tile([np.pi, np.pi, 0.0], (rows, 1)) / np.sqrt(2))
        np.testing.assert_allclose(
            quat.exp(got), np.tile([-1.0, 0.0, 0.0, 0.0], (rows, 1)), atol=1e-15
        )
    np.testing.assert_array_equal(quat.log(np.array([-1.0, 0.0, 0.0, 0.0])), 0.0)


@pytest.mark.kernels
def test_row_kernels_split_over_two_threads_give_the_same_bits(monkeypatch) -> None:
    """From 32,768 rows the row-wise kernels run their two halves at once; every row's result
    is the one-thread result (strided rows and one quaternion for all rows included)."""
    from pdmp_cli.core import native

    assert native.kernels() is not None, "pdmp_cli._kernels was not built"
    rng = np.random.default_rng(17)
    n = 2001
    q, p = quat.exp(rng.normal(size=(n, 3))), quat.exp(rng.normal(size=(n, 3)))
    zeta, wide = rng.normal(size=(n, 3)), rng.normal(size=(n, 6))[:, 1:5]
    t = np.arange(n, dtype=float)
    t_new = rng.uniform(0.0, n - 1.0, n)

    def all_of() -> list[np.ndarray]:
        return [
            quat.multiply(q, p), quat.multiply(wide, q[0]), quat.multiply(q[3], q),
            quat.geodesic_distance(q, p), quat.geodesic_distance(wide, q[1]), quat.log(q),
            quat.exp(zeta), quat.exp_mu(zeta, q[5]),
            quat.slerp_resample(t, quat.make_continuous(q), t_new),
        ]  # fmt: skip

    monkeypatch.setattr(native, "_PARALLEL_KERNEL_ROWS", 10**9)
    one = all_of()
    monkeypatch.setattr(native, "_PARALLEL_KERNEL_ROWS", 1000)  # n = 2001: split
    for got, want in zip(all_of(), one, strict=True):
        np.testing.assert_array_equal(got, want)
