/* The interpreter's merging of nearly collinear feed moves in G64 Q, in C: the greedy
 * scan of LinuxCNC's emccanon.cc (see_segment, linkable, flush_segments), one pass over
 * the chain points. pkmcheck.planner.naivecam prepares the points and has the same scan
 * in numpy (its fallback); both compute each distance with the same operations in the
 * same order (no contraction into fused multiply-adds: setup.py), so their answers are
 * the same bit for bit.
 *
 * chain_segments(points, origin, fresh, q, segment)
 *   points (M, 3) float64: each chain point (a feed line's end, or a half of an arc the
 *     interpreter turns into two lines);
 *   origin (M, 3) float64: where the move to each point starts;
 *   fresh (M,) uint8: 1 where the chain is flushed before the point whatever its
 *     geometry (a rapid, an arc, a feed, mode or offset change, a dwell before it, a
 *     mode that does not link: not G64, or Q 0);
 *   q (M,) float64: the naive CAM tolerance in force at each point, mm;
 *   segment (M,) int64, written: the index of the segment each point ends in, from 0.
 */
#include <math.h>
#include <stdint.h>

#include "../_buffer.h"

/* LinuxCNC's bound on a chain: linkable refuses a point once 101 are chained */
#define MAX_CHAINED 100

/* linkable: whether every chained point p[first..last] lies within tol of the segment
 * from b to x (the projection clamped to it) */
static int linkable(const double *p, Py_ssize_t first, Py_ssize_t last, const double *b,
                    const double *x, double tol)
{
    double m[3] = {x[0] - b[0], x[1] - b[1], x[2] - b[2]};
    if (m[0] == 0.0 && m[1] == 0.0 && m[2] == 0.0)
        return 0; /* a move back to the chain's start */
    double mm = m[0] * m[0] + m[1] * m[1] + m[2] * m[2];
    for (Py_ssize_t k = first; k <= last; k++) {
        const double *pk = p + 3 * k;
        double r[3] = {pk[0] - b[0], pk[1] - b[1], pk[2] - b[2]};
        double t = (m[0] * r[0] + m[1] * r[1] + m[2] * r[2]) / mm;
        if (t < 0.0)
            t = 0.0;
        if (t > 1.0)
            t = 1.0;
        double e[3] = {pk[0] - (b[0] + t * m[0]), pk[1] - (b[1] + t * m[1]),
                       pk[2] - (b[2] + t * m[2])};
        if (sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2]) > tol)
            return 0;
    }
    return 1;
}

static PyObject *chain_segments(PyObject *self, PyObject *args)
{
    Py_buffer points, origin, fresh, q, segment;
    (void)self;
    if (!PyArg_ParseTuple(args, "y*y*y*y*w*", &points, &origin, &fresh, &q, &segment))
        return NULL;
    const Py_ssize_t d = (Py_ssize_t)sizeof(double), n = q.len / d;
    PyObject *result = NULL;
    if (!(check(&points, 3 * n, d, "points") || check(&origin, 3 * n, d, "origin")
          || check(&fresh, n, 1, "fresh")
          || check(&segment, n, (Py_ssize_t)sizeof(int64_t), "segment"))) {
        const double *p = points.buf, *o = origin.buf, *tol = q.buf;
        const uint8_t *f = fresh.buf;
        int64_t *seg = segment.buf;
        Py_BEGIN_ALLOW_THREADS
        int64_t current = -1;
        Py_ssize_t first = 0; /* the chain's first point: its origin is the chain's start */
        for (Py_ssize_t j = 0; j < n; j++) {
            if (j == 0 || f[j] || j - first > MAX_CHAINED
                || !linkable(p, first, j - 1, o + 3 * first, p + 3 * j, tol[j])) {
                current++;
                first = j;
            }
            seg[j] = current;
        }
        Py_END_ALLOW_THREADS
        result = Py_None;
        Py_INCREF(result);
    }
    PyBuffer_Release(&points); PyBuffer_Release(&origin); PyBuffer_Release(&fresh);
    PyBuffer_Release(&q); PyBuffer_Release(&segment);
    return result;
}

static PyMethodDef methods[] = {
    {"chain_segments", chain_segments, METH_VARARGS,
     "The segment each chain point of G64 Q ends in (see the module source)."},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {PyModuleDef_HEAD_INIT, "_naivecam", NULL, -1, methods};

PyMODINIT_FUNC PyInit__naivecam(void) { return PyModule_Create(&module); }
