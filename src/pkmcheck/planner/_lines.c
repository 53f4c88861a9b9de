/* The joint rates of short straight moves (pkmcheck.planner.joints._line_rates) in one
 * pass per motion: the compiled form, optional (without a C compiler at install time the
 * numpy function runs, and the tests hold the two to the same peaks and windows).
 *
 * line_peaks(m, base, lin, length, peak, acc, ramp, cruise, start, params, limits,
 *            peaks, windows) -> None
 *
 *   m          int64 (k,): the motions to compute (rows of the arrays below)
 *   base, lin  float64 (N, 3): each motion's start and displacement, machine mm
 *   length, peak, acc, ramp, cruise, start
 *              float64 (N,): the profile (mm, mm/s, mm/s², s, s, s)
 *   params     float64 (P_COUNT,): see P_* (the mechanism and the frame)
 *   limits     float64 (6,): the joints' velocity limits (3), then acceleration limits (3)
 *   peaks      float64 (N, 6), rows m written: |rho dot| peaks (3), then |rho ddot| (3)
 *   windows    float64 (N, 12), rows m written: per joint the first and last instant over
 *              the velocity limit (6), then over the acceleration limit (6); NaN where
 *              never
 *
 * Each instant's expressions are joints.py's, in its order of operations. The GIL is
 * released during the loop.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <math.h>
#include <stdint.h>

enum {
    P_SERIAL, P_SIGN, P_ORIGIN_X, P_ORIGIN_Y,
    P_O0X, P_O0Y, P_U0X, P_U0Y, P_L0, P_M0,
    P_O1X, P_O1Y, P_U1X, P_U1Y, P_L1, P_M1,
    P_COUNT
};

/* numpy's maximum: NaN if either is NaN */
static inline double np_max(double a, double b) { return (a > b || a != a) ? a : b; }

static void one(const double *base, const double *lin, double length, double v, double a,
                double tr, double tc, double t0, const double *p, const double *lim,
                double *peaks, double *win)
{
    double unit[3], t[6], speed[6], acc[6];
    double sr;
    static const int point[6] = {0, 1, 1, 2, 2, 3};
    double vel[6][3], accel[6][3];
    for (int c = 0; c < 3; c++)
        unit[c] = length > 0 ? lin[c] / length : 0.0;
    sr = length > 0 ? 0.5 * v * tr / length : 0.0;
    t[0] = t0; t[1] = t0 + tr; t[2] = t0 + tr; t[3] = t0 + tr + tc; t[4] = t0 + tr + tc;
    t[5] = t0 + 2 * tr + tc;
    speed[0] = 0.0; speed[1] = v; speed[2] = v; speed[3] = v; speed[4] = v; speed[5] = 0.0;
    acc[0] = a; acc[1] = a; acc[2] = 0.0; acc[3] = 0.0; acc[4] = -a; acc[5] = -a;
    for (int k = 0; k < 6; k++) {
        vel[k][2] = speed[k] * unit[2];
        accel[k][2] = acc[k] * unit[2];
    }
    double sign = p[P_SIGN];
    double ttx = sign * unit[0], tty = sign * unit[1];
    if (p[P_SERIAL] != 0.0) {
        for (int k = 0; k < 6; k++) {
            vel[k][0] = speed[k] * ttx; vel[k][1] = speed[k] * tty;
            accel[k][0] = acc[k] * ttx; accel[k][1] = acc[k] * tty;
        }
    } else {
        double f[4] = {0.0, sr, 1.0 - sr, 1.0};
        double px[4], py[4];
        for (int q = 0; q < 4; q++) {
            px[q] = p[P_ORIGIN_X] + sign * (base[0] + f[q] * lin[0]);
            py[q] = p[P_ORIGIN_Y] + sign * (base[1] + f[q] * lin[1]);
        }
        for (int i = 0; i < 2; i++) {
            const double *leg = p + (i == 0 ? P_O0X : P_O1X);
            double ox = leg[0], oy = leg[1], ux = leg[2], uy = leg[3], len = leg[4], mode = leg[5];
            double along = ttx * ux + tty * uy;
            double across = ttx * -uy + tty * ux;
            double g[4], h[4];
            for (int q = 0; q < 4; q++) {
                double wx = px[q] - ox, wy = py[q] - oy;
                double n = ux * wy - uy * wx;
                double r2 = len * len - n * n;
                double r = sqrt(r2 > 0.0 ? r2 : 0.0);
                g[q] = along + mode * n / r * across;
                h[q] = mode * len * len / (r * r * r) * across * across;
            }
            for (int k = 0; k < 6; k++) {
                int q = point[k];
                vel[k][i] = speed[k] * g[q];
                accel[k][i] = speed[k] * speed[k] * h[q] + acc[k] * g[q];
            }
        }
    }
    for (int j = 0; j < 3; j++) {
        double pv = fabs(vel[0][j]), pa = fabs(accel[0][j]);
        double fv = NAN, lv = NAN, fa = NAN, la = NAN;
        for (int k = 0; k < 6; k++) {
            double av = fabs(vel[k][j]), aa = fabs(accel[k][j]);
            if (k) { pv = np_max(pv, av); pa = np_max(pa, aa); }
            if (av > lim[j]) { if (fv != fv) fv = t[k]; lv = t[k]; }
            if (aa > lim[3 + j]) { if (fa != fa) fa = t[k]; la = t[k]; }
        }
        peaks[j] = pv; peaks[3 + j] = pa;
        win[2 * j] = fv; win[2 * j + 1] = lv; win[6 + 2 * j] = fa; win[6 + 2 * j + 1] = la;
    }
}

static int check(Py_buffer *b, Py_ssize_t n, const char *name)
{
    if (b->len != n * (Py_ssize_t)sizeof(double)) {
        PyErr_Format(PyExc_ValueError, "%s: expected %zd doubles, got %zd bytes", name, n,
                     b->len);
        return -1;
    }
    return 0;
}

static PyObject *line_peaks(PyObject *self, PyObject *args)
{
    Py_buffer mb, base, lin, prof[6], params, limits, peaks, windows;
    (void)self;
    if (!PyArg_ParseTuple(args, "y*y*y*y*y*y*y*y*y*y*y*w*w*", &mb, &base, &lin, &prof[0],
                          &prof[1], &prof[2], &prof[3], &prof[4], &prof[5], &params, &limits,
                          &peaks, &windows))
        return NULL;
    Py_ssize_t n = base.len / (3 * (Py_ssize_t)sizeof(double));
    Py_ssize_t k = mb.len / (Py_ssize_t)sizeof(int64_t);
    PyObject *result = NULL;
    int bad = check(&base, 3 * n, "base") || check(&lin, 3 * n, "lin")
        || check(&params, P_COUNT, "params") || check(&limits, 6, "limits")
        || check(&peaks, 6 * n, "peaks") || check(&windows, 12 * n, "windows");
    for (int r = 0; r < 6 && !bad; r++)
        bad = check(&prof[r], n, "profile");
    if (!bad) {
        const int64_t *m = mb.buf;
        for (Py_ssize_t j = 0; j < k && !bad; j++)
            if (m[j] < 0 || m[j] >= n) {
                PyErr_SetString(PyExc_IndexError, "m: a motion out of range");
                bad = 1;
            }
    }
    if (!bad) {
        const int64_t *m = mb.buf;
        const double *b = base.buf, *l = lin.buf, *p = params.buf, *lim = limits.buf;
        const double *len = prof[0].buf, *v = prof[1].buf, *a = prof[2].buf;
        const double *tr = prof[3].buf, *tc = prof[4].buf, *t0 = prof[5].buf;
        double *pk = peaks.buf, *w = windows.buf;
        Py_BEGIN_ALLOW_THREADS
        for (Py_ssize_t j = 0; j < k; j++) {
            Py_ssize_t i = (Py_ssize_t)m[j];
            one(b + 3 * i, l + 3 * i, len[i], v[i], a[i], tr[i], tc[i], t0[i], p, lim,
                pk + 6 * i, w + 12 * i);
        }
        Py_END_ALLOW_THREADS
        result = Py_None;
        Py_INCREF(result);
    }
    PyBuffer_Release(&mb); PyBuffer_Release(&base); PyBuffer_Release(&lin);
    for (int r = 0; r < 6; r++)
        PyBuffer_Release(&prof[r]);
    PyBuffer_Release(&params); PyBuffer_Release(&limits); PyBuffer_Release(&peaks);
    PyBuffer_Release(&windows);
    return result;
}

static PyMethodDef methods[] = {
    {"line_peaks", line_peaks, METH_VARARGS,
     "Joint peaks and over-limit windows of short straight moves (see the module source)."},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {PyModuleDef_HEAD_INIT, "_lines", NULL, -1, methods};

PyMODINIT_FUNC PyInit__lines(void) { return PyModule_Create(&module); }
