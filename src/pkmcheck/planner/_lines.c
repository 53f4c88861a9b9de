/* The fast pass of the certified joint peaks (pkmcheck.planner.joints._fast_pass) on
 * lines and arcs (circles, helices, spirals), for the mechanisms the compiled kernels know: closed-form
 * enclosures, one per piece (or per run of a motion's pieces on one curve), decided per
 * motion. Optional: without a C compiler at install time the numpy bisection encloses
 * every piece (the tests hold both to sampling).
 *
 * fast_pass(lo, hi, k, curve, motion, d0, d1, duration, v0, a, base, lin, ea, eb, r0, dr,
 *           phi0, sweep, length, is_arc, spline, params, controls, upper, attained,
 *           status) -> None
 *
 *   lo, hi     the positions [lo, hi) of the pieces to enclose, in k (or, k empty, the
 *              pieces lo .. hi − 1 themselves); grouped by motion (non-decreasing)
 *   k          int64 (K,) or (0,): an order of the pieces
 *   curve, motion
 *              int64 (P,): each piece's curve and motion
 *   d0, d1, duration, v0, a
 *              float64 (P,): each piece's stretch (mm), time (s), start speed (mm/s) and
 *              tangential acceleration (mm/s²)
 *   base, lin, ea, eb
 *              float64 (C, 3): each curve's start, displacement and arc frame, machine mm
 *   r0, dr, phi0, sweep, length
 *              float64 (C,): each curve's radius (mm) and its change, start angle and
 *              sweep (rad), length (mm)
 *   is_arc     bool (C,): the curved motions (arcs and splines)
 *   spline     bool (C,) or (0,): the splines (none)
 *   params     float64 (P_COUNT,): see P_* (the mechanism and the frame)
 *   controls   float64 (C_COUNT,): the limits (6), under_rtol (NaN: none), the arcs' pad
 *              (1 + rtol; 0: the straight pieces alone), timeline.INSTANT_S (s)
 *   upper, attained
 *              float64 (N, 6), the rows of the pieces' motions written: upper bounds of
 *              |rho dot| (3, mm/s) then |rho ddot| (3, mm/s²), and attained values
 *   status     uint8 (N,), the rows of the pieces' motions written: 0 the motion is done
 *              (every piece within every limit: straight ones by their bounds and, where
 *              under_rtol is set, within it of the attained values; arcs by their bounds
 *              times the pad); 1 its straight pieces are done, not its curved ones (upper
 *              holds the straight pieces' bounds); 2 not even its straight pieces (upper
 *              cleared, attained the straight pieces' values)
 *
 * A motion is first enclosed run by run (pad set: its straight pieces and arcs;
 * each run's enclosure holds each of its pieces' own), then, unless that proves it
 * within, piece by piece: the straight pieces, then (pad set, the straight ones done)
 * the arcs. The GIL is released during the loop.
 */
#include "_params.h"
#include <float.h>
#include <math.h>
#include <stdint.h>

static inline double max2(double a, double b) { return a > b ? a : b; }
static inline double min2(double a, double b) { return a < b ? a : b; }
static inline double unit_clip(double x) { return x < 0.0 ? 0.0 : (x > 1.0 ? 1.0 : x); }

/* the range of x y for x in [xl, xh], y in [yl, yh]: its four corners */
static void mul(double xl, double xh, double yl, double yh, double *lo, double *hi)
{
    double p1 = xl * yl, p2 = xl * yh, p3 = xh * yl, p4 = xh * yh;
    *lo = min2(min2(p1, p2), min2(p3, p4));
    *hi = max2(max2(p1, p2), max2(p3, p4));
}

/* raise out to the upper bound of |x| over [lo, hi] (infinite when either is NaN) */
static inline void raise_bound(double *out, double lo, double hi)
{
    double m = (lo != lo || hi != hi) ? INFINITY : max2(fabs(lo), fabs(hi));
    if (m > *out)
        *out = m;
}

/* raise out to |x| (NaN wins: a value out of reach stays visible) */
static inline void raise_value(double *out, double x)
{
    double m = fabs(x);
    if (m > *out || m != m)
        *out = m;
}

/* What an enclosure reads of a piece, or of a run of a motion's pieces on one curve:
 * the curve parameter at its first and last instants (s[1] >= s[0], every instant's
 * within), the speed (mm/s, >= 0) and the tangential acceleration (mm/s²) at those two
 * instants and at one instant inside (centre_*), and their ranges over it. */
typedef struct {
    double s[2], speed[2], accel[2];
    double centre_s, centre_speed, centre_accel;
    double vl, vh, al, ah;
} Stretch;

/* a piece's stretch: d = d_0 + v_0 tau + a tau²/2 from d_0 to d_1, s = d / L, the speed
 * affine (joints._stretch); its centre instant the middle of its time */
static Stretch piece_stretch(double length, double d0, double d1, double dur, double v0,
                             double a)
{
    Stretch st;
    st.s[0] = length > 0 ? unit_clip(d0 / length) : 0.0;
    st.s[1] = length > 0 ? unit_clip(d1 / length) : 0.0;
    st.speed[0] = v0 > 0.0 ? v0 : 0.0;
    st.speed[1] = v0 + a * dur;
    st.speed[1] = st.speed[1] > 0.0 ? st.speed[1] : 0.0;
    st.accel[0] = st.accel[1] = a;
    double tm = 0.5 * dur, dm = d0 + v0 * tm + 0.5 * a * tm * tm;
    dm = dm < d0 ? d0 : (dm > d1 ? d1 : dm);
    st.centre_s = length > 0 ? unit_clip(dm / length) : 0.0;
    st.centre_s = min2(max2(st.centre_s, st.s[0]), st.s[1]);
    st.centre_speed = max2(v0 + a * tm, 0.0);
    st.centre_accel = a;
    st.vl = min2(st.speed[0], st.speed[1]);
    st.vh = max2(st.speed[0], st.speed[1]);
    st.al = st.ah = a;
    return st;
}

/* Along a straight piece (or run) of unit direction T (table frame) a leg's joint has
 * rho dot = v G and rho ddot = v² H + a G with G = u.T + q (u⊥.T) and H = h (u⊥.T)²,
 * q = sigma n / r, h = sigma L² / r³, r = sqrt(L² − n²), n the point's signed distance to
 * the rail, affine along the line. q is monotone in n (dq/dn = sigma L²/r³), so G's range
 * over the stretch is its ends' values; |h| grows with |n|, so H's range is its ends'
 * values and, where n changes sign, sigma/L (u⊥.T)². Then interval products with the
 * ranges of v and a; rho_3 = z: v T_z and a T_z. The values at the two instants are
 * attained ones. A NaN (a leg out of reach) gives an infinite bound. */
static void line(const double *base, const double *lin, double length, const Stretch *st,
                 const double *p, double *up, double *att)
{
    double unit[3];
    const double *s = st->s, *speed = st->speed, *accel = st->accel;
    for (int c = 0; c < 3; c++)
        unit[c] = length > 0 ? lin[c] / length : 0.0;
    double vl = st->vl, vh = st->vh, al = st->al, ah = st->ah;
    double lo, hi;
    /* rho_3 = z */
    mul(vl, vh, unit[2], unit[2], &lo, &hi);
    raise_bound(&up[2], lo, hi);
    mul(al, ah, unit[2], unit[2], &lo, &hi);
    raise_bound(&up[5], lo, hi);
    for (int e = 0; e < 2; e++) {
        raise_value(&att[2], speed[e] * unit[2]);
        raise_value(&att[5], accel[e] * unit[2]);
    }
    double sign = p[P_SIGN];
    double ttx = sign * unit[0], tty = sign * unit[1];
    for (int i = 0; i < 2; i++) {
        double g[2], h[2], hzero = 0.0;
        int crosses = 0;
        if (p[P_SERIAL] != 0.0) {
            g[0] = g[1] = i == 0 ? ttx : tty;
            h[0] = h[1] = 0.0;
        } else {
            const double *leg = p + (i == 0 ? P_O0X : P_O1X);
            double ox = leg[0], oy = leg[1], ux = leg[2], uy = leg[3], len = leg[4];
            double mode = leg[5];
            double along = ttx * ux + tty * uy;
            double across = ttx * -uy + tty * ux;
            double n[2];
            for (int e = 0; e < 2; e++) {
                double px = p[P_ORIGIN_X] + sign * (base[0] + s[e] * lin[0]);
                double py = p[P_ORIGIN_Y] + sign * (base[1] + s[e] * lin[1]);
                double wx = px - ox, wy = py - oy;
                n[e] = ux * wy - uy * wx;
                double r2 = len * len - n[e] * n[e];
                double r = r2 >= 0.0 ? sqrt(r2) : NAN;
                g[e] = along + mode * n[e] / r * across;
                h[e] = mode * len * len / (r * r * r) * across * across;
            }
            crosses = (n[0] <= 0.0 && n[1] >= 0.0) || (n[0] >= 0.0 && n[1] <= 0.0);
            hzero = mode / len * across * across;
        }
        double gl = min2(g[0], g[1]), gh = max2(g[0], g[1]);
        double hl = min2(h[0], h[1]), hh = max2(h[0], h[1]);
        if (g[0] != g[0] || g[1] != g[1])
            gl = gh = NAN;
        if (h[0] != h[0] || h[1] != h[1])
            hl = hh = NAN;
        if (crosses) {
            hl = min2(hl, hzero);
            hh = max2(hh, hzero);
        }
        mul(vl, vh, gl, gh, &lo, &hi);
        raise_bound(&up[i], lo, hi);
        double ql, qh, rl, rh;
        mul(vl * vl, vh * vh, hl, hh, &ql, &qh);
        mul(al, ah, gl, gh, &rl, &rh);
        raise_bound(&up[3 + i], ql + rl, qh + rh);
        for (int e = 0; e < 2; e++) {
            double vel = speed[e] * g[e];
            double acc = speed[e] * speed[e] * h[e] + accel[e] * g[e];
            raise_value(&att[i], vel);
            raise_value(&att[3 + i], acc);
            /* the bounds hold the values they are made of, rounding aside */
            raise_bound(&up[i], vel, vel);
            raise_bound(&up[3 + i], acc, acc);
        }
    }
}

/* A midpoint-radius interval: x in [c - r, c + r], r >= 0. */
typedef struct {
    double c, r;
} Ball;

static inline Ball ball(double c, double r) { Ball b = {c, r}; return b; }
static inline Ball ball_add(Ball x, Ball y) { return ball(x.c + y.c, x.r + y.r); }
static inline Ball ball_mul(Ball x, Ball y)
{
    return ball(x.c * y.c, fabs(x.c) * y.r + x.r * fabs(y.c) + x.r * y.r);
}
/* the ball of [lo, hi] */
static inline Ball ball_of(double lo, double hi) { return ball(0.5 * (lo + hi), 0.5 * (hi - lo)); }
/* the ball of centre c holding [lo, hi] (c within it) */
static inline Ball ball_around(double c, double lo, double hi)
{
    return ball(c, max2(fabs(hi - c), fabs(c - lo)));
}

/* raise up to pad times the upper bound of |x| over a ball (infinite when not finite) */
static inline void raise_ball(double *up, Ball x, double pad)
{
    double m = (fabs(x.c) + x.r) * pad;
    if (!(m <= DBL_MAX))
        m = INFINITY;
    if (m > *up)
        *up = m;
}

/* raise att to |value| (an attained one) and up to hold it (rounding aside) */
static inline void raise_attained(double *up, double *att, double value)
{
    raise_value(att, value);
    raise_bound(up, value, value);
}

/* u.x and u⊥.x, u⊥ = (-u_y, u_x), over the box x ± r of the plane */
static inline Ball along(double ux, double uy, const double *x, const double *r)
{
    return ball(ux * x[0] + uy * x[1], fabs(ux) * r[0] + fabs(uy) * r[1]);
}
static inline Ball across(double ux, double uy, const double *x, const double *r)
{
    return ball(-uy * x[0] + ux * x[1], fabs(uy) * r[0] + fabs(ux) * r[1]);
}

/* A leg's q = sigma n / r and h = sigma L² / r³, r = sqrt(L² − n²), over n in
 * [nl, nh], centred on their values at nc: q is monotone in n, |h| grows with |n| (its
 * least at the least |n|, 0 where n crosses); NaN out of reach */
static inline void leg_balls(double mode, double len, double nl, double nc, double nh,
                             Ball *q, Ball *hb)
{
    double l2 = len * len;
    double rl = sqrt(l2 - nl * nl), rc = sqrt(l2 - nc * nc), rh = sqrt(l2 - nh * nh);
    double ql = mode * nl / rl, qc = mode * nc / rc, qh = mode * nh / rh;
    if (ql != ql || qh != qh) {
        *q = *hb = ball(NAN, NAN);
        return;
    }
    *q = ball_around(qc, min2(ql, qh), max2(ql, qh));
    int low_far = fabs(nl) > fabs(nh);
    double rfar = low_far ? rl : rh;
    double rnear = (nl <= 0.0 && nh >= 0.0) ? len : (low_far ? rh : rl);
    double hfar = mode * l2 / (rfar * rfar * rfar), hnear = mode * l2 / (rnear * rnear * rnear);
    *hb = ball_around(mode * l2 / (rc * rc * rc), min2(hfar, hnear), max2(hfar, hnear));
}

/* An arc, helix or spiral: M(s) = C + s D + r(s) (cos phi E_a + sin phi E_b), r(s) =
 * r_0 + s dr, phi = phi_0 + s Delta, s proportional to the path (the planner's
 * parameter), so M' = D + dr e + r Delta t and M'' = 2 dr Delta t − r Delta² e (e the
 * radial, t the tangential direction: e' = Delta t, t' = −Delta e), M''' = −3 dr Delta² e
 * − r Delta³ t. Around the stretch's centre instant (s_c) every s of it is within
 * h = max(s_c − s_0, s_1 − s_c), so, component by component (|e_c|, |t_c| <= |E_a,c| +
 * |E_b,c| = w_c, |r| <= R its largest over the stretch): M_c within h (|D_c| + (|dr| +
 * R |Delta|) w_c) of its value at s_c, M'_c within h (2 |dr Delta| + R Delta²) w_c, M''_c
 * within h (3 |dr| Delta² + R |Delta|³) w_c. Then midpoint-radius products, ṡ = v / L and
 * s̈ = a / L over their ranges: rho dot_i = ṡ (A + q C), rho ddot_i = ṡ² (h_i C² + A'' +
 * q C'') + s̈ (A + q C), with A, C (A'', C'') the components of M' (M'') along u_i and
 * u_i⊥, q_i and h_i over the range of the point's distance n_i to the rail (monotone in
 * n_i, |h_i| in |n_i|: their ends, as for lines; centred on their values at s_c);
 * rho_3 = z. The balls' centres are the geometry at s_c: with the centre instant's speed
 * and acceleration, attained values. The bounds are raised times pad (>= 1). */
static void arc(const double *base, const double *lin, const double *ea, const double *eb,
                double r0, double dr, double phi0, double sweep, double length,
                const Stretch *st, const double *p, double pad, double *up, double *att)
{
    double inv = length > 0 ? 1.0 / length : 0.0;
    double sc = st->centre_s, h = max2(sc - st->s[0], st->s[1] - sc);
    double wc = st->centre_speed * inv, ac = st->centre_accel * inv;
    Ball w = ball_of(st->vl * inv, st->vh * inv);
    Ball w2 = ball_of(st->vl * inv * (st->vl * inv), st->vh * inv * (st->vh * inv));
    Ball acc = ball_of(st->al * inv, st->ah * inv);
    double phi = phi0 + sc * sweep, co = cos(phi), sn = sin(phi);
    double radius = r0 + sc * dr;
    double big = max2(fabs(r0 + st->s[0] * dr), fabs(r0 + st->s[1] * dr));
    double sw = fabs(sweep), dra = fabs(dr);
    double k1 = dra + big * sw, k2 = 2.0 * dra * sw + big * sw * sw;
    double k3 = 3.0 * dra * sw * sw + big * sw * sw * sw;
    double pm[3], pr[3], m1[3], m1r[3], m2[3], m2r[3];
    for (int c = 0; c < 3; c++) {
        double e = co * ea[c] + sn * eb[c], t = co * eb[c] - sn * ea[c];
        double span = fabs(ea[c]) + fabs(eb[c]);
        pm[c] = base[c] + sc * lin[c] + radius * e;
        pr[c] = h * (fabs(lin[c]) + k1 * span);
        m1[c] = lin[c] + dr * e + radius * sweep * t;
        m1r[c] = h * k2 * span;
        m2[c] = 2.0 * dr * sweep * t - radius * sweep * sweep * e;
        m2r[c] = h * k3 * span;
    }
    /* rho_3 = z */
    Ball z1 = ball(m1[2], m1r[2]), z2 = ball(m2[2], m2r[2]);
    raise_ball(&up[2], ball_mul(w, z1), pad);
    raise_ball(&up[5], ball_add(ball_mul(w2, z2), ball_mul(acc, z1)), pad);
    raise_attained(&up[2], &att[2], wc * m1[2]);
    raise_attained(&up[5], &att[5], wc * wc * m2[2] + ac * m1[2]);
    /* the table frame: P = origin + sign M, its rates sign times M's */
    double sign = p[P_SIGN];
    double pt[2] = {p[P_ORIGIN_X] + sign * pm[0], p[P_ORIGIN_Y] + sign * pm[1]};
    double t1[2] = {sign * m1[0], sign * m1[1]}, t2[2] = {sign * m2[0], sign * m2[1]};
    for (int i = 0; i < 2; i++) {
        Ball g, g2;
        if (p[P_SERIAL] != 0.0) {
            g = ball(t1[i], m1r[i]);
            g2 = ball(t2[i], m2r[i]);
        } else {
            const double *leg = p + (i == 0 ? P_O0X : P_O1X);
            double ux = leg[2], uy = leg[3], len = leg[4], mode = leg[5];
            double nc = ux * (pt[1] - leg[1]) - uy * (pt[0] - leg[0]);
            double nr = fabs(uy) * pr[0] + fabs(ux) * pr[1];
            Ball q, hh;
            leg_balls(mode, len, nc - nr, nc, nc + nr, &q, &hh);
            Ball c1 = across(ux, uy, t1, m1r), c2 = across(ux, uy, t2, m2r);
            g = ball_add(along(ux, uy, t1, m1r), ball_mul(q, c1));
            /* h_i (u_i⊥.M')² + g_i.M'' */
            g2 = ball_add(ball_mul(hh, ball_mul(c1, c1)),
                          ball_add(along(ux, uy, t2, m2r), ball_mul(q, c2)));
        }
        raise_ball(&up[i], ball_mul(w, g), pad);
        raise_ball(&up[3 + i], ball_add(ball_mul(w2, g2), ball_mul(acc, g)), pad);
        raise_attained(&up[i], &att[i], wc * g.c);
        raise_attained(&up[3 + i], &att[3 + i], wc * wc * g2.c + ac * g.c);
    }
}

enum { C_LIM = 0, C_UNDER = 6, C_PAD, C_INSTANT, C_COUNT };

/* the timeline's columns, as numpy holds them */
typedef struct {
    const int64_t *curve, *motion;
    const double *d0, *d1, *dur, *v0, *a;
    const double *base, *lin, *ea, *eb, *r0, *dr, *phi0, *sweep, *length;
    const uint8_t *arc, *spline; /* spline NULL: none */
    double instant; /* timeline.INSTANT_S, s */
} Program;

static inline Stretch stretch_of(const Program *g, Py_ssize_t i)
{
    return piece_stretch(g->length[g->curve[i]], g->d0[i], g->d1[i], g->dur[i], g->v0[i],
                         g->a[i]);
}

/* a piece of at most timeline.INSTANT_S: an instant between two pieces, where the
 * acceleration jumps, not a stretch the machine runs (joints.certified_joint_peaks
 * leaves it out) */
static inline int instant(const Program *g, Py_ssize_t i) { return g->dur[i] <= g->instant; }

/* an arc, helix or spiral, which arc() encloses: not a spline */
static inline int circular(const Program *g, Py_ssize_t c)
{
    return !(g->spline && g->spline[c]);
}

/* A motion's pieces, one enclosure per run of pieces on one curve (their stretches
 * joined: the first's start to the last's end, the ranges of speed and acceleration
 * over all); 0 when some run is not joined so (its pieces not in order along the curve)
 * or is on a curve with no closed form here. Each run's enclosure holds its pieces'
 * (interval products of wider ranges): within the limits, so are the pieces'. */
static int by_runs(const Program *g, const int64_t *ks, Py_ssize_t lo, Py_ssize_t hi,
                   const double *p, double pad, double *up, double *att)
{
    for (Py_ssize_t j = lo; j < hi;) {
        Py_ssize_t i = ks ? (Py_ssize_t)ks[j] : j, c = (Py_ssize_t)g->curve[i];
        if (instant(g, i)) {
            j++;
            continue;
        }
        if ((g->arc[c] && !circular(g, c)) || g->d1[i] < g->d0[i])
            return 0;
        Py_ssize_t last = i, widest = i;
        double end_speed = max2(g->v0[i] + g->a[i] * g->dur[i], 0.0);
        double vl = min2(max2(g->v0[i], 0.0), end_speed), vh = max2(max2(g->v0[i], 0.0), end_speed);
        double al = g->a[i], ah = g->a[i];
        for (j++; j < hi; j++) {
            Py_ssize_t n = ks ? (Py_ssize_t)ks[j] : j;
            if (g->curve[n] != c)
                break;
            if (instant(g, n))
                continue;
            if (g->d0[n] < g->d1[last] || g->d1[n] < g->d0[n])
                return 0;
            double v0 = max2(g->v0[n], 0.0), v1 = max2(g->v0[n] + g->a[n] * g->dur[n], 0.0);
            vl = min2(vl, min2(v0, v1));
            vh = max2(vh, max2(v0, v1));
            al = min2(al, g->a[n]);
            ah = max2(ah, g->a[n]);
            if (g->d1[n] - g->d0[n] > g->d1[widest] - g->d0[widest])
                widest = n;
            last = n;
        }
        /* the first piece's start to the last one's end; the centre the widest piece's */
        Stretch run = stretch_of(g, widest), first = stretch_of(g, i), end = stretch_of(g, last);
        run.s[0] = first.s[0];
        run.speed[0] = first.speed[0];
        run.accel[0] = first.accel[0];
        run.s[1] = end.s[1];
        run.speed[1] = end.speed[1];
        run.accel[1] = end.accel[1];
        run.vl = vl;
        run.vh = vh;
        run.al = al;
        run.ah = ah;
        if (g->arc[c])
            arc(g->base + 3 * c, g->lin + 3 * c, g->ea + 3 * c, g->eb + 3 * c, g->r0[c],
                g->dr[c], g->phi0[c], g->sweep[c], g->length[c], &run, p, pad, up, att);
        else
            line(g->base + 3 * c, g->lin + 3 * c, g->length[c], &run, p, up, att);
    }
    return 1;
}

/* One motion's pieces ks[j], j in [lo, hi) (the pieces j themselves where ks is NULL):
 * its status (fast_pass), its rows of upper and attained written. */
static char one_motion(const Program *g, const int64_t *ks, Py_ssize_t lo, Py_ssize_t hi,
                       const double *p, const double *ctl, double *upper, double *attained)
{
    double up[6] = {0}, att[6] = {0};
    const double *lim = ctl + C_LIM;
    double pad = ctl[C_PAD], under = ctl[C_UNDER];
    if (pad != 0.0 && by_runs(g, ks, lo, hi, p, pad, up, att)) {
        int within = 1;
        for (int e = 0; e < 6; e++)
            within = within && up[e] <= lim[e];
        if (within) {
            for (int e = 0; e < 6; e++) {
                upper[e] = up[e];
                attained[e] = att[e];
            }
            return 0;
        }
        for (int e = 0; e < 6; e++)
            up[e] = att[e] = 0.0;
    }
    /* piece by piece: the straight pieces, then (pad) the arcs */
    int curved = 0, other = 0, line_done = 1;
    for (Py_ssize_t j = lo; j < hi; j++) {
        Py_ssize_t i = ks ? (Py_ssize_t)ks[j] : j, c = (Py_ssize_t)g->curve[i];
        if (instant(g, i))
            continue;
        if (!g->arc[c]) {
            Stretch st = stretch_of(g, i);
            line(g->base + 3 * c, g->lin + 3 * c, g->length[c], &st, p, up, att);
            continue;
        }
        curved = 1;
        other = other || !circular(g, c);
    }
    for (int e = 0; e < 6; e++) {
        line_done = line_done && up[e] <= lim[e];
        if (under == under)
            line_done = line_done && up[e] <= att[e] * (1.0 + under);
    }
    char status = 0;
    if (!line_done) {
        for (int e = 0; e < 6; e++)
            up[e] = 0.0;
        status = 2;
    } else if (curved && (pad == 0.0 || other)) {
        status = 1;
    } else if (curved) {
        double aup[6] = {0}, aatt[6] = {0};
        for (Py_ssize_t j = lo; j < hi; j++) {
            Py_ssize_t i = ks ? (Py_ssize_t)ks[j] : j, c = (Py_ssize_t)g->curve[i];
            if (!g->arc[c] || instant(g, i))
                continue;
            Stretch st = stretch_of(g, i);
            arc(g->base + 3 * c, g->lin + 3 * c, g->ea + 3 * c, g->eb + 3 * c, g->r0[c],
                g->dr[c], g->phi0[c], g->sweep[c], g->length[c], &st, p, pad, aup, aatt);
        }
        int arcs_done = 1;
        for (int e = 0; e < 6; e++)
            arcs_done = arcs_done && aup[e] <= lim[e];
        if (arcs_done)
            for (int e = 0; e < 6; e++) {
                up[e] = max2(up[e], aup[e]);
                att[e] = max2(att[e], aatt[e]);
            }
        status = arcs_done ? 0 : 1;
    }
    for (int e = 0; e < 6; e++) {
        upper[e] = up[e];
        attained[e] = att[e];
    }
    return status;
}

static PyObject *fast_pass(PyObject *self, PyObject *args)
{
    enum { F_K, F_CURVE, F_MOTION, F_D0, F_D1, F_DUR, F_V0, F_A, F_BASE, F_LIN, F_EA, F_EB,
           F_R0, F_DR, F_PHI0, F_SWEEP, F_LENGTH, F_ARC, F_SPLINE, F_PARAMS, F_CONTROLS,
           F_UPPER, F_ATTAINED, F_STATUS, F_COUNT };
    Py_buffer b[F_COUNT];
    Py_ssize_t lo, hi;
    (void)self;
    if (!PyArg_ParseTuple(args, "nny*y*y*y*y*y*y*y*y*y*y*y*y*y*y*y*y*y*y*y*y*w*w*w*", &lo, &hi,
                          &b[0], &b[1], &b[2], &b[3], &b[4], &b[5], &b[6], &b[7], &b[8],
                          &b[9], &b[10], &b[11], &b[12], &b[13], &b[14], &b[15], &b[16],
                          &b[17], &b[18], &b[19], &b[20], &b[21], &b[22], &b[23]))
        return NULL;
    const Py_ssize_t d = (Py_ssize_t)sizeof(double), q = (Py_ssize_t)sizeof(int64_t);
    Py_ssize_t np_ = b[F_CURVE].len / q, nc = b[F_LENGTH].len / d;
    Py_ssize_t nm = b[F_STATUS].len, nk = b[F_K].len / q;
    PyObject *result = NULL;
    int bad = check(&b[F_MOTION], np_, q, "motion") || check(&b[F_ARC], nc, 1, "is_arc")
        || check(&b[F_PARAMS], P_COUNT, d, "params")
        || check(&b[F_CONTROLS], C_COUNT, d, "controls")
        || check(&b[F_UPPER], 6 * nm, d, "upper") || check(&b[F_ATTAINED], 6 * nm, d, "attained");
    if (!bad && b[F_SPLINE].len != 0)
        bad = check(&b[F_SPLINE], nc, 1, "spline");
    for (int r = F_D0; r <= F_A && !bad; r++)
        bad = check(&b[r], np_, d, "pieces");
    for (int r = F_BASE; r <= F_EB && !bad; r++)
        bad = check(&b[r], 3 * nc, d, "curves (3 columns)");
    for (int r = F_R0; r <= F_SWEEP && !bad; r++)
        bad = check(&b[r], nc, d, "curves");
    if (!bad && (lo < 0 || hi < lo || hi > (nk ? nk : np_))) {
        PyErr_SetString(PyExc_IndexError, "the range of pieces is out of range");
        bad = 1;
    }
    const int64_t *ks = nk ? b[F_K].buf : NULL, *cu = b[F_CURVE].buf, *mo = b[F_MOTION].buf;
    if (!bad) {
        Program g = {cu, mo, b[F_D0].buf, b[F_D1].buf, b[F_DUR].buf, b[F_V0].buf, b[F_A].buf,
                     b[F_BASE].buf, b[F_LIN].buf, b[F_EA].buf, b[F_EB].buf, b[F_R0].buf,
                     b[F_DR].buf, b[F_PHI0].buf, b[F_SWEEP].buf, b[F_LENGTH].buf,
                     b[F_ARC].buf, b[F_SPLINE].len ? b[F_SPLINE].buf : NULL, 0.0};
        const double *p = b[F_PARAMS].buf, *ctl = b[F_CONTROLS].buf;
        g.instant = ctl[C_INSTANT];
        double *up = b[F_UPPER].buf, *att = b[F_ATTAINED].buf;
        char *status = b[F_STATUS].buf;
        int misplaced = 0;
        /* the indices checked before anything is written, without the GIL (the threads
         * of one program check their parts side by side) */
        Py_BEGIN_ALLOW_THREADS
        for (Py_ssize_t j = lo; j < hi && !misplaced; j++) {
            int64_t i = ks ? ks[j] : j;
            int64_t before = j > lo ? (ks ? ks[j - 1] : j - 1) : -1;
            misplaced = i < 0 || i >= np_ || cu[i] < 0 || cu[i] >= nc || mo[i] < 0
                || mo[i] >= nm || (before >= 0 && mo[i] < mo[before]);
        }
        for (Py_ssize_t start = lo; start < hi && !misplaced;) {
            Py_ssize_t m = (Py_ssize_t)mo[ks ? ks[start] : start], end = start + 1;
            while (end < hi && mo[ks ? ks[end] : end] == m)
                end++;
            status[m] = one_motion(&g, ks, start, end, p, ctl, up + 6 * m, att + 6 * m);
            start = end;
        }
        Py_END_ALLOW_THREADS
        if (misplaced) {
            PyErr_SetString(PyExc_ValueError,
                            "a piece, curve or motion out of range, or the pieces not by motion");
        } else {
            result = Py_None;
            Py_INCREF(result);
        }
    }
    for (int r = 0; r < F_COUNT; r++)
        PyBuffer_Release(&b[r]);
    return result;
}

static PyMethodDef methods[] = {
    {"fast_pass", fast_pass, METH_VARARGS,
     "Certified joint-rate bounds of lines and arcs, per motion (see the source)."},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {PyModuleDef_HEAD_INIT, "_lines", NULL, -1, methods};

PyMODINIT_FUNC PyInit__lines(void) { return PyModule_Create(&module); }
