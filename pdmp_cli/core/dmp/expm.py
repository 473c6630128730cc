"""The matrix exponential of a small dense matrix, in numpy (no scipy import on the hot path).

Scaling and squaring with Padé approximants of degree 3 to 13 (Higham, "The scaling and squaring
method for the matrix exponential revisited", SIAM J. Matrix Anal. Appl. 26(4), 2005), the
degree and the scaling ``2^-s`` chosen from ``||A^k||^(1/k)`` rather than ``||A||`` (Al-Mohy and
Higham, "A new scaling and squaring algorithm for the matrix exponential", 2009; without their
backward-error correction term), then squared ``s`` times. Tested against ``scipy.linalg.expm``
and against the closed form of a critically damped step.
"""

from __future__ import annotations

import numpy as np

__all__ = ["expm"]

# Padé coefficients b_0 .. b_m of degree m, and the 1-norm bound theta_m below which degree m is
# accurate to double precision (Higham 2005, Table 2.3).
_PADE = {
    3: (120.0, 60.0, 12.0, 1.0),
    5: (30240.0, 15120.0, 3360.0, 420.0, 30.0, 1.0),
    7: (17297280.0, 8648640.0, 1995840.0, 277200.0, 25200.0, 1512.0, 56.0, 1.0),
    9: (
        17643225600.0,
        8821612800.0,
        2075673600.0,
        302702400.0,
        30270240.0,
        2162160.0,
        110880.0,
        3960.0,
        90.0,
        1.0,
    ),
    13: (
        64764752532480000.0,
        32382376266240000.0,
        7771770303897600.0,
        1187353796428800.0,
        129060195264000.0,
        10559470521600.0,
        670442572800.0,
        33522128640.0,
        1323241920.0,
        40840800.0,
        960960.0,
        16380.0,
        182.0,
        1.0,
    ),
}
_THETA = {
    3: 1.495585217958292e-2,
    5: 2.539398330063230e-1,
    7: 9.504178996162932e-1,
    9: 2.097847961257068,
    13: 5.371920351148152,
}


def expm(a: np.ndarray) -> np.ndarray:
    """``exp(a)`` of a square matrix ``a`` (n, n), float64."""
    a = np.asarray(a, dtype=float)
    n = a.shape[0]
    if a.shape != (n, n):
        raise ValueError(f"expected a square matrix, got shape {a.shape}")
    eye = np.eye(n)
    if not np.all(np.isfinite(a)):
        raise ValueError("expm: the matrix has non-finite entries")
    if n == 0:
        return eye

    def norm1(x: np.ndarray) -> float:
        return float(np.max(np.sum(np.abs(x), axis=0)))

    # Al-Mohy and Higham (2009): bound the Pade error by ||A^k||^(1/k), not ||A||, so a
    # non-normal matrix (a stiff DMP step: ||A|| in the thousands, spectral radius ~10) is not
    # over-scaled; every squaring would multiply the rounding error.
    a2 = a @ a
    a4 = a2 @ a2
    a6 = a4 @ a2
    d4, d6 = norm1(a4) ** 0.25, norm1(a6) ** (1 / 6)
    eta = {3: max(d4, d6), 5: max(d4, d6)}
    a8 = a4 @ a4
    d8 = norm1(a8) ** 0.125
    eta[7] = eta[9] = max(d6, d8)
    for m in (3, 5, 7, 9):
        if eta[m] <= _THETA[m]:
            b = _PADE[m]
            u = b[1] * eye
            v = b[0] * eye
            power = eye
            for k in range(1, m // 2 + 1):
                power = power @ a2
                u = u + b[2 * k + 1] * power
                v = v + b[2 * k] * power
            u = a @ u
            return np.linalg.solve(v - u, v + u)
    d10 = norm1(a8 @ a2) ** 0.1
    eta13 = min(max(d6, d8), max(d8, d10))
    s = max(0, int(np.ceil(np.log2(eta13 / _THETA[13])))) if eta13 > 0 else 0
    a, a2, a4, a6 = a / 2.0**s, a2 / 4.0**s, a4 / 16.0**s, a6 / 64.0**s
    b = _PADE[13]
    u = a @ (
        a6 @ (b[13] * a6 + b[11] * a4 + b[9] * a2) + b[7] * a6 + b[5] * a4 + b[3] * a2 + b[1] * eye
    )
    v = a6 @ (b[12] * a6 + b[10] * a4 + b[8] * a2) + b[6] * a6 + b[4] * a4 + b[2] * a2 + b[0] * eye
    r = np.linalg.solve(v - u, v + u)
    for _ in range(s):
        r = r @ r
    return r
