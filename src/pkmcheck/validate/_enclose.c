/* The enclosures of pkmcheck.validate.enclose in one pass per piece: the compiled form of
 * enclose() and point_values(), and of the fast pass's block (fastpass._fast_block, see
 * fast_block below) (optional: without a C compiler at install time the numpy functions
 * run, and the tests hold the two to the same results).
 *
 * enclose(fam, curves, is_arc, crit, m, s0, s1, fol, params, flags, out) -> None
 * point_values(fam, curves, is_arc, m, s, params, out) -> None
 * fast_block(params, grid, start, end, is_arc, length, feeds, ok, qmax, a0, a1, chained,
 *            accepted, cell, seen) -> None
 *
 *   fam      float64 (4, 5, N): the family's a, b, p, q, rows nu_1, nu_2, t_1, t_2, z
 *   curves   float64 (4, N): phi0, sweep, r0, dr of the N motions
 *   is_arc   uint8 (N,)
 *   crit     float64 (2, N): s* of rho_i along lines (NaN if none)
 *   m        int64 (n,) motion of each piece, or None (piece j is motion j, n == N)
 *   s0, s1   float64 (n,)
 *   fol      float64 (n,) F / min|M'| of each piece, 1/min, or None (speed rows NaN)
 *   params   float64 (P_COUNT,): the machine's numbers and the thresholds (see P_*)
 *   flags    POINTS (1): s0 == s1, no mean-value forms; MV (2): the refinement rounds'
 *            mean-value forms of S, D, delta and the speeds
 *   out      float64 (N_OUT, n), written: g_lo (N_SUB rows), g_hi (N_SUB), q_lo (N_QTY),
 *            q_hi (N_QTY);
 *            for point_values (7, n): the q rows and the reach rows 1 - nu_i^2 at s
 *
 * Every expression is that of enclose.py and its sections (intervals, problem, legs,
 * sigmas, points), term for term and in its order of operations, so that
 * each piece's doubles are those of the numpy functions (up to the last bit of cos, sin,
 * atan2, hypot and pow, which numpy may compute with its own routines): the soundness
 * argument of pkmcheck.validate holds for both, and the tests compare them on every piece
 * of the corpus. Compile without contraction of a*b + c into fused multiply-adds
 * (setup.py: -ffp-contract=off), which would change the rounding.
 *
 * numpy's minimum and maximum propagate NaN (np_min, np_max); fmin and fmax ignore it, as
 * numpy's fmin and fmax do. The GIL is released during the loop.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <math.h>
#include <stdint.h>
#include <string.h>

/* the margin rows (ROW_*), N_SUB, N_QTY and the parameters (P_*), generated from the
 * checks' declaration in pkmcheck.checks */
#include "_checks.h"

#define K 5
#define N_OUT (2 * N_SUB + 2 * N_QTY)

#define FLAG_POINTS 1
#define FLAG_MV 2

/* numpy's minimum and maximum on x86: NaN if either is NaN, else the second of two equal
 * values (np.minimum(-0.0, 0.0) is 0.0), so that even the sign of a zero is numpy's */
static inline double np_min(double a, double b) { return (a < b || a != a) ? a : b; }
static inline double np_max(double a, double b) { return (a > b || a != a) ? a : b; }
static inline double np_clip(double x, double lo, double hi) { return np_min(np_max(x, lo), hi); }

typedef struct { double lo, hi; } Iv;

/* curves.mul_range */
static inline Iv mul_range(double al, double ah, double bl, double bh)
{
    double p1 = al * bl, p2 = al * bh, p3 = ah * bl, p4 = ah * bh;
    Iv r = {np_min(np_min(p1, p2), np_min(p3, p4)), np_max(np_max(p1, p2), np_max(p3, p4))};
    return r;
}

/* intervals.sq_range */
static inline Iv sq_range(double lo, double hi)
{
    double a = lo * lo, b = hi * hi;
    Iv r = {np_min(a, b), np_max(a, b)};
    if (lo <= 0 && hi >= 0)
        r.lo = 0.0;
    return r;
}

/* intervals.abs_range */
static inline Iv abs_range(double lo, double hi)
{
    double al = fabs(lo), ah = fabs(hi);
    Iv r = {np_min(al, ah), np_max(al, ah)};
    if (lo <= 0 && hi >= 0)
        r.lo = 0.0;
    return r;
}

/* intervals.lin_range */
static inline Iv lin(double k, double lo, double hi, double c)
{
    double a = k * lo + c, b = k * hi + c;
    Iv r = {np_min(a, b), np_max(a, b)};
    return r;
}

/* intervals.q_of_nu */
static inline double q_of_nu(double nu, double sigma, double qclip)
{
    double q = nu / (sigma * sqrt(np_max(1.0 - nu * nu, 1e-300)));
    return np_clip(q, -qclip, qclip);
}

/* intervals.rho_of (not serial), with sl = sigma_i L_i */
static inline double rho_of(double sl, double nu, double t)
{
    return t - sl * sqrt(np_max(1.0 - nu * nu, 0.0));
}

/* curves.cos_range */
static inline Iv cos_range(double x0, double x1, double pi, double two_pi)
{
    double c0 = cos(x0), c1 = cos(x1);
    int has_max = ceil(x0 / two_pi) <= floor(x1 / two_pi);
    int has_min = ceil((x0 - pi) / two_pi) <= floor((x1 - pi) / two_pi);
    Iv r = {has_min ? -1.0 : np_min(c0, c1), has_max ? 1.0 : np_max(c0, c1)};
    return r;
}

typedef struct {
    const double *a, *b, *p, *q; /* (K, N) each */
    const double *phi0, *sweep, *r0, *dr;
    const unsigned char *is_arc;
    const double *crit; /* (2, N) */
    Py_ssize_t N;
    const double *pr;
} Problem;

/* Family.values at (mi, s): f and f' of the K functions */
static void values(const Problem *pb, Py_ssize_t mi, double s, double *val, double *der)
{
    Py_ssize_t N = pb->N;
    int arc = pb->is_arc[mi] != 0;
    double c = 0.0, sn = 0.0, r = 0.0, dr = 0.0, sw = 0.0;
    if (arc) {
        sw = pb->sweep[mi];
        dr = pb->dr[mi];
        double phi = pb->phi0[mi] + s * sw;
        r = pb->r0[mi] + s * dr;
        c = cos(phi);
        sn = sin(phi);
    }
    for (int k = 0; k < K; k++) {
        double a = pb->a[k * N + mi], b = pb->b[k * N + mi];
        double v = a + s * b, d = b;
        if (arc) {
            double p = pb->p[k * N + mi], q = pb->q[k * N + mi];
            double trig = p * c + q * sn;
            v = v + r * trig;
            d = d + (dr * trig + r * sw * (q * c - p * sn));
        }
        val[k] = v;
        if (der)
            der[k] = d;
    }
}

typedef struct {
    double lo[K], hi[K], d_lo[K], d_hi[K], v0[K], v1[K], d2_lo[K], d2_hi[K], fm[K];
} Ranges;

/* curves.family_ranges for one piece */
static void family_ranges(const Problem *pb, Py_ssize_t mi, double t0, double t1, int second,
                          Ranges *rg)
{
    Py_ssize_t N = pb->N;
    const double *pr = pb->pr;
    double pi = pr[P_PI], two_pi = pr[P_TWO_PI];
    int arc = pb->is_arc[mi] != 0;
    double sw = 0, x0 = 0, x1 = 0, xl = 0, xh = 0, r0 = 0, r1 = 0, rl = 0, rh = 0, drc = 0;
    double sm = 0, h = 0, xm = 0, rm = 0, cxm = 0, sxm = 0, cx0 = 0, sx0 = 0, cx1 = 0, sx1 = 0;
    if (arc) {
        sw = pb->sweep[mi];
        x0 = pb->phi0[mi] + t0 * sw;
        x1 = pb->phi0[mi] + t1 * sw;
        xl = np_min(x0, x1);
        xh = np_max(x0, x1);
        r0 = pb->r0[mi] + t0 * pb->dr[mi];
        r1 = pb->r0[mi] + t1 * pb->dr[mi];
        rl = np_min(r0, r1);
        rh = np_max(r0, r1);
        drc = pb->dr[mi];
        sm = 0.5 * (t0 + t1);
        h = 0.5 * (t1 - t0);
        xm = pb->phi0[mi] + sm * sw;
        rm = pb->r0[mi] + sm * pb->dr[mi];
        cx0 = cos(x0);
        sx0 = sin(x0);
        cx1 = cos(x1);
        sx1 = sin(x1);
        cxm = cos(xm);
        sxm = sin(xm);
    }
    for (int k = 0; k < K; k++) {
        double a = pb->a[k * N + mi], b = pb->b[k * N + mi];
        double v0 = a + t0 * b, v1 = a + t1 * b;
        double f_lo = np_min(v0, v1), f_hi = np_max(v0, v1);
        double d_lo = b, d_hi = b, d2_lo = 0.0, d2_hi = 0.0, fm = NAN;
        if (arc) {
            double p = pb->p[k * N + mi], q = pb->q[k * N + mi];
            double amp = hypot(p, q), psi = atan2(q, p);
            Iv c = cos_range(xl - psi, xh - psi, pi, two_pi);
            double tl = amp * c.lo, th = amp * c.hi;
            c = cos_range(xl - psi + 0.5 * pi, xh - psi + 0.5 * pi, pi, two_pi);
            double ul = amp * c.lo, uh = amp * c.hi;
            double trig0 = p * cx0 + q * sx0, trig1 = p * cx1 + q * sx1;
            v0 = v0 + r0 * trig0;
            v1 = v1 + r1 * trig1;
            double nat_lo = f_lo + np_min(rl * tl, rh * tl);
            double nat_hi = f_hi + np_max(rl * th, rh * th);
            double e1l = np_min(drc * tl, drc * th), e1h = np_max(drc * tl, drc * th);
            double rsl = np_min(rl * sw, rh * sw), rsh = np_max(rl * sw, rh * sw);
            Iv d = mul_range(rsl, rsh, ul, uh);
            double dl = d.lo + (b + e1l), dh = d.hi + (b + e1h);
            fm = a + sm * b + rm * (p * cxm + q * sxm);
            double dmax = np_max(fabs(dl), fabs(dh));
            double lo_arc = np_max(nat_lo, fm - h * dmax);
            double hi_arc = np_min(nat_hi, fm + h * dmax);
            f_lo = np_min(lo_arc, np_min(v0, v1));
            f_hi = np_max(hi_arc, np_max(v0, v1));
            d_lo = dl;
            d_hi = dh;
            if (second) {
                double a1l = np_min(2 * drc * sw * ul, 2 * drc * sw * uh);
                double a1h = np_max(2 * drc * sw * ul, 2 * drc * sw * uh);
                double r2l = rl * sw * sw, r2h = rh * sw * sw;
                Iv p2 = mul_range(r2l, r2h, tl, th);
                d2_lo = a1l - p2.hi;
                d2_hi = a1h - p2.lo;
            }
        }
        rg->lo[k] = f_lo;
        rg->hi[k] = f_hi;
        rg->d_lo[k] = d_lo;
        rg->d_hi[k] = d_hi;
        rg->v0[k] = v0;
        rg->v1[k] = v1;
        rg->d2_lo[k] = d2_lo;
        rg->d2_hi[k] = d2_hi;
        rg->fm[k] = fm;
    }
}

/* intervals.dq_range */
static inline Iv dq_range(const Ranges *rg, int i, Iv nu_sq, double sig, double qclip)
{
    double k_lo = np_min(pow(np_max(1.0 - nu_sq.lo, 0.0), -1.5), qclip);
    double k_hi = np_min(pow(np_max(1.0 - nu_sq.hi, 0.0), -1.5), qclip);
    return mul_range(rg->d_lo[i], rg->d_hi[i], sig * np_min(k_lo, k_hi), sig * np_max(k_lo, k_hi));
}

/* intervals.sigma_bounds: big_lo, big_hi, small_lo, small_hi */
static inline void sigma_bounds(double s_lo, double s_hi, double dd_lo, double dd_hi, double *sig)
{
    Iv d2 = sq_range(dd_lo, dd_hi);
    double disc_l = sqrt(np_max(s_lo * s_lo - 4.0 * d2.hi, 0.0));
    double disc_h = sqrt(np_max(s_hi * s_hi - 4.0 * d2.lo, 0.0));
    sig[0] = 0.5 * (s_lo + disc_l);
    sig[1] = 0.5 * (s_hi + disc_h);
    sig[2] = 2.0 * d2.lo / (s_hi + disc_h);
    sig[3] = (s_lo * s_lo >= 4.0 * d2.hi) ? 2.0 * d2.hi / np_max(s_lo + disc_l, 1e-300)
                                           : sqrt(d2.hi);
}

/* intervals.d_range */
static inline Iv d_range(double s12, double c12, double q1l, double q1h, double q2l, double q2h)
{
    double c1 = s12 * (1.0 + q1l * q2l) + c12 * (q2l - q1l);
    double c2 = s12 * (1.0 + q1l * q2h) + c12 * (q2h - q1l);
    double c3 = s12 * (1.0 + q1h * q2l) + c12 * (q2l - q1h);
    double c4 = s12 * (1.0 + q1h * q2h) + c12 * (q2h - q1h);
    Iv r = {np_min(np_min(c1, c2), np_min(c3, c4)), np_max(np_max(c1, c2), np_max(c3, c4))};
    return r;
}

/* sigmas.sigmas_bounded's denom */
static inline double denom(double x, double y, double e)
{
    return x + y + sqrt(np_max((x + y) * (x + y) - 4.0 * e * x * y, 0.0));
}

/* enclose() for piece j of motion mi; g_lo..q_hi point at column j of rows of stride n */
static void enclose_piece(const Problem *pb, Py_ssize_t mi, double s0, double s1,
                          const double *fol, int points, int mv, double *out, Py_ssize_t n)
{
    const double *pr = pb->pr;
    Py_ssize_t N = pb->N;
    int serial = pr[P_SERIAL] != 0.0;
    double qclip = pr[P_QCLIP];
    double *g_lo = out, *g_hi = out + N_SUB * n, *q_lo = out + 2 * N_SUB * n,
           *q_hi = out + (2 * N_SUB + N_QTY) * n;
#define G_LO(r) g_lo[(r) * n]
#define G_HI(r) g_hi[(r) * n]
#define Q_LO(r) q_lo[(r) * n]
#define Q_HI(r) q_hi[(r) * n]
    int speeds = fol != NULL;
    Ranges rg;
    family_ranges(pb, mi, s0, s1, mv && speeds, &rg);
    int arc = pb->is_arc[mi] != 0;
    double inner = np_min(1.0 - rg.lo[0] * rg.lo[0], 1.0 - rg.hi[0] * rg.hi[0]);
    inner = np_min(inner, np_min(1.0 - rg.lo[1] * rg.lo[1], 1.0 - rg.hi[1] * rg.hi[1]));
    double mid[K], mid_der[K];
    double sm = 0.5 * (s0 + s1);
    if (mv)
        values(pb, mi, sm, mid, mid_der);
    int ok = inner >= pr[P_MV_REACH];
    double h = 0.5 * (s1 - s0);
    double modes[2] = {pr[P_MODE0], pr[P_MODE1]}, lengths[2] = {pr[P_LEN0], pr[P_LEN1]};
    double lim_lo[3] = {pr[P_LIM0_LO], pr[P_LIM1_LO], pr[P_LIMZ_LO]};
    double lim_hi[3] = {pr[P_LIM0_HI], pr[P_LIM1_HI], pr[P_LIMZ_HI]};
    double vmax[3] = {pr[P_VMAX0], pr[P_VMAX1], pr[P_VMAX2]};
    double s12 = pr[P_S12], c12 = pr[P_C12], tau = pr[P_TAU];
    double f = speeds ? *fol : NAN;
    /* pieces.Pieces' shared ranges */
    Iv nu_sq[2], beta_sq[2], signed_beta[2], dq[2], qbox[2];
    double q_mid[2] = {0.0, 0.0};
    for (int i = 0; i < 2; i++) {
        nu_sq[i] = sq_range(rg.lo[i], rg.hi[i]);
        beta_sq[i].lo = np_max(1.0 - nu_sq[i].hi, 0.0);
        beta_sq[i].hi = np_clip(1.0 - nu_sq[i].lo, 0.0, 1.0);
        double b_l = sqrt(beta_sq[i].lo), b_h = sqrt(beta_sq[i].hi);
        if (modes[i] > 0) {
            signed_beta[i].lo = b_l;
            signed_beta[i].hi = b_h;
        } else {
            signed_beta[i].lo = -b_h;
            signed_beta[i].hi = -b_l;
        }
        dq[i] = dq_range(&rg, i, nu_sq[i], modes[i], qclip);
        if (mv)
            q_mid[i] = q_of_nu(mid[i], modes[i], qclip);
    }
    /* legs.leg_margins */
    for (int i = 0; i < 2; i++) {
        double nl = rg.lo[i], nh = rg.hi[i], sigma = modes[i];
        Iv a2 = nu_sq[i];
        G_LO(ROW_REACH(i)) = 1.0 - a2.hi;
        G_HI(ROW_REACH(i)) = 1.0 - a2.lo;
        G_LO(ROW_SERIAL(i)) = pr[P_SER] - a2.hi;
        G_HI(ROW_SERIAL(i)) = pr[P_SER] - a2.lo;
        double ql, qh;
        if (sigma > 0) {
            ql = q_of_nu(nl, sigma, qclip);
            qh = q_of_nu(nh, sigma, qclip);
        } else {
            ql = q_of_nu(nh, sigma, qclip);
            qh = q_of_nu(nl, sigma, qclip);
        }
        qbox[i].lo = ql;
        qbox[i].hi = qh;
        /* legs.rho_range */
        double r_lo, r_hi;
        if (serial) {
            r_lo = rg.lo[2 + i];
            r_hi = rg.hi[2 + i];
        } else {
            double sl = sigma * lengths[i];
            double r0 = rho_of(sl, rg.v0[i], rg.v0[2 + i]);
            double r1 = rho_of(sl, rg.v1[i], rg.v1[2 + i]);
            r_lo = np_min(r0, r1);
            r_hi = np_max(r0, r1);
            double ci = pb->crit[i * N + mi];
            if (ci > s0 && ci < s1) {
                double val[K];
                values(pb, mi, ci, val, NULL);
                double rc = rho_of(sl, val[i], val[2 + i]);
                r_lo = np_min(r_lo, rc);
                r_hi = np_max(r_hi, rc);
            }
            if (a2.hi >= 1.0 && a2.lo <= 1.0 && !arc && !points) {
                double nu0 = pb->a[i * N + mi], nup = pb->b[i * N + mi];
                double t0 = pb->a[(2 + i) * N + mi], tp = pb->b[(2 + i) * N + mi];
                for (int side = -1; side <= 1; side += 2) {
                    double sk = ((double)side - nu0) / nup;
                    int hit = isfinite(sk) && sk >= s0 && sk <= s1;
                    double tk = hit ? t0 + sk * tp : NAN;
                    r_lo = fmin(r_lo, tk);
                    r_hi = fmax(r_hi, tk);
                }
            }
            if (arc && !points) {
                double li = lengths[i];
                double b_lo = sqrt(np_max(1.0 - a2.hi, 0.0)) * (sigma * li);
                double b_hi = sqrt(np_max(1.0 - a2.lo, 0.0)) * (sigma * li);
                double nat_lo = rg.lo[2 + i] - np_max(b_lo, b_hi);
                double nat_hi = rg.hi[2 + i] - np_min(b_lo, b_hi);
                Iv pp = mul_range(ql, qh, li * rg.d_lo[i], li * rg.d_hi[i]);
                double der = np_max(fabs(rg.d_lo[2 + i] + pp.lo), fabs(rg.d_hi[2 + i] + pp.hi));
                double rm = rho_of(sl, rg.fm[i], rg.fm[2 + i]);
                double lo_a = ok ? np_max(nat_lo, rm - h * der) : nat_lo;
                double hi_a = ok ? np_min(nat_hi, rm + h * der) : nat_hi;
                r_lo = np_min(lo_a, r_lo);
                r_hi = np_max(hi_a, r_hi);
            }
        }
        G_LO(ROW_RHO_LO(i)) = r_lo - lim_lo[i];
        G_HI(ROW_RHO_LO(i)) = r_hi - lim_lo[i];
        G_LO(ROW_RHO_HI(i)) = lim_hi[i] - r_hi;
        G_HI(ROW_RHO_HI(i)) = lim_hi[i] - r_lo;
        Q_LO(i) = r_lo;
        Q_HI(i) = r_hi;
        /* joint speed */
        if (!speeds) {
            G_LO(ROW_SPEED(i)) = G_HI(ROW_SPEED(i)) = NAN;
            continue;
        }
        double k_lo, k_hi;
        if (serial) {
            k_lo = rg.d_lo[2 + i];
            k_hi = rg.d_hi[2 + i];
        } else {
            double li = lengths[i];
            Iv pp = mul_range(ql, qh, li * rg.d_lo[i], li * rg.d_hi[i]);
            k_lo = rg.d_lo[2 + i] + pp.lo;
            k_hi = rg.d_hi[2 + i] + pp.hi;
            if (mv) { /* legs._speed_mean_value */
                Iv a = mul_range(dq[i].lo, dq[i].hi, rg.d_lo[i], rg.d_hi[i]);
                Iv b = mul_range(ql, qh, rg.d2_lo[i], rg.d2_hi[i]);
                double dk_lo = rg.d2_lo[2 + i] + li * (a.lo + b.lo);
                double dk_hi = rg.d2_hi[2 + i] + li * (a.hi + b.hi);
                double km = mid_der[2 + i] + q_mid[i] * li * mid_der[i];
                double dmax = np_max(fabs(dk_lo), fabs(dk_hi));
                if (ok) {
                    k_lo = np_max(k_lo, km - h * dmax);
                    k_hi = np_min(k_hi, km + h * dmax);
                }
            }
        }
        Iv ab = abs_range(k_lo, k_hi);
        G_LO(ROW_SPEED(i)) = 1.0 - ab.hi * f / vmax[i];
        G_HI(ROW_SPEED(i)) = 1.0 - ab.lo * f / vmax[i];
    }
    /* enclose._z */
    {
        double z_lo = rg.lo[4], z_hi = rg.hi[4];
        G_LO(ROW_Z_LO) = z_lo - lim_lo[2];
        G_HI(ROW_Z_LO) = z_hi - lim_lo[2];
        G_LO(ROW_Z_HI) = lim_hi[2] - z_hi;
        G_HI(ROW_Z_HI) = lim_hi[2] - z_lo;
        Q_LO(2) = z_lo;
        Q_HI(2) = z_hi;
        if (!speeds) {
            G_LO(ROW_SPEED(2)) = G_HI(ROW_SPEED(2)) = NAN;
        } else {
            Iv ab = abs_range(rg.d_lo[4], rg.d_hi[4]);
            G_LO(ROW_SPEED(2)) = 1.0 - ab.hi * f / vmax[2];
            G_HI(ROW_SPEED(2)) = 1.0 - ab.lo * f / vmax[2];
        }
    }
    /* sigmas.sigmas */
    double q1l = qbox[0].lo, q1h = qbox[0].hi, q2l = qbox[1].lo, q2h = qbox[1].hi;
    Iv a1 = sq_range(q1l, q1h), a2 = sq_range(q2l, q2h);
    double s_lo = 2.0 + a1.lo + a2.lo, s_hi = 2.0 + a1.hi + a2.hi;
    Iv dd = d_range(s12, c12, q1l, q1h, q2l, q2h);
    if (mv) {
        Iv t1 = mul_range(2.0 * q1l, 2.0 * q1h, dq[0].lo, dq[0].hi);
        Iv t2 = mul_range(2.0 * q2l, 2.0 * q2h, dq[1].lo, dq[1].hi);
        double sd = np_max(fabs(t1.lo + t2.lo), fabs(t1.hi + t2.hi));
        double smid = 2.0 + q_mid[0] * q_mid[0] + q_mid[1] * q_mid[1];
        if (ok) {
            s_lo = np_max(s_lo, smid - h * sd);
            s_hi = np_min(s_hi, smid + h * sd);
        }
        Iv l1 = lin(s12, q2l, q2h, -c12), l2 = lin(s12, q1l, q1h, c12);
        Iv e1 = mul_range(l1.lo, l1.hi, dq[0].lo, dq[0].hi);
        Iv e2 = mul_range(l2.lo, l2.hi, dq[1].lo, dq[1].hi);
        double ddd = np_max(fabs(e1.lo + e2.lo), fabs(e1.hi + e2.hi));
        double dm = s12 * (1.0 + q_mid[0] * q_mid[1]) + c12 * (q_mid[1] - q_mid[0]);
        if (ok) {
            dd.lo = np_max(dd.lo, dm - h * ddd);
            dd.hi = np_min(dd.hi, dm + h * ddd);
        }
    }
    double sig[4];
    sigma_bounds(s_lo, s_hi, dd.lo, dd.hi, sig);
    /* sigmas.parallel_margin */
    Iv td;
    if (serial) {
        G_LO(ROW_PARALLEL) = G_HI(ROW_PARALLEL) = 1.0 - pr[P_PARALLEL];
        td.lo = td.hi = 1.0;
    } else {
        double bb_lo = sqrt(beta_sq[0].lo * beta_sq[1].lo), bb_hi = sqrt(beta_sq[0].hi * beta_sq[1].hi);
        double sgn = tau * modes[0] * modes[1];
        double dl = sgn > 0 ? dd.lo : -dd.hi, dh = sgn > 0 ? dd.hi : -dd.lo;
        td = mul_range(bb_lo, bb_hi, dl, dh);
        Iv b0 = signed_beta[0], b1 = signed_beta[1];
        Iv bb = mul_range(b0.lo, b0.hi, b1.lo, b1.hi);
        Iv nn = mul_range(rg.lo[0], rg.hi[0], rg.lo[1], rg.hi[1]);
        Iv bn = mul_range(b0.lo, b0.hi, rg.lo[1], rg.hi[1]);
        Iv nb = mul_range(rg.lo[0], rg.hi[0], b1.lo, b1.hi);
        Iv sv = lin(s12, bb.lo + nn.lo, bb.hi + nn.hi, 0.0);
        Iv cv = lin(c12, bn.lo - nb.hi, bn.hi - nb.lo, 0.0);
        Iv nat = lin(tau, sv.lo + cv.lo, sv.hi + cv.hi, 0.0);
        td.lo = np_max(td.lo, nat.lo);
        td.hi = np_min(td.hi, nat.hi);
        if (mv) { /* _delta_mean_value */
            Iv dbeta[2];
            for (int i = 0; i < 2; i++) {
                Iv nd = mul_range(qbox[i].lo, qbox[i].hi, rg.d_lo[i], rg.d_hi[i]);
                dbeta[i].lo = -nd.hi;
                dbeta[i].hi = -nd.lo;
            }
            Iv ts0 = mul_range(dbeta[0].lo, dbeta[0].hi, b1.lo, b1.hi);
            Iv ts1 = mul_range(b0.lo, b0.hi, dbeta[1].lo, dbeta[1].hi);
            Iv ts2 = mul_range(rg.d_lo[0], rg.d_hi[0], rg.lo[1], rg.hi[1]);
            Iv ts3 = mul_range(rg.lo[0], rg.hi[0], rg.d_lo[1], rg.d_hi[1]);
            Iv tc0 = mul_range(dbeta[0].lo, dbeta[0].hi, rg.lo[1], rg.hi[1]);
            Iv tc1 = mul_range(b0.lo, b0.hi, rg.d_lo[1], rg.d_hi[1]);
            Iv tc2 = mul_range(rg.d_lo[0], rg.d_hi[0], b1.lo, b1.hi);
            Iv tc3 = mul_range(rg.lo[0], rg.hi[0], dbeta[1].lo, dbeta[1].hi);
            double lo_s = ts0.lo + ts1.lo + ts2.lo + ts3.lo;
            double hi_s = ts0.hi + ts1.hi + ts2.hi + ts3.hi;
            double lo_c = tc0.lo + tc1.lo - tc2.hi - tc3.hi;
            double hi_c = tc0.hi + tc1.hi - tc2.lo - tc3.lo;
            Iv dv = mul_range(lo_s, hi_s, s12, s12);
            Iv ev = mul_range(lo_c, hi_c, c12, c12);
            double dmax = np_max(fabs(dv.lo + ev.lo), fabs(dv.hi + ev.hi));
            double bm0 = modes[0] * sqrt(np_max(1.0 - mid[0] * mid[0], 0.0));
            double bm1 = modes[1] * sqrt(np_max(1.0 - mid[1] * mid[1], 0.0));
            double delta_m = s12 * (bm0 * bm1 + mid[0] * mid[1]) + c12 * (bm0 * mid[1] - mid[0] * bm1);
            if (ok) {
                td.lo = np_max(td.lo, tau * delta_m - h * dmax);
                td.hi = np_min(td.hi, tau * delta_m + h * dmax);
            }
        }
        G_LO(ROW_PARALLEL) = td.lo - pr[P_PARALLEL];
        G_HI(ROW_PARALLEL) = td.hi - pr[P_PARALLEL];
    }
    /* sigmas.sigmas_bounded */
    if (!serial) {
        double x_lo = beta_sq[0].lo, x_hi = beta_sq[0].hi, y_lo = beta_sq[1].lo, y_hi = beta_sq[1].hi;
        Iv e = sq_range(np_clip(td.lo, -1.0, 1.0), np_clip(td.hi, -1.0, 1.0));
        double l1_lo = 2.0 * x_lo * y_lo / denom(x_lo, y_lo, e.lo);
        double l1_hi = 2.0 * x_hi * y_hi / denom(x_hi, y_hi, e.hi);
        double sm_lo = 2.0 * e.lo / denom(x_hi, y_hi, e.lo);
        double sm_hi = 2.0 * e.hi / denom(x_lo, y_lo, e.hi);
        sig[0] = fmax(sig[0], 1.0 / l1_hi);
        sig[1] = fmin(sig[1], 1.0 / l1_lo);
        sig[2] = fmax(sig[2], sm_lo);
        sig[3] = fmin(sig[3], sm_hi);
    }
    double lam_min = pr[P_LAM_MIN], lam_max = pr[P_LAM_MAX];
    G_LO(ROW_LAMBDA_MIN) = 1.0 - (lam_min * lam_min) * sig[1];
    G_HI(ROW_LAMBDA_MIN) = 1.0 - (lam_min * lam_min) * sig[0];
    G_LO(ROW_LAMBDA_MAX) = (lam_max * lam_max) * sig[2] - 1.0;
    G_HI(ROW_LAMBDA_MAX) = (lam_max * lam_max) * sig[3] - 1.0;
    Q_LO(3) = 1.0 / sqrt(sig[1]);
    Q_HI(3) = 1.0 / sqrt(sig[0]);
    Q_LO(4) = 1.0 / sqrt(sig[3]);
    Q_HI(4) = 1.0 / sqrt(sig[2]);
#undef G_LO
#undef G_HI
#undef Q_LO
#undef Q_HI
}

static int check_buffer(Py_buffer *b, Py_ssize_t items, Py_ssize_t itemsize, const char *name)
{
    if (b->len != items * itemsize || (uintptr_t)b->buf % (uintptr_t)itemsize) {
        PyErr_Format(PyExc_ValueError, "enclose: %s must be an aligned array of %zd items",
                     name, items);
        return 0;
    }
    return 1;
}

/* The problem's buffers (crit may be NULL: point values need none), checked against the
 * number of motions N = len(is_arc), as a Problem */
static int problem_of(Py_buffer *fam, Py_buffer *curves, Py_buffer *is_arc, Py_buffer *crit,
                      Py_buffer *params, Problem *pb)
{
    Py_ssize_t N = is_arc->len;
    if (!check_buffer(fam, 4 * K * N, sizeof(double), "fam")
        || !check_buffer(curves, 4 * N, sizeof(double), "curves")
        || (crit && !check_buffer(crit, 2 * N, sizeof(double), "crit"))
        || !check_buffer(params, P_COUNT, sizeof(double), "params"))
        return 0;
    const double *fb = fam->buf, *cb = curves->buf;
    Problem p = {fb, fb + K * N, fb + 2 * K * N, fb + 3 * K * N,
                 cb, cb + N, cb + 2 * N, cb + 3 * N,
                 is_arc->buf, crit ? crit->buf : NULL, N, params->buf};
    *pb = p;
    return 1;
}

/* The contract, checked so that no input reads outside the buffers: every motion index
 * of the pieces is one of the N motions */
static int motions_in_range(const int64_t *mi, Py_ssize_t n, Py_ssize_t N, const char *who)
{
    for (Py_ssize_t j = 0; j < n; j++) {
        if (mi[j] < 0 || mi[j] >= N) {
            PyErr_Format(PyExc_IndexError, "%s: a motion index out of range", who);
            return 0;
        }
    }
    return 1;
}

static PyObject *enclose(PyObject *self, PyObject *args)
{
    Py_buffer fam, curves, is_arc, crit, m = {0}, s0, s1, fol = {0}, params, out;
    PyObject *m_obj, *fol_obj;
    int flags;
    (void)self;
    if (!PyArg_ParseTuple(args, "y*y*y*y*Oy*y*Oy*iw*", &fam, &curves, &is_arc, &crit, &m_obj,
                          &s0, &s1, &fol_obj, &params, &flags, &out))
        return NULL;
    PyObject *result = NULL;
    int have_m = m_obj != Py_None, have_fol = fol_obj != Py_None;
    if (have_m && PyObject_GetBuffer(m_obj, &m, PyBUF_SIMPLE) < 0)
        goto done;
    if (have_fol && PyObject_GetBuffer(fol_obj, &fol, PyBUF_SIMPLE) < 0) {
        have_fol = 0;
        goto done;
    }
    Py_ssize_t N = is_arc.len, n = s0.len / (Py_ssize_t)sizeof(double);
    Problem pb;
    if (!problem_of(&fam, &curves, &is_arc, &crit, &params, &pb)
        || !check_buffer(&s0, n, sizeof(double), "s0")
        || !check_buffer(&s1, n, sizeof(double), "s1")
        || !check_buffer(&out, N_OUT * n, sizeof(double), "out")
        || (have_m && !check_buffer(&m, n, sizeof(int64_t), "m"))
        || (have_fol && !check_buffer(&fol, n, sizeof(double), "fol")))
        goto done;
    if (!have_m && n != N) {
        PyErr_SetString(PyExc_ValueError, "enclose: without m, one piece per motion");
        goto done;
    }
    const int64_t *mi = have_m ? m.buf : NULL;
    if (mi && !motions_in_range(mi, n, N, "enclose"))
        goto done;
    const double *a = s0.buf, *b = s1.buf, *f = have_fol ? fol.buf : NULL;
    double *o = out.buf;
    int points = (flags & FLAG_POINTS) != 0, mv = (flags & FLAG_MV) != 0;
    Py_BEGIN_ALLOW_THREADS
    for (Py_ssize_t j = 0; j < n; j++)
        enclose_piece(&pb, mi ? (Py_ssize_t)mi[j] : j, a[j], b[j], f ? f + j : NULL, points, mv,
                      o + j, n);
    Py_END_ALLOW_THREADS
    result = Py_None;
    Py_INCREF(result);
done:
    if (have_m && m.obj)
        PyBuffer_Release(&m);
    if (have_fol && fol.obj)
        PyBuffer_Release(&fol);
    PyBuffer_Release(&fam);
    PyBuffer_Release(&curves);
    PyBuffer_Release(&is_arc);
    PyBuffer_Release(&crit);
    PyBuffer_Release(&s0);
    PyBuffer_Release(&s1);
    PyBuffer_Release(&params);
    PyBuffer_Release(&out);
    return result;
}

/* points.point_lambdas at a point whose q are q0, q1: lambda_1 = 1 / sigma_max and
 * lambda_2 = 1 / sigma_min of J^-1 */
static inline void point_lambdas(const double *pr, double q0, double q1, double *lam1,
                                 double *lam2)
{
    double s_f = 2.0 + q0 * q0 + q1 * q1;
    double det = pr[P_S12] * (1.0 + q0 * q1) + pr[P_C12] * (q1 - q0);
    double big = 0.5 * (s_f + sqrt(np_max(s_f * s_f - 4.0 * det * det, 0.0)));
    double small = det * det / np_max(big, 1e-300);
    *lam1 = 1.0 / sqrt(big);
    *lam2 = 1.0 / sqrt(small);
}

static inline void fold(double x, double *lo, double *hi)
{
    if (x < *lo)
        *lo = x;
    if (x > *hi)
        *hi = x;
}

/* points.point_values at (m[j], s[j]): out (7, n) = rho_1, rho_2, z, lambda_1, lambda_2
 * (the q rows) and 1 - nu_i^2 (the reach rows) */
static void point_piece(const Problem *pb, Py_ssize_t mi, double s, double *out, Py_ssize_t n)
{
    const double *pr = pb->pr;
    int serial = pr[P_SERIAL] != 0.0;
    double val[K];
    values(pb, mi, s, val, NULL);
    double q0 = 0.0, q1 = 0.0;
    if (serial) {
        out[0] = val[2];
        out[n] = val[3];
    } else {
        out[0] = rho_of(pr[P_MODE0] * pr[P_LEN0], val[0], val[2]);
        out[n] = rho_of(pr[P_MODE1] * pr[P_LEN1], val[1], val[3]);
        q0 = q_of_nu(val[0], pr[P_MODE0], pr[P_QCLIP]);
        q1 = q_of_nu(val[1], pr[P_MODE1], pr[P_QCLIP]);
    }
    out[2 * n] = val[4];
    point_lambdas(pr, q0, q1, out + 3 * n, out + 4 * n);
    out[5 * n] = 1.0 - val[0] * val[0];
    out[6 * n] = 1.0 - val[1] * val[1];
}

static PyObject *point_values(PyObject *self, PyObject *args)
{
    Py_buffer fam, curves, is_arc, m, s, params, out;
    (void)self;
    if (!PyArg_ParseTuple(args, "y*y*y*y*y*y*w*", &fam, &curves, &is_arc, &m, &s, &params, &out))
        return NULL;
    PyObject *result = NULL;
    Py_ssize_t N = is_arc.len, n = s.len / (Py_ssize_t)sizeof(double);
    Problem pb;
    if (!problem_of(&fam, &curves, &is_arc, NULL, &params, &pb)
        || !check_buffer(&m, n, sizeof(int64_t), "m")
        || !check_buffer(&s, n, sizeof(double), "s")
        || !check_buffer(&out, 7 * n, sizeof(double), "out"))
        goto done;
    const int64_t *mi = m.buf;
    if (!motions_in_range(mi, n, N, "point_values"))
        goto done;
    const double *sb = s.buf;
    double *o = out.buf;
    Py_BEGIN_ALLOW_THREADS
    for (Py_ssize_t j = 0; j < n; j++)
        point_piece(&pb, (Py_ssize_t)mi[j], sb[j], o + j, n);
    Py_END_ALLOW_THREADS
    result = Py_None;
    Py_INCREF(result);
done:
    PyBuffer_Release(&fam);
    PyBuffer_Release(&curves);
    PyBuffer_Release(&is_arc);
    PyBuffer_Release(&m);
    PyBuffer_Release(&s);
    PyBuffer_Release(&params);
    PyBuffer_Release(&out);
    return result;
}

/* fastpass._fast_block over motions a0 .. a1 - 1 (see its docstring for the soundness):
 * the same expressions in the same order, motion by motion.
 *
 *   params   as enclose()'s (P_*)
 *   grid     float64 (G_COUNT,): w (3, 5) row-major, w0 (5,), -DECISION_EPS, x0, y0, h, nx, ny
 *   start, end  float64 (N, 3) C-contiguous; is_arc uint8 (N,); length, feeds float64 (N,)
 *   ok       uint8 (nx * ny,): each 2x2 block of tiles proven; qmax float64 (2, nx * ny)
 *   accepted uint8 (N,), cell int32 (N,): written over a0 .. a1 - 1
 *   seen     float64 (2, 5): the extremes rho_1, rho_2, z, lambda_1, lambda_2 folded in
 *   chained  the motions' starts are the previous ends: only the ends are folded into
 *            seen (the caller folds the first start)
 */
enum { G_W = 0, G_W0 = 15, G_EPS = 20, G_X0, G_Y0, G_H, G_NX, G_NY, G_COUNT };

typedef struct {
    const double *pr, *g, *start, *end, *length, *feeds, *qmax;
    const unsigned char *is_arc, *ok;
    Py_ssize_t ncell;
} FastIn;

/* The functionals nu_1, nu_2, t_1, t_2, z at point p: arrays.linear_rows' sum order */
static inline void functionals_at(const double *g, const double *p, double *v)
{
    for (int k = 0; k < K; k++) {
        double row = p[0] * g[G_W + k];
        row += p[1] * g[G_W + K + k];
        row += p[2] * g[G_W + 2 * K + k];
        v[k] = row + g[G_W0 + k];
    }
}

/* fastpass._seen of one vertex: rho_1, rho_2 (given), z, lambda_1, lambda_2 where finite
 * (rho and lambda only where both legs reach) */
static inline void fold_vertex(const double *pr, const double *v, const double *rho,
                               double *lo, double *hi)
{
    int serial = pr[P_SERIAL] != 0.0;
    double q0 = 0.0, q1 = 0.0;
    if (!serial) {
        q0 = q_of_nu(v[0], pr[P_MODE0], pr[P_QCLIP]);
        q1 = q_of_nu(v[1], pr[P_MODE1], pr[P_QCLIP]);
    }
    double x[N_QTY] = {rho[0], rho[1], v[4], 0.0, 0.0};
    point_lambdas(pr, q0, q1, x + 3, x + 4);
    int reach = serial || ((1.0 - v[0] * v[0] > 0.0) && (1.0 - v[1] * v[1] > 0.0));
    for (int c = 0; c < N_QTY; c++)
        if (isfinite(x[c]) && (c == 2 || reach))
            fold(x[c], lo + c, hi + c);
}

/* floor(x), exact: below 2^52 in magnitude by the truncation to an integer, which the
 * baseline x86-64 instruction set does in one instruction (its floor is a call); NaN,
 * infinities and larger values by floor itself */
static inline double fast_floor(double x)
{
    if (!(fabs(x) < 4503599627370496.0))
        return floor(x);
    double t = (double)(int64_t)x;
    return t > x ? t - 1.0 : copysign(t, x); /* copysign: floor(-0.0) is -0.0 */
}

static void fast_motions(const FastIn *in, Py_ssize_t a0, Py_ssize_t a1, int chained,
                         unsigned char *accepted, int32_t *cell_out, double *lo, double *hi)
{
    const double *pr = in->pr, *g = in->g;
    int serial = pr[P_SERIAL] != 0.0;
    double eps = g[G_EPS], x0 = g[G_X0], y0 = g[G_Y0], h = g[G_H];
    double nx = g[G_NX], ny = g[G_NY];
    double sl[2] = {pr[P_MODE0] * pr[P_LEN0], pr[P_MODE1] * pr[P_LEN1]};
    double len[2] = {pr[P_LEN0], pr[P_LEN1]}, mode[2] = {pr[P_MODE0], pr[P_MODE1]};
    double vmax[3] = {pr[P_VMAX0], pr[P_VMAX1], pr[P_VMAX2]};
    double va[K], vb[K], ra[2], rb[2];
    for (Py_ssize_t j = a0; j < a1; j++) {
        const double *pa = in->start + 3 * j, *pb = in->end + 3 * j;
        if (chained && j > a0) {
            /* numpy's chained rows: a motion's start values are the previous end's */
            memcpy(va, vb, sizeof va);
            memcpy(ra, rb, sizeof ra);
        } else {
            functionals_at(g, pa, va);
            for (int i = 0; i < 2; i++)
                ra[i] = serial ? va[2 + i] : rho_of(sl[i], va[i], va[2 + i]);
        }
        functionals_at(g, pb, vb);
        for (int i = 0; i < 2; i++)
            rb[i] = serial ? vb[2 + i] : rho_of(sl[i], vb[i], vb[2 + i]);
        if (!chained)
            fold_vertex(pr, va, ra, lo, hi);
        fold_vertex(pr, vb, rb, lo, hi);
        double i0 = fast_floor((np_min(pa[0], pb[0]) - x0) / h);
        double j0 = fast_floor((np_min(pa[1], pb[1]) - y0) / h);
        int acc = fast_floor((np_max(pa[0], pb[0]) - x0) / h) - i0 <= 1.0;
        acc &= fast_floor((np_max(pa[1], pb[1]) - y0) / h) - j0 <= 1.0;
        acc &= !in->is_arc[j];
        double cf = np_min(i0, nx - 1.0) * ny + np_min(j0, ny - 1.0);
        /* numpy would raise on a cell outside the grid (only non-finite or out-of-grid
         * points make one, which the caller rules out): here such a motion is not accepted */
        int64_t cell = (cf >= 0.0 && cf < (double)in->ncell) ? (int64_t)cf : -1;
        acc &= cell >= 0 && in->ok[cell];
        double z_lo = np_min(va[4], vb[4]), z_hi = np_max(va[4], vb[4]);
        acc &= (z_lo - pr[P_LIMZ_LO] >= eps) && (pr[P_LIMZ_HI] - z_hi >= eps);
        double der[K];
        for (int k = 0; k < K; k++)
            der[k] = vb[k] - va[k];
        double length = in->length[j];
        double fol = length > 0 ? in->feeds[j] / length : 0.0;
        for (int i = 0; i < 2 && acc; i++) {
            double k = fabs(der[2 + i]);
            if (!serial)
                k += in->qmax[i * in->ncell + cell] * (len[i] * fabs(der[i]));
            acc &= 1.0 - k * fol / vmax[i] >= eps;
        }
        acc = acc && 1.0 - fabs(der[4]) * fol / vmax[2] >= eps;
        accepted[j] = (unsigned char)acc;
        cell_out[j] = acc ? (int32_t)cell : -1;
        if (!acc)
            continue;
        /* an accepted line: rho_i at its ends and at its interior critical point
         * (fastpass._line_crit), and z, are its exact ranges */
        for (int i = 0; i < 2; i++) {
            fold(ra[i], lo + i, hi + i);
            fold(rb[i], lo + i, hi + i);
            if (serial)
                continue;
            double tp = der[2 + i], nup = der[i];
            double lp = hypot(tp, len[i] * nup);
            double sgn = nup > 0 ? 1.0 : (nup < 0 ? -1.0 : (nup == 0 ? 0.0 : nup));
            double nstar = (-mode[i] * tp) * sgn / lp;
            double s_star = (nstar - va[i]) / nup;
            if (nup != 0 && lp > 0 && isfinite(s_star) && s_star > 0.0 && s_star < 1.0)
                fold(rho_of(sl[i], va[i] + s_star * der[i], va[2 + i] + s_star * der[2 + i]),
                     lo + i, hi + i);
        }
        fold(z_lo, lo + 2, hi + 2);
        fold(z_hi, lo + 2, hi + 2);
    }
}

static PyObject *fast_block(PyObject *self, PyObject *args)
{
    Py_buffer params, grid, start, end, is_arc, length, feeds, ok, qmax, accepted, cell, seen;
    Py_ssize_t a0, a1;
    int chained;
    (void)self;
    if (!PyArg_ParseTuple(args, "y*y*y*y*y*y*y*y*y*nnpw*w*w*", &params, &grid, &start, &end,
                          &is_arc, &length, &feeds, &ok, &qmax, &a0, &a1, &chained, &accepted,
                          &cell, &seen))
        return NULL;
    PyObject *result = NULL;
    Py_ssize_t N = is_arc.len, ncell = ok.len;
    if (!check_buffer(&params, P_COUNT, sizeof(double), "params")
        || !check_buffer(&grid, G_COUNT, sizeof(double), "grid")
        || !check_buffer(&start, 3 * N, sizeof(double), "start")
        || !check_buffer(&end, 3 * N, sizeof(double), "end")
        || !check_buffer(&length, N, sizeof(double), "length")
        || !check_buffer(&feeds, N, sizeof(double), "feeds")
        || !check_buffer(&qmax, 2 * ncell, sizeof(double), "qmax")
        || !check_buffer(&accepted, N, 1, "accepted")
        || !check_buffer(&cell, N, sizeof(int32_t), "cell")
        || !check_buffer(&seen, 2 * N_QTY, sizeof(double), "seen"))
        goto done;
    const double *gb = grid.buf;
    if (a0 < 0 || a1 > N || a0 > a1 || gb[G_NX] * gb[G_NY] != (double)ncell) {
        PyErr_SetString(PyExc_IndexError, "fast_block: motions or grid out of range");
        goto done;
    }
    FastIn in = {params.buf, gb, start.buf, end.buf, length.buf, feeds.buf, qmax.buf,
                 is_arc.buf, ok.buf, ncell};
    double *sb = seen.buf;
    Py_BEGIN_ALLOW_THREADS
    fast_motions(&in, a0, a1, chained, accepted.buf, cell.buf, sb, sb + N_QTY);
    Py_END_ALLOW_THREADS
    result = Py_None;
    Py_INCREF(result);
done:
    PyBuffer_Release(&params);
    PyBuffer_Release(&grid);
    PyBuffer_Release(&start);
    PyBuffer_Release(&end);
    PyBuffer_Release(&is_arc);
    PyBuffer_Release(&length);
    PyBuffer_Release(&feeds);
    PyBuffer_Release(&ok);
    PyBuffer_Release(&qmax);
    PyBuffer_Release(&accepted);
    PyBuffer_Release(&cell);
    PyBuffer_Release(&seen);
    return result;
}

static PyMethodDef methods[] = {
    {"enclose", enclose, METH_VARARGS, "Enclosures of every margin over pieces (see the source)."},
    {"point_values", point_values, METH_VARARGS,
     "The summary's quantities and the reach margins at points (see the source)."},
    {"fast_block", fast_block, METH_VARARGS,
     "The fast pass over a block of motions (see the source)."},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT, "pkmcheck.validate._enclose",
    "The compiled enclosures of pkmcheck.validate.enclose.", -1, methods,
    NULL, NULL, NULL, NULL,
};

PyMODINIT_FUNC PyInit__enclose(void)
{
    return PyModule_Create(&module);
}
