/* The G64 chain's per-junction and sequential passes in C (pkmcheck.planner.chain):
 * optional; without a C compiler at install time the numpy functions they follow
 * operation by operation (planner/blend.py line_blends, planner/lookahead.py
 * final_speeds and trapezoid_times, chain.BlendedChain.timeline) give the same bits
 * (libm's sqrt, sin and cos are numpy's own on float64; the junctions' acos and tan
 * are not on AVX-512 machines, where numpy takes SVML's: numpy computes theta and
 * tan(theta) for the kernel, blend.half_angles; no fused multiply-adds). Semantics of LinuxCNC 2.9's tp.c, blendmath.c and tc.c, as those
 * numpy functions document them; our own code. Every minimum and maximum propagates NaN
 * as numpy's do. The GIL is released during the loops.
 *
 * line_blends(start, end, requested, maxvel, acceleration, tolerance, blending,
 *             axis_vmax, axis_amax, params, tan_theta,
 *             kind, theta (in: numpy's half angles, kept), radius, trim, arc_length,
 *             speed, target, a_max, kink_speed, kink_reduce) -> None
 *   start, end            float64 (N, 3), machine mm
 *   requested, maxvel, acceleration, tolerance
 *                         float64 (N,)
 *   blending              bool (N - 1,)
 *   axis_vmax, axis_amax  float64 (3,)
 *   params                float64 (LB_COUNT,): see LB_*
 *   tan_theta             float64 (N - 1,): numpy's tan of theta
 *   kind                  int64 (N - 1,), out; the other outputs float64 (N - 1,)
 *
 * blend_arcs(k, general, base, lin, corner, u_in, u_out, radius, theta, trim,
 *            arc_length, centre, e_a, e_b, r0, sweep, length) -> None
 *   the blend arcs of junctions k (int64 (K,)) as arc curves (chain._blend_arcs), their
 *   rows (K, 3) and (K,) written out; corner and the unit tangents in and out (K, 3) are
 *   read where general (bool (K,)) is set, elsewhere they are the straight curves'
 *   (base + lin, lin's direction: Curves.points and .derivatives of a line)
 *
 * segments(kind, trim, arc_length, speed, target, a_max, kink_speed, curve_length,
 *          line_acc, line_vmax, requested, params, line_at, curve, owner, offset, length,
 *          acc, vmax, seg_target, tangent, kink) -> None
 *   chain._segments: the junctions (N - 1,), the motions (N,), params (SG_COUNT,) in;
 *   line_at int64 (N,), curve and owner int64 (M,), tangent bool (M,) and the others
 *   float64 (M,) out, M = N + the blend arcs
 *
 * straight_limits(d, chord, limit, out) -> None
 *   limits._straight: chord / max_i(|d_i| / limit_i) of each row of d (N, 3), 0 where
 *   nothing moves; chord and out float64 (N,), limit (3,)
 *
 * final_speeds(length, acceleration, maxvel, target, tangent, kink_speed, reached,
 *              depth, overshoot_rtol) -> None
 *   the look-ahead's final speeds as the runtime reaches them, float64 (M,) out;
 *   overshoot_rtol is lookahead.OVERSHOOT_RTOL
 *
 * segment_times(length, acceleration, target, reached, gap, v_start, duration, peak,
 *               start) -> None
 *   each segment's trapezoid and start time (the gaps' and durations' running sums)
 *
 * pieces(curve, owner, offset, length, acceleration, peak, v_start, v_end, duration,
 *        start, p_curve, p_motion, d0, d1, t0, p_duration, v0, a, instant) -> None
 *   the timeline's three pieces per segment, rows 3k .. 3k + 2; a ramp of at most
 *   instant (timeline.INSTANT_S, s) carries no acceleration
 */
#include "../_buffer.h"
#include <math.h>
#include <stdint.h>
#include <stdlib.h>

enum {
    LB_PERIOD, LB_FEED_SCALE, LB_KINK, LB_SHARP2, LB_ANGLE_EPSILON, LB_MIN_ARC_LENGTH,
    LB_TOLERANCE_RATIO, LB_DIST_FRACTION, LB_ACC_RATIO_NORMAL, LB_COS_TOLERANCE_LIMIT,
    LB_HALF_PI, LB_PHI_CAP, LB_COUNT
};

enum { SG_ACC_RATIO_TANGENTIAL, SG_GAP_S, SG_MIN_SEGMENT_S, SG_COUNT };

enum { STOP = 0, TANGENT = 1, ARC = 2, PARABOLIC = 3 };

/* numpy's minimum and maximum: NaN wins */
static inline double nmin(double a, double b) { return (a < b || a != a) ? a : b; }
static inline double nmax(double a, double b) { return (a > b || a != a) ? a : b; }

/* np.nan_to_num */
static inline double finite_or(double x)
{
    if (x != x)
        return 0.0;
    if (x == INFINITY)
        return 1.7976931348623157e308;
    if (x == -INFINITY)
        return -1.7976931348623157e308;
    return x;
}

/* _rows.row_dot's order: ((a0 b0 + 0) + a1 b1) + a2 b2 */
static inline double dot3(const double *a, const double *b)
{
    double s = a[0] * b[0];
    s += 0.0;
    s += a[1] * b[1];
    s += a[2] * b[2];
    return s;
}

static inline double min3(const double *x) { return nmin(nmin(x[0], x[1]), x[2]); }
static inline double max3(const double *x) { return nmax(nmax(x[0], x[1]), x[2]); }

/* the unit direction of a move and its length (blend.line_blends's u and length) */
static inline double direction(const double *s, const double *e, double *u)
{
    double d[3] = {e[0] - s[0], e[1] - s[1], e[2] - s[2]};
    double len = sqrt(dot3(d, d));
    for (int c = 0; c < 3; c++)
        u[c] = len > 0 ? d[c] / len : 0.0;
    return len;
}

/* lookahead.parabolic_speeds's v_net with finalized2 false (sin_t, cos_t: of theta) */
static double parabolic_net(double len1, double len2, double target1, double target2,
                            double acc1, double acc2, double sin_t, double cos_t,
                            double tolerance, double cos_limit)
{
    double reach1 = nmin(sqrt(acc1 * len1), target1);
    double reach2 = nmin(sqrt(acc2 * (len2 / 2.0)), target2);
    double t_reach = nmin(len1 / reach1, len2 / reach2);
    double t_blend = nmin(t_reach, nmax(reach1 / acc1, reach2 / acc2));
    double v1 = nmin(reach1, t_blend * acc1);
    double v2 = nmin(reach2, t_blend * acc2);
    double tol_v = 2.0 * sqrt(acc1 * tolerance / cos_t);
    if (tolerance > 0 && cos_t > cos_limit) {
        v1 = nmin(v1, tol_v);
        v2 = nmin(v2, tol_v);
    }
    v1 = finite_or(v1);
    v2 = finite_or(v2);
    return sin_t * (v1 + v2) / 2.0;
}

typedef struct {
    const double *start, *end, *req, *maxv, *acc, *tol;
    const uint8_t *blending;
    const double *vmax_ax, *amax_ax, *p, *tan_theta;
    int64_t *kind;
    double *theta, *radius, *trim, *arc_length, *speed, *target, *a_max, *kink_speed,
        *kink_reduce;
} Junctions;

/* junction j, between moves j and j + 1 (u1, len1 the first's, u2, len2 the second's) */
static void junction(const Junctions *J, Py_ssize_t j, const double *u1, double len1,
                     const double *u2, double len2)
{
    const double *p = J->p;
    const double fs = p[LB_FEED_SCALE], kink = p[LB_KINK];
    double req1 = J->req[j], req2 = J->req[j + 1], max1 = J->maxv[j], max2 = J->maxv[j + 1];
    double acc1 = J->acc[j], acc2 = J->acc[j + 1];
    double tol1 = J->tol[j], tol2 = J->tol[j + 1];
    int moving = (len1 > 0) & (len2 > 0);
    double s[3] = {u1[0] + u2[0], u1[1] + u2[1], u1[2] + u2[2]};
    int sharp = dot3(s, s) < p[LB_SHARP2];
    /* tpSetupTangent */
    double v_tan = nmin(nmin(req1 * fs, max1), nmin(req2 * fs, max2));
    double a_inst = v_tan / p[LB_PERIOD] + acc2;
    double ratio[3];
    for (int c = 0; c < 3; c++)
        ratio[c] = fabs(a_inst * (u2[c] - u1[c])) / J->amax_ax[c];
    double acc_scale = max3(ratio);
    int tangent = acc_scale < kink;
    double kink_speed = tangent ? v_tan : v_tan * kink / acc_scale;
    double kink_reduce = tangent ? acc_scale : kink;
    /* the blend arc: theta and tan(theta) are numpy's (blend.half_angles), given in:
     * numpy's arccos and tan are SVML's on AVX-512 machines, an ulp or so from libm's,
     * and the same bits either way is what the tests hold the two paths to */
    double theta = J->theta[j];
    double cross[3], normal[3];
    for (int i = 0; i < 3; i++) {
        int a = (i + 1) % 3, b = (i + 2) % 3;
        cross[i] = u1[a] * u2[b] - u1[b] * u2[a];
    }
    double cn = sqrt(dot3(cross, cross));
    for (int c = 0; c < 3; c++)
        normal[c] = cn > 0 ? cross[c] / cn : (c == 2 ? 1.0 : 0.0);
    /* blend._inscribed_scale, then calculateInscribedDiameter on both bounds */
    double n2[3], scale[3], on_a[3], on_v[3];
    for (int c = 0; c < 3; c++)
        n2[c] = normal[c] * normal[c];
    double total = n2[0] + 0.0 + n2[1] + n2[2];
    for (int c = 0; c < 3; c++) {
        double diag = nmax(fabs(1.0 - n2[c]), 1e-12);
        scale[c] = sqrt(diag * diag + n2[c] * (total - n2[c]));
        on_a[c] = J->amax_ax[c] / scale[c];
        on_v[c] = J->vmax_ax[c] / scale[c];
    }
    double a_max = min3(on_a);
    int64_t kind = STOP;
    double r_plan = 0.0, d_plan = 0.0, s_arc = 0.0, v_plan = 0.0, v_req = 0.0;
    if (J->blending[j] && moving && !sharp)
        kind = TANGENT;
    if (kind == TANGENT && !tangent) {
        /* only a candidate past the tangent check needs its arc and its parabolic blend
         * (the numpy function computes them everywhere and keeps them here alone); each
         * of sin, cos and tan of theta taken once, the same bits as numpy's twice */
        double sin_t = sin(theta), cos_t = cos(theta), tan_t = J->tan_theta[j];
        int fits = (p[LB_HALF_PI] - theta >= p[LB_ANGLE_EPSILON])
                   & (theta >= p[LB_ANGLE_EPSILON]);
        double v_planar = min3(on_v);
        double a_n = a_max * p[LB_ACC_RATIO_NORMAL];
        double ratio_t = p[LB_TOLERANCE_RATIO];
        double t1 = tol1 > 0 ? tol1 : len1 * ratio_t;
        double t2 = tol2 > 0 ? tol2 : len2 * ratio_t;
        double tol = nmin(nmin(t1, t2), nmin(len1 * ratio_t, len2 * ratio_t));
        v_req = nmax(nmin(req1, max1), nmin(req2, max2));
        double v_goal = nmax(nmin(req1 * fs, max1), nmin(req2 * fs, max2));
        double phi = M_PI - 2.0 * theta;
        double cos_eff = cos(nmin(phi, p[LB_PHI_CAP]));
        double v_max1 = nmin(max1, max2 / cos_eff);
        double v_max2 = nmin(max2, max1 / cos_eff);
        double base[3];
        for (int c = 0; c < 3; c++)
            base[c] = v_max2 * u2[c] - v_max1 * u1[c];
        double base_len = sqrt(dot3(base, base));
        double v_alt = base_len > 0 ? v_max1 * v_max2 * sin(phi) / base_len : 0.0;
        v_goal = nmin(v_goal, nmax(v_alt, v_planar));
        double d_tol = cos_t * tol / (1.0 - sin_t);
        double frac = p[LB_DIST_FRACTION];
        double d_geom = nmin(nmin(len1 * frac, len2 * frac), d_tol);
        double r_geom = tan_t * d_geom;
        v_plan = nmin(sqrt(a_n * r_geom), v_goal);
        double a_par = 0.5 * a_max;
        double t_blend = nmin(sqrt(2.0 * a_par * d_geom), v_plan) / a_par;
        double r_blend = nmin(t_blend * v_plan / phi, r_geom);
        r_plan = nmax(v_plan * v_plan / a_n, r_blend);
        d_plan = r_plan / tan_t;
        s_arc = r_plan * phi;
        int arc_ok = fits & (r_plan >= 1e-12) & (s_arc >= p[LB_MIN_ARC_LENGTH]);
        /* tpChooseBestBlend: np.argmax of (parabolic, tangent, arc), the first of equals
         * (or the first NaN) wins */
        double perf[3] = {
            parabolic_net(len1, len2, nmin(req1 * fs, max1), nmin(req2 * fs, max2),
                          0.5 * acc1, 0.5 * acc2, sin_t, cos_t, tol1,
                          p[LB_COS_TOLERANCE_LIMIT]) / 2.0,
            kink_speed, arc_ok ? v_plan : 0.0};
        int best = 0;
        if (perf[0] == perf[0]) {
            for (int c = 1; c < 3; c++) {
                if (perf[c] != perf[c]) {
                    best = c;
                    break;
                }
                if (perf[c] > perf[best])
                    best = c;
            }
        }
        kind = best == 0 ? PARABOLIC : (best == 1 ? TANGENT : ARC);
    }
    int arc = kind == ARC;
    J->kind[j] = kind;
    J->theta[j] = theta;
    J->radius[j] = arc ? r_plan : 0.0;
    J->trim[j] = arc ? d_plan : 0.0;
    J->arc_length[j] = arc ? s_arc : 0.0;
    J->speed[j] = arc ? v_plan : 0.0;
    J->target[j] = arc ? nmin(v_req, v_plan) : 0.0;
    J->a_max[j] = a_max;
    J->kink_speed[j] = kind == TANGENT ? kink_speed : INFINITY;
    J->kink_reduce[j] = kind == TANGENT ? kink_reduce : 0.0;
}

static PyObject *line_blends(PyObject *self, PyObject *args)
{
    enum { IN = 11, OUT = 10 };
    Py_buffer b[IN + OUT];
    (void)self;
    if (buffers(args, IN, OUT, b))
        return NULL;
    const Py_ssize_t d = (Py_ssize_t)sizeof(double);
    Py_ssize_t n = b[2].len / d, nj = n > 0 ? n - 1 : 0;
    int bad = check(&b[0], 3 * n, d, "start") || check(&b[1], 3 * n, d, "end");
    for (int r = 3; r < 6 && !bad; r++)
        bad = check(&b[r], n, d, "limits");
    bad = bad || check(&b[6], nj, 1, "blending") || check(&b[7], 3, d, "axis_vmax")
          || check(&b[8], 3, d, "axis_amax") || check(&b[9], LB_COUNT, d, "params")
          || check(&b[10], nj, d, "tan_theta")
          || check(&b[11], nj, (Py_ssize_t)sizeof(int64_t), "kind");
    for (int r = 12; r < IN + OUT && !bad; r++)
        bad = check(&b[r], nj, d, "junctions");
    if (!bad) {
        /* b[12], theta, is read (numpy's half angles) and written back unchanged */
        Junctions J = {b[0].buf, b[1].buf, b[2].buf, b[3].buf, b[4].buf, b[5].buf,
                       b[6].buf, b[7].buf, b[8].buf, b[9].buf, b[10].buf, b[11].buf,
                       b[12].buf, b[13].buf, b[14].buf, b[15].buf, b[16].buf, b[17].buf,
                       b[18].buf, b[19].buf, b[20].buf};
        Py_BEGIN_ALLOW_THREADS
        double u[2][3];
        double len[2];
        if (n > 0)
            len[0] = direction(J.start, J.end, u[0]);
        for (Py_ssize_t j = 0; j < nj; j++) {
            int cur = (int)(j & 1), nxt = cur ^ 1;
            len[nxt] = direction(J.start + 3 * (j + 1), J.end + 3 * (j + 1), u[nxt]);
            junction(&J, j, u[cur], len[cur], u[nxt], len[nxt]);
        }
        Py_END_ALLOW_THREADS
    }
    return released(b, IN + OUT, bad);
}

/* chain._unit of one row */
static inline void unit3(const double *x, double *u)
{
    double n = sqrt(dot3(x, x));
    for (int c = 0; c < 3; c++)
        u[c] = n > 0 ? x[c] / n : 0.0;
}

/* chain._blend_arcs: centre on the bisector at R / sin theta from the corner, from the
 * tangent point on the first line, sweeping pi - 2 theta */
static PyObject *blend_arcs(PyObject *self, PyObject *args)
{
    enum { COUNT = 17 };
    Py_buffer b[COUNT];
    (void)self;
    if (buffers(args, 11, 6, b))
        return NULL;
    const Py_ssize_t d = (Py_ssize_t)sizeof(double), q = (Py_ssize_t)sizeof(int64_t);
    Py_ssize_t k = b[0].len / q, n = b[2].len / (3 * d), nj = b[7].len / d;
    int bad = check(&b[1], k, 1, "general") || check(&b[3], 3 * n, d, "lin");
    for (int r = 4; r < 7 && !bad; r++)
        bad = check(&b[r], 3 * k, d, "tangents");
    for (int r = 8; r < 11 && !bad; r++)
        bad = check(&b[r], nj, d, "junctions");
    for (int r = 11; r < 14 && !bad; r++)
        bad = check(&b[r], 3 * k, d, "rows");
    for (int r = 14; r < COUNT && !bad; r++)
        bad = check(&b[r], k, d, "rows");
    const int64_t *ks = b[0].buf;
    for (Py_ssize_t i = 0; i < k && !bad; i++) {
        if (ks[i] < 0 || ks[i] >= nj || ks[i] + 1 >= n) {
            PyErr_SetString(PyExc_IndexError, "a junction out of range");
            bad = 1;
        }
    }
    if (!bad) {
        const uint8_t *general = b[1].buf;
        const double *base = b[2].buf, *lin = b[3].buf, *corner_in = b[4].buf;
        const double *u1_in = b[5].buf, *u2_in = b[6].buf, *radius = b[7].buf;
        const double *theta = b[8].buf, *trim = b[9].buf, *arc_length = b[10].buf;
        double *centre = b[11].buf, *e_a = b[12].buf, *e_b = b[13].buf, *r0 = b[14].buf;
        double *sweep = b[15].buf, *length = b[16].buf;
        Py_BEGIN_ALLOW_THREADS
        for (Py_ssize_t i = 0; i < k; i++) {
            Py_ssize_t j = (Py_ssize_t)ks[i];
            double corner[3], u1[3], u2[3], gap[3], bis[3], toward[3];
            if (general[i]) {
                for (int c = 0; c < 3; c++) {
                    corner[c] = corner_in[3 * i + c];
                    u1[c] = u1_in[3 * i + c];
                    u2[c] = u2_in[3 * i + c];
                }
            } else {
                for (int c = 0; c < 3; c++)
                    corner[c] = base[3 * j + c] + lin[3 * j + c];
                unit3(lin + 3 * j, u1);
                unit3(lin + 3 * (j + 1), u2);
            }
            for (int c = 0; c < 3; c++)
                gap[c] = u2[c] - u1[c];
            unit3(gap, bis);
            double r = radius[j], along = r / sin(theta[j]);
            double *o = centre + 3 * i;
            for (int c = 0; c < 3; c++) {
                o[c] = corner[c] + bis[c] * along;
                toward[c] = corner[c] - u1[c] * trim[j] - o[c];
                e_b[3 * i + c] = u1[c];
            }
            unit3(toward, e_a + 3 * i);
            r0[i] = r;
            sweep[i] = M_PI - 2.0 * theta[j];
            length[i] = arc_length[j];
        }
        Py_END_ALLOW_THREADS
    }
    return released(b, COUNT, bad);
}

/* chain._segments: each motion's trimmed line, then its blend arc if its junction has
 * one; a line left shorter than the gap's time at the arc's speed taken into the arc
 * (blendCheckConsume) */
static PyObject *segments(PyObject *self, PyObject *args)
{
    enum { IN = 12, OUT = 10 };
    Py_buffer b[IN + OUT];
    (void)self;
    if (buffers(args, 12, 10, b))
        return NULL;
    const Py_ssize_t d = (Py_ssize_t)sizeof(double), q = (Py_ssize_t)sizeof(int64_t);
    Py_ssize_t n = b[7].len / d, nj = n > 0 ? n - 1 : 0, m = b[13].len / q;
    int bad = check(&b[0], nj, q, "kind");
    for (int r = 1; r < 7 && !bad; r++)
        bad = check(&b[r], nj, d, "junctions");
    for (int r = 8; r < 11 && !bad; r++)
        bad = check(&b[r], n, d, "motions");
    bad = bad || check(&b[11], SG_COUNT, d, "params") || check(&b[12], n, q, "line_at")
          || check(&b[14], m, q, "owner") || check(&b[20], m, 1, "tangent");
    for (int r = 15; r < IN + OUT && !bad; r++)
        bad = r != 20 && check(&b[r], m, d, "segments");
    const int64_t *kind = b[0].buf;
    Py_ssize_t arcs = 0;
    for (Py_ssize_t j = 0; j < nj && !bad; j++)
        arcs += kind[j] == ARC;
    if (!bad && m != n + arcs) {
        PyErr_SetString(PyExc_ValueError, "segments: M is not N plus the blend arcs");
        bad = 1;
    }
    if (!bad) {
        const double *trim = b[1].buf, *arc_length = b[2].buf, *speed = b[3].buf;
        const double *arc_target = b[4].buf, *a_max = b[5].buf, *kink_speed = b[6].buf;
        const double *curve_length = b[7].buf, *line_acc = b[8].buf;
        const double *line_vmax = b[9].buf, *requested = b[10].buf, *p = b[11].buf;
        int64_t *line_at = b[12].buf, *curve = b[13].buf, *owner = b[14].buf;
        double *offset = b[15].buf, *length = b[16].buf, *acc = b[17].buf;
        double *vmax = b[18].buf, *target = b[19].buf, *kink = b[21].buf;
        uint8_t *tangent = b[20].buf;
        const double ratio = p[SG_ACC_RATIO_TANGENTIAL], gap_s = p[SG_GAP_S];
        const double min_s = p[SG_MIN_SEGMENT_S];
        Py_BEGIN_ALLOW_THREADS
        Py_ssize_t at = 0, arc_row = n;
        for (Py_ssize_t i = 0; i < n; i++) {
            /* the junctions' trims (zero where there is no arc) */
            double trim_in = i > 0 ? trim[i - 1] : 0.0, trim_out = i < nj ? trim[i] : 0.0;
            double len = nmax(curve_length[i] - trim_in - trim_out, 0.0);
            line_at[i] = at;
            curve[at] = i;
            owner[at] = i;
            offset[at] = nmin(trim_in, curve_length[i]);
            length[at] = len;
            acc[at] = line_acc[i];
            vmax[at] = nmin(line_vmax[i], len / min_s);
            target[at] = nmin(requested[i], vmax[at]);
            tangent[at] = i < nj && (kind[i] == TANGENT || kind[i] == ARC);
            kink[at] = i < nj ? kink_speed[i] : INFINITY;
            at++;
            if (i < nj && kind[i] == ARC) {
                double s_arc = arc_length[i];
                curve[at] = arc_row++;
                owner[at] = i;
                offset[at] = 0.0;
                length[at] = s_arc;
                acc[at] = a_max[i] * ratio;
                vmax[at] = nmin(speed[i], s_arc / min_s);
                target[at] = nmin(arc_target[i], vmax[at]);
                tangent[at] = 1;
                kink[at] = INFINITY;
                if (len / speed[i] < gap_s) {
                    /* the line before, taken into the arc */
                    vmax[at - 1] = speed[i];
                    acc[at - 1] = acc[at];
                    target[at - 1] = target[at];
                }
                at++;
            }
        }
        Py_END_ALLOW_THREADS
    }
    return released(b, IN + OUT, bad);
}

/* limits._straight, row by row */
static PyObject *straight_limits(PyObject *self, PyObject *args)
{
    Py_buffer b[4];
    (void)self;
    if (buffers(args, 3, 1, b))
        return NULL;
    const Py_ssize_t d = (Py_ssize_t)sizeof(double);
    Py_ssize_t n = b[1].len / d;
    int bad = check(&b[0], 3 * n, d, "d") || check(&b[2], 3, d, "limit")
              || check(&b[3], n, d, "out");
    if (!bad) {
        const double *dd = b[0].buf, *chord = b[1].buf, *limit = b[2].buf;
        double *out = b[3].buf;
        Py_BEGIN_ALLOW_THREADS
        for (Py_ssize_t i = 0; i < n; i++) {
            double ratio[3];
            for (int c = 0; c < 3; c++)
                ratio[c] = fabs(dd[3 * i + c]) / limit[c];
            double t = max3(ratio);
            out[i] = t > 0 ? chord[i] / t : 0.0;
        }
        Py_END_ALLOW_THREADS
    }
    return released(b, 4, bad);
}

/* lookahead.final_speeds's cap_i: the speed a tangent end carries at most, squared */
static inline double end_cap(Py_ssize_t i, Py_ssize_t m, const double *maxv,
                             const uint8_t *tangent, const double *kink)
{
    if (!(tangent[i] && i < m - 1))
        return 0.0;
    double c = nmin(nmin(maxv[i], maxv[i + 1]), kink[i]);
    return c * c;
}

/* lookahead.final_speeds's reached (see there): the minima of key_i = cap_i + W_{i+1}
 * over the windows [i, i + reach], walking back with a queue of the window's rising
 * minima (each key in and out once; a minimum is one of the keys, the bits of the
 * numpy function's minima in blocks; a NaN in the window wins, as there), the stop at
 * the window's edge, then the forward pass's running minimum. W's running sum is
 * taken in the numpy function's order (np.cumsum's, left to right). */
static int final_speeds_into(Py_ssize_t m, const double *len, const double *acc,
                             const double *maxv, const double *target,
                             const uint8_t *tangent, const double *kink, Py_ssize_t reach,
                             double overshoot_rtol, double *reached)
{
    Py_ssize_t ring = reach + 2;
    double *big_w = malloc((size_t)(m + 1) * sizeof(double));
    double *queue_key = malloc((size_t)ring * sizeof(double));
    Py_ssize_t *queue_at = malloc((size_t)ring * sizeof(Py_ssize_t));
    if (!big_w || !queue_key || !queue_at) {
        free(big_w); free(queue_key); free(queue_at);
        return -1;
    }
    big_w[0] = 0.0;
    for (Py_ssize_t i = 0; i < m; i++)
        big_w[i + 1] = big_w[i] + 2.0 * acc[i] * len[i];
    /* the queue: positions head .. tail - 1 (mod ring), the oldest (largest index,
     * smallest key) at head; reached[i] holds the window's minimum until the forward
     * pass */
    Py_ssize_t head = 0, tail = 0, last_nan = -1;
    for (Py_ssize_t i = m - 1; i >= 0; i--) {
        double key = end_cap(i, m, maxv, tangent, kink) + big_w[i + 1];
        /* out of the window first, so that at most reach + 1 keys are queued */
        while (tail != head && queue_at[head] > i + reach)
            head = (head + 1) % ring;
        if (key != key) {
            last_nan = i; /* the nearest NaN: in the window while i + reach reaches it */
        } else {
            while (tail != head && queue_key[(tail - 1 + ring) % ring] >= key)
                tail = (tail - 1 + ring) % ring;
            queue_key[tail] = key;
            queue_at[tail] = i;
            tail = (tail + 1) % ring;
        }
        double best = tail != head ? queue_key[head] : INFINITY;
        if (last_nan >= 0 && last_nan <= i + reach)
            best = NAN;
        reached[i] = best;
    }
    double floor_ = 0.0;
    /* lookahead._carry_overshoots, inline: in_run while the recurrence runs (from an
     * overshoot until it meets the forward pass's speeds again) */
    int in_run = 0;
    for (Py_ssize_t i = 0; i < m; i++) {
        int tan = tangent[i] && i < m - 1;
        Py_ssize_t edge = i + reach + 1;
        double stop = edge < m ? big_w[edge] + 0.5 * (2.0 * acc[edge] * len[edge]) : INFINITY;
        double best = nmin(reached[i], stop);
        double planned = sqrt(nmax(best - big_w[i + 1], 0.0));
        planned = tan ? nmin(planned, sqrt(end_cap(i, m, maxv, tangent, kink))) : 0.0;
        double nxt_target = i < m - 1 ? target[i + 1] : 0.0;
        double fin = nmin(nmin(planned, target[i]), nxt_target);
        double gain = fin * fin - big_w[i + 1];
        floor_ = i == 0 ? gain : nmin(floor_, gain);
        double r = sqrt(nmax(big_w[i + 1] + nmin(0.0, floor_), 0.0));
        r = nmin(r, fin);
        double prev = i > 0 ? reached[i - 1] : 0.0, e2 = prev * prev;
        double w = 2.0 * acc[i] * len[i], low = e2 - w;
        if (!in_run) {
            if (tan && low > r * r + overshoot_rtol * e2) {
                r = sqrt(low);
                in_run = 1;
            }
        } else {
            double cand = nmin(fin * fin, e2 + w);
            double v = sqrt(tan && low > cand + overshoot_rtol * e2 ? low : cand);
            if (v <= r)
                in_run = 0;
            else
                r = v;
        }
        reached[i] = r;
    }
    free(big_w); free(queue_key); free(queue_at);
    return 0;
}

static PyObject *final_speeds(PyObject *self, PyObject *args)
{
    Py_buffer b[7];
    (void)self;
    if (PyTuple_Check(args) && PyTuple_GET_SIZE(args) != 9) {
        PyErr_SetString(PyExc_TypeError,
                        "final_speeds: expected 7 buffers, the depth and the overshoot rtol");
        return NULL;
    }
    if (buffers(args, 6, 1, b))
        return NULL;
    Py_ssize_t depth = PyLong_AsSsize_t(PyTuple_GET_ITEM(args, 7));
    double rtol = PyFloat_AsDouble(PyTuple_GET_ITEM(args, 8));
    const Py_ssize_t d = (Py_ssize_t)sizeof(double);
    Py_ssize_t m = b[0].len / d;
    int bad = (depth == -1 && PyErr_Occurred()) || (rtol == -1.0 && PyErr_Occurred())
              || check(&b[4], m, 1, "tangent");
    for (int r = 1; r < 7 && !bad; r++)
        bad = r != 4 && check(&b[r], m, d, "segments");
    if (!bad) {
        Py_ssize_t reach = depth > 1 ? depth : 1;
        Py_BEGIN_ALLOW_THREADS
        bad = final_speeds_into(m, b[0].buf, b[1].buf, b[2].buf, b[3].buf, b[4].buf,
                                b[5].buf, reach, rtol, b[6].buf);
        Py_END_ALLOW_THREADS
        if (bad)
            PyErr_NoMemory();
    }
    return released(b, 7, bad);
}

/* lookahead.trapezoid_times on v_start = (0, reached[:-1]), and the start times: the
 * gaps' running sum plus the durations' before */
static PyObject *segment_times(PyObject *self, PyObject *args)
{
    Py_buffer b[9];
    (void)self;
    if (buffers(args, 5, 4, b))
        return NULL;
    const Py_ssize_t d = (Py_ssize_t)sizeof(double);
    Py_ssize_t m = b[0].len / d;
    int bad = 0;
    for (int r = 1; r < 9 && !bad; r++)
        bad = check(&b[r], m, d, "segments");
    if (!bad) {
        const double *len = b[0].buf, *acc = b[1].buf, *target = b[2].buf;
        const double *reached = b[3].buf, *gap = b[4].buf;
        double *v_start = b[5].buf, *duration = b[6].buf, *peak_out = b[7].buf;
        double *start = b[8].buf;
        Py_BEGIN_ALLOW_THREADS
        double gaps = 0.0, before = 0.0;
        for (Py_ssize_t i = 0; i < m; i++) {
            double v0 = i > 0 ? reached[i - 1] : 0.0, v1 = reached[i];
            double a = acc[i], l = len[i];
            double peak = nmin(target[i], sqrt(a * l + 0.5 * (v0 * v0 + v1 * v1)));
            peak = nmax(peak, nmax(nmin(v0, target[i]), v1));
            double up = fabs(peak - v0) / a, down = (peak - v1) / a;
            double ramps = (v0 <= peak ? 2.0 * (peak * peak) - v0 * v0 - v1 * v1
                                       : v0 * v0 - v1 * v1) / (2.0 * a);
            double cruise = peak > 0 ? nmax(l - ramps, 0.0) / peak : 0.0;
            double time = l > 0 ? up + down + cruise : 0.0;
            v_start[i] = v0;
            duration[i] = finite_or(time);
            peak_out[i] = peak;
            gaps += gap[i];
            start[i] = gaps + before;
            before += duration[i];
        }
        Py_END_ALLOW_THREADS
    }
    return released(b, 9, bad);
}

/* BlendedChain.timeline's pieces: up to the peak, the cruise, down to the exit speed */
static PyObject *pieces(PyObject *self, PyObject *args)
{
    enum { IN = 10, OUT = 8 };
    Py_buffer b[IN + OUT];
    (void)self;
    if (PyTuple_Check(args) && PyTuple_GET_SIZE(args) != IN + OUT + 1) {
        PyErr_SetString(PyExc_TypeError, "pieces: expected 18 buffers and the instant");
        return NULL;
    }
    double instant = PyFloat_AsDouble(PyTuple_GET_ITEM(args, IN + OUT));
    if (instant == -1.0 && PyErr_Occurred())
        return NULL;
    if (buffers(args, 10, 8, b))
        return NULL;
    const Py_ssize_t d = (Py_ssize_t)sizeof(double), q = (Py_ssize_t)sizeof(int64_t);
    Py_ssize_t m = b[0].len / q;
    int bad = check(&b[1], m, q, "owner") || check(&b[10], 3 * m, q, "p_curve")
              || check(&b[11], 3 * m, q, "p_motion");
    for (int r = 2; r < IN && !bad; r++)
        bad = check(&b[r], m, d, "segments");
    for (int r = 12; r < IN + OUT && !bad; r++)
        bad = check(&b[r], 3 * m, d, "pieces");
    if (!bad) {
        const int64_t *curve = b[0].buf, *owner = b[1].buf;
        const double *offset = b[2].buf, *len = b[3].buf, *acc = b[4].buf, *peak = b[5].buf;
        const double *vs = b[6].buf, *ve = b[7].buf, *dur = b[8].buf, *start = b[9].buf;
        int64_t *pc = b[10].buf, *pm = b[11].buf;
        double *d0 = b[12].buf, *d1 = b[13].buf, *t0 = b[14].buf, *pd = b[15].buf;
        double *v0 = b[16].buf, *pa = b[17].buf;
        Py_BEGIN_ALLOW_THREADS
        for (Py_ssize_t i = 0; i < m; i++) {
            double a = acc[i], v = peak[i], base = offset[i];
            double up = a > 0 ? fabs(v - vs[i]) / a : 0.0;
            double down = a > 0 ? (v - ve[i]) / a : 0.0;
            double cruise = nmax(dur[i] - up - down, 0.0);
            double end = base + len[i];
            double inner1 = base + 0.5 * (v + vs[i]) * up;
            double inner2 = inner1 + v * cruise;
            inner1 = nmin(inner1, end);
            inner2 = nmin(inner2, end);
            Py_ssize_t k = 3 * i;
            pc[k] = pc[k + 1] = pc[k + 2] = curve[i];
            pm[k] = pm[k + 1] = pm[k + 2] = owner[i];
            d0[k] = base; d0[k + 1] = inner1; d0[k + 2] = inner2;
            d1[k] = inner1; d1[k + 1] = inner2; d1[k + 2] = end;
            t0[k] = start[i] + 0.0; t0[k + 1] = start[i] + up; t0[k + 2] = start[i] + (up + cruise);
            pd[k] = up; pd[k + 1] = cruise; pd[k + 2] = down;
            v0[k] = vs[i]; v0[k + 1] = v; v0[k + 2] = v;
            /* a ramp of at most an instant (timeline.INSTANT_S) carries no acceleration
             * (timeline.Pieces; a NaN duration keeps it) */
            pa[k] = up <= instant ? 0.0 : (vs[i] > v ? -a : a);
            pa[k + 1] = 0.0;
            pa[k + 2] = down <= instant ? 0.0 : -a;
        }
        Py_END_ALLOW_THREADS
    }
    return released(b, IN + OUT, bad);
}

static PyMethodDef methods[] = {
    {"line_blends", line_blends, METH_VARARGS,
     "The junctions of consecutive straight moves (see the module source)."},
    {"blend_arcs", blend_arcs, METH_VARARGS,
     "The blend arcs of junctions as arc curves (see the module source)."},
    {"segments", segments, METH_VARARGS,
     "The chain's segments before the look-ahead (see the module source)."},
    {"straight_limits", straight_limits, METH_VARARGS,
     "A straight move's limit from the axes' (see the module source)."},
    {"final_speeds", final_speeds, METH_VARARGS,
     "The look-ahead's end speeds as the runtime reaches them (see the module source)."},
    {"segment_times", segment_times, METH_VARARGS,
     "Each segment's trapezoid and start time (see the module source)."},
    {"pieces", pieces, METH_VARARGS,
     "The timeline's three pieces per segment (see the module source)."},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {PyModuleDef_HEAD_INIT, "_chain", NULL, -1, methods,
                                     NULL, NULL, NULL, NULL};

PyMODINIT_FUNC PyInit__chain(void) { return PyModule_Create(&module); }
