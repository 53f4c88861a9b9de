/* The singular values of a stack of 3x3 matrices (pkmcheck.mechanisms.orthoglide's
 * singular_values), by _jacobi3.h's one-sided Jacobi iteration, without the GIL.
 * Optional: without a C compiler at install time LAPACK's batched SVD (numpy.linalg.svd)
 * gives the same values to a few units of 2^-53 of each matrix's Frobenius norm; this
 * is five times faster on 200,000 matrices.
 *
 * singular_values(m, out) -> None
 *
 *   m    float64 (K, 9): the matrices, row major
 *   out  float64 (K, 3), out: their singular values, descending; NaN for a matrix with
 *        a non-finite entry
 */
#include "../_buffer.h"
#include "../_jacobi3.h"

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

static PyMethodDef methods[] = {
    {"singular_values", singular_values, METH_VARARGS,
     "The singular values of (K, 9) row-major 3x3 matrices, descending, into (K, 3)."},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {PyModuleDef_HEAD_INIT, "_svd3", NULL, -1, methods};

PyMODINIT_FUNC PyInit__svd3(void) { return PyModule_Create(&module); }
