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
 *
 * mapped_parts(owner, second, halved, segment, kept, row_of_segment, row_of_kept, head,
 *              length, part_motion, part_row, share, before, offset, part_length,
 *              first_part, total, parts)
 *   the map of the queued segments back to the programmed motions
 *   (QueuedRows.mapped: its numpy expressions, operation by operation, the same bits):
 *   owner, segment (M,) int64, second, halved (M,) uint8: the chain points' motions,
 *     segments, and whether each is an arc's second half or a half at all;
 *   kept (K,) int64: the motions queued as they are; row_of_segment (S,), row_of_kept
 *     (K,) int64 their rows; head (S,) int64 each merged segment's first chain point;
 *   length (N,) float64: the programmed motions' lengths, mm;
 *   part_motion, part_row (M + K,) int64, share, before, offset, part_length (M + K,)
 *     float64, first_part (N,) int64, written: NaiveCamSegments' columns;
 *   total (R,) float64, parts (R,) int64: scratch, R the rows.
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

static PyObject *mapped_parts(PyObject *self, PyObject *args)
{
    enum { IN = 9, OUT = 9 };
    /* in: owner, second, halved, segment, kept, row_of_segment, row_of_kept, head,
     * length; out: part_motion, part_row, share, before, offset, part_length,
     * first_part, total, parts */
    Py_buffer b[IN + OUT];
    (void)self;
    if (buffers(args, IN, OUT, b))
        return NULL;
    const Py_ssize_t d = (Py_ssize_t)sizeof(double), q = (Py_ssize_t)sizeof(int64_t);
    const Py_ssize_t m = b[0].len / q, k = b[4].len / q, s = b[5].len / q, n = b[8].len / d;
    const Py_ssize_t rows = b[16].len / d, p = m + k;
    int bad = check(&b[1], m, 1, "second") || check(&b[2], m, 1, "halved")
              || check(&b[3], m, q, "segment") || check(&b[6], k, q, "row_of_kept")
              || check(&b[7], s, q, "head") || check(&b[9], p, q, "part_motion")
              || check(&b[10], p, q, "part_row") || check(&b[11], p, d, "share")
              || check(&b[12], p, d, "before") || check(&b[13], p, d, "offset")
              || check(&b[14], p, d, "part_length") || check(&b[15], n, q, "first_part")
              || check(&b[17], rows, q, "parts");
    if (!bad) {
        const int64_t *owner = b[0].buf, *segment = b[3].buf, *kept = b[4].buf;
        const int64_t *row_of_segment = b[5].buf, *row_of_kept = b[6].buf, *head = b[7].buf;
        const uint8_t *second = b[1].buf, *halved = b[2].buf;
        const double *length = b[8].buf;
        int64_t *part_motion = b[9].buf, *part_row = b[10].buf, *first_part = b[15].buf;
        int64_t *parts = b[17].buf;
        double *share = b[11].buf, *before = b[12].buf, *offset = b[13].buf;
        double *part_length = b[14].buf, *total = b[16].buf;
        /* every index read is checked first (and each point's head at or before it): a
         * bad one is an IndexError, not a crash */
        Py_ssize_t wrong = -1;
        for (Py_ssize_t j = 0; j < m && wrong < 0; j++)
            if (owner[j] < 0 || owner[j] >= n || segment[j] < 0 || segment[j] >= s
                || row_of_segment[segment[j]] < 0 || row_of_segment[segment[j]] >= rows
                || head[segment[j]] < 0 || head[segment[j]] > j)
                wrong = j;
        for (Py_ssize_t j = 0; j < k && wrong < 0; j++)
            if (kept[j] < 0 || kept[j] >= n || row_of_kept[j] < 0 || row_of_kept[j] >= rows)
                wrong = m + j;
        if (wrong >= 0) {
            PyErr_Format(PyExc_IndexError, "part %zd: an index out of range", wrong);
            bad = 1;
        } else {
            Py_BEGIN_ALLOW_THREADS
            for (Py_ssize_t r = 0; r < rows; r++) {
                total[r] = 0.0;
                parts[r] = 0;
            }
            for (Py_ssize_t j = 0; j < m; j++) {
                double ol = length[owner[j]];
                part_motion[j] = owner[j];
                part_row[j] = row_of_segment[segment[j]];
                part_length[j] = halved[j] ? ol / 2 : ol;
                offset[j] = second[j] ? ol / 2 : 0.0;
            }
            for (Py_ssize_t j = 0; j < k; j++) {
                part_motion[m + j] = kept[j];
                part_row[m + j] = row_of_kept[j];
                part_length[m + j] = length[kept[j]];
                offset[m + j] = 0.0;
            }
            /* np.bincount: each row's sum in the parts' order */
            for (Py_ssize_t j = 0; j < p; j++) {
                total[part_row[j]] += part_length[j];
                parts[part_row[j]] += 1;
            }
            for (Py_ssize_t j = 0; j < p; j++) {
                double t = total[part_row[j]];
                share[j] = t > 0 ? part_length[j] / t : 1.0 / (double)parts[part_row[j]];
            }
            /* before: the inclusive running sum of the chain points' shares less their
             * own (np.cumsum(s) - s), less that of their segment's head */
            double run = 0.0;
            for (Py_ssize_t j = 0; j < m; j++) {
                run += share[j];
                before[j] = run - share[j];
            }
            /* downwards: a point's head comes before it (checked), so it is read before
             * it is written */
            for (Py_ssize_t j = m - 1; j >= 0; j--)
                before[j] = before[j] - before[head[segment[j]]];
            for (Py_ssize_t j = 0; j < k; j++)
                before[m + j] = 0.0;
            for (Py_ssize_t j = 0; j < m; j++)
                if (!second[j])
                    first_part[owner[j]] = j;
            for (Py_ssize_t j = 0; j < k; j++)
                first_part[kept[j]] = m + j;
            Py_END_ALLOW_THREADS
        }
    }
    return released(b, IN + OUT, bad);
}

static PyMethodDef methods[] = {
    {"chain_segments", chain_segments, METH_VARARGS,
     "The segment each chain point of G64 Q ends in (see the module source)."},
    {"mapped_parts", mapped_parts, METH_VARARGS,
     "The queued segments' map back to the programmed motions (see the module source)."},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {PyModuleDef_HEAD_INIT, "_naivecam", NULL, -1, methods};

PyMODINIT_FUNC PyInit__naivecam(void) { return PyModule_Create(&module); }
