/* The Orthoglide's two steps that cost in numpy (pkmcheck.mechanisms.orthoglide), one
 * call each over a stack, without the GIL. Optional: without a C compiler at install
 * time numpy computes them.
 *
 * singular_values(m, out) -> None
 *
 *   m    float64 (K, 9): 3x3 matrices, row major
 *   out  float64 (K, 3), out: their singular values, descending (_jacobi3.h's one-sided
 *        Jacobi iteration); NaN for a matrix with a non-finite entry. LAPACK's batched
 *        SVD (numpy.linalg.svd) gives the same values to a few units of 2^-53 of each
 *        matrix's Frobenius norm; this is five times faster on 200,000 matrices.
 *
 * leg_boxes(legs, lo, hi, t_lo, t_hi, n_lo, n_hi, r_lo, r_hi, m_lo, m_hi) -> None
 *
 *   legs     float64 (24,): per leg i at 8 i its rail's origin (3), direction (3),
 *            length and working mode
 *   lo, hi   float64 (K, 3): boxes of base-frame points, mm, finite
 *   t_lo, t_hi, r_lo, r_hi
 *            float64 (K, 3), out; n_lo, n_hi, m_lo, m_hi float64 (K, 9), out: the legs'
 *            ranges and J^-1's entries over each box (_orthoglide_legs.h: the numpy
 *            expressions of OrthoglideMechanism._leg_boxes and _inverse_jacobian_box,
 *            the same bits)
 */
#include "../_buffer.h"
#include "../_jacobi3.h"
#include "../_orthoglide_legs.h"

static PyObject *singular_values(PyObject *self, PyObject *args)
{
    Py_buffer b[2]; /* m, out */
    (void)self;
    if (buffers(args, 1, 1, b))
        return NULL;
    const Py_ssize_t d = (Py_ssize_t)sizeof(double), K = b[0].len / (9 * d);
    int bad = check(&b[0], 9 * K, d, "m") || check(&b[1], 3 * K, d, "out");
    if (!bad) {
        const double *m = b[0].buf;
        double *out = b[1].buf;
        Py_BEGIN_ALLOW_THREADS
        for (Py_ssize_t k = 0; k < K; k++) {
            const double *mk = m + 9 * k;
            int finite = 1;
            for (int e = 0; e < 9; e++)
                finite &= isfinite(mk[e]) != 0;
            if (finite) {
                singular_values_3x3(mk, out + 3 * k);
            } else {
                out[3 * k] = out[3 * k + 1] = out[3 * k + 2] = NAN;
            }
        }
        Py_END_ALLOW_THREADS
    }
    return released(b, 2, bad);
}

static PyObject *leg_boxes(PyObject *self, PyObject *args)
{
    enum { IN = 3, OUT = 8 };
    /* legs, lo, hi; t_lo, t_hi, n_lo, n_hi, r_lo, r_hi, m_lo, m_hi */
    Py_buffer b[IN + OUT];
    static const Py_ssize_t width[IN + OUT] = {0, 3, 3, 3, 3, 9, 9, 3, 3, 9, 9};
    static const char *names[IN + OUT] = {"legs", "lo", "hi", "t_lo", "t_hi", "n_lo",
                                          "n_hi", "r_lo", "r_hi", "m_lo", "m_hi"};
    (void)self;
    if (buffers(args, IN, OUT, b))
        return NULL;
    const Py_ssize_t d = (Py_ssize_t)sizeof(double), K = b[1].len / (3 * d);
    int bad = check(&b[0], 24, d, "legs");
    for (int e = 1; e < IN + OUT && !bad; e++)
        bad = check(&b[e], width[e] * K, d, names[e]);
    if (!bad) {
        const double *legs = b[0].buf, *lo = b[1].buf, *hi = b[2].buf;
        double *tlo = b[3].buf, *thi = b[4].buf, *rlo = b[7].buf, *rhi = b[8].buf;
        double (*nlo)[3] = b[5].buf, (*nhi)[3] = b[6].buf; /* (K * 3, 3): row major */
        double *mlo = b[9].buf, *mhi = b[10].buf;
        Py_BEGIN_ALLOW_THREADS
        for (Py_ssize_t k = 0; k < K; k++) {
            double n2hi[3];
            int finite;
            orthoglide_legs(legs, lo + 3 * k, hi + 3 * k, tlo + 3 * k, thi + 3 * k,
                            nlo + 3 * k, nhi + 3 * k, n2hi, rlo + 3 * k, rhi + 3 * k,
                            mlo + 9 * k, mhi + 9 * k, &finite);
        }
        Py_END_ALLOW_THREADS
    }
    return released(b, IN + OUT, bad);
}

static PyMethodDef methods[] = {
    {"singular_values", singular_values, METH_VARARGS,
     "The singular values of (K, 9) row-major 3x3 matrices, descending, into (K, 3)."},
    {"leg_boxes", leg_boxes, METH_VARARGS,
     "The Orthoglide's legs and J^-1's entries over boxes (see the module source)."},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {PyModuleDef_HEAD_INIT, "_orthoglide", NULL, -1, methods};

PyMODINIT_FUNC PyInit__orthoglide(void) { return PyModule_Create(&module); }
