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

/* ---- RMP-DMP: the exact linear step (twin of periodic_dmp._linear_recurrence) -------------
 * x_{i+1} = Phi x_i + v_i.  phi (2, 2), x0 (2, d), v (2, k, d); out (2, k + 1, d) = x_0 .. x_k. */
void pdmp_linear_recurrence(const double *phi, const double *x0, const double *v, int64_t k,
                            int64_t d, double *out)
{
    const double p00 = phi[0], p01 = phi[1], p10 = phi[2], p11 = phi[3];
    const double *v0 = v, *v1 = v + k * d;
    double *y = out, *z = out + (k + 1) * d;
    for (int64_t j = 0; j < d; ++j) {
        double a = x0[j], b = x0[d + j];
        y[j] = a;
        z[j] = b;
        for (int64_t i = 0; i < k; ++i) {
            const double na = p00 * a + p01 * b + v0[i * d + j];
            const double nb = p10 * a + p11 * b + v1[i * d + j];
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
 * steps of qp.QpDmp._phase_step, with core.follow.Follower._forcing's table interpolation), and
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
