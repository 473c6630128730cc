"""Batch unit-quaternion kernels.

Conventions (pinned by ``tests/core/test_quaternion.py``):

- quaternions are ``[w, x, y, z]`` (scalar first), Hamilton product, arrays of shape ``(..., 4)``;
- tangent vectors ``zeta`` have shape ``(..., 3)``; ``Exp(zeta)`` rotates by ``2 |zeta|`` about
  ``zeta / |zeta|``, so the rotation vector of ``q`` is ``2 * Log(q)`` (paper eq. 7-9;
  docs/equations.md);
- angles in radians.

The functions take and return float64 arrays and do not validate their input: callers that take
user data go through :mod:`pdmp_cli.core.trajectory` first.
"""

from __future__ import annotations

import warnings

import numpy as np

from pdmp_cli.core import native
from pdmp_cli.core.errors import ConvergenceWarning

__all__ = [
    "IDENTITY",
    "angular_velocity",
    "angular_velocity_from_tangent",
    "conjugate",
    "continuity_signs",
    "exp",
    "exp_mu",
    "geodesic_distance",
    "karcher_mean",
    "log",
    "log_mu",
    "make_continuous",
    "matrix_from_quaternion",
    "multiply",
    "normalize",
    "path_mean",
    "rotate_vectors",
    "slerp_resample",
    "wxyz_from_xyzw",
    "xyzw_from_wxyz",
]

IDENTITY = np.array([1.0, 0.0, 0.0, 0.0])

_CHUNK = 65536


def wxyz_from_xyzw(q_xyzw: np.ndarray) -> np.ndarray:
    """Scalar-last quaternions (ROS, TUM, scipy) as pdmp's scalar-first ``w, x, y, z``.

    Parameters
    ----------
    q_xyzw : array_like, shape (..., 4), x y z w
    """
    q = np.asarray(q_xyzw, dtype=float)
    return np.concatenate([q[..., 3:], q[..., :3]], axis=-1)


def xyzw_from_wxyz(q_wxyz: np.ndarray) -> np.ndarray:
    """pdmp's ``w, x, y, z`` as scalar-last ``x, y, z, w`` (ROS, TUM, scipy), shape (..., 4)."""
    q = np.asarray(q_wxyz, dtype=float)
    return np.concatenate([q[..., 1:], q[..., :1]], axis=-1)


_COMPILED_ROWS = 64
"""Rows from which :func:`multiply` runs the compiled loop (the same bits; ~6x faster for many
rows, and a third of NumPy's per-call cost for a few hundred; for one quaternion NumPy's)."""


def _compiled(p: np.ndarray, q: np.ndarray):
    """The compiled kernels when ``p`` and ``q`` are rows of quaternions they take: (n, 4) or
    (4,) with adjacent components and whole-double row strides, equal n where both are rows;
    else None."""
    shapes_ok = all(
        a.ndim in (1, 2)
        and a.shape[-1] == 4
        and a.strides[-1] == 8
        and (a.ndim == 1 or (a.strides[0] % 8 == 0 and a.strides[0] >= 0))
        for a in (p, q)
    )
    if not shapes_ok or (p.ndim == 2 and q.ndim == 2 and len(p) != len(q)):
        return None
    return native.kernels()


def multiply(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Hamilton product ``p * q``.

    Parameters
    ----------
    p, q : ndarray, shape (..., 4), w x y z
        Broadcast against each other.

    Returns
    -------
    ndarray, shape (..., 4), w x y z
    """
    p = np.asarray(p, dtype=float)
    q = np.asarray(q, dtype=float)
    if (p.ndim == 2 and len(p) >= _COMPILED_ROWS) or (q.ndim == 2 and len(q) >= _COMPILED_ROWS):
        fast = _compiled(p, q)
        if fast is not None:
            return fast.quat_multiply(p, q)
    pw, px, py, pz = p[..., 0], p[..., 1], p[..., 2], p[..., 3]
    qw, qx, qy, qz = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    out = np.empty(np.broadcast_shapes(p.shape, q.shape))
    out[..., 0] = pw * qw - px * qx - py * qy - pz * qz
    out[..., 1] = pw * qx + px * qw + py * qz - pz * qy
    out[..., 2] = pw * qy - px * qz + py * qw + pz * qx
    out[..., 3] = pw * qz + px * qy - py * qx + pz * qw
    return out


def conjugate(q: np.ndarray) -> np.ndarray:
    """Quaternion conjugate ``[w, -x, -y, -z]`` (the inverse rotation for unit ``q``)."""
    q = np.asarray(q, dtype=float)
    return q * np.array([1.0, -1.0, -1.0, -1.0])


def normalize(q: np.ndarray) -> np.ndarray:
    """Scale ``q`` (shape (..., 4)) to unit norm; zero rows give NaN (validate first)."""
    q = np.asarray(q, dtype=float)
    with np.errstate(invalid="ignore", divide="ignore"):
        return q / np.linalg.norm(q, axis=-1, keepdims=True)


def log(q: np.ndarray) -> np.ndarray:
    """Logarithmic map ``Log(q) = arccos(w) u/|u|`` of unit quaternions (paper eq. 7).

    Computed as ``atan2(|u|, w) u/|u|``, which keeps full precision for angles near 0 and near pi
    where ``arccos`` does not. ``Log([±1, 0, 0, 0]) = 0``.

    Parameters
    ----------
    q : ndarray, shape (..., 4), w x y z, unit norm

    Returns
    -------
    ndarray, shape (..., 3); norm in [0, pi]
    """
    q = np.asarray(q, dtype=float)
    fast = _compiled(q, q) if q.ndim == 2 and len(q) >= _COMPILED_ROWS else None
    if fast is not None:
        return fast.quat_log(q)  # (the C library's atan2: within an ulp of NumPy's)
    w = q[..., 0]
    u = q[..., 1:]
    n = np.linalg.norm(u, axis=-1)
    theta = np.arctan2(n, w)
    positive = n > 0.0
    factor = np.divide(theta, n, out=np.ones_like(n), where=positive)
    # theta/n stays finite for every n > 0; at n == 0 the vector part is zero anyway.
    out = factor[..., None] * u
    tiny = (n < _TINY_NORM) & np.any(u != 0.0, axis=-1)
    if np.any(tiny):  # squares below the normal range: u scaled to its largest entry first
        big = np.max(np.abs(u), axis=-1, keepdims=True)
        scaled = u / np.where(big > 0.0, big, 1.0)
        ns = np.linalg.norm(scaled, axis=-1)
        safe = np.where(tiny, ns, 1.0)
        direction = scaled / safe[..., None]
        exact = np.arctan2(ns * big[..., 0], w)[..., None] * direction
        out = np.where(tiny[..., None], exact, out)
    return out


_TINY_NORM = 1e-150
"""Vector-part norms below which ``Log`` rescales before squaring (the squares would leave the
normal range and lose their digits; near ``-1`` the direction ``u / |u|`` is all of ``Log``)."""


def exp(zeta: np.ndarray) -> np.ndarray:
    """Exponential map ``Exp(zeta) = [cos|zeta|, sin|zeta| zeta/|zeta|]`` (paper eq. 8).

    ``sin(n)/n`` is evaluated with ``numpy.sinc``, exact to rounding for tiny ``n``.

    Parameters
    ----------
    zeta : ndarray, shape (..., 3)

    Returns
    -------
    ndarray, shape (..., 4), w x y z, unit norm
    """
    zeta = np.asarray(zeta, dtype=float)
    fast = _compiled_tangent(zeta)
    if fast is not None:
        return fast.quat_exp(zeta)  # (the C library's sin and cos: within an ulp of NumPy's)
    n = np.linalg.norm(zeta, axis=-1)
    s = np.sinc(n / np.pi)
    return np.concatenate([np.cos(n)[..., None], s[..., None] * zeta], axis=-1)


def log_mu(q: np.ndarray, mu: np.ndarray) -> np.ndarray:
    """Project ``q`` onto the tangent space at ``mu``: ``Log(q * conj(mu))``, shape (..., 3)."""
    return log(multiply(q, conjugate(mu)))


def exp_mu(zeta: np.ndarray, mu: np.ndarray) -> np.ndarray:
    """Map a tangent vector at ``mu`` back to the sphere: ``Exp(zeta) * mu``, shape (..., 4)."""
    zeta = np.asarray(zeta, dtype=float)
    mu = np.asarray(mu, dtype=float)
    fast = _compiled_tangent(zeta) if mu.shape == (4,) else None
    if fast is not None:
        return fast.quat_exp(zeta, mu)  # one pass: Exp, then the product's operations
    return multiply(exp(zeta), mu)


def _compiled_tangent(zeta: np.ndarray):
    """The compiled kernels when ``zeta`` is 64+ tangent rows (n, 3) with adjacent components
    and a whole-double row stride; else None."""
    if (
        zeta.ndim == 2
        and len(zeta) >= _COMPILED_ROWS
        and zeta.shape[1] == 3
        and zeta.strides[1] == 8
        and zeta.strides[0] % 8 == 0
        and zeta.strides[0] >= 0
    ):
        return native.kernels()
    return None


def geodesic_distance(q1: np.ndarray, q2: np.ndarray) -> np.ndarray:
    """Rotation angle between two orientations, ``2 arccos(|<q1, q2>|)`` in radians.

    Sign-invariant (``q`` and ``-q`` are the same rotation). Evaluated as
    ``2 atan2(|vec(q1 * conj(q2))|, |<q1, q2>|)`` so that small angles keep full precision.
    Result in ``[0, pi]``, shape ``(...)``.
    """
    q1 = np.asarray(q1, dtype=float)
    q2 = np.asarray(q2, dtype=float)
    if (q1.ndim == 2 and len(q1) >= _COMPILED_ROWS) or (q2.ndim == 2 and len(q2) >= _COMPILED_ROWS):
        fast = _compiled(q1, q2)
        if fast is not None:
            return fast.geodesic(q1, q2)  # (the C library's atan2: within an ulp of NumPy's)
    d = multiply(q1, conjugate(q2))
    return 2.0 * np.arctan2(np.linalg.norm(d[..., 1:], axis=-1), np.abs(d[..., 0]))


def make_continuous(q: np.ndarray) -> np.ndarray:
    """Flip signs so consecutive quaternions lie in the same hemisphere (Assumption 1; see
    docs/equations.md).

    Where ``q_t . q_{t+1} < 0`` the sample is replaced by its antipode ``-q_{t+1}`` (the same
    rotation); the paper's "conjugate" would invert the rotation. The first row is kept.

    Parameters
    ----------
    q : ndarray, shape (n, 4), w x y z

    Returns
    -------
    ndarray, shape (n, 4), a new array
    """
    q = np.asarray(q, dtype=float)
    if len(q) < 2:
        return q.copy()
    return q * continuity_signs(q)[:, None]


def continuity_signs(q: np.ndarray) -> np.ndarray:
    """The signs (n,) of :func:`make_continuous`: ``make_continuous(q) == q * signs[:, None]``
    (for an in-place flip of a large array)."""
    q = np.asarray(q, dtype=float)
    if len(q) < 2:
        return np.ones(len(q))
    dots = np.einsum("ij,ij->i", q[1:], q[:-1])
    # Flipping both neighbours keeps the sign of their dot product, so the flips accumulate.
    return np.concatenate([[1.0], np.cumprod(np.where(dots < 0.0, -1.0, 1.0))])


def karcher_mean(q: np.ndarray, *, tol: float = 1e-13, max_iter: int = 100) -> np.ndarray:
    """Riemannian (Karcher) mean of unit quaternions.

    Iterates ``zeta = mean_t Log(q_t * conj(mu))``, ``mu <- Exp(zeta) * mu`` (docs/equations.md)
    from the normalised chordal mean of the sign-aligned samples, until ``|zeta| < tol``.

    Parameters
    ----------
    q : ndarray, shape (n, 4), w x y z

    Returns
    -------
    ndarray, shape (4,), on the samples' hemisphere (``sum_t <q_t, mu> >= 0``), so that
    ``Log(q_t * conj(mu))`` of a sign-continuous demonstration stays continuous and short.
    """
    q = np.asarray(q, dtype=float)
    if len(q) > 4 * _CHUNK:
        # A long record: start from the mean of an evenly spaced subset, which leaves the full
        # iteration a few steps (each one a pass over all samples) instead of about ten.
        mu = karcher_mean(q[:: len(q) // _CHUNK], tol=tol, max_iter=max_iter)
    else:
        aligned = np.where((q @ q[0] < 0.0)[:, None], -q, q)
        mu = normalize(aligned.mean(axis=0))
        if not np.all(np.isfinite(mu)):
            mu = aligned[0].copy()
    mu = _karcher_steps(q, mu, fold=True, tol=tol, max_iter=max_iter, what="Karcher mean")
    return mu if float(np.sum(q @ mu)) >= 0.0 else -mu


def _karcher_steps(
    q: np.ndarray, mu: np.ndarray, *, fold: bool, tol: float, max_iter: int, what: str
) -> np.ndarray:
    """``mu <- Exp(mean_t Log(q_t conj(mu))) mu`` until the step is below ``tol`` (a warning
    naming ``what`` if ``max_iter`` steps do not get there). Compiled for 64+ rows (within
    ~1e-16 of the NumPy loop below: blocked sums and the C library's ``atan2``)."""
    fast = _compiled(q, q) if q.ndim == 2 and len(q) >= _COMPILED_ROWS else None
    if fast is not None:
        mu, converged = fast.karcher_steps(q, mu, fold, tol, max_iter)
        if not converged:
            warnings.warn(
                f"{what} did not converge in {max_iter} iterations",
                ConvergenceWarning,
                stacklevel=3,
            )
        return mu
    for _ in range(max_iter):
        step = _mean_log_relative(q, mu, fold=fold)
        mu = multiply(exp(step), mu)
        if np.linalg.norm(step) < tol:
            return mu
    warnings.warn(
        f"{what} did not converge in {max_iter} iterations", ConvergenceWarning, stacklevel=3
    )
    return mu


PATH_MEAN_FLOOR = 0.05
"""Norm of the chordal mean below which a path has no mean of its own (it winds around S^3)."""


_PATH_MEAN_MEMO_ROWS = 65536
"""Paths of at most this many rows have their last mean remembered: a fit asks for the same
one twice (the period rule and the centre); the samples are compared, not hashed."""

_path_mean_memo: list = []


def path_mean(q: np.ndarray, *, tol: float = 1e-13, max_iter: int = 100) -> np.ndarray:
    """Mean of a sign-continuous path on S^3, taken as one curve: the centre of a demonstration.

    :func:`karcher_mean` treats ``q`` and ``-q`` as one orientation, which is right for a set of
    rotations and wrong for a path that turns far: a valve turned 257 deg and back reaches, on
    S^3, 128 deg from its start, so folding signs moves its mean to the far side of the sphere,
    nearly 180 deg of rotation from the middle of the path. Here the samples are taken as they
    are: the normalised chordal mean, refined by Karcher steps whose ``Log`` does not fold
    (``mean_t Log(q_t * conj(mu))`` with the norm up to pi), so that a back-and-forth of up to
    nearly 360 deg along its path stays inside the chart at the result (docs/equations.md).
    Within one hemisphere of the result the two means are the same.

    A path that winds around S^3 (a crank turning two revolutions or more: its chordal mean is
    shorter than :data:`PATH_MEAN_FLOOR`) has no such centre; then the folded
    :func:`karcher_mean` is returned.

    Parameters
    ----------
    q : ndarray, shape (n, 4), w x y z, sign-continuous (:func:`make_continuous`)

    Returns
    -------
    ndarray, shape (4,), unit, with ``sum_t <q_t, mu> >= 0``
    """
    q = np.asarray(q, dtype=float)
    key = None
    if len(q) <= _PATH_MEAN_MEMO_ROWS:
        key = (q.shape, tol, max_iter, q.tobytes())
        if _path_mean_memo and _path_mean_memo[0][0] == key:
            return _path_mean_memo[0][1].copy()
    mu = _path_mean(q, tol=tol, max_iter=max_iter)
    if key is not None:
        _path_mean_memo[:] = [(key, mu.copy())]
    return mu


def _path_mean(q: np.ndarray, *, tol: float, max_iter: int) -> np.ndarray:
    """:func:`path_mean`, computed."""
    q = np.asarray(q, dtype=float)
    if len(q) > 4 * _CHUNK:
        mu = path_mean(q[:: len(q) // _CHUNK], tol=tol, max_iter=max_iter)
    else:
        chord = q.mean(axis=0)
        size = float(np.linalg.norm(chord))
        if not size > PATH_MEAN_FLOOR:
            return karcher_mean(q, tol=tol, max_iter=max_iter)
        mu = chord / size
    return _karcher_steps(q, mu, fold=False, tol=tol, max_iter=max_iter, what="the path mean")


def _right_matrix(r: np.ndarray) -> np.ndarray:
    """The 4 x 4 ``M`` with ``q @ M = q * r`` for rows ``q`` (Hamilton product, w x y z)."""
    rw, rx, ry, rz = r
    return np.array(
        [
            [rw, rx, ry, rz],
            [-rx, rw, -rz, ry],
            [-ry, rz, rw, -rx],
            [-rz, -ry, rx, rw],
        ]
    )


def _mean_log_relative(q: np.ndarray, mu: np.ndarray, *, fold: bool = True) -> np.ndarray:
    """``mean_t Log(±q_t * conj(mu))``, each term on the shortest arc (the sign making ``w >= 0``);
    with ``fold=False`` the samples' own signs (``Log`` norms up to pi).

    One Karcher step, in chunks (O(chunk) memory for any n) and with the product as a 4 x 4
    matrix product: ``Log`` of the sign-corrected ``[w, u]`` is ``atan2(|u|, |w|) sign(w) u/|u|``.
    """
    m = _right_matrix(conjugate(mu))
    total = np.zeros(3)
    for s in range(0, len(q), _CHUNK):
        rel = q[s : s + _CHUNK] @ m
        w, u = rel[:, 0], rel[:, 1:]
        n = np.sqrt(np.einsum("ij,ij->i", u, u))
        if fold:
            factor = np.divide(np.arctan2(n, np.abs(w)), n, out=np.ones_like(n), where=n > 0.0)
            total += np.where(w < 0.0, -factor, factor) @ u
        else:
            total += np.divide(np.arctan2(n, w), n, out=np.ones_like(n), where=n > 0.0) @ u
    return total / len(q)


def slerp_resample(t: np.ndarray, q: np.ndarray, t_new: np.ndarray) -> np.ndarray:
    """Spherical linear interpolation of a sign-continuous sequence at new times.

    Parameters
    ----------
    t : ndarray, shape (n,), strictly increasing, seconds
    q : ndarray, shape (n, 4), w x y z, unit, sign-continuous
    t_new : ndarray, shape (m,), inside ``[t[0], t[-1]]``

    Returns
    -------
    ndarray, shape (m, 4)
    """
    if len(t_new) >= _COMPILED_ROWS and len(t) >= 2 and q.ndim == 2:
        fast = native.kernels()
        if fast is not None:
            return fast.slerp(t, q, t_new)  # (C's atan2, sin and cos: within ulps of NumPy's)
    idx = np.clip(np.searchsorted(t, t_new, side="right") - 1, 0, len(t) - 2)
    frac = (t_new - t[idx]) / (t[idx + 1] - t[idx])
    q0 = q[idx]
    rel = multiply(conjugate(q0), q[idx + 1])
    return multiply(q0, exp(frac[:, None] * log(rel)))


def angular_velocity_from_tangent(zeta: np.ndarray, zeta_dot: np.ndarray) -> np.ndarray:
    """World-frame angular velocity of ``q = Exp(zeta) * mu`` for a constant ``mu``.

    With the rotation vector ``r = 2 zeta``, ``omega = J_l(r) r_dot`` where ``J_l`` is the left
    Jacobian of SO(3). Units: ``zeta_dot`` per second gives rad/s.

    Parameters
    ----------
    zeta, zeta_dot : ndarray, shape (..., 3)

    Returns
    -------
    ndarray, shape (..., 3)
    """
    zeta = np.asarray(zeta, dtype=float)
    zeta_dot = np.asarray(zeta_dot, dtype=float)
    if zeta.shape == zeta_dot.shape:
        fast = _compiled_tangent(zeta)
        if fast is not None and _compiled_tangent(zeta_dot) is not None:
            return fast.tangent_output(zeta, zeta_dot, IDENTITY, 1.0)[1]
    r = 2.0 * zeta
    r_dot = 2.0 * zeta_dot
    theta = np.linalg.norm(r, axis=-1)
    small = theta < 1e-4
    th = np.where(small, 1.0, theta)
    # Series below 1e-4 rad: (1-cos)/t^2 = 1/2 - t^2/24, (t-sin)/t^3 = 1/6 - t^2/120.
    a = np.where(small, 0.5 - theta**2 / 24.0, (1.0 - np.cos(th)) / th**2)
    b = np.where(small, 1.0 / 6.0 - theta**2 / 120.0, (th - np.sin(th)) / th**3)
    rxv = np.cross(r, r_dot)
    return r_dot + a[..., None] * rxv + b[..., None] * np.cross(r, rxv)


def angular_velocity(t_s: np.ndarray, q: np.ndarray) -> np.ndarray:
    """World-frame angular velocity of a sampled sequence, rad/s, shape (n, 3).

    Central differences ``2 Log(q_{t+1} * conj(q_{t-1})) / (t_{t+1} - t_{t-1})`` inside,
    one-sided at the ends (docs/equations.md). ``q`` must be sign-continuous; ``n >= 2``.
    """
    t_s = np.asarray(t_s, dtype=float)
    q = np.asarray(q, dtype=float)
    nxt = np.concatenate([q[1:], q[-1:]])
    prv = np.concatenate([q[:1], q[:-1]])
    tn = np.concatenate([t_s[1:], t_s[-1:]])
    tp = np.concatenate([t_s[:1], t_s[:-1]])
    rel = multiply(nxt, conjugate(prv))
    return 2.0 * log(rel) / (tn - tp)[:, None]


def matrix_from_quaternion(q: np.ndarray) -> np.ndarray:
    """Rotation matrices of unit quaternions (``R v = vec(q [0, v] conj(q))``).

    Parameters
    ----------
    q : ndarray, shape (..., 4), w x y z, unit (``q`` and ``-q`` give the same matrix)

    Returns
    -------
    ndarray, shape (..., 3, 3)
    """
    q = np.asarray(q, dtype=float)
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    xx, yy, zz = x * x, y * y, z * z
    xy, xz, yz, wx, wy, wz = x * y, x * z, y * z, w * x, w * y, w * z
    out = np.empty((*q.shape[:-1], 3, 3))
    out[..., 0, 0] = 1.0 - 2.0 * (yy + zz)
    out[..., 0, 1] = 2.0 * (xy - wz)
    out[..., 0, 2] = 2.0 * (xz + wy)
    out[..., 1, 0] = 2.0 * (xy + wz)
    out[..., 1, 1] = 1.0 - 2.0 * (xx + zz)
    out[..., 1, 2] = 2.0 * (yz - wx)
    out[..., 2, 0] = 2.0 * (xz - wy)
    out[..., 2, 1] = 2.0 * (yz + wx)
    out[..., 2, 2] = 1.0 - 2.0 * (xx + yy)
    return out


def rotate_vectors(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Rotate vectors by unit quaternions: ``vec(q * [0, v] * conj(q))``.

    Parameters
    ----------
    q : ndarray, shape (..., 4), w x y z, unit
    v : ndarray, shape (..., 3), broadcast against ``q``

    Returns
    -------
    ndarray, shape (..., 3)
    """
    v = np.asarray(v, dtype=float)
    pure = np.concatenate([np.zeros((*v.shape[:-1], 1)), v], axis=-1)
    return multiply(multiply(q, pure), conjugate(q))[..., 1:]
