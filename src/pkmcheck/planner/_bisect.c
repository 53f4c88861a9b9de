/* The certified joint peaks' bisection (pkmcheck.planner.joints._bisect) in C, for the
 * mechanisms the compiled kernels know (the 2-PRR and the serial table) on lines, arcs,
 * helices and spirals: the same rounds, the same enclosures and the same decisions as the
 * numpy reference, operation by operation (built without fused multiply-adds), so that
 * its peaks, bounds and windows are the reference's up to the last bits of the
 * transcendental functions. Optional: without a C compiler at install time the numpy
 * bisection does everything (the tests hold the two to each other).
 *
 * bisect(k, curve, motion, d0, d1, t0, duration, v0, a, base, lin, ea, eb, r0, dr, phi0,
 *        sweep, length, is_arc, params, controls, attained, upper, windows) -> None
 *
 *   k          int64 (K,): the pieces to bisect, grouped by motion (stable order)
 *   curve, motion
 *              int64 (P,): each piece's curve and motion
 *   d0, d1, t0, duration, v0, a
 *              float64 (P,): each piece's stretch (mm), start and time (s), start speed
 *              (mm/s) and tangential acceleration (mm/s²)
 *   base, lin, ea, eb
 *              float64 (C, 3): each curve's start, displacement and arc frame, machine mm
 *   r0, dr, phi0, sweep, length
 *              float64 (C,): each curve's radius (mm) and its change, start angle and
 *              sweep (rad), length (mm)
 *   is_arc     bool (C,): the arcs (lines, helices, spirals; never a spline)
 *   params     float64 (P_COUNT,): the mechanism and the frame (_params.h)
 *   controls   float64 (C_COUNT,): the limits (6), rtol, under_rtol (NaN: none), the
 *              window's resolution (s), the most rounds, the rounds after which an
 *              unbounded interval is no longer cut, the parts an interval is cut into
 *   attained, upper
 *              float64 (N, 6), the rows of the pieces' motions raised (never lowered): the
 *              largest |rho dot| and |rho ddot| evaluated, their certified upper bounds
 *   windows    float64 (N, 12), the rows of the pieces' motions written: the first and
 *              last instant not proven within the limit where the upper bound is over it,
 *              NaN elsewhere
 *
 * Every decision the numpy reference takes per motion (which interval to cut) reads
 * only that motion's intervals, so the motions are bisected one after the other here,
 * each its rounds to the end: the same intervals, in the same order, as the reference's
 * rounds over the whole program. The GIL is released during the work.
 */
#include "_params.h"
#include <math.h>
#include <stdint.h>
#include <stdlib.h>

enum {
    C_LIM = 0, C_RTOL = 6, C_UNDER, C_WINDOW, C_ROUNDS, C_UNBOUNDED, C_PARTS, C_COUNT
};

enum { K_BASE = 0, K_LIN = 3, K_EA = 6, K_EB = 9, K_R0 = 12, K_DR, K_PHI0, K_SWEEP, K_LENGTH,
       K_ARC, K_COUNT };

enum { Q_D0, Q_D1, Q_T0, Q_DUR, Q_V0, Q_A, Q_COUNT };

static const double TWO_PI = 2.0 * M_PI;
static const double Q_CLIP = 1e50; /* prr2.py's _Q_CLIP */

/* numpy's minimum and maximum: NaN wins, and of two equal values the second */
static inline double nmin(double a, double b) { return (a < b || a != a) ? a : b; }
static inline double nmax(double a, double b) { return (a > b || a != a) ? a : b; }
static inline double clip(double x, double lo, double hi) { return nmin(nmax(x, lo), hi); }

/* the range of x y for x in [xl, xh], y in [yl, yh]: its four corners */
static inline void interval_mul(double xl, double xh, double yl, double yh, double *lo,
                                double *hi)
{
    double p1 = xl * yl, p2 = xl * yh, p3 = xh * yl, p4 = xh * yh;
    *lo = nmin(nmin(p1, p2), nmin(p3, p4));
    *hi = nmax(nmax(p1, p2), nmax(p3, p4));
}

/* the range of x² for x in [lo, hi] */
static inline void interval_square(double lo, double hi, double *out_lo, double *out_hi)
{
    double a = lo * lo, b = hi * hi;
    *out_lo = (lo <= 0.0 && hi >= 0.0) ? 0.0 : nmin(a, b);
    *out_hi = nmax(a, b);
}

/* curves.cos_range: the exact range of cos over [x0, x1] */
static inline void cos_interval(double x0, double x1, double *lo, double *hi)
{
    double c0 = cos(x0), c1 = cos(x1);
    int has_max = ceil(x0 / TWO_PI) <= floor(x1 / TWO_PI);
    int has_min = ceil((x0 - M_PI) / TWO_PI) <= floor((x1 - M_PI) / TWO_PI);
    *lo = has_min ? -1.0 : nmin(c0, c1);
    *hi = has_max ? 1.0 : nmax(c0, c1);
}

/* joints._stretch: the curve parameter and the speed of a piece at local time tau */
static inline void stretch(const double *q, double tau, double length, double *s, double *v)
{
    double d = q[Q_D0] + q[Q_V0] * tau + 0.5 * q[Q_A] * tau * tau;
    d = clip(d, q[Q_D0], q[Q_D1]);
    *s = length > 0 ? clip(d / length, 0.0, 1.0) : 0.0;
    *v = nmax(q[Q_V0] + q[Q_A] * tau, 0.0);
}

/* joints._values: |rho dot| (3) then |rho ddot| (3) at local time tau of a piece */
static void end_rates(const double *k, const double *q, double tau, const double *p,
                      double *out)
{
    double length = k[K_LENGTH], s, v;
    stretch(q, tau, length, &s, &v);
    double sd = length > 0 ? v / length : 0.0, sdd = length > 0 ? q[Q_A] / length : 0.0;
    double pt[3], d1[3], d2[3];
    for (int c = 0; c < 3; c++) {
        pt[c] = k[K_BASE + c] + s * k[K_LIN + c];
        d1[c] = k[K_LIN + c];
        d2[c] = 0.0;
    }
    if (k[K_ARC] != 0.0) {
        double sweep = k[K_SWEEP], dr = k[K_DR];
        double phi = k[K_PHI0] + s * sweep, r = k[K_R0] + s * dr;
        double co = cos(phi), sn = sin(phi);
        for (int c = 0; c < 3; c++) {
            double radial = co * k[K_EA + c] + sn * k[K_EB + c];
            double tangent = co * k[K_EB + c] - sn * k[K_EA + c];
            pt[c] += r * radial;
            d1[c] += dr * radial + r * sweep * tangent;
            d2[c] = 2.0 * dr * sweep * tangent - r * (sweep * sweep) * radial;
        }
    }
    double pdot[3], pddot[3];
    for (int c = 0; c < 3; c++) {
        pdot[c] = d1[c] * sd;
        pddot[c] = d2[c] * (sd * sd) + d1[c] * sdd;
    }
    out[2] = fabs(pdot[2]);
    out[5] = fabs(pddot[2]);
    double sign = p[P_SIGN];
    double tv[2] = {sign * pdot[0], sign * pdot[1]}, ta[2] = {sign * pddot[0], sign * pddot[1]};
    if (p[P_SERIAL] != 0.0) {
        for (int i = 0; i < 2; i++) {
            out[i] = fabs(tv[i]);
            out[3 + i] = fabs(ta[i]);
        }
        return;
    }
    double px = p[P_ORIGIN_X] + sign * pt[0], py = p[P_ORIGIN_Y] + sign * pt[1];
    for (int i = 0; i < 2; i++) {
        const double *leg = p + (i == 0 ? P_O0X : P_O1X);
        double ux = leg[2], uy = leg[3], len = leg[4], mode = leg[5];
        double wx = px - leg[0], wy = py - leg[1];
        double n = ux * wy - uy * wx;
        double r = sqrt(nmax(len * len - n * n, 0.0));
        double qq = mode * n / r, h = mode * len * len / (r * r * r);
        double across = tv[0] * -uy + tv[1] * ux;
        out[i] = fabs(tv[0] * ux + tv[1] * uy + qq * across);
        out[3 + i] = fabs(h * across * across + (ta[0] * ux + ta[1] * uy)
                          + qq * (ta[0] * -uy + ta[1] * ux));
    }
}

/* prr2._affine_range of one functional: the exact range of w.x + w0 over [lo, hi] */
static inline void affine(const double *lo, const double *hi, double w0x, double w0y,
                          double w00, double *out_lo, double *out_hi)
{
    double mx = 0.5 * (lo[0] + hi[0]), my = 0.5 * (lo[1] + hi[1]);
    double hx = 0.5 * (hi[0] - lo[0]), hy = 0.5 * (hi[1] - lo[1]);
    double c = mx * w0x + my * w0y + w00;
    double r = hx * fabs(w0x) + hy * fabs(w0y);
    *out_lo = c - r;
    *out_hi = c + r;
}

/* prr2._leg_ranges and _q_ranges for leg i: the ranges of beta_i and q_i over a box */
static void leg_q(const double *leg, const double *plo, const double *phi, double *beta_lo,
                  double *beta_hi, double *q_lo, double *q_hi)
{
    double ox = leg[0], oy = leg[1], ux = leg[2], uy = leg[3], len = leg[4], sig = leg[5];
    double nl, nh;
    affine(plo, phi, -uy / len, ux / len, (ux * oy - uy * ox) / -len, &nl, &nh);
    double a = clip(nl, -1.0, 1.0), b = clip(nh, -1.0, 1.0);
    double root_a = sqrt(1.0 - a * a), root_b = sqrt(1.0 - b * b);
    double sq_lo, sq_hi;
    interval_square(a, b, &sq_lo, &sq_hi);
    double r_lo = sqrt(1.0 - sq_hi), r_hi = sqrt(1.0 - sq_lo);
    *beta_lo = sig > 0 ? r_lo : -r_hi;
    *beta_hi = sig > 0 ? r_hi : -r_lo;
    double qa = clip(sig * a / root_a, -Q_CLIP, Q_CLIP);
    double qb = clip(sig * b / root_b, -Q_CLIP, Q_CLIP);
    *q_lo = nmin(qa, qb);
    *q_hi = nmax(qa, qb);
}

/* prr2._row_products: g_i.d = u_i.d + q_i (u_i⊥.d) over q_i's range and the box of d */
static void row_products(const double *leg, double q_lo, double q_hi, const double *dlo,
                         const double *dhi, double *lo, double *hi)
{
    double ux = leg[2], uy = leg[3], al, ah, cl, ch, pl, ph;
    affine(dlo, dhi, ux, uy, 0.0, &al, &ah);
    affine(dlo, dhi, -uy, ux, 0.0, &cl, &ch);
    interval_mul(q_lo, q_hi, cl, ch, &pl, &ph);
    *lo = al + pl;
    *hi = ah + ph;
}

/* joints._enclose: certified enclosures of rho dot (3) and rho ddot (3) over the local
 * times [ta, tb] of a piece (curves.family_ranges on the identity family, the interval
 * products, the mechanism's rate_bounds and acceleration_bounds) */
static void enclose(const double *k, const double *q, double ta, double tb, const double *p,
                    double *lo, double *hi)
{
    double length = k[K_LENGTH], sa, va, sb, vb;
    stretch(q, ta, length, &sa, &va);
    stretch(q, tb, length, &sb, &vb);
    double t0 = sa, t1 = nmax(sa, sb);
    double inv = length > 0 ? 1.0 / length : 0.0;
    double w_lo = nmin(va, vb) * inv, w_hi = nmax(va, vb) * inv, acc = q[Q_A] * inv;
    int arc = k[K_ARC] != 0.0;
    double sw = k[K_SWEEP], dr = k[K_DR];
    double x0 = 0, x1 = 0, xl = 0, xh = 0, r0 = 0, r1 = 0, rl = 0, rh = 0;
    double cx0 = 0, sx0 = 0, cx1 = 0, sx1 = 0, cxm = 0, sxm = 0, sm = 0, h = 0, rm = 0;
    if (arc) {
        x0 = k[K_PHI0] + t0 * sw;
        x1 = k[K_PHI0] + t1 * sw;
        xl = nmin(x0, x1);
        xh = nmax(x0, x1);
        r0 = k[K_R0] + t0 * dr;
        r1 = k[K_R0] + t1 * dr;
        rl = nmin(r0, r1);
        rh = nmax(r0, r1);
        cx0 = cos(x0); sx0 = sin(x0); cx1 = cos(x1); sx1 = sin(x1);
        sm = 0.5 * (t0 + t1);
        h = 0.5 * (t1 - t0);
        double xm = k[K_PHI0] + sm * sw;
        rm = k[K_R0] + sm * dr;
        cxm = cos(xm); sxm = sin(xm);
    }
    double f_lo[3], f_hi[3], v_lo[3], v_hi[3], a_lo[3], a_hi[3];
    for (int j = 0; j < 3; j++) {
        /* the identity family's rows (Family.of: base·1 + 0) */
        double a = k[K_BASE + j] + 0.0, b = k[K_LIN + j];
        double v0 = a + t0 * b, v1 = a + t1 * b;
        double flo = nmin(v0, v1), fhi = nmax(v0, v1);
        double dlo = b, dhi = b, d2lo = 0.0, d2hi = 0.0;
        if (arc) {
            double pp = k[K_EA + j], qq = k[K_EB + j];
            double amp = hypot(pp, qq), psi = atan2(qq, pp);
            double cl, ch, ul, uh;
            cos_interval(xl - psi, xh - psi, &cl, &ch);
            double tl = amp * cl, th = amp * ch;
            cos_interval(xl - psi + 0.5 * M_PI, xh - psi + 0.5 * M_PI, &cl, &ch);
            ul = amp * cl;
            uh = amp * ch;
            v0 += r0 * (pp * cx0 + qq * sx0);
            v1 += r1 * (pp * cx1 + qq * sx1);
            double nat_lo = flo + nmin(rl * tl, rh * tl);
            double nat_hi = fhi + nmax(rl * th, rh * th);
            double e1l = nmin(dr * tl, dr * th), e1h = nmax(dr * tl, dr * th);
            double rsl = nmin(rl * sw, rh * sw), rsh = nmax(rl * sw, rh * sw);
            double dl, dh;
            interval_mul(rsl, rsh, ul, uh, &dl, &dh);
            dl += b + e1l;
            dh += b + e1h;
            double fm = a + sm * b + rm * (pp * cxm + qq * sxm);
            double dmax = nmax(fabs(dl), fabs(dh));
            double lo_arc = nmax(nat_lo, fm - h * dmax), hi_arc = nmin(nat_hi, fm + h * dmax);
            flo = nmin(lo_arc, nmin(v0, v1));
            fhi = nmax(hi_arc, nmax(v0, v1));
            dlo = dl;
            dhi = dh;
            double a1l = nmin(2 * dr * sw * ul, 2 * dr * sw * uh);
            double a1h = nmax(2 * dr * sw * ul, 2 * dr * sw * uh);
            double p2l, p2h;
            interval_mul(rl * sw * sw, rh * sw * sw, tl, th, &p2l, &p2h);
            d2lo = a1l - p2h;
            d2hi = a1h - p2l;
        }
        double el, eh;
        f_lo[j] = flo;
        f_hi[j] = fhi;
        interval_mul(dlo, dhi, w_lo, w_hi, &v_lo[j], &v_hi[j]);
        interval_mul(d2lo, d2hi, w_lo * w_lo, w_hi * w_hi, &a_lo[j], &a_hi[j]);
        interval_mul(dlo, dhi, acc, acc, &el, &eh);
        a_lo[j] = a_lo[j] + el;
        a_hi[j] = a_hi[j] + eh;
    }
    lo[2] = v_lo[2];
    hi[2] = v_hi[2];
    lo[5] = a_lo[2];
    hi[5] = a_hi[2];
    /* the table frame: P = origin ± M (a mirrored box when the table carries the part) */
    double plo[2], phi[2], tvl[2], tvh[2], tal[2], tah[2];
    const double origin[2] = {p[P_ORIGIN_X], p[P_ORIGIN_Y]};
    for (int c = 0; c < 2; c++) {
        if (p[P_SIGN] > 0) {
            plo[c] = f_lo[c] + origin[c]; phi[c] = f_hi[c] + origin[c];
            tvl[c] = v_lo[c] + 0.0; tvh[c] = v_hi[c] + 0.0;
            tal[c] = a_lo[c] + 0.0; tah[c] = a_hi[c] + 0.0;
        } else {
            plo[c] = origin[c] - f_hi[c]; phi[c] = origin[c] - f_lo[c];
            tvl[c] = 0.0 - v_hi[c]; tvh[c] = 0.0 - v_lo[c];
            tal[c] = 0.0 - a_hi[c]; tah[c] = 0.0 - a_lo[c];
        }
    }
    if (p[P_SERIAL] != 0.0) {
        for (int c = 0; c < 2; c++) {
            lo[c] = tvl[c]; hi[c] = tvh[c];
            lo[3 + c] = tal[c]; hi[3 + c] = tah[c];
        }
        return;
    }
    for (int i = 0; i < 2; i++) {
        const double *leg = p + (i == 0 ? P_O0X : P_O1X);
        double bl, bh, ql, qh, cl, ch, sl, sh, hl, hh, tl, th, gl, gh;
        leg_q(leg, plo, phi, &bl, &bh, &ql, &qh);
        row_products(leg, ql, qh, tvl, tvh, &lo[i], &hi[i]);
        affine(tvl, tvh, -leg[3], leg[2], 0.0, &cl, &ch);
        interval_square(cl, ch, &sl, &sh);
        /* 1/beta³ decreases on each side of 0 (prr2.acceleration_bounds) */
        hl = 1.0 / (leg[4] * pow(bh, 3.0));
        hh = 1.0 / (leg[4] * pow(bl, 3.0));
        interval_mul(hl, hh, sl, sh, &tl, &th);
        if (tl != tl)
            tl = -INFINITY;
        if (th != th)
            th = INFINITY;
        row_products(leg, ql, qh, tal, tah, &gl, &gh);
        lo[3 + i] = tl + gl;
        hi[3 + i] = th + gh;
    }
}

/* an interval of a piece, its ends' values */
typedef struct {
    Py_ssize_t piece;
    double ta, tb, va[6], vb[6];
} Interval;

/* the scratch of one motion's rounds, grown as needed */
typedef struct {
    Interval *cur, *next;
    double *lo, *hi; /* per interval: |x|'s range, 6 each */
    Py_ssize_t cap;
    double *pieces, *curves; /* the motion's pieces (Q_*) and their curves (K_*) */
    Py_ssize_t own;
} Scratch;

/* the timeline's columns, as numpy holds them */
typedef struct {
    const int64_t *curve;
    const double *d0, *d1, *t0, *dur, *v0, *a;
    const double *base, *lin, *ea, *eb, *r0, *dr, *phi0, *sweep, *length;
    const uint8_t *arc;
} Program;

/* gather a motion's n pieces ks and their curves into the scratch's rows */
static int gather(Scratch *w, const Program *g, const int64_t *ks, Py_ssize_t n)
{
    if (n > w->own) {
        double *pq = realloc(w->pieces, (size_t)n * Q_COUNT * sizeof(double));
        if (pq)
            w->pieces = pq;
        double *pk = realloc(w->curves, (size_t)n * K_COUNT * sizeof(double));
        if (pk)
            w->curves = pk;
        if (!pq || !pk)
            return -1;
        w->own = n;
    }
    for (Py_ssize_t i = 0; i < n; i++) {
        Py_ssize_t j = (Py_ssize_t)ks[i], c = (Py_ssize_t)g->curve[j];
        double *q = w->pieces + Q_COUNT * i, *k = w->curves + K_COUNT * i;
        q[Q_D0] = g->d0[j]; q[Q_D1] = g->d1[j]; q[Q_T0] = g->t0[j];
        q[Q_DUR] = g->dur[j]; q[Q_V0] = g->v0[j]; q[Q_A] = g->a[j];
        for (int e = 0; e < 3; e++) {
            k[K_BASE + e] = g->base[3 * c + e];
            k[K_LIN + e] = g->lin[3 * c + e];
            k[K_EA + e] = g->ea[3 * c + e];
            k[K_EB + e] = g->eb[3 * c + e];
        }
        k[K_R0] = g->r0[c]; k[K_DR] = g->dr[c]; k[K_PHI0] = g->phi0[c];
        k[K_SWEEP] = g->sweep[c]; k[K_LENGTH] = g->length[c];
        k[K_ARC] = g->arc[c] ? 1.0 : 0.0;
    }
    return 0;
}

static int reserve(Scratch *w, Py_ssize_t n)
{
    if (n <= w->cap)
        return 0;
    Py_ssize_t cap = w->cap ? w->cap : 64;
    while (cap < n)
        cap *= 2;
    Interval *cur = realloc(w->cur, (size_t)cap * sizeof(Interval));
    if (cur)
        w->cur = cur;
    Interval *next = realloc(w->next, (size_t)cap * sizeof(Interval));
    if (next)
        w->next = next;
    double *lo = realloc(w->lo, (size_t)cap * 6 * sizeof(double));
    if (lo)
        w->lo = lo;
    double *hi = realloc(w->hi, (size_t)cap * 6 * sizeof(double));
    if (hi)
        w->hi = hi;
    if (!cur || !next || !lo || !hi)
        return -1;
    w->cap = cap;
    return 0;
}

/* one motion's bisection, its pieces [first_piece, end_piece): joints._bisect's rounds */
static int one_motion(Scratch *w, const Program *g, const int64_t *ks, Py_ssize_t n,
                      const double *p, const double *ctl, double *attained_out,
                      double *upper_out, double *windows)
{
    if (gather(w, g, ks, n))
        return -1;
    const double *pieces = w->pieces, *curves = w->curves;
    double attained[6], upper[6];
    const double *lim = ctl + C_LIM;
    double rtol = ctl[C_RTOL], under = ctl[C_UNDER], window = ctl[C_WINDOW];
    int rounds = (int)ctl[C_ROUNDS], unbounded = (int)ctl[C_UNBOUNDED];
    int parts = (int)ctl[C_PARTS];
    int has_under = under == under;
    double first[6], last[6], sure_first[6], sure_last[6], lead[6], trail[6];
    for (int j = 0; j < 6; j++) {
        attained[j] = 0.0;
        upper[j] = 0.0;
        first[j] = sure_first[j] = INFINITY;
        last[j] = sure_last[j] = -INFINITY;
    }
    if (reserve(w, n))
        return -1;
    for (Py_ssize_t i = 0; i < n; i++) {
        Interval *iv = &w->cur[i];
        const double *q = pieces + Q_COUNT * i, *k = curves + K_COUNT * i;
        iv->piece = i;
        iv->ta = 0.0;
        iv->tb = q[Q_DUR];
        end_rates(k, q, iv->ta, p, iv->va);
        end_rates(k, q, iv->tb, p, iv->vb);
    }
    for (int depth = 0; depth <= rounds && n > 0; depth++) {
        for (Py_ssize_t i = 0; i < n; i++) {
            const Interval *iv = &w->cur[i];
            const double *q = pieces + Q_COUNT * iv->piece;
            double lo[6], hi[6];
            for (int j = 0; j < 6; j++)
                attained[j] = nmax(attained[j], nmax(iv->va[j], iv->vb[j]));
            enclose(curves + K_COUNT * iv->piece, q, iv->ta, iv->tb, p, lo, hi);
            double at = q[Q_T0] + iv->ta, bt = q[Q_T0] + iv->tb;
            for (int j = 0; j < 6; j++) {
                /* joints._magnitudes, an unbounded enclosure over, the ends held */
                double l = fabs(lo[j]), hgh = fabs(hi[j]);
                double top = nmax(l, hgh);
                double low = (lo[j] <= 0.0 && hi[j] >= 0.0) ? 0.0 : nmin(l, hgh);
                if (top != top)
                    top = INFINITY;
                top = nmax(top, nmax(iv->va[j], iv->vb[j]));
                w->lo[6 * i + j] = low;
                w->hi[6 * i + j] = top;
                int end_a = iv->va[j] > lim[j], end_b = iv->vb[j] > lim[j];
                int sure = low > lim[j];
                sure_first[j] = nmin(sure_first[j],
                                     (sure || end_a) ? at : (end_b ? bt : INFINITY));
                sure_last[j] = nmax(sure_last[j],
                                    (sure || end_b) ? bt : (end_a ? at : -INFINITY));
            }
        }
        for (int j = 0; j < 6; j++) {
            lead[j] = first[j];
            trail[j] = last[j];
        }
        for (Py_ssize_t i = 0; i < n; i++) {
            const Interval *iv = &w->cur[i];
            const double *q = pieces + Q_COUNT * iv->piece;
            double at = q[Q_T0] + iv->ta, bt = q[Q_T0] + iv->tb;
            for (int j = 0; j < 6; j++)
                if (w->hi[6 * i + j] > lim[j]) {
                    lead[j] = nmin(lead[j], at);
                    trail[j] = nmax(trail[j], bt);
                }
        }
        Py_ssize_t m = 0;
        for (Py_ssize_t i = 0; i < n; i++) {
            const Interval *iv = &w->cur[i];
            const double *q = pieces + Q_COUNT * iv->piece;
            double at = q[Q_T0] + iv->ta, bt = q[Q_T0] + iv->tb;
            const double *alo = w->lo + 6 * i, *ahi = w->hi + 6 * i;
            int need = 0, finite = 1;
            int wide = (iv->tb - iv->ta) > 0.125 * window;
            for (int j = 0; j < 6; j++) {
                int over = ahi[j] > lim[j];
                int nj = over && ahi[j] > attained[j] * (1.0 + rtol);
                if (has_under)
                    nj = nj || ahi[j] > attained[j] * (1.0 + under);
                /* a window's ends, to the resolution (joints._bisect) */
                int clear = iv->va[j] * (1.0 + rtol) < lim[j] && iv->vb[j] * (1.0 + rtol) < lim[j];
                int straddle = over && alo[j] <= lim[j] && (wide || clear);
                nj = nj || (straddle && sure_first[j] - lead[j] > window && at < sure_first[j]);
                nj = nj || (straddle && trail[j] - sure_last[j] > window && bt > sure_last[j]);
                need = need || nj;
                finite = finite && isfinite(ahi[j]);
            }
            int split = depth < rounds ? need : 0;
            if (depth >= unbounded)
                split = split && finite;
            if (!split) {
                for (int j = 0; j < 6; j++) {
                    upper[j] = nmax(upper[j], ahi[j]);
                    if (ahi[j] > lim[j]) {
                        first[j] = nmin(first[j], at);
                        last[j] = nmax(last[j], bt);
                    }
                }
                continue;
            }
            /* cut into equal parts, each where its parent stood */
            Interval parent = *iv;
            const double *k = curves + K_COUNT * parent.piece;
            if (reserve(w, m + parts > n ? m + parts : n))
                return -1;
            double prev = parent.ta;
            const double *prev_v = parent.va;
            for (int c = 1; c <= parts; c++) {
                Interval *out = &w->next[m++];
                out->piece = parent.piece;
                out->ta = prev;
                for (int j = 0; j < 6; j++)
                    out->va[j] = prev_v[j];
                if (c < parts) {
                    out->tb = parent.ta + (parent.tb - parent.ta) * ((double)c / parts);
                    end_rates(k, q, out->tb, p, out->vb);
                } else {
                    out->tb = parent.tb;
                    for (int j = 0; j < 6; j++)
                        out->vb[j] = parent.vb[j];
                }
                prev = out->tb;
                prev_v = out->vb;
            }
        }
        Interval *swap = w->cur;
        w->cur = w->next;
        w->next = swap;
        n = m;
    }
    for (int j = 0; j < 6; j++) {
        int hot = upper[j] > lim[j];
        windows[2 * j] = hot ? first[j] : NAN;
        windows[2 * j + 1] = hot ? last[j] : NAN;
        /* beside the fast pass's answer for the motion's straight pieces it did */
        attained_out[j] = nmax(attained_out[j], attained[j]);
        upper_out[j] = nmax(upper_out[j], upper[j]);
    }
    return 0;
}

static PyObject *bisect(PyObject *self, PyObject *args)
{
    enum { B_K, B_CURVE, B_MOTION, B_D0, B_D1, B_T0, B_DUR, B_V0, B_A, B_BASE, B_LIN, B_EA,
           B_EB, B_R0, B_DR, B_PHI0, B_SWEEP, B_LENGTH, B_ARC, B_PARAMS, B_CONTROLS,
           B_ATTAINED, B_UPPER, B_WINDOWS, B_COUNT };
    Py_buffer b[B_COUNT];
    (void)self;
    if (!PyArg_ParseTuple(args, "y*y*y*y*y*y*y*y*y*y*y*y*y*y*y*y*y*y*y*y*y*w*w*w*", &b[0],
                          &b[1], &b[2], &b[3], &b[4], &b[5], &b[6], &b[7], &b[8], &b[9],
                          &b[10], &b[11], &b[12], &b[13], &b[14], &b[15], &b[16], &b[17],
                          &b[18], &b[19], &b[20], &b[21], &b[22], &b[23]))
        return NULL;
    const Py_ssize_t d = (Py_ssize_t)sizeof(double), q = (Py_ssize_t)sizeof(int64_t);
    Py_ssize_t nk = b[B_K].len / q, np_ = b[B_CURVE].len / q, nc = b[B_LENGTH].len / d;
    Py_ssize_t nm = b[B_ATTAINED].len / (6 * d);
    PyObject *result = NULL;
    int bad = check(&b[B_MOTION], np_, q, "motion") || check(&b[B_ARC], nc, 1, "is_arc")
        || check(&b[B_PARAMS], P_COUNT, d, "params")
        || check(&b[B_CONTROLS], C_COUNT, d, "controls")
        || check(&b[B_UPPER], 6 * nm, d, "upper") || check(&b[B_WINDOWS], 12 * nm, d, "windows");
    for (int r = B_D0; r <= B_A && !bad; r++)
        bad = check(&b[r], np_, d, "pieces");
    for (int r = B_BASE; r <= B_EB && !bad; r++)
        bad = check(&b[r], 3 * nc, d, "curves (3 columns)");
    for (int r = B_R0; r <= B_SWEEP && !bad; r++)
        bad = check(&b[r], nc, d, "curves");
    const int64_t *ks = b[B_K].buf, *cu = b[B_CURVE].buf, *mo = b[B_MOTION].buf;
    for (Py_ssize_t i = 0; i < nk && !bad; i++) {
        int64_t j = ks[i];
        if (j < 0 || j >= np_ || cu[j] < 0 || cu[j] >= nc || mo[j] < 0 || mo[j] >= nm
            || (i > 0 && mo[j] < mo[ks[i - 1]])) {
            PyErr_SetString(PyExc_ValueError,
                            "a piece, curve or motion out of range, or the pieces not by motion");
            bad = 1;
        }
    }
    if (!bad) {
        Program g = {cu, b[B_D0].buf, b[B_D1].buf, b[B_T0].buf, b[B_DUR].buf, b[B_V0].buf,
                     b[B_A].buf, b[B_BASE].buf, b[B_LIN].buf, b[B_EA].buf, b[B_EB].buf,
                     b[B_R0].buf, b[B_DR].buf, b[B_PHI0].buf, b[B_SWEEP].buf,
                     b[B_LENGTH].buf, b[B_ARC].buf};
        const double *p = b[B_PARAMS].buf, *ctl = b[B_CONTROLS].buf;
        double *att = b[B_ATTAINED].buf, *up = b[B_UPPER].buf, *win = b[B_WINDOWS].buf;
        Scratch w = {NULL, NULL, NULL, NULL, 0, NULL, NULL, 0};
        int failed = 0;
        Py_BEGIN_ALLOW_THREADS
        for (Py_ssize_t start = 0; start < nk && !failed;) {
            Py_ssize_t end = start + 1;
            while (end < nk && mo[ks[end]] == mo[ks[start]])
                end++;
            Py_ssize_t m = (Py_ssize_t)mo[ks[start]];
            failed = one_motion(&w, &g, ks + start, end - start, p, ctl, att + 6 * m,
                                up + 6 * m, win + 12 * m);
            start = end;
        }
        Py_END_ALLOW_THREADS
        free(w.cur); free(w.next); free(w.lo); free(w.hi); free(w.pieces); free(w.curves);
        if (failed) {
            PyErr_NoMemory();
        } else {
            result = Py_None;
            Py_INCREF(result);
        }
    }
    for (int r = 0; r < B_COUNT; r++)
        PyBuffer_Release(&b[r]);
    return result;
}

static PyMethodDef methods[] = {
    {"bisect", bisect, METH_VARARGS,
     "The certified joint peaks' bisection of lines and arcs, per motion (see the source)."},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {PyModuleDef_HEAD_INIT, "_bisect", NULL, -1, methods};

PyMODINIT_FUNC PyInit__bisect(void) { return PyModule_Create(&module); }
