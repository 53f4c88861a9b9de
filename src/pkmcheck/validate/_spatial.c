/* The Orthoglide's fast pass (pkmcheck.validate.spatial_kernel): the tiles' certified
 * enclosures and the lookup of every straight motion in them, in one call each, without
 * the GIL. Optional: without a C compiler at install time the numpy fast pass
 * (pkmcheck.validate.spatial_fast), the reference, does the same (the tests hold the two
 * to the same accepted motions and to the brute-force oracle).
 *
 * tiles(params, lo, hi, ok, inv_lo, inv_hi, obj) -> None
 *
 *   params   float64 (P_COUNT,): see P_* (the mechanism, the thresholds, the limits)
 *   lo, hi   float64 (K, 3): boxes of base-frame points, mm
 *   ok       uint8 (K,), out: every position margin proven over the box (>= -eps)
 *   inv_lo, inv_hi
 *            float64 (K, 9), out: J^-1's entries over the box, row major (-inf/+inf in
 *            the rows of a leg whose reach is not proven)
 *   obj      float64 (9, K), out: lower bounds of rho_1..3, -rho_1..3, lambda_1,
 *            -lambda_3, the least distance of a joint to its limit (NaN: unknown)
 *
 * The expressions are OrthoglideMechanism.box_bounds and rate_bounds' (t_i and n_i
 * affine in P, so exact ranges over a box from its centre and half-widths; |n_i|² from
 * the components' square ranges; r_i = sqrt(L_i² − |n_i|²); J^-1's entries
 * u_ij + sigma_i n_ij / r_i by interval division; the parallel measure v_1·(v_2 × v_3) by
 * interval products; lambda_1 = 1/sigma_max(J^-1), lambda_3 = 1/sigma_min(J^-1) by
 * Weyl's inequality around the centre matrix). Their rounding, a few dozen operations of
 * relative error 2^-53 on quantities of order 1 (margins) or L (joints), is what the
 * decision band eps = 1e-9 covers, as on the numpy path. The one step that is not a
 * plain expression, the centre matrix's singular values, is a one-sided Jacobi
 * iteration (Hestenes) instead of LAPACK's SVD: both are accurate to a few units of
 * 2^-53 times its Frobenius norm; the Weyl radius is widened by SVD_MARGIN (1e-13, about
 * 450 of those units) times that norm, so that the bound stays outward whatever the last
 * bits of either.
 *
 * lookup(params, start, end, feeds, lengths, shape, blk_ok, held, blk_lo, blk_hi,
 *        acc, cell) -> None
 *
 *   params   float64 (L_COUNT,): see L_* (the grid, the frame, the joints' maxima)
 *   start, end
 *            float64 (N, 3): the motions' ends, machine mm
 *   feeds, lengths
 *            float64 (N,): feed (mm/min) and length (mm)
 *   shape    int64 (3,): the grid's tiles per axis
 *   blk_ok   uint8 (B,): each 2x2x2 block of tiles proven; held float64 (B,) the feed
 *            it holds whatever the direction; blk_lo, blk_hi float64 (B, 9) J^-1 there
 *   acc      uint8 (N,), out: the motion lies in a proven block and its joints' speeds
 *            are within their maxima there; cell int64 (N,), out: its block
 *
 *
 * lines(params, frame, start, end, lengths, feeds, cell, blk_lo, blk_hi, lam, ok, obj)
 *   -> None
 *
 *   params   as tiles'; frame float64 (F_COUNT,): see F_* (T, the carrier, vmax)
 *   start, end, lengths, feeds
 *            float64 (k, 3), (k, 3), (k,), (k,): straight motions, machine mm, mm/min
 *   cell     int64 (k,) or empty: the motions' blocks in blk_lo, blk_hi (B, 9), whose
 *            J^-1 gives the slopes and lam float64 (2, k) the λ rows (a tile-accepted
 *            motion, nothing enclosed again); empty: each motion's own box of its ends is
 *            enclosed as tiles' and its ok, out uint8 (k,), decided (position margins,
 *            and the joints' speeds F |J^-1 (e − a)|_i / length within vmax_i)
 *   obj      float64 (9, k), out: the summary's lower bounds over each motion (-inf
 *            where a box is not proven): rho at the midpoint ± half the slope
 *            max |J^-1 (e − a)|_i (the mean-value form), met with the box's joints
 *            (pkmcheck.validate.spatial_fast._line_objectives)
 *
 * lambda_lines(params, w, v, least, line, s0, s1, out) -> None
 *   params   as tiles'; w, v float64 (n, 3): lines w + s v, base-frame mm; least uint8
 *            (n,): each line's row is lambda_1's (else lambda_3's)
 *   line     int64 (K,): each piece's line; s0, s1 float64 (K,): its ends on it
 *   out      float64 (K,), out: the row's margin's lower bound over the box of the
 *            piece's ends, as tiles' obj gives it (lambda_1/lambda_min - 1 or
 *            1 - lambda_3/lambda_max; NaN -> -inf, +-inf -> +-DBL_MAX): the lambda
 *            worst-value search's bound, without the tiles' other outputs
 * A motion's tile per axis is trunc((x − g0) / h) (x >= g0), the tiles being padded far
 * beyond that rounding; its ends' tiles at most one apart on each axis put the segment
 * (inside its ends' box) inside the block. Its speed: feed <= held, or else
 * |J^-1 u|_i F <= vmax_i (1 + eps) by interval products with its unit direction u.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <float.h>
#include <math.h>
#include <stdint.h>

#include "../_buffer.h"
#include "../_jacobi3.h"
#include "../_orthoglide_legs.h"

enum {
    P_LEGS = 0,      /* per leg i: O (3), u (3), L, sigma at P_LEGS + 8 i */
    P_TAU = 24, P_BETA, P_DELTA, P_LAM_MIN, P_LAM_MAX,
    P_LIM = 29,      /* lo_1, hi_1, lo_2, hi_2, lo_3, hi_3 */
    P_EPS = 35,
    P_COUNT
};

enum {
    L_G0 = 0,        /* the grid's origin (3), machine mm */
    L_INV_H = 3, L_CARRIER, L_EPS,
    L_VMAX = 6,      /* the joints' maxima (3), mm/min */
    L_COUNT = 9
};

enum {
    F_ORIGIN = 0,    /* T, the base-frame point at machine 0 (3), mm */
    F_CARRIER = 3,
    F_VMAX = 4,      /* the joints' maxima (3), mm/min */
    F_COUNT = 7
};

#define SVD_MARGIN 1e-13


static void mul(double xl, double xh, double yl, double yh, double *lo, double *hi)
{
    double p1 = xl * yl, p2 = xl * yh, p3 = xh * yl, p4 = xh * yh;
    *lo = min2(min2(p1, p2), min2(p3, p4));
    *hi = max2(max2(p1, p2), max2(p3, p4));
}


/* The largest and least singular values of a 3x3 matrix (row major), _jacobi3.h's. */
static void sv_extremes(const double m[9], double *smax, double *smin)
{
    double sv[3];
    singular_values_3x3(m, sv);
    *smax = sv[0];
    *smin = sv[2];
}

static inline int proven(double lo, double eps) { return lo >= -eps; } /* NaN: not */

/* The legs over the box [blo, bhi] of tool points: n_i's components (nlo, nhi), r_i's
 * range (rlo, rhi), J^-1's entries (m_lo, m_hi, row major) and the joints' range (jlo,
 * jhi); *finite false where some r_i may be 0 (J^-1 unbounded), *good false unless the
 * reach, serial and joint-limit margins are proven. */
static void leg_boxes(const double *p, const double *blo, const double *bhi,
                      double nlo[3][3], double nhi[3][3], double rlo[3], double rhi[3],
                      double m_lo[9], double m_hi[9], double jlo[3], double jhi[3],
                      int *good_out, int *finite_out)
{
    double tlo[3], thi[3], n2hi[3];
    orthoglide_legs(p + P_LEGS, blo, bhi, tlo, thi, nlo, nhi, n2hi, rlo, rhi, m_lo, m_hi,
                    finite_out);
    const double eps = p[P_EPS], beta = p[P_BETA];
    int good = 1;
    for (int i = 0; i < 3; i++) {
        const double len = p[P_LEGS + 8 * i + 6], sig = p[P_LEGS + 8 * i + 7];
        double reach_lo = 1.0 - n2hi[i] / (len * len);
        jlo[i] = tlo[i] - max2(sig * rlo[i], sig * rhi[i]);
        jhi[i] = thi[i] - min2(sig * rlo[i], sig * rhi[i]);
        good &= proven(reach_lo, eps) && proven(reach_lo - beta * beta, eps)
            && proven(jlo[i] - p[P_LIM + 2 * i], eps)
            && proven(p[P_LIM + 2 * i + 1] - jhi[i], eps);
    }
    *good_out = good;
}

/* lambda_1's lower bound and lambda_3's upper one over J^-1 in [m_lo, m_hi] (the checks
 * read those two) by Weyl's inequality around the centre matrix; 0 and +inf where J^-1
 * is unbounded (not finite). */
static void weyl_lambdas(const double m_lo[9], const double m_hi[9], int finite,
                         double *l1lo_out, double *l3hi_out)
{
    double l1lo = 0.0, l3hi = INFINITY;
    if (finite) {
        double c[9], spread = 0.0, fro = 0.0, smax, smin;
        for (int e = 0; e < 9; e++) {
            c[e] = 0.5 * (m_lo[e] + m_hi[e]);
            double h = 0.5 * (m_hi[e] - m_lo[e]);
            spread += h * h;
            fro += c[e] * c[e];
        }
        spread = sqrt(spread) + SVD_MARGIN * sqrt(fro);
        sv_extremes(c, &smax, &smin);
        l1lo = 1.0 / (smax + spread);
        l3hi = smin - spread > 0.0 ? 1.0 / (smin - spread) : INFINITY;
    }
    *l1lo_out = l1lo;
    *l3hi_out = l3hi;
}

static void one_tile(const double *p, const double *blo, const double *bhi,
                     unsigned char *ok, double *inv_lo, double *inv_hi, double *obj,
                     Py_ssize_t k, Py_ssize_t K)
{
    const double eps = p[P_EPS];
    double jlo[3], jhi[3], nlo[3][3], nhi[3][3], rlo[3], rhi[3];
    double m_lo[9], m_hi[9], l1lo, l3hi;
    int good, finite;
    leg_boxes(p, blo, bhi, nlo, nhi, rlo, rhi, m_lo, m_hi, jlo, jhi, &good, &finite);
    weyl_lambdas(m_lo, m_hi, finite, &l1lo, &l3hi);
    good &= proven(l1lo / p[P_LAM_MIN] - 1.0, eps) && proven(1.0 - l3hi / p[P_LAM_MAX], eps);
    /* the parallel measure: v_i = n_i + sigma_i r_i u_i, det A = v_1·(v_2 × v_3) */
    double vlo[3][3], vhi[3][3];
    for (int i = 0; i < 3; i++) {
        const double *u = p + P_LEGS + 8 * i + 3, sig = p[P_LEGS + 8 * i + 7];
        for (int j = 0; j < 3; j++) {
            double a, b;
            mul(sig * u[j], sig * u[j], rlo[i], rhi[i], &a, &b);
            vlo[i][j] = nlo[i][j] + a;
            vhi[i][j] = nhi[i][j] + b;
        }
    }
    double det_lo = 0.0, det_hi = 0.0;
    for (int k3 = 0; k3 < 3; k3++) {
        int i = (k3 + 1) % 3, j = (k3 + 2) % 3;
        double plo, phi, qlo, qhi, clo, chi, dlo, dhi;
        mul(vlo[1][i], vhi[1][i], vlo[2][j], vhi[2][j], &plo, &phi);
        mul(vlo[1][j], vhi[1][j], vlo[2][i], vhi[2][i], &qlo, &qhi);
        clo = plo - qhi;
        chi = phi - qlo;
        mul(vlo[0][k3], vhi[0][k3], clo, chi, &dlo, &dhi);
        det_lo += dlo;
        det_hi += dhi;
    }
    const double scale = p[P_LEGS + 6] * p[P_LEGS + 14] * p[P_LEGS + 22];
    double par_lo = (p[P_TAU] > 0 ? det_lo / scale : -det_hi / scale) - p[P_DELTA];
    good &= proven(par_lo, eps);
    ok[k] = (unsigned char)good;
    /* J^-1's columns as rate_bounds gives them for the unit vectors: a row with an
     * unbounded entry is unbounded (0 * inf) */
    for (int i = 0; i < 3; i++) {
        int bounded = rlo[i] > 0.0;
        for (int j = 0; j < 3; j++) {
            inv_lo[9 * k + 3 * i + j] = bounded ? m_lo[3 * i + j] : -INFINITY;
            inv_hi[9 * k + 3 * i + j] = bounded ? m_hi[3 * i + j] : INFINITY;
        }
    }
    double least = INFINITY;
    for (int i = 0; i < 3; i++) {
        obj[i * K + k] = jlo[i];
        obj[(3 + i) * K + k] = -jhi[i];
        double d = min2(jlo[i] - p[P_LIM + 2 * i], p[P_LIM + 2 * i + 1] - jhi[i]);
        least = (d != d || least != least) ? NAN : min2(least, d);
    }
    obj[6 * K + k] = l1lo;
    obj[7 * K + k] = -l3hi;
    obj[8 * K + k] = least;
}


static PyObject *tiles(PyObject *self, PyObject *args)
{
    Py_buffer par, lo, hi, ok, ilo, ihi, obj;
    (void)self;
    if (!PyArg_ParseTuple(args, "y*y*y*w*w*w*w*", &par, &lo, &hi, &ok, &ilo, &ihi, &obj))
        return NULL;
    const Py_ssize_t d = (Py_ssize_t)sizeof(double);
    Py_ssize_t K = ok.len;
    PyObject *result = NULL;
    if (!(check(&par, P_COUNT, d, "params") || check(&lo, 3 * K, d, "lo")
          || check(&hi, 3 * K, d, "hi") || check(&ilo, 9 * K, d, "inv_lo")
          || check(&ihi, 9 * K, d, "inv_hi") || check(&obj, 9 * K, d, "obj"))) {
        const double *p = par.buf, *bl = lo.buf, *bh = hi.buf;
        unsigned char *o = ok.buf;
        double *a = ilo.buf, *b = ihi.buf, *ob = obj.buf;
        Py_BEGIN_ALLOW_THREADS
        for (Py_ssize_t k = 0; k < K; k++)
            one_tile(p, bl + 3 * k, bh + 3 * k, o, a, b, ob, k, K);
        Py_END_ALLOW_THREADS
        result = Py_None;
        Py_INCREF(result);
    }
    PyBuffer_Release(&par); PyBuffer_Release(&lo); PyBuffer_Release(&hi);
    PyBuffer_Release(&ok); PyBuffer_Release(&ilo); PyBuffer_Release(&ihi);
    PyBuffer_Release(&obj);
    return result;
}

/* |J^-1 u|_i F within each maximum, for J^-1 in [m_lo, m_hi] and the point u */
static int speeds_ok(const double *p, const double *mlo, const double *mhi,
                     const double u[3], double feed)
{
    for (int i = 0; i < 3; i++) {
        double lo = 0.0, hi = 0.0;
        for (int j = 0; j < 3; j++) {
            double a = mlo[3 * i + j] * u[j], b = mhi[3 * i + j] * u[j];
            if (a != a || b != b)
                return 0;
            lo += min2(a, b);
            hi += max2(a, b);
        }
        double top = max2(fabs(lo), fabs(hi));
        if (!(1.0 - top * feed / p[L_VMAX + i] >= -p[L_EPS]))
            return 0;
    }
    return 1;
}

static PyObject *lookup(PyObject *self, PyObject *args)
{
    Py_buffer par, st, en, fe, le, sh, bok, held, blo, bhi, acc, cell;
    (void)self;
    if (!PyArg_ParseTuple(args, "y*y*y*y*y*y*y*y*y*y*w*w*", &par, &st, &en, &fe, &le, &sh,
                          &bok, &held, &blo, &bhi, &acc, &cell))
        return NULL;
    const Py_ssize_t d = (Py_ssize_t)sizeof(double), q = (Py_ssize_t)sizeof(int64_t);
    Py_ssize_t n = acc.len, nb = bok.len;
    PyObject *result = NULL;
    if (!(check(&par, L_COUNT, d, "params") || check(&st, 3 * n, d, "start")
          || check(&en, 3 * n, d, "end") || check(&fe, n, d, "feeds")
          || check(&le, n, d, "lengths") || check(&sh, 3, q, "shape")
          || check(&held, nb, d, "held") || check(&blo, 9 * nb, d, "blk_lo")
          || check(&bhi, 9 * nb, d, "blk_hi") || check(&cell, n, q, "cell"))) {
        const double *p = par.buf, *a = st.buf, *e = en.buf, *f = fe.buf, *len = le.buf;
        const double *hd = held.buf, *ml = blo.buf, *mh = bhi.buf;
        const int64_t *shape = sh.buf;
        const unsigned char *ok = bok.buf;
        unsigned char *out = acc.buf;
        int64_t *ce = cell.buf;
        int bad = 0;
        Py_BEGIN_ALLOW_THREADS
        for (Py_ssize_t k = 0; k < n; k++) {
            int64_t c = 0;
            int fits = 1;
            for (int ax = 0; ax < 3; ax++) {
                double xa = (a[3 * k + ax] - p[L_G0 + ax]) * p[L_INV_H];
                double xe = (e[3 * k + ax] - p[L_G0 + ax]) * p[L_INV_H];
                if (!(xa >= 0.0 && xe >= 0.0 && xa < (double)shape[ax]
                      && xe < (double)shape[ax])) {
                    fits = 0; /* outside the grid (the caller's grid spans every end) */
                    c = 0;
                    break;
                }
                int64_t ia = (int64_t)xa, ie = (int64_t)xe;
                fits &= (ia - ie <= 1) && (ie - ia <= 1);
                c = c * shape[ax] + (ia < ie ? ia : ie);
            }
            if (c < 0 || c >= nb) {
                bad = 1;
                c = 0;
                fits = 0;
            }
            fits &= ok[c] != 0;
            int fast = f[k] <= hd[c];
            if (fits && !fast) {
                double u[3] = {0.0, 0.0, 0.0};
                if (len[k] > 0)
                    for (int ax = 0; ax < 3; ax++)
                        u[ax] = p[L_CARRIER] * (e[3 * k + ax] - a[3 * k + ax]) / len[k];
                fast = speeds_ok(p, ml + 9 * c, mh + 9 * c, u, f[k]);
            }
            out[k] = (unsigned char)(fits && fast);
            ce[k] = c;
        }
        Py_END_ALLOW_THREADS
        if (bad)
            PyErr_SetString(PyExc_IndexError, "a motion's block is outside the grid");
        else {
            result = Py_None;
            Py_INCREF(result);
        }
    }
    PyBuffer_Release(&par); PyBuffer_Release(&st); PyBuffer_Release(&en);
    PyBuffer_Release(&fe); PyBuffer_Release(&le); PyBuffer_Release(&sh);
    PyBuffer_Release(&bok); PyBuffer_Release(&held); PyBuffer_Release(&blo);
    PyBuffer_Release(&bhi); PyBuffer_Release(&acc); PyBuffer_Release(&cell);
    return result;
}

/* the slopes max |(J^-1 d)_i| for J^-1 in [mlo, mhi] (row major) and the point d;
 * infinite where a product is NaN (an unbounded entry times 0) */
static void slopes(const double *mlo, const double *mhi, const double d[3], double out[3])
{
    for (int i = 0; i < 3; i++) {
        double lo = 0.0, hi = 0.0;
        int nan = 0;
        for (int j = 0; j < 3; j++) {
            double a = mlo[3 * i + j] * d[j], b = mhi[3 * i + j] * d[j];
            nan |= (a != a) || (b != b);
            lo += min2(a, b);
            hi += max2(a, b);
        }
        out[i] = nan ? INFINITY : max2(fabs(lo), fabs(hi));
    }
}

/* rho_i = t_i − sigma_i sqrt(L_i² − |n_i|²) at the base-frame point q (NaN out of reach) */
static void joints_at(const double *p, const double q[3], double rho[3])
{
    for (int i = 0; i < 3; i++) {
        const double *o = p + P_LEGS + 8 * i, *u = o + 3;
        double w[3], t = 0.0, n2 = 0.0;
        for (int j = 0; j < 3; j++)
            w[j] = q[j] - o[j];
        for (int j = 0; j < 3; j++)
            t += w[j] * u[j];
        for (int j = 0; j < 3; j++) {
            double n = w[j] - t * u[j];
            n2 += n * n;
        }
        double rad = o[6] * o[6] - n2;
        rho[i] = rad >= 0.0 ? t - o[7] * sqrt(rad) : NAN;
    }
}

static inline double fmax_(double a, double b) { return a != a ? b : (b != b ? a : max2(a, b)); }
static inline double fmin_(double a, double b) { return a != a ? b : (b != b ? a : min2(a, b)); }

static void one_line(const double *p, const double *fr, const double *a, const double *e,
                     double len, double feed, const double *mlo, const double *mhi,
                     const double *lam, Py_ssize_t k, Py_ssize_t K, unsigned char *ok,
                     double *obj)
{
    const double c = fr[F_CARRIER];
    double d[3], mid[3], jlo[3], jhi[3], slope[3], l1, l3;
    int good = 1;
    for (int j = 0; j < 3; j++) {
        d[j] = c * (e[j] - a[j]);
        mid[j] = fr[F_ORIGIN + j] + c * (0.5 * (a[j] + e[j]));
    }
    if (mlo == NULL) { /* the motion's own box */
        double blo[3], bhi[3], ilo[9], ihi[9], o9[9];
        unsigned char bok;
        for (int j = 0; j < 3; j++) {
            double lo = min2(a[j], e[j]), hi = max2(a[j], e[j]);
            blo[j] = c > 0 ? fr[F_ORIGIN + j] + lo : fr[F_ORIGIN + j] - hi;
            bhi[j] = c > 0 ? fr[F_ORIGIN + j] + hi : fr[F_ORIGIN + j] - lo;
        }
        /* the legs' margins first: where one is not proven the motion is refused and
         * its bounds are -inf whatever λ and the parallel measure are (the box of a
         * motion that leaves the zone: no singular values, no determinant) */
        double nlo[3][3], nhi[3][3], rlo[3], rhi[3], mlo_b[9], mhi_b[9];
        int legs_ok, finite;
        leg_boxes(p, blo, bhi, nlo, nhi, rlo, rhi, mlo_b, mhi_b, jlo, jhi, &legs_ok, &finite);
        if (!legs_ok) {
            ok[k] = 0;
            for (int r = 0; r < 9; r++)
                obj[r * K + k] = -INFINITY;
            return;
        }
        one_tile(p, blo, bhi, &bok, ilo, ihi, o9, 0, 1);
        slopes(ilo, ihi, d, slope);
        good = bok;
        for (int i = 0; i < 3; i++) {
            double speed = len > 0 ? slope[i] / len * feed : 0.0;
            good &= (1.0 - speed / fr[F_VMAX + i] >= -p[P_EPS]);
            jlo[i] = o9[i];
            jhi[i] = -o9[3 + i];
        }
        l1 = o9[6];
        l3 = o9[7];
        ok[k] = (unsigned char)good;
    } else {
        slopes(mlo, mhi, d, slope);
        for (int i = 0; i < 3; i++) {
            jlo[i] = -INFINITY;
            jhi[i] = INFINITY;
        }
        l1 = lam[k];
        l3 = lam[K + k];
    }
    if (!good) {
        for (int r = 0; r < 9; r++)
            obj[r * K + k] = -INFINITY;
        return;
    }
    double rho[3], least = INFINITY;
    joints_at(p, mid, rho);
    for (int i = 0; i < 3; i++) {
        double lo = fmax_(jlo[i], rho[i] - 0.5 * slope[i]);
        double hi = fmin_(jhi[i], rho[i] + 0.5 * slope[i]);
        obj[i * K + k] = lo;
        obj[(3 + i) * K + k] = -hi;
        double dl = min2(lo - p[P_LIM + 2 * i], p[P_LIM + 2 * i + 1] - hi);
        least = (dl != dl || least != least) ? NAN : min2(least, dl);
    }
    obj[6 * K + k] = l1;
    obj[7 * K + k] = l3;
    obj[8 * K + k] = least;
}

static PyObject *lines(PyObject *self, PyObject *args)
{
    Py_buffer par, fr, st, en, le, fe, ce, blo, bhi, lam, ok, obj;
    (void)self;
    if (!PyArg_ParseTuple(args, "y*y*y*y*y*y*y*y*y*y*w*w*", &par, &fr, &st, &en, &le, &fe,
                          &ce, &blo, &bhi, &lam, &ok, &obj))
        return NULL;
    const Py_ssize_t d = (Py_ssize_t)sizeof(double), q = (Py_ssize_t)sizeof(int64_t);
    Py_ssize_t K = le.len / d, nb = blo.len / (9 * d);
    int tiled = ce.len > 0;
    PyObject *result = NULL;
    if (!(check(&par, P_COUNT, d, "params") || check(&fr, F_COUNT, d, "frame")
          || check(&st, 3 * K, d, "start") || check(&en, 3 * K, d, "end")
          || check(&fe, K, d, "feeds") || check(&ok, K, 1, "ok")
          || check(&obj, 9 * K, d, "obj") || check(&bhi, 9 * nb, d, "blk_hi")
          || (tiled && (check(&ce, K, q, "cell") || check(&lam, 2 * K, d, "lam"))))) {
        const double *p = par.buf, *f = fr.buf, *a = st.buf, *e = en.buf, *len = le.buf;
        const double *fd = fe.buf, *ml = blo.buf, *mh = bhi.buf, *lm = lam.buf;
        const int64_t *cell = ce.buf;
        unsigned char *o = ok.buf;
        double *ob = obj.buf;
        int bad = 0;
        for (Py_ssize_t k = 0; tiled && k < K; k++)
            bad |= cell[k] < 0 || cell[k] >= nb;
        if (bad)
            PyErr_SetString(PyExc_IndexError, "a motion's block is outside the grid");
        else {
            Py_BEGIN_ALLOW_THREADS
            for (Py_ssize_t k = 0; k < K; k++) {
                const double *mlo = tiled ? ml + 9 * cell[k] : NULL;
                const double *mhi = tiled ? mh + 9 * cell[k] : NULL;
                one_line(p, f, a + 3 * k, e + 3 * k, len[k], fd[k], mlo, mhi, lm, k, K, o,
                         ob);
            }
            Py_END_ALLOW_THREADS
            result = Py_None;
            Py_INCREF(result);
        }
    }
    PyBuffer_Release(&par); PyBuffer_Release(&fr); PyBuffer_Release(&st);
    PyBuffer_Release(&en); PyBuffer_Release(&le); PyBuffer_Release(&fe);
    PyBuffer_Release(&ce); PyBuffer_Release(&blo); PyBuffer_Release(&bhi);
    PyBuffer_Release(&lam); PyBuffer_Release(&ok); PyBuffer_Release(&obj);
    return result;
}

/* One piece [s0, s1] of a line w + s v (base frame, mm): the box of its ends
 * (min/max per axis), enclosed as tiles' are, and the lambda row's margin's lower bound
 * over it, lambda_1/lambda_min - 1 (least) or 1 - lambda_3/lambda_max, as
 * spatial_search._lambda_lines read it of tiles' obj before: NaN -> -inf, +-inf -> the
 * largest finite double of that sign (numpy's nan_to_num). */
static double lambda_piece(const double *p, const double *w, const double *v, double s0,
                           double s1, int least)
{
    double blo[3], bhi[3];
    for (int j = 0; j < 3; j++) {
        double a = w[j] + s0 * v[j], b = w[j] + s1 * v[j];
        blo[j] = a < b ? a : b;
        bhi[j] = a > b ? a : b;
    }
    double jlo[3], jhi[3], nlo[3][3], nhi[3][3], rlo[3], rhi[3];
    double m_lo[9], m_hi[9], l1lo, l3hi;
    int good, finite;
    leg_boxes(p, blo, bhi, nlo, nhi, rlo, rhi, m_lo, m_hi, jlo, jhi, &good, &finite);
    weyl_lambdas(m_lo, m_hi, finite, &l1lo, &l3hi);
    double g = least ? l1lo / p[P_LAM_MIN] - 1.0 : 1.0 + (-l3hi) / p[P_LAM_MAX];
    if (g != g)
        return -INFINITY;
    if (isinf(g))
        return g > 0 ? DBL_MAX : -DBL_MAX;
    return g;
}

static PyObject *lambda_lines(PyObject *self, PyObject *args)
{
    Py_buffer par, wb, vb, lb, jb, ab, bb, gb;
    (void)self;
    if (!PyArg_ParseTuple(args, "y*y*y*y*y*y*y*w*", &par, &wb, &vb, &lb, &jb, &ab, &bb, &gb))
        return NULL;
    const Py_ssize_t d = (Py_ssize_t)sizeof(double), q = (Py_ssize_t)sizeof(int64_t);
    Py_ssize_t n = lb.len, K = gb.len / d;
    PyObject *result = NULL;
    if (!(check(&par, P_COUNT, d, "params") || check(&wb, 3 * n, d, "w")
          || check(&vb, 3 * n, d, "v") || check(&jb, K, q, "line")
          || check(&ab, K, d, "s0") || check(&bb, K, d, "s1") || check(&gb, K, d, "out"))) {
        const double *p = par.buf, *w = wb.buf, *v = vb.buf, *s0 = ab.buf, *s1 = bb.buf;
        const unsigned char *least = lb.buf;
        const int64_t *line = jb.buf;
        double *g = gb.buf;
        Py_ssize_t bad = -1;
        for (Py_ssize_t k = 0; k < K && bad < 0; k++)
            if (line[k] < 0 || line[k] >= n)
                bad = k;
        if (bad >= 0) {
            PyErr_Format(PyExc_IndexError, "line[%zd] out of range", bad);
        } else {
            Py_BEGIN_ALLOW_THREADS
            for (Py_ssize_t k = 0; k < K; k++) {
                const Py_ssize_t j = (Py_ssize_t)line[k];
                g[k] = lambda_piece(p, w + 3 * j, v + 3 * j, s0[k], s1[k], least[j]);
            }
            Py_END_ALLOW_THREADS
            result = Py_None;
            Py_INCREF(result);
        }
    }
    PyBuffer_Release(&par); PyBuffer_Release(&wb); PyBuffer_Release(&vb);
    PyBuffer_Release(&lb); PyBuffer_Release(&jb); PyBuffer_Release(&ab);
    PyBuffer_Release(&bb); PyBuffer_Release(&gb);
    return result;
}

static PyMethodDef methods[] = {
    {"tiles", tiles, METH_VARARGS,
     "The Orthoglide's certified enclosures over boxes (see the module source)."},
    {"lookup", lookup, METH_VARARGS,
     "Straight motions accepted by a grid of proven tiles (see the module source)."},
    {"lines", lines, METH_VARARGS,
     "Straight motions decided by their own boxes, and their summary's bounds."},
    {"lambda_lines", lambda_lines, METH_VARARGS,
     "The lambda rows' lower bounds over pieces of lines (see the module source)."},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {PyModuleDef_HEAD_INIT, "_spatial", NULL, -1, methods};

PyMODINIT_FUNC PyInit__spatial(void) { return PyModule_Create(&module); }
