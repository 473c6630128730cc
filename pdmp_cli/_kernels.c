/* pdmp's compiled inner loops, loaded with ctypes by pdmp_cli/core/native.py.
 *
 * Each function is the twin of a NumPy / plain-Python reference path that stays in the package,
 * built with -ffp-contract=off so no multiply-add is fused. The step kernels (the RMP recurrence,
 * QP-DMP's RKMK4 and Euler steps) do the reference's operations in its order and match it to
 * rounding; where the reference's vectorised NumPy orders sums differently (the RMP
 * recurrence's FFT convolution for long rollouts), the tests hold the two equal to 1e-13, not
 * bit for bit. All arrays are C-contiguous float64 (int64 for decimals); no Python API is used,
 * so a failure can only be a wrong answer, never a crash of the interpreter's state.
 */
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

/* The Hamilton product o = a * b of [w, x, y, z] quaternions, in quaternion.multiply's order. */
static inline void hamilton(const double *a, const double *b, double *o)
{
    const double pw = a[0], px = a[1], py = a[2], pz = a[3];
    const double qw = b[0], qx = b[1], qy = b[2], qz = b[3];
    o[0] = pw * qw - px * qx - py * qy - pz * qz;
    o[1] = pw * qx + px * qw + py * qz - pz * qy;
    o[2] = pw * qy - px * qz + py * qw + pz * qx;
    o[3] = pw * qz + px * qy - py * qx + pz * qw;
}

/* ---- RMP-DMP: the exact linear step (twin of periodic_dmp.rollout's NumPy path) ----------
 * x_{i+1} = Phi x_i + v_i with v_i = c0 u_{2i} + cm u_{2i+1} + c1 u_{2i+2} (per state row, in
 * the reference's order) formed from the inputs at half steps u (2k + 1, d); phi (2, 2), c0,
 * cm, c1 (2,), x0 (2, d); out (2, k + 1, d) = x_0 .. x_k. */
void pdmp_hold_recurrence(const double *phi, const double *c0, const double *cm,
                          const double *c1, const double *x0, const double *u, int64_t k,
                          int64_t d, double *out)
{
    const double p00 = phi[0], p01 = phi[1], p10 = phi[2], p11 = phi[3];
    double *y = out, *z = out + (k + 1) * d;
    for (int64_t j = 0; j < d; ++j) {
        double a = x0[j], b = x0[d + j];
        y[j] = a;
        z[j] = b;
        for (int64_t i = 0; i < k; ++i) {
            const double u0 = u[2 * i * d + j], um = u[(2 * i + 1) * d + j],
                         u1 = u[(2 * i + 2) * d + j];
            const double v0 = c0[0] * u0 + cm[0] * um + c1[0] * u1;
            const double v1 = c0[1] * u0 + cm[1] * um + c1[1] * u1;
            const double na = p00 * a + p01 * b + v0;
            const double nb = p10 * a + p11 * b + v1;
            a = na;
            b = nb;
            y[(i + 1) * d + j] = a;
            z[(i + 1) * d + j] = b;
        }
    }
}

/* ---- RMP-DMP output: tangent state to orientation and angular velocity --------------------
 * Twin of quaternion.exp_mu and quaternion.angular_velocity_from_tangent: for each row,
 * q = Exp(zeta) * mu and omega = J_l(r) r_dot with r = 2 zeta, r_dot = 2 zeta_dot, where
 * zeta_dot = scale * z.  zeta, z (n, 3); mu (4,); q (n, 4), omega (n, 3) out. */
void pdmp_tangent_output(const double *zeta, const double *z, int64_t n, const double *mu,
                         double scale, double *q, double *omega)
{
    const double mw = mu[0], mx = mu[1], my = mu[2], mz = mu[3];
    for (int64_t i = 0; i < n; ++i) {
        const double zx = zeta[3 * i], zy = zeta[3 * i + 1], zz = zeta[3 * i + 2];
        /* Exp(zeta) = [cos |zeta|, sinc(|zeta|) zeta] (numpy.sinc(x / pi) = sin(x) / x) */
        const double nn = sqrt(zx * zx + zy * zy + zz * zz);
        const double c = cos(nn);
        const double s = nn == 0.0 ? 1.0 : sin(nn) / nn;
        const double ew = c, ex = s * zx, ey = s * zy, ez = s * zz;
        q[4 * i] = ew * mw - ex * mx - ey * my - ez * mz;
        q[4 * i + 1] = ew * mx + ex * mw + ey * mz - ez * my;
        q[4 * i + 2] = ew * my - ex * mz + ey * mw + ez * mx;
        q[4 * i + 3] = ew * mz + ex * my - ey * mx + ez * mw;
        /* omega = r_dot + a r x r_dot + b r x (r x r_dot) */
        const double rx = 2.0 * zx, ry = 2.0 * zy, rz = 2.0 * zz;
        const double vx = 2.0 * (scale * z[3 * i]), vy = 2.0 * (scale * z[3 * i + 1]),
                     vz = 2.0 * (scale * z[3 * i + 2]);
        const double theta = sqrt(rx * rx + ry * ry + rz * rz);
        double a, b;
        if (theta < 1e-4) {
            a = 0.5 - theta * theta / 24.0;
            b = 1.0 / 6.0 - theta * theta / 120.0;
        } else {
            a = (1.0 - cos(theta)) / (theta * theta);
            b = (theta - sin(theta)) / (theta * theta * theta);
        }
        const double cx = ry * vz - rz * vy, cy = rz * vx - rx * vz, cz = rx * vy - ry * vx;
        const double dx = ry * cz - rz * cy, dy = rz * cx - rx * cz, dz = rx * cy - ry * cx;
        omega[3 * i] = vx + a * cx + b * dx;
        omega[3 * i + 1] = vy + a * cy + b * dy;
        omega[3 * i + 2] = vz + a * cz + b * dz;
    }
}

/* ---- QP-DMP on S^3 x R^3 (twins of qp._accel, qp._rotate, qp._dexpinv, qp._rkmk4_step,
 * qp._euler_step).  p = (Omega, alpha_z, beta_z, gw, gx, gy, gz, h). */
static void accel(const double *q, const double *e, const double *f, const double *p, double *a)
{
    const double big_omega = p[0], alpha = p[1], beta = p[2];
    const double gw = p[3], gx = p[4], gy = p[5], gz = p[6];
    const double qw = q[0], qx = q[1], qy = q[2], qz = q[3];
    const double rw = gw * qw + gx * qx + gy * qy + gz * qz;
    const double rx = -gw * qx + gx * qw - gy * qz + gz * qy;
    const double ry = -gw * qy + gx * qz + gy * qw - gz * qx;
    const double rz = -gw * qz - gx * qy + gy * qx + gz * qw;
    const double nv = sqrt(rx * rx + ry * ry + rz * rz);
    const double k = 2.0 * beta * (nv > 0.0 ? atan2(nv, rw) / nv : 1.0);
    a[0] = big_omega * (alpha * (k * rx - e[0]) + f[0]);
    a[1] = big_omega * (alpha * (k * ry - e[1]) + f[1]);
    a[2] = big_omega * (alpha * (k * rz - e[2]) + f[2]);
}

/* out = Exp(v / 2) * q */
static void rotate(const double *v, const double *q, double *out)
{
    const double hx = 0.5 * v[0], hy = 0.5 * v[1], hz = 0.5 * v[2];
    const double nn = sqrt(hx * hx + hy * hy + hz * hz);
    const double c = cos(nn);
    const double s = nn > 1e-8 ? sin(nn) / nn : 1.0 - nn * nn / 6.0;
    const double ew = c, ex = s * hx, ey = s * hy, ez = s * hz;
    const double qw = q[0], qx = q[1], qy = q[2], qz = q[3];
    out[0] = ew * qw - ex * qx - ey * qy - ez * qz;
    out[1] = ew * qx + ex * qw + ey * qz - ez * qy;
    out[2] = ew * qy - ex * qz + ey * qw + ez * qx;
    out[3] = ew * qz + ex * qy - ey * qx + ez * qw;
}

/* out = k - 1/2 u x k + 1/12 u x (u x k) */
static void dexpinv(const double *u, const double *k, double *out)
{
    const double cx = u[1] * k[2] - u[2] * k[1];
    const double cy = u[2] * k[0] - u[0] * k[2];
    const double cz = u[0] * k[1] - u[1] * k[0];
    const double dx = u[1] * cz - u[2] * cy;
    const double dy = u[2] * cx - u[0] * cz;
    const double dz = u[0] * cy - u[1] * cx;
    out[0] = k[0] - 0.5 * cx + dx / 12.0;
    out[1] = k[1] - 0.5 * cy + dy / 12.0;
    out[2] = k[2] - 0.5 * cz + dz / 12.0;
}

static void renormalize(const double *q, double *out)
{
    const double inv = 1.0 / sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
    out[0] = q[0] * inv;
    out[1] = q[1] * inv;
    out[2] = q[2] * inv;
    out[3] = q[3] * inv;
}

static void rkmk4_step(const double *s, const double *f0, const double *fm, const double *f1,
                       const double *p, double *out)
{
    const double big_omega = p[0], h = p[7], hh = 0.5 * h, h6 = h / 6.0;
    const double *q = s, *e = s + 4;
    double a1[3], a2[3], a3[3], a4[3], u1[3], u2[3], u3[3], u4[3];
    double e2[3], e3[3], e4[3], v[3], k[3], qs[4], qn[4];
    int i;
    accel(q, e, f0, p, a1);
    for (i = 0; i < 3; ++i) u1[i] = big_omega * e[i];
    /* stage 2 */
    for (i = 0; i < 3; ++i) e2[i] = e[i] + hh * a1[i];
    for (i = 0; i < 3; ++i) v[i] = hh * u1[i];
    rotate(v, q, qs);
    accel(qs, e2, fm, p, a2);
    for (i = 0; i < 3; ++i) k[i] = big_omega * e2[i];
    dexpinv(v, k, u2);
    /* stage 3 */
    for (i = 0; i < 3; ++i) e3[i] = e[i] + hh * a2[i];
    for (i = 0; i < 3; ++i) v[i] = hh * u2[i];
    rotate(v, q, qs);
    accel(qs, e3, fm, p, a3);
    for (i = 0; i < 3; ++i) k[i] = big_omega * e3[i];
    dexpinv(v, k, u3);
    /* stage 4 */
    for (i = 0; i < 3; ++i) e4[i] = e[i] + h * a3[i];
    for (i = 0; i < 3; ++i) v[i] = h * u3[i];
    rotate(v, q, qs);
    accel(qs, e4, f1, p, a4);
    for (i = 0; i < 3; ++i) k[i] = big_omega * e4[i];
    dexpinv(v, k, u4);
    /* combine */
    for (i = 0; i < 3; ++i) v[i] = h6 * (u1[i] + 2.0 * u2[i] + 2.0 * u3[i] + u4[i]);
    rotate(v, q, qn);
    renormalize(qn, out);
    for (i = 0; i < 3; ++i) out[4 + i] = e[i] + h6 * (a1[i] + 2.0 * a2[i] + 2.0 * a3[i] + a4[i]);
}

static void euler_step(const double *s, const double *f0, const double *p, double *out)
{
    const double big_omega = p[0], h = p[7];
    const double *q = s, *e = s + 4;
    double a[3], v[3], qn[4];
    int i;
    accel(q, e, f0, p, a);
    for (i = 0; i < 3; ++i) v[i] = h * big_omega * e[i];
    rotate(v, q, qn);
    renormalize(qn, out);
    for (i = 0; i < 3; ++i) out[4 + i] = e[i] + h * a[i];
}

/* count steps of r rollouts.  state (r, 7) rows qw qx qy qz ex ey ez; f (2 count + 1, 3) the
 * forcing at the half steps; out (count, r, 7) the states after each step. */
void pdmp_qp_steps(const double *state, int64_t r, const double *f, const double *p,
                   int64_t count, int32_t euler, double *out)
{
    for (int64_t j = 0; j < r; ++j) {
        const double *prev = state + 7 * j;
        for (int64_t k = 0; k < count; ++k) {
            double *next = out + (k * r + j) * 7;
            const double *fk = f + 6 * k;
            if (euler)
                euler_step(prev, fk, p, next);
            else
                rkmk4_step(prev, fk, fk + 3, fk + 6, p, next);
            prev = next;
        }
    }
}

/* ---- Following a rhythm: a DMP stepped in phase (twins of periodic_dmp.phase_rk4 and the QP
 * steps of qp.QpDmp._phase_step, with core.online.follow.Follower._forcing's table interpolation), and
 * one adaptive-oscillator step (twin of phase.AdaptiveOscillator.step). */

/* The forcing at phase phi, columns col0 .. col0 + d - 1 of table (T + 1, width), linearly
 * interpolated: table row i holds phase 2 pi i / T. */
static void table_row(const double *table, int64_t T, int64_t width, int64_t col0, int64_t d,
                      double phi, double *out)
{
    const double two_pi = 6.283185307179586;
    double x = fmod(phi, two_pi);
    if (x < 0.0) x += two_pi;
    x *= (double)T / two_pi;
    int64_t i = (int64_t)x;
    if (i >= T) i = T - 1;
    const double a = x - (double)i;
    const double *lo = table + i * width + col0, *hi = lo + width;
    for (int64_t c = 0; c < d; ++c) out[c] = lo[c] + a * (hi[c] - lo[c]);
}

/* n classical Runge-Kutta steps of `step` rad of the linear DMP y' = z,
 * z' = alpha beta (g - y) - alpha z + f, d axes, the forcing read at first + j spacing. */
void pdmp_phase_linear(double *y, double *z, int64_t d, const double *goal, double alpha,
                       double beta, const double *table, int64_t T, int64_t width, int64_t col0,
                       double first, double spacing, int64_t n, double step)
{
    const double ab = alpha * beta, hh = 0.5 * step, h6 = step / 6.0;
    double f0[8], fm[8], f1[8];
    if (d > 8) return;
    table_row(table, T, width, col0, d, first, f0);
    for (int64_t s = 0; s < n; ++s) {
        table_row(table, T, width, col0, d, first + (2 * s + 1) * spacing, fm);
        table_row(table, T, width, col0, d, first + (2 * s + 2) * spacing, f1);
        for (int64_t i = 0; i < d; ++i) {
            const double yi = y[i], zi = z[i], gi = goal[i];
            const double k1y = zi, k1z = ab * (gi - yi) - alpha * zi + f0[i];
            const double y2 = yi + hh * k1y, z2 = zi + hh * k1z;
            const double k2y = z2, k2z = ab * (gi - y2) - alpha * z2 + fm[i];
            const double y3 = yi + hh * k2y, z3 = zi + hh * k2z;
            const double k3y = z3, k3z = ab * (gi - y3) - alpha * z3 + fm[i];
            const double y4 = yi + step * k3y, z4 = zi + step * k3z;
            const double k4y = z4, k4z = ab * (gi - y4) - alpha * z4 + f1[i];
            y[i] = yi + h6 * (k1y + 2.0 * k2y + 2.0 * k3y + k4y);
            z[i] = zi + h6 * (k1z + 2.0 * k2z + 2.0 * k3z + k4z);
        }
        for (int64_t i = 0; i < d; ++i) f0[i] = f1[i];
    }
}

/* n QP-DMP steps (RKMK4, or Euler) of state (7) in phase, p = (1, alpha, beta, g, step). */
void pdmp_phase_qp(double *state, const double *p, int32_t euler, const double *table,
                   int64_t T, int64_t width, double first, double spacing, int64_t n)
{
    double f0[3], fm[3], f1[3], next[7];
    table_row(table, T, width, 0, 3, first, f0);
    for (int64_t s = 0; s < n; ++s) {
        table_row(table, T, width, 0, 3, first + (2 * s + 1) * spacing, fm);
        table_row(table, T, width, 0, 3, first + (2 * s + 2) * spacing, f1);
        if (euler)
            euler_step(state, f0, p, next);
        else
            rkmk4_step(state, f0, fm, f1, p, next);
        for (int i = 0; i < 7; ++i) state[i] = next[i];
        for (int i = 0; i < 3; ++i) f0[i] = f1[i];
    }
}

/* One oscillator step of `substeps` Euler steps of h with the input held at u; the series
 * sum_c (re_c - i im_c)... kept as re + i im = alpha - i beta; s = (phi, Omega, error). */
void pdmp_oscillator_step(double *re, double *im, int64_t m1, double *s, double u, double h,
                          int64_t substeps, double k, double eta)
{
    double phi = s[0], big_omega = s[1], e = s[2];
    const double rate = h * eta;
    double cs[128], sn[128];
    if (m1 > 128) return;
    for (int64_t j = 0; j < substeps; ++j) {
        double acc = 0.0;
        for (int64_t c = 0; c < m1; ++c) {
            cs[c] = cos((double)c * phi);
            sn[c] = sin((double)c * phi);
            acc += re[c] * cs[c] - im[c] * sn[c];
        }
        e = u - acc;
        const double coupling = k * e * sin(phi);
        const double re_e = rate * e;
        for (int64_t c = 0; c < m1; ++c) {
            re[c] += re_e * cs[c];
            im[c] -= re_e * sn[c];
        }
        phi += h * (big_omega - coupling);
        big_omega -= h * coupling;
    }
    s[0] = phi;
    s[1] = big_omega;
    s[2] = e;
}

/* ---- CSV: fixed-point rows (twin of io.fastcsv's NumPy path) ------------------------------
 * cols (c, n): column j, rows first .. first + count - 1, printed with decimals[j] fractional
 * digits, trailing zeros and a bare point dropped, '-' only on a non-zero rounded negative, ','
 * between columns, '\n' after each row.  buf must hold count * sum_j (20 + decimals[j]) bytes.
 * Returns the number of bytes written, or -1 when a value is not finite or |v| 10^d >= 2^53
 * (the caller then uses the NumPy path, which prints those with repr). */
static const char PAIRS[] =
    "00010203040506070809101112131415161718192021222324252627282930313233343536373839"
    "40414243444546474849505152535455565758596061626364656667686970717273747576777879"
    "8081828384858687888990919293949596979899";

static char *write_digits(char *pos, uint64_t value, int count)
{
    char *t = pos + count;
    while (t - pos >= 2) {
        const uint64_t pair = value % 100u;
        value /= 100u;
        t -= 2;
        t[0] = PAIRS[2 * pair];
        t[1] = PAIRS[2 * pair + 1];
    }
    if (t > pos) *pos = (char)('0' + value % 10u);
    return pos + count;
}

int64_t pdmp_format_rows(const double *cols, int64_t n, int64_t c, int64_t first, int64_t count,
                         const int64_t *decimals, char *buf)
{
    double scales[64];
    uint64_t units[64];
    char *pos = buf;
    if (c > 64) return -1;
    for (int64_t j = 0; j < c; ++j) {
        scales[j] = pow(10.0, (double)decimals[j]);
        units[j] = 1;
        for (int64_t t = 0; t < decimals[j]; ++t) units[j] *= 10u;
    }
    for (int64_t i = first; i < first + count; ++i) {
        for (int64_t j = 0; j < c; ++j) {
            const double v = cols[j * n + i];
            const double scaled = rint(fabs(v) * scales[j]);
            if (!(scaled < 9007199254740992.0)) return -1; /* 2^53; false for NaN too */
            const uint64_t total = (uint64_t)scaled;
            const uint64_t ip = total / units[j];
            uint64_t fp = total - ip * units[j];
            uint64_t rest = ip / 10u;
            int m = 1;
            if (v < 0.0 && total > 0) *pos++ = '-';
            while (rest > 0) {
                rest /= 10u;
                ++m;
            }
            pos = write_digits(pos, ip, m);
            if (fp > 0) {
                int keep = (int)decimals[j];
                while (fp % 10u == 0) {
                    fp /= 10u;
                    --keep;
                }
                *pos++ = '.';
                pos = write_digits(pos, fp, keep);
            }
            *pos++ = j == c - 1 ? '\n' : ',';
        }
    }
    return pos - buf;
}

/* ---- The forcing term at uniformly spaced phases (twin of basis.forcing) ------------------
 * f(phi) = amplitude * sum_i psi_i w_i / sum_i psi_i, psi_i = exp(h (cos(phi - c_i) - 1)),
 * c_i = 2 pi i / N, at phi = (first + k) delta, k = 0 .. count - 1.  cos(phi - c_i) is
 * expanded as cos(phi) cos(c_i) + sin(phi) sin(c_i) (two trigonometric calls per phase, not N),
 * and only the kernels within 40 of the largest exponent are summed (psi_i / psi_max >= 4e-18;
 * the others' share of either sum is below rounding): walking out from the nearest centre,
 * where the exponent falls monotonically on both sides.  weights (N, d), amplitude (d,),
 * out (count, d), d <= 64; cc, sc (N,) hold cos(c_i), sin(c_i). */
void pdmp_forcing_steps(int64_t first, int64_t count, double delta, const double *weights,
                        int64_t nb, int64_t d, double h, const double *amplitude,
                        const double *cc, const double *sc, double *out)
{
    const double two_pi = 6.283185307179586;
    double num[64];
    if (d > 64 || nb < 1) return;
    for (int64_t k = 0; k < count; ++k) {
        const double phi = (double)(first + k) * delta;
        const double c = cos(phi), s = sin(phi);
        double x = fmod(phi, two_pi);
        if (x < 0.0) x += two_pi;
        const int64_t i0 = (int64_t)floor(x * (double)nb / two_pi + 0.5) % nb;
        const double top = h * ((c * cc[i0] + s * sc[i0]) - 1.0);
        double den = exp(top);
        for (int64_t j = 0; j < d; ++j) num[j] = den * weights[i0 * d + j];
        int left = 1, right = 1;
        for (int64_t step = 1; 2 * step <= nb && (left || right); ++step) {
            const int64_t both = 2 * step == nb; /* the opposite centre: visit it once */
            for (int side = 0; side < 2; ++side) {
                if (side == 0 ? !left : (!right || both)) continue;
                const int64_t i = side == 0 ? (i0 - step + nb) % nb : (i0 + step) % nb;
                const double arg = h * ((c * cc[i] + s * sc[i]) - 1.0);
                if (arg < top - 40.0) {
                    if (side == 0) left = 0; else right = 0;
                    continue;
                }
                const double psi = exp(arg);
                den += psi;
                for (int64_t j = 0; j < d; ++j) num[j] += psi * weights[i * d + j];
            }
        }
        for (int64_t j = 0; j < d; ++j) out[k * d + j] = num[j] / den * amplitude[j];
    }
}

/* ---- Symmetric eigendecomposition of a small matrix by cyclic Jacobi rotations -------------
 * a (n, n) symmetric, n <= 6, overwritten; w (n,) the eigenvalues ascending; v (n, n) the
 * eigenvectors as columns (v may be NULL for the values only).  Jacobi rotations are accurate
 * to a few ulps of the matrix norm, like LAPACK's eigh which the reference paths use. */
static void jacobi_eigh(double *a, int n, double *w, double *v)
{
    if (v)
        for (int i = 0; i < n; ++i)
            for (int j = 0; j < n; ++j) v[i * n + j] = i == j ? 1.0 : 0.0;
    for (int sweep = 0; sweep < 60; ++sweep) {
        double off = 0.0, diag = 0.0;
        for (int p = 0; p < n; ++p) {
            diag += a[p * n + p] * a[p * n + p];
            for (int q = p + 1; q < n; ++q) off += a[p * n + q] * a[p * n + q];
        }
        if (off <= 1e-36 * diag || off == 0.0) break;
        for (int p = 0; p < n; ++p) {
            for (int q = p + 1; q < n; ++q) {
                const double apq = a[p * n + q];
                if (apq == 0.0) continue;
                const double app = a[p * n + p], aqq = a[q * n + q];
                const double theta = (aqq - app) / (2.0 * apq);
                double t = 1.0 / (fabs(theta) + sqrt(theta * theta + 1.0));
                if (fabs(theta) > 1e150) t = 0.5 / fabs(theta);
                if (theta < 0.0) t = -t;
                const double c = 1.0 / sqrt(t * t + 1.0), s = t * c;
                for (int r = 0; r < n; ++r) {
                    const double arp = a[r * n + p], arq = a[r * n + q];
                    a[r * n + p] = c * arp - s * arq;
                    a[r * n + q] = s * arp + c * arq;
                }
                for (int r = 0; r < n; ++r) {
                    const double apr = a[p * n + r], aqr = a[q * n + r];
                    a[p * n + r] = c * apr - s * aqr;
                    a[q * n + r] = s * apr + c * aqr;
                }
                a[p * n + q] = a[q * n + p] = 0.0;
                if (v)
                    for (int r = 0; r < n; ++r) {
                        const double vrp = v[r * n + p], vrq = v[r * n + q];
                        v[r * n + p] = c * vrp - s * vrq;
                        v[r * n + q] = s * vrp + c * vrq;
                    }
            }
        }
    }
    for (int i = 0; i < n; ++i) w[i] = a[i * n + i];
    for (int i = 1; i < n; ++i) /* insertion sort, ascending, the vectors along */
        for (int j = i; j > 0 && w[j] < w[j - 1]; --j) {
            const double tw = w[j];
            w[j] = w[j - 1];
            w[j - 1] = tw;
            if (v)
                for (int r = 0; r < n; ++r) {
                    const double tv = v[r * n + j];
                    v[r * n + j] = v[r * n + j - 1];
                    v[r * n + j - 1] = tv;
                }
        }
}

/* 3 x 3 symmetric Jacobi on LANES matrices at once, in lockstep: a[e][l] holds entry e
 * (a00 a01 a02 a11 a12 a22) of matrix l.  Each lane stops (its rotations become the identity,
 * exactly: t = 0 gives c = 1, s = 0) when its own off-diagonal part is negligible, so a lane's
 * result does not depend on its neighbours: only the independent chains of divisions and square
 * roots of the lanes overlap, which is what makes this faster than one matrix at a time. */
#define LANES 4

static void jrot_lanes(double a[6][LANES], double v[9][LANES], const int *on, int ip, int iq,
                       int ipq, int irp, int irq, int P, int Q)
{
    for (int l = 0; l < LANES; ++l) {
        const double apq = a[ipq][l];
        const int live = on[l] && apq != 0.0;
        const double safe = live ? apq : 1.0;
        const double theta = (a[iq][l] - a[ip][l]) / (2.0 * safe);
        double t = fabs(theta) > 1e150 ? 0.5 / fabs(theta)
                                       : 1.0 / (fabs(theta) + sqrt(theta * theta + 1.0));
        if (theta < 0.0) t = -t;
        if (!live) t = 0.0;
        const double c = 1.0 / sqrt(t * t + 1.0), s = t * c;
        a[ip][l] -= t * apq;
        a[iq][l] += t * apq;
        if (live) a[ipq][l] = 0.0;
        const double rp = a[irp][l], rq = a[irq][l];
        a[irp][l] = c * rp - s * rq;
        a[irq][l] = s * rp + c * rq;
        if (v)
            for (int r = 0; r < 3; ++r) {
                const double vp = v[3 * r + P][l], vq = v[3 * r + Q][l];
                v[3 * r + P][l] = c * vp - s * vq;
                v[3 * r + Q][l] = s * vp + c * vq;
            }
    }
}

static void jacobi3_lanes(double a[6][LANES], double w[3][LANES], double v[9][LANES])
{
    int on[LANES];
    if (v)
        for (int e = 0; e < 9; ++e)
            for (int l = 0; l < LANES; ++l) v[e][l] = e % 4 == 0 ? 1.0 : 0.0;
    for (int l = 0; l < LANES; ++l) on[l] = 1;
    for (int sweep = 0; sweep < 60; ++sweep) {
        int active = 0;
        for (int l = 0; l < LANES; ++l) {
            const double off = a[1][l] * a[1][l] + a[2][l] * a[2][l] + a[4][l] * a[4][l];
            const double diag = a[0][l] * a[0][l] + a[3][l] * a[3][l] + a[5][l] * a[5][l];
            if (off <= 1e-36 * diag || off == 0.0) on[l] = 0;
            active |= on[l];
        }
        if (!active) break;
        jrot_lanes(a, v, on, 0, 3, 1, 2, 4, 0, 1);
        jrot_lanes(a, v, on, 0, 5, 2, 1, 4, 0, 2);
        jrot_lanes(a, v, on, 3, 5, 4, 1, 2, 1, 2);
    }
    for (int l = 0; l < LANES; ++l) {
        double ww[3] = {a[0][l], a[3][l], a[5][l]};
        int idx[3] = {0, 1, 2};
        for (int i = 1; i < 3; ++i)
            for (int j = i; j > 0 && ww[j] < ww[j - 1]; --j) {
                const double tw = ww[j]; ww[j] = ww[j - 1]; ww[j - 1] = tw;
                const int ti = idx[j]; idx[j] = idx[j - 1]; idx[j - 1] = ti;
            }
        for (int i = 0; i < 3; ++i) w[i][l] = ww[i];
        if (v) {
            double col[9];
            for (int r = 0; r < 3; ++r)
                for (int j = 0; j < 3; ++j) col[3 * r + j] = v[3 * r + idx[j]][l];
            for (int e = 0; e < 9; ++e) v[e][l] = col[e];
        }
    }
}

/* Rows of 3 x 3 SPD output, LANES at a time (pdmp_spd_output for n = 3). */
static void spd_output3(const double *xi, int64_t m, const double *root, double *k, double *lam)
{
    const double r2 = 1.4142135623730951;
    double a[6][LANES], w[3][LANES], v[9][LANES];
    for (int64_t first = 0; first < m; first += LANES) {
        const int live = m - first < LANES ? (int)(m - first) : LANES;
        for (int l = 0; l < LANES; ++l) {
            const double *x = xi + (first + (l < live ? l : 0)) * 6;
            a[0][l] = x[0]; a[1][l] = x[1] / r2; a[2][l] = x[2] / r2;
            a[3][l] = x[3]; a[4][l] = x[4] / r2; a[5][l] = x[5];
        }
        jacobi3_lanes(a, w, v);
        for (int l = 0; l < LANES; ++l) {
            double b[9];
            for (int j = 0; j < 3; ++j) {
                const double e = exp(0.5 * w[j][l]);
                for (int i = 0; i < 3; ++i) {
                    double acc = 0.0;
                    for (int q = 0; q < 3; ++q) acc += root[3 * i + q] * v[3 * q + j][l];
                    b[3 * i + j] = acc * e;
                }
            }
            double kk[9];
            for (int i = 0; i < 3; ++i)
                for (int j = i; j < 3; ++j) {
                    double acc = 0.0;
                    for (int q = 0; q < 3; ++q) acc += b[3 * i + q] * b[3 * j + q];
                    kk[3 * i + j] = kk[3 * j + i] = acc;
                }
            a[0][l] = kk[0]; a[1][l] = kk[1]; a[2][l] = kk[2];
            a[3][l] = kk[4]; a[4][l] = kk[5]; a[5][l] = kk[8];
            if (l < live)
                for (int e = 0; e < 9; ++e) k[(first + l) * 9 + e] = kk[e];
        }
        jacobi3_lanes(a, w, (double (*)[LANES])0);
        for (int l = 0; l < live; ++l)
            for (int i = 0; i < 3; ++i) lam[(first + l) * 3 + i] = w[i][l];
    }
}

/* ---- SPD-DMP output (twin of spd.exp_at followed by numpy.linalg.eigvalsh) ----------------
 * For each row of Mandel coordinates xi (m, n (n + 1) / 2): X = mat(xi), X = V diag(w) V^T,
 * B = root V diag(exp(w / 2)), K = B B^T (written symmetric: the upper triangle mirrored) and
 * its eigenvalues ascending.  root (n, n); k (m, n, n), lam (m, n) out; n <= 6. */
void pdmp_spd_output(const double *xi, int64_t m, int64_t n, const double *root, double *k,
                     double *lam)
{
    const double r2 = 1.4142135623730951;
    double a[36], v[36], b[36], w[6];
    const int nn = (int)n;
    if (n > 6 || n < 1) return;
    if (n == 3) {
        spd_output3(xi, m, root, k, lam);
        return;
    }
    const int64_t dd = n * (n + 1) / 2;
    for (int64_t row = 0; row < m; ++row) {
        const double *x = xi + row * dd;
        int64_t idx = 0;
        for (int i = 0; i < nn; ++i)
            for (int j = i; j < nn; ++j, ++idx) {
                const double val = i == j ? x[idx] : x[idx] / r2;
                a[i * nn + j] = a[j * nn + i] = val;
            }
        jacobi_eigh(a, nn, w, v);
        for (int j = 0; j < nn; ++j) {
            const double e = exp(0.5 * w[j]);
            for (int i = 0; i < nn; ++i) {
                double acc = 0.0;
                for (int l = 0; l < nn; ++l) acc += root[i * nn + l] * v[l * nn + j];
                b[i * nn + j] = acc * e;
            }
        }
        double *kr = k + row * n * n;
        for (int i = 0; i < nn; ++i)
            for (int j = i; j < nn; ++j) {
                double acc = 0.0;
                for (int l = 0; l < nn; ++l) acc += b[i * nn + l] * b[j * nn + l];
                kr[i * nn + j] = kr[j * nn + i] = acc;
                a[i * nn + j] = a[j * nn + i] = acc;
            }
        jacobi_eigh(a, nn, lam + row * n, (double *)0);
    }
}

/* ---- CSV: plain numeric columns (twin of io.tabular.parse._parse_small, the Python parser) --------
 * buf[0 .. len) holds the data rows of a CSV (no header), one per '\n' ("\r\n" too), fields
 * split by `sep`.  For each of the nw wanted field indices fields[c], the column is written to
 * outs[c][row * strides[c]] as a double (strtod, correctly rounded, as Python's float()); a
 * missing or empty field (or a blank line) is NaN.  Columns with ints[c] >= 0 are candidates
 * for int64: each cell that is a plain integer is also written to iout[ints[c] * max_rows + row],
 * and is_int[c] is cleared as soon as a cell is not one (or is missing).  Returns the number of
 * rows, or -1 when a cell is not a plain decimal number ([+-]digits[.digits][e[+-]digits],
 * spaces around it allowed; 'NA', 'nan', 'inf', text, ...): the caller then lets pandas parse
 * the file, as before.  -2: more rows than max_rows.  -3: a line of more than one byte whose
 * separators are not want_seps (>= 0; -1: not checked): its fields would shift columns. */
static const double POW10[] = {1e0,  1e1,  1e2,  1e3,  1e4,  1e5,  1e6,  1e7,
                               1e8,  1e9,  1e10, 1e11, 1e12, 1e13, 1e14, 1e15,
                               1e16, 1e17, 1e18, 1e19, 1e20, 1e21, 1e22};

/* The cell at s, up to the separator `sep` or `e`: 0 empty, 1 a number (*value; *integer and
 * *ivalue when it is a plain integer), -1 not a plain decimal number ([+-]digits[.digits]
 * [e[+-]digits], spaces around it) or an integer beyond int64.  *next is where the cell ends (its
 * separator, or e).  Clinger's fast path: digits forming m < 10^15 < 2^53 and a power of ten
 * 10^k, k <= 22, give m / 10^k in one correctly rounded IEEE operation, the value strtod
 * gives; anything else goes through strtod. */
static int parse_cell(const char *s, const char *e, char sep, const char **next, double *value,
                      int64_t *ivalue, int *integer)
{
    const char *p = s;
    while (p < e && (*p == ' ' || *p == '\t')) ++p;
    if (p == e || *p == sep) {
        *next = p;
        return 0;
    }
    const char *first = p;
    int negative = 0;
    if (*p == '+' || *p == '-') negative = *p++ == '-';
    uint64_t m = 0;
    int sig = 0, scale = 0, digits = 0, point = 0, exponent = 0;
    unsigned d;
    while (p < e && (d = (unsigned)(*p - '0')) < 10) {
        if (m | d) {
            if (sig < 19) m = 10 * m + d;
            ++sig;
        }
        ++digits;
        ++p;
    }
    const int int_digits = digits;
    if (p < e && *p == '.') {
        point = 1;
        ++p;
        while (p < e && (d = (unsigned)(*p - '0')) < 10) {
            if (m | d) {
                if (sig < 19) m = 10 * m + d;
                ++sig;
            }
            ++scale;
            ++digits;
            ++p;
        }
    }
    if (digits == 0) return -1;
    if (p < e && (*p == 'e' || *p == 'E')) {
        exponent = 1;
        ++p;
        if (p < e && (*p == '+' || *p == '-')) ++p;
        const char *x = p;
        while (p < e && (unsigned)(*p - '0') < 10) ++p;
        if (p == x) return -1;
    }
    const char *last = p;
    while (p < e && (*p == ' ' || *p == '\t')) ++p;
    if (p < e && *p != sep) return -1;
    *next = p;
    (void)int_digits;
    *integer = 0;
    if (!point && !exponent) { /* an integer: int64, or beyond it (the caller's parser) */
        if (sig > 19 || m > (negative ? (uint64_t)1 << 63 : ((uint64_t)1 << 63) - 1)) return -1;
        *integer = 1;
        *ivalue = negative ? (int64_t)(0 - m) : (int64_t)m;
    }
    if (!exponent && sig <= 15 && scale <= 22) {
        const double v = scale ? (double)m / POW10[scale] : (double)m;
        *value = negative ? -v : v;
        return 1;
    }
    char tmp[128];
    const int64_t n = last - first;
    if (n >= (int64_t)sizeof tmp) return -1;
    memcpy(tmp, first, (size_t)n);
    tmp[n] = '\0';
    /* strtod reads the locale's decimal point: in a host process with LC_NUMERIC set to a
     * decimal-comma locale it stops at '.'. A cell it does not read whole goes to the caller's
     * locale-free parser. */
    char *end = (char *)0;
    *value = strtod(tmp, &end);
    if (end != tmp + n) return -1;
    return 1;
}

/* The version of this file's functions and their signatures, checked by core/native.py: a
 * build from another version of this file is not used (and named). */
int32_t pdmp_abi_version(void) { return 2; }

int64_t pdmp_parse_columns(const char *buf, int64_t len, char sep, const int64_t *fields,
                           int64_t nw, const int64_t *ints, int64_t max_rows, double *const *outs,
                           const int64_t *strides, int64_t *iout, int32_t *is_int,
                           int64_t want_seps)
{
    int64_t want[256], max_field = 0, row = 0, pos = 0;
    for (int i = 0; i < 256; ++i) want[i] = -1;
    for (int64_t c = 0; c < nw; ++c) {
        if (fields[c] < 0 || fields[c] >= 256) return -1;
        want[fields[c]] = c;
        if (fields[c] > max_field) max_field = fields[c];
    }
    while (pos < len) {
        if (row >= max_rows) return -2;
        const char *nl = memchr(buf + pos, '\n', (size_t)(len - pos));
        const int64_t end = nl ? (int64_t)(nl - buf) : len;
        if (want_seps >= 0 && end - pos > 1) { /* the field count (a line of 0 or 1 bytes is
                                                  a blank row, left to the validation) */
            int64_t count = 0;
            const char *s0 = buf + pos, *s1 = buf + end;
            while ((s0 = memchr(s0, sep, (size_t)(s1 - s0))) != 0) {
                ++count;
                ++s0;
            }
            if (count != want_seps) return -3;
        }
        const char *e = buf + end;
        if (e > buf + pos && e[-1] == '\r') --e;
        const char *p = buf + pos;
        int64_t field = 0, found = 0;
        for (;;) {
            const int64_t c = want[field];
            if (c >= 0) {
                double *o = outs[c] + row * strides[c];
                const char *next = p;
                int integer = 0;
                int64_t iv = 0;
                const int kind = parse_cell(p, e, sep, &next, o, &iv, &integer);
                if (kind < 0) return -1;
                if (kind == 0) {
                    *o = NAN;
                    is_int[c] = 0;
                } else if (ints[c] >= 0) {
                    if (integer) iout[ints[c] * max_rows + row] = iv;
                    else is_int[c] = 0;
                }
                ++found;
                p = next;
            } else {
                const char *q = memchr(p, sep, (size_t)(e - p));
                p = q ? q : e;
            }
            if (field == max_field || p >= e) break;
            ++p; /* past the separator */
            ++field;
        }
        if (found < nw) /* a short row (or a blank line): its missing cells are NaN */
            for (int64_t f = field + 1; f <= max_field; ++f)
                if (want[f] >= 0) {
                    outs[want[f]][row * strides[want[f]]] = NAN;
                    is_int[want[f]] = 0;
                }
        ++row;
        pos = end + 1;
    }
    return row;
}

/* ---- Hamilton products of many quaternions (twin of quaternion.multiply) -------------------
 * out[i] = p[i * sp ..] * q[i * sq ..] for i < n, w x y z: sp, sq the row strides in doubles
 * (0: one quaternion for all rows), the four components adjacent.  The reference's operations
 * in its order: the same bits. */
void pdmp_quat_multiply(const double *p, int64_t sp, const double *q, int64_t sq, int64_t n,
                        double *out)
{
    for (int64_t i = 0; i < n; ++i) {
        hamilton(p + sp * i, q + sq * i, out + 4 * i);
    }
}

/* ---- Geodesic distances of many quaternion pairs (twin of quaternion.geodesic_distance) ----
 * out[i] = 2 atan2(|vec(d)|, |w(d)|), d = a_i * conj(b_i); sa, sb the row strides in doubles
 * (0: one quaternion for all rows).  The product as the reference computes it; atan2 is the C
 * library's (NumPy's own may differ in the last bit). */
void pdmp_geodesic(const double *a, int64_t sa, const double *b, int64_t sb, int64_t n,
                   double *out)
{
    for (int64_t i = 0; i < n; ++i) {
        const double *r = b + sb * i;
        const double inverse[4] = {r[0], -r[1], -r[2], -r[3]};
        double d[4];
        hamilton(a + sa * i, inverse, d);
        out[i] = 2.0 * atan2(sqrt(d[1] * d[1] + d[2] * d[2] + d[3] * d[3]), fabs(d[0]));
    }
}

/* ---- Logarithmic map of many unit quaternions (twin of quaternion.log) ----------------------
 * out[i] = atan2(|u|, w) u / |u| (0 where u = 0) for q_i = [w, u]; sq the row stride in
 * doubles.  atan2 is the C library's (NumPy's own may differ in the last bit). */
void pdmp_quat_log(const double *q, int64_t sq, int64_t n, double *out)
{
    for (int64_t i = 0; i < n; ++i) {
        const double *p = q + sq * i;
        const double w = p[0], x = p[1], y = p[2], z = p[3];
        const double norm = sqrt(x * x + y * y + z * z);
        if (norm < 1e-150 && (x != 0.0 || y != 0.0 || z != 0.0)) {
            /* squares below the normal range: u scaled to its largest entry first */
            double big = fabs(x) > fabs(y) ? fabs(x) : fabs(y);
            big = fabs(z) > big ? fabs(z) : big;
            const double a = x / big, b = y / big, c = z / big;
            const double ns = sqrt(a * a + b * b + c * c);
            const double f = atan2(ns * big, w) / ns;
            out[3 * i] = f * a;
            out[3 * i + 1] = f * b;
            out[3 * i + 2] = f * c;
            continue;
        }
        const double factor = norm > 0.0 ? atan2(norm, w) / norm : 1.0;
        out[3 * i] = factor * x;
        out[3 * i + 1] = factor * y;
        out[3 * i + 2] = factor * z;
    }
}

/* Karcher steps mu <- Exp(mean_t Log(q_t conj(mu))) mu on n quaternion rows q (row stride sq
 * doubles), from mu (4,) in place, until the step's norm is below tol or max_iter steps; fold
 * takes each term on the shortest arc (the sign making w >= 0), else the rows' own signs (the
 * path mean). Each mean is summed in blocks of 1024 terms (rounding ~1e-16 for any n).
 * Returns the steps taken, or -1 when max_iter steps did not converge (twin:
 * quaternion._karcher_steps). */
int64_t pdmp_karcher_steps(const double *q, int64_t sq, int64_t n, double *mu, int32_t fold,
                           double tol, int64_t max_iter)
{
    for (int64_t it = 0; it < max_iter; ++it) {
        const double inverse[4] = {mu[0], -mu[1], -mu[2], -mu[3]}; /* conj(mu) */
        double tx = 0.0, ty = 0.0, tz = 0.0;
        for (int64_t s = 0; s < n; s += 1024) {
            const int64_t e = s + 1024 < n ? s + 1024 : n;
            double bx = 0.0, by = 0.0, bz = 0.0;
            for (int64_t i = s; i < e; ++i) {
                double r[4];
                hamilton(q + sq * i, inverse, r);
                const double w = r[0], x = r[1], y = r[2], z = r[3];
                const double norm = sqrt(x * x + y * y + z * z);
                double factor = 1.0;
                if (norm > 0.0) {
                    factor = (fold ? atan2(norm, fabs(w)) : atan2(norm, w)) / norm;
                    if (fold && w < 0.0)
                        factor = -factor;
                }
                bx += factor * x;
                by += factor * y;
                bz += factor * z;
            }
            tx += bx;
            ty += by;
            tz += bz;
        }
        tx /= (double)n;
        ty /= (double)n;
        tz /= (double)n;
        const double norm = sqrt(tx * tx + ty * ty + tz * tz);
        const double sc = norm > 0.0 ? sin(norm) / norm : 1.0;
        const double step[4] = {cos(norm), sc * tx, sc * ty, sc * tz};
        const double last[4] = {mu[0], mu[1], mu[2], mu[3]};
        hamilton(step, last, mu);
        if (norm < tol)
            return it + 1;
    }
    return -1;
}

/* ---- Exponential map of many tangent vectors (twin of quaternion.exp / exp_mu) -------------
 * out[i] = Exp(zeta_i) = [cos n, sin(n)/n zeta_i] (n = |zeta_i|; [1, 0, 0, 0] at 0), then
 * times mu (4,) on the right when mu is not NULL; sz the row stride of zeta in doubles.  sin
 * and cos are the C library's (NumPy's sinc rounds n / pi first: the last bit may differ). */
void pdmp_quat_exp(const double *zeta, int64_t sz, int64_t n, const double *mu, double *out)
{
    for (int64_t i = 0; i < n; ++i) {
        const double *v = zeta + sz * i;
        const double x = v[0], y = v[1], z = v[2];
        const double norm = sqrt(x * x + y * y + z * z);
        const double s = norm > 0.0 ? sin(norm) / norm : 1.0;
        const double e[4] = {cos(norm), s * x, s * y, s * z};
        double *o = out + 4 * i;
        if (mu == NULL)
            memcpy(o, e, sizeof e);
        else
            hamilton(e, mu, o);
    }
}

/* ---- Spherical linear interpolation at new times (twin of quaternion.slerp_resample) ------
 * For each t_new[j]: i the last sample with t[i] <= t_new[j] (clipped to 0 .. n - 2), f the
 * fraction of its step, out[j] = q_i Exp(f Log(conj(q_i) q_{i+1})); q (n, 4) contiguous. */
void pdmp_slerp(const double *t, const double *q, int64_t n, const double *t_new, int64_t m,
                double *out)
{
    for (int64_t j = 0; j < m; ++j) {
        const double tj = t_new[j];
        int64_t lo = 0, hi = n; /* first index with t[index] > tj */
        while (lo < hi) {
            const int64_t mid = lo + (hi - lo) / 2;
            if (t[mid] <= tj)
                lo = mid + 1;
            else
                hi = mid;
        }
        int64_t i = lo - 1;
        if (i > n - 2)
            i = n - 2;
        if (i < 0)
            i = 0;
        const double f = (tj - t[i]) / (t[i + 1] - t[i]);
        const double *a = q + 4 * i;
        const double inverse[4] = {a[0], -a[1], -a[2], -a[3]}; /* conj(q_i) */
        double r[4];
        hamilton(inverse, a + 4, r);
        const double w = r[0], x = r[1], y = r[2], z = r[3];
        const double un = sqrt(x * x + y * y + z * z);
        const double lf = un > 0.0 ? atan2(un, w) / un : 1.0;
        const double lx = f * (lf * x), ly = f * (lf * y), lz = f * (lf * z);
        const double en = sqrt(lx * lx + ly * ly + lz * lz);
        const double es = en > 0.0 ? sin(en) / en : 1.0;
        const double e[4] = {cos(en), es * lx, es * ly, es * lz};
        hamilton(a, e, out + 4 * j);
    }
}

/* ---- Fourier design (twin of fourier.design) ------------------------------------------------
 * rows (2K + 1, n), row-major: 1, cos phi, sin phi, then cos k phi, sin k phi by the
 * angle-addition recurrence in the reference's order (the same bits where the C library's cos
 * and sin are NumPy's). */
void pdmp_fourier_design(const double *phi, int64_t n, int64_t harmonics, double *rows)
{
    for (int64_t i = 0; i < n; ++i)
        rows[i] = 1.0;
    if (harmonics < 1)
        return;
    double *c1 = rows + n, *s1 = rows + 2 * n;
    for (int64_t i = 0; i < n; ++i) {
        c1[i] = cos(phi[i]);
        s1[i] = sin(phi[i]);
    }
    for (int64_t k = 2; k <= harmonics; ++k) {
        const double *c = rows + (2 * k - 3) * n, *s = rows + (2 * k - 2) * n;
        double *ck = rows + (2 * k - 1) * n, *sk = rows + 2 * k * n;
        for (int64_t i = 0; i < n; ++i) {
            ck[i] = c[i] * c1[i] - s[i] * s1[i];
            sk[i] = s[i] * c1[i] + c[i] * s1[i];
        }
    }
}
