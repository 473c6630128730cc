"""Building blocks: basis, regression, Fourier smoothing, the exact linear step."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.integrate

from pdmp_cli.core import native
from pdmp_cli.core.dmp import basis, periodic_dmp
from pdmp_cli.core.dmp.regression import fit_weights
from pdmp_cli.core.rhythm import fourier


def compiled() -> native.Kernels:
    """The C kernels; a failure here means the install did not build them (needs a C compiler)."""
    kernels = native.kernels()
    assert kernels is not None, "pdmp_cli._kernels was not built (C compiler missing at install?)"
    return kernels


def test_normalised_basis_is_a_partition_of_unity_and_periodic() -> None:
    phi = np.linspace(-7.0, 7.0, 301)
    psi = basis.normalized_kernels(phi, 20, 50.0)
    np.testing.assert_allclose(psi.sum(axis=1), 1.0)
    np.testing.assert_allclose(basis.normalized_kernels(phi + 2 * np.pi, 20, 50.0), psi, atol=1e-12)
    assert np.argmax(basis.kernels(np.array([basis.centres(20)[7]]), 20, 50.0)) == 7


def test_least_squares_recovers_a_representable_forcing_exactly() -> None:
    rng = np.random.default_rng(0)
    w = rng.normal(size=(30, 3))
    phi = np.linspace(0, 2 * np.pi, 2000, endpoint=False)
    f = basis.forcing(phi, w, 75.0, np.ones(3))
    np.testing.assert_allclose(fit_weights(phi, f, 30, 75.0), w, atol=1e-6)
    lwr = fit_weights(phi, f, 30, 75.0, method="lwr")
    assert np.abs(basis.forcing(phi, lwr, 75.0, np.ones(3)) - f).max() > 1e-3


def test_fourier_fit_and_exact_phase_derivatives() -> None:
    phi = np.random.default_rng(1).uniform(0, 6 * np.pi, 3000)  # non-uniform, several cycles
    y = np.column_stack([np.sin(phi) + 0.3 * np.cos(3 * phi), np.cos(2 * phi) + 0.5])
    coef = fourier.fit(phi, y, 5)
    grid = np.linspace(0, 2 * np.pi, 50)
    np.testing.assert_allclose(
        fourier.evaluate(coef, grid),
        np.column_stack([np.sin(grid) + 0.3 * np.cos(3 * grid), np.cos(2 * grid) + 0.5]),
        atol=1e-12,
    )
    np.testing.assert_allclose(
        fourier.evaluate(coef, grid, 1)[:, 0], np.cos(grid) - 0.9 * np.sin(3 * grid), atol=1e-11
    )
    np.testing.assert_allclose(
        fourier.evaluate(coef, grid, 2)[:, 1], -4 * np.cos(2 * grid), atol=1e-10
    )


@pytest.mark.parametrize("derivative", [0, 1, 2])
def test_fourier_series_on_the_uniform_grid_by_inverse_fft(derivative: int) -> None:
    """``evaluate_grid`` (one inverse FFT) is ``evaluate`` at ``2 pi j / m``; it is the closer of
    the two to an 80-bit evaluation at the exact grid phases; ``m <= 2K`` falls back."""
    rng = np.random.default_rng(2)
    scale = np.r_[1.0, np.repeat(np.arange(1, 26), 2)][:, None] ** 2
    coef = rng.normal(size=(51, 3)) / scale
    m = 1024
    j = np.arange(m)
    exact = np.zeros((m, 3), dtype=np.longdouble)
    two_pi = np.longdouble("6.28318530717958647692528676655900577")
    for k in range(26):
        a, b = coef[2 * k - 1].astype(np.longdouble), coef[2 * k].astype(np.longdouble)
        if k == 0:
            exact += coef[0] if derivative == 0 else 0.0
            continue
        for _ in range(derivative):
            a, b = k * b, -k * a
        angle = two_pi * ((k * j) % m).astype(np.longdouble) / m
        exact += np.outer(np.cos(angle), a) + np.outer(np.sin(angle), b)
    exact = exact.astype(float)
    by_fft = fourier.evaluate_grid(coef, m, derivative)
    by_design = fourier.evaluate(coef, 2.0 * np.pi * j / m, derivative)
    size = np.abs(exact).max()
    assert np.abs(by_fft - exact).max() <= 1e-15 * size
    assert np.abs(by_fft - exact).max() <= np.abs(by_design - exact).max()
    np.testing.assert_allclose(by_fft, by_design, rtol=0, atol=1e-13 * size)
    small = fourier.evaluate_grid(coef, 40, derivative)  # 40 <= 2 x 25: the design's path
    np.testing.assert_array_equal(
        small, fourier.evaluate(coef, 2.0 * np.pi * np.arange(40) / 40, derivative)
    )


@pytest.mark.kernels
def test_compiled_fourier_design_has_the_numpy_bits(monkeypatch) -> None:
    compiled()
    phi = np.random.default_rng(3).uniform(-40.0, 40.0, 3000)
    fast = fourier.design(phi, 30)
    monkeypatch.setenv("PDMP_KERNELS", "python")
    np.testing.assert_array_equal(fast, fourier.design(phi, 30))


def test_normal_equations_solved_directly_only_when_gershgorin_bounds_them() -> None:
    """A nearly orthogonal design is solved by LU (to the SVD's answer); a rank-deficient one,
    where LU would be meaningless, gets least squares' minimum-norm answer."""
    rng = np.random.default_rng(4)
    phi = rng.uniform(0.0, 6.0 * np.pi, 2000)
    y = rng.normal(size=(2000, 2))
    gram, rhs, _ = fourier.normal_equations(phi, y, 10)
    np.testing.assert_allclose(
        fourier.solve_normal(gram, rhs), np.linalg.lstsq(gram, rhs, rcond=None)[0], atol=1e-13
    )
    few = np.linspace(0.0, 2.0 * np.pi, 7, endpoint=False)  # 7 phases, 21 columns
    gram, rhs, _ = fourier.normal_equations(few, rng.normal(size=(7, 1)), 10)
    got = fourier.solve_normal(gram, rhs)
    np.testing.assert_allclose(got, np.linalg.lstsq(gram, rhs, rcond=None)[0], atol=1e-12)
    assert np.all(np.isfinite(got))


def test_exact_step_matches_ode_solution_for_quadratic_input() -> None:
    alpha, beta, omega, h = 48.0, 12.0, 2 * np.pi, 0.05  # a coarse step: Omega h sqrt(ab) = 7.5
    phi_m, c0, cm, c1 = periodic_dmp.step_matrices(alpha, beta, omega, h)

    def u(t: float) -> float:
        return 3.0 - 40.0 * t + 500.0 * t * t

    def rhs(t, x):
        return [omega * x[1], omega * (-alpha * beta * x[0] - alpha * x[1] + u(t))]

    x0 = np.array([0.2, -0.5])
    ref = scipy.integrate.solve_ivp(rhs, (0, h), x0, rtol=1e-12, atol=1e-14).y[:, -1]
    got = phi_m @ x0 + c0 * u(0) + cm * u(h / 2) + c1 * u(h)
    np.testing.assert_allclose(got, ref, rtol=1e-9, atol=1e-12)


def test_classic_periodic_dmp_reproduces_a_1d_cycle() -> None:
    n, omega = 400, 2 * np.pi / 1.5
    phi = 2 * np.pi * np.arange(n) / n
    y, dy, ddy = (
        np.sin(phi) + 0.2 * np.sin(2 * phi),
        np.cos(phi) + 0.4 * np.cos(2 * phi),
        (-np.sin(phi) - 0.8 * np.sin(2 * phi)),
    )
    target = periodic_dmp.forcing_target(y[:, None], dy[:, None], ddy[:, None], np.zeros(1), 48, 12)
    w = fit_weights(phi, target, 50, 125.0)
    yy, zz = periodic_dmp.rollout(
        weights=w,
        h_width=125.0,
        amplitude=np.ones(1),
        goal=np.zeros(1),
        alpha_z=48.0,
        beta_z=12.0,
        big_omega=omega,
        dt=1.5 / n,
        n_samples=4 * n,
        y0=np.array([1.0]),
        z0=np.array([0.0]),
    )
    assert np.abs(yy[-n:, 0] - y).max() < 1e-4
    # z is the phase derivative: y_dot / Omega.
    assert np.abs(zz[-n:, 0] - dy).max() < 1e-3


@pytest.mark.parametrize("integrator", ["exact", "euler"])
def test_substeps_sample_the_same_trajectory(integrator: str) -> None:
    w = np.random.default_rng(2).normal(size=(20, 2))
    kwargs = dict(
        weights=w,
        h_width=50.0,
        amplitude=np.ones(2),
        goal=np.zeros(2),
        alpha_z=48.0,
        beta_z=12.0,
        big_omega=2 * np.pi,
        y0=np.zeros(2),
        z0=np.zeros(2),
        integrator=integrator,
    )
    coarse = periodic_dmp.rollout(dt=0.01, n_samples=101, substeps=4, **kwargs)[0]
    fine = periodic_dmp.rollout(dt=0.0025, n_samples=401, substeps=1, **kwargs)[0]
    np.testing.assert_allclose(coarse, fine[::4], atol=1e-12)


@pytest.mark.kernels
def test_fft_and_compiled_recurrences_equal_the_plain_loop() -> None:
    """The NumPy path's FFT convolution and the compiled recurrence (which forms the quadratic
    hold's input from the half-step inputs itself) against the step taken one at a time."""
    rng = np.random.default_rng(4)
    phi_m, c0, cm, c1 = periodic_dmp.step_matrices(48.0, 12.0, 2 * np.pi, 0.004)
    x0 = rng.normal(size=(2, 3))
    u = rng.normal(size=(1001, 3))
    v = np.stack([c0[i] * u[0:-1:2] + cm[i] * u[1::2] + c1[i] * u[2::2] for i in (0, 1)])
    x = x0.copy()
    expected = [x]
    for k in range(500):
        x = phi_m @ x + v[:, k]
        expected.append(x)
    expected = np.stack(expected, axis=1)
    np.testing.assert_allclose(periodic_dmp._linear_recurrence(phi_m, x0, v), expected, atol=1e-11)
    held = compiled().hold_recurrence(phi_m, (c0, cm, c1), x0, u)
    np.testing.assert_allclose(held, expected, atol=1e-12)


def test_rls_without_forgetting_is_batch_least_squares_with_its_prior() -> None:
    from pdmp_cli.core.dmp.regression import RLS_MIN_RIDGE, rls_weights

    rng = np.random.default_rng(5)
    phi = np.mod(np.cumsum(rng.uniform(0.005, 0.02, 20000)), 2 * np.pi)  # many cycles, in order
    target = np.column_stack([np.sin(phi), np.cos(2 * phi), 0.3 + 0 * phi])
    for ridge in (0.0, 1e-3):
        batch = fit_weights(phi, target, 25, 60.0, method="lstsq", ridge=max(ridge, RLS_MIN_RIDGE))
        rls = rls_weights(phi, target, 25, 60.0, forgetting=1.0, ridge=ridge)
        np.testing.assert_allclose(rls, batch, rtol=0, atol=1e-9)


def test_rls_with_forgetting_follows_a_change() -> None:
    from pdmp_cli.core.dmp.regression import rls_weights

    phi = np.mod(np.arange(40000) * 0.01, 2 * np.pi)
    target = np.where((np.arange(40000) < 20000)[:, None], 1.0, 2.0) * np.ones((40000, 1))
    remembering = rls_weights(phi, target, 20, 40.0, forgetting=1.0)
    forgetting = rls_weights(phi, target, 20, 40.0, forgetting=0.994)
    assert np.all(np.abs(forgetting - 2.0) < 1e-6)  # tracks the new value
    assert np.all(np.abs(remembering - 1.5) < 0.05)  # averages both halves
    with pytest.raises(ValueError, match="forgetting"):
        rls_weights(phi, target, 20, 40.0, forgetting=1.5)


@pytest.mark.parametrize(("per_cycle", "bound"), [(200, 1e-4), (1000, 3e-3), (2000, 1e-2)])
def test_rls_does_not_wind_up_at_higher_rates(per_cycle: int, bound: float) -> None:
    # lambda^-2000 would grow P by 1.7e5 between two visits of a kernel without the trace bound.
    from pdmp_cli.core.dmp.regression import rls_weights

    phi = 2 * np.pi * np.arange(3 * per_cycle) / per_cycle
    target = np.column_stack([np.sin(phi), np.cos(3 * phi)])
    w = rls_weights(phi, target, 50, 125.0, forgetting=0.994)
    assert np.abs(w - fit_weights(phi, target, 50, 125.0)).max() < bound  # 4e-5, 1e-3, 3e-3


@pytest.mark.parametrize("steps_per_cycle", [400.0, 400.5])
def test_step_forcing_tiles_whole_cycles_exactly(steps_per_cycle: float) -> None:
    w = np.random.default_rng(3).normal(size=(30, 3))
    delta = 2 * np.pi / steps_per_cycle
    sf = basis.StepForcing(delta, w, 75.0, np.ones(3))
    assert (sf.period_steps is not None) == (steps_per_cycle == 400.0)
    got = sf(12345, 1000)
    direct = basis.forcing(np.arange(12345, 13345) * delta, w, 75.0, np.ones(3))
    np.testing.assert_allclose(got, direct, atol=1e-10)


@pytest.mark.kernels
@pytest.mark.parametrize("euler", [False, True])
def test_compiled_qp_kernel_matches_the_reference_step(euler: bool) -> None:
    from pdmp_cli.core.methods import qp

    rng = np.random.default_rng(9)
    q = rng.normal(size=(3, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    g = rng.normal(size=4)
    g /= np.linalg.norm(g)
    state = np.concatenate([q, rng.normal(size=(3, 3))], axis=1)
    params = (2 * np.pi, 48.0, 12.0, *g, 0.004)
    f = rng.normal(size=(2 * 50 + 1, 3))
    jit = compiled().qp_steps(state, f, np.array(params), 50, euler)
    step = qp._euler_step if euler else qp._rkmk4_step
    for i in range(3):
        ref = state[i].tolist()
        for k in range(50):
            ref = step(ref, f[2 * k].tolist(), f[2 * k + 1].tolist(), f[2 * k + 2].tolist(), params)
            np.testing.assert_allclose(jit[k, i], ref, rtol=0, atol=1e-13)


@pytest.mark.parametrize("scale", [1e-3, 0.1, 1.0, 3.0, 20.0, 300.0])
def test_expm_matches_scipy(scale: float) -> None:
    """pdmp's own expm (Higham's scaling and squaring, Pade degrees 3-13) against scipy's."""
    import scipy.linalg

    from pdmp_cli.core.dmp.expm import expm

    rng = np.random.default_rng(int(scale * 1000) % 2**31)
    for n in (1, 2, 5, 8):
        a = rng.normal(size=(n, n)) * scale / n
        want = scipy.linalg.expm(a)
        np.testing.assert_allclose(
            expm(a), want, rtol=1e-12 * max(1.0, scale), atol=1e-14 * np.abs(want).max()
        )


def test_expm_of_the_dmp_step_matrix_matches_scipy() -> None:
    """The augmented 5x5 matrix the exact RMP step exponentiates, at every rate the tests use."""
    import scipy.linalg

    from pdmp_cli.core.dmp.expm import expm

    for alpha, step in ((48.0, 1e-4), (48.0, 0.01), (48.0, 0.2), (500.0, 0.05), (4.0, 2.0)):
        beta = alpha / 4.0
        z = np.zeros((5, 5))
        z[:2, :2] = step * np.array([[0.0, 1.0], [-alpha * beta, -alpha]])
        z[:2, 2] = step * np.array([0.0, 1.0])
        z[2, 3] = z[3, 4] = 1.0
        np.testing.assert_allclose(expm(z), scipy.linalg.expm(z), rtol=1e-12, atol=1e-15)


@pytest.mark.parametrize(
    ("f", "lo", "hi"),
    [
        (lambda x: (x - 0.3) ** 2, -1.0, 2.0),
        (lambda x: np.cos(3 * x) + 0.1 * x, 0.0, 2.0),
        (lambda x: abs(x - 1.234567), 1.0, 1.5),
        (lambda x: x, 0.0, 1.0),  # the minimum at the lower end
    ],
)
def test_brent_matches_scipy_bounded(f, lo: float, hi: float) -> None:
    from scipy.optimize import minimize_scalar

    from pdmp_cli.core.rhythm.brent import minimize_bounded

    want = minimize_scalar(f, bounds=(lo, hi), method="bounded", options={"xatol": 1e-10}).x
    got = minimize_bounded(f, lo, hi, xatol=1e-10)
    assert got == pytest.approx(want, abs=1e-8)
    assert f(got) <= f(want) + 1e-12


@pytest.mark.parametrize(("alpha", "step"), [(48.0, 0.2), (500.0, 0.05), (48.0, 1.0), (48.0, 3.0)])
def test_expm_of_a_critically_damped_step_matches_the_closed_form(
    alpha: float, step: float
) -> None:
    """With beta = alpha / 4 the step matrix F has one eigenvalue l twice and F - l I is
    nilpotent: exp(F) = e^l (I + F - l I), exactly. (A stiff, non-normal case: ||F|| up to
    3125 while |l| <= 72.)"""
    from pdmp_cli.core.dmp.expm import expm

    f = step * np.array([[0.0, 1.0], [-alpha * alpha / 4.0, -alpha]])
    lam = -step * alpha / 2.0
    exact = np.exp(lam) * (np.eye(2) + f - lam * np.eye(2))
    z = np.zeros((5, 5))
    z[:2, :2] = f
    z[:2, 2] = step * np.array([0.0, 1.0])
    z[2, 3] = z[3, 4] = 1.0
    got = expm(z)[:2, :2]
    assert np.abs(got - exact).max() <= 1e-12 * np.abs(exact).max()  # measured <= 2.2e-13


def _forcing_80bit(phi: np.ndarray, w: np.ndarray, h: float, amp: np.ndarray) -> np.ndarray:
    """The forcing term summed in x87 extended precision: the oracle for both float64 paths."""
    phi = phi.astype(np.longdouble)
    c = 2 * np.pi * np.arange(len(w), dtype=np.longdouble) / len(w)
    psi = np.exp(h * (np.cos(phi[:, None] - c[None, :]) - 1))
    return ((psi @ w.astype(np.longdouble)) / psi.sum(axis=1)[:, None] * amp).astype(float)


@pytest.mark.kernels
@pytest.mark.parametrize(
    ("n_basis", "d", "h"),
    [(50, 6, 125.0), (20, 3, 50.0), (101, 3, 250.0), (5, 2, 2.0), (1, 2, 3.0)],
)
@pytest.mark.parametrize(("first", "delta"), [(0, 0.01), (10**6, 0.00314159), (-500, 0.1)])
def test_compiled_forcing_at_steps_equals_the_kernel_sum(
    n_basis: int, d: int, h: float, first: int, delta: float
) -> None:
    rng = np.random.default_rng(n_basis + d)
    w, amp = rng.normal(size=(n_basis, d)), rng.uniform(0.5, 2.0, d)
    phi = np.arange(first, first + 700) * delta
    exact = _forcing_80bit(phi, w, h, amp)
    got = compiled().forcing_steps(first, 700, delta, w, h, amp)
    scale = np.abs(w).max() * amp.max()
    assert np.abs(got - exact).max() <= 5e-14 * scale  # measured 2.4e-14 at worst
    # The float64 reference rounds phi - c_i: 1e-12 off by 3000 rad, 1e-14 near 0.
    assert np.abs(basis.forcing(phi, w, h, amp) - exact).max() <= 5e-12 * scale
    if abs(first * delta) < 100:
        np.testing.assert_allclose(got, basis.forcing(phi, w, h, amp), rtol=0, atol=5e-14 * scale)


@pytest.mark.kernels
def test_step_forcing_without_whole_steps_uses_the_compiled_sum() -> None:
    w = np.random.default_rng(3).normal(size=(30, 3))
    delta = 2 * np.pi / 400.5
    sf = basis.StepForcing(delta, w, 75.0, np.ones(3))
    np.testing.assert_array_equal(
        sf(12345, 1000), compiled().forcing_steps(12345, 1000, delta, w, 75.0, np.ones(3))
    )


@pytest.mark.kernels
@pytest.mark.parametrize("n", [1, 2, 3, 4, 5, 6])
def test_compiled_spd_output_equals_eigh_based_maps(n: int) -> None:
    from pdmp_cli.core.methods import spd

    rng = np.random.default_rng(20 + n)
    xi = rng.normal(size=(503, n * (n + 1) // 2)) * 2.0  # condition numbers up to ~1e6
    a = rng.normal(size=(n, n))
    root = spd.sqrtm(a @ a.T + n * np.eye(n))
    k, lam = compiled().spd_output(xi, root)
    ref = spd.exp_at(root, xi)
    ref_lam = np.linalg.eigvalsh(ref)
    np.testing.assert_array_equal(k, np.swapaxes(k, 1, 2))  # exactly symmetric
    big = np.abs(ref).max(axis=(1, 2))
    assert np.all(np.abs(k - ref).max(axis=(1, 2)) <= 1e-13 * big)
    assert np.all(np.abs(lam - ref_lam).max(axis=1) <= 1e-13 * ref_lam[:, -1])
    assert np.all(np.diff(lam, axis=1) >= 0) and np.all(lam > 0)
    # Rows are independent of how they are grouped (the 3 x 3 path works four at a time).
    part_k, part_lam = compiled().spd_output(xi[5:82], root)
    np.testing.assert_array_equal(part_k, k[5:82])
    np.testing.assert_array_equal(part_lam, lam[5:82])


@pytest.mark.parametrize("chunk", [None, 700])
def test_fourier_residual_with_a_trend_is_the_fit_with_the_trend_column(chunk, monkeypatch) -> None:
    """The period refinement's residual projects the trend out of the normal equations: the
    same residual as least squares with the trend as one more column, in one chunk or many."""
    rng = np.random.default_rng(5)
    t = np.arange(3000) / 100.0
    y = np.column_stack([np.sin(2 * np.pi * t / 1.37), 0.01 * t]) + rng.normal(size=(3000, 2))
    phi, trend = 2 * np.pi * t / 1.37, t - t.mean()
    if chunk is not None:
        monkeypatch.setattr(fourier, "_CHUNK", chunk)
    a = np.concatenate([fourier.design(phi, 7), trend[:, None]], axis=1)
    want = float(np.sum((y - a @ np.linalg.lstsq(a, y, rcond=None)[0]) ** 2))
    assert fourier.residual(phi, y, 7, trend) == pytest.approx(want, rel=1e-12)
    plain = fourier.design(phi, 7)
    without = float(np.sum((y - plain @ np.linalg.lstsq(plain, y, rcond=None)[0]) ** 2))
    assert fourier.residual(phi, y, 7) == pytest.approx(without, rel=1e-12)
    assert without > want  # the trend column is used
