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
    Py_buffer mb, ob;
    (void)self;
    if (!PyArg_ParseTuple(args, "y*w*", &mb, &ob))
        return NULL;
    const Py_ssize_t d = (Py_ssize_t)sizeof(double);
    Py_ssize_t K = mb.len / (9 * d);
    PyObject *result = NULL;
    if (!(check(&mb, 9 * K, d, "m") || check(&ob, 3 * K, d, "out"))) {
        const double *m = mb.buf;
        double *out = ob.buf;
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
        result = Py_None;
        Py_INCREF(result);
    }
    PyBuffer_Release(&mb);
    PyBuffer_Release(&ob);
    return result;
}

static PyObject *leg_boxes(PyObject *self, PyObject *args)
{
    Py_buffer lb, lob, hib, b[8];
    (void)self;
    if (!PyArg_ParseTuple(args, "y*y*y*w*w*w*w*w*w*w*w*", &lb, &lob, &hib, &b[0], &b[1],
                          &b[2], &b[3], &b[4], &b[5], &b[6], &b[7]))
        return NULL;
    const Py_ssize_t d = (Py_ssize_t)sizeof(double);
    Py_ssize_t K = lob.len / (3 * d);
    /* t_lo, t_hi, n_lo, n_hi, r_lo, r_hi, m_lo, m_hi: items per box */
    static const Py_ssize_t width[8] = {3, 3, 9, 9, 3, 3, 9, 9};
    static const char *names[8] = {"t_lo", "t_hi", "n_lo", "n_hi", "r_lo", "r_hi", "m_lo",
                                   "m_hi"};
    int bad = check(&lb, 24, d, "legs") || check(&lob, 3 * K, d, "lo")
        || check(&hib, 3 * K, d, "hi");
    for (int e = 0; e < 8 && !bad; e++)
        bad = check(&b[e], width[e] * K, d, names[e]);
    PyObject *result = NULL;
    if (!bad) {
        const double *legs = lb.buf, *lo = lob.buf, *hi = hib.buf;
        double *tlo = b[0].buf, *thi = b[1].buf, *nlo = b[2].buf, *nhi = b[3].buf;
        double *rlo = b[4].buf, *rhi = b[5].buf, *mlo = b[6].buf, *mhi = b[7].buf;
        Py_BEGIN_ALLOW_THREADS
        for (Py_ssize_t k = 0; k < K; k++) {
            double n_lo[3][3], n_hi[3][3], n2hi[3];
            int finite;
            orthoglide_legs(legs, lo + 3 * k, hi + 3 * k, tlo + 3 * k, thi + 3 * k, n_lo,
                            n_hi, n2hi, rlo + 3 * k, rhi + 3 * k, mlo + 9 * k, mhi + 9 * k,
                            &finite);
            for (int i = 0; i < 3; i++)
                for (int j = 0; j < 3; j++) {
                    nlo[9 * k + 3 * i + j] = n_lo[i][j];
                    nhi[9 * k + 3 * i + j] = n_hi[i][j];
                }
        }
        Py_END_ALLOW_THREADS
        result = Py_None;
        Py_INCREF(result);
    }
    PyBuffer_Release(&lb);
    PyBuffer_Release(&lob);
    PyBuffer_Release(&hib);
    for (int e = 0; e < 8; e++)
        PyBuffer_Release(&b[e]);
    return result;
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
