/* The word scan of pkmcheck.gcode.words in one pass over the bytes: the compiled form of
 * _read_words' whole-array passes (optional: without a C compiler at install time the
 * numpy passes run, and the tests hold the two to the same tables).
 *
 * scan(buf, classes, class_table, pairs, letters, starts, columns, bad_line, comment_break,
 *      n_index, g_index) -> cut_line
 *
 *   buf            the padded chunk (bytes)
 *   classes        its byte classes, plain comments already blanked (bytes-like, len(buf)),
 *                  or None: then each byte's class is class_table's (a chunk without
 *                  comments: no pass to make them)
 *   class_table    words._CLASS: the class of each byte value (256 bytes)
 *   pairs          words._PAIR: flags EVENT (1) and BROKEN (2) of each pair code
 *                  8 * class(byte k) + class(byte k + 1)  (256 bytes)
 *   letters        words._LETTER_INDEX as bytes: the column of each letter byte (256)
 *   starts         int64 offsets of the nl lines in buf
 *   columns        float64 (NLET, nl + 1), C order, NaN-filled: written (NLET <= 32)
 *   bad_line       bool (nl + 1,), False-filled: written
 *   comment_break  offset of the first byte a comment breaks at, or -1
 *   n_index, g_index  the columns of N and G
 *
 * The rules are words.py's: the first BROKEN pair (or the comment break) cuts the lines;
 * before the cut, letters and number ends alternate as EVENT pairs; a number is read from
 * its characters (at most MAX_WIDTH = 16, at most 15 digits, at most one dot) as the exact
 * integer mantissa divided by the power of ten of its fraction (one correctly rounded
 * division of two exact doubles: the value float() and strtod give); a line is bad with a
 * bad number, a letter twice, N other than a plain integer first on its line, or G other
 * than 0-3. The GIL is released during the pass: the buffers are the caller's, unchanged.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <math.h>
#include <stdint.h>
#include <string.h>

#define EVENT 1
#define BROKEN 2
#define MAX_WIDTH 16
#define MAX_DIGITS 15

static const double POW10[MAX_WIDTH + 2] = {
    1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9,
    1e10, 1e11, 1e12, 1e13, 1e14, 1e15, 1e16, 1e17,
};

/* The last line (index) whose start is <= pos: numpy.searchsorted(starts, pos, "right") - 1. */
static Py_ssize_t line_at(const int64_t *starts, Py_ssize_t nl, Py_ssize_t pos)
{
    Py_ssize_t lo = 0, hi = nl; /* first index with starts[i] > pos lies in [lo, hi] */
    while (lo < hi) {
        Py_ssize_t mid = lo + (hi - lo) / 2;
        if (starts[mid] <= pos)
            lo = mid + 1;
        else
            hi = mid;
    }
    return lo - 1;
}

static Py_ssize_t scan_words(const unsigned char *buf, const unsigned char *cls,
                             const unsigned char *class_table, Py_ssize_t n,
                             const unsigned char *pairs, const unsigned char *letters,
                             const int64_t *starts, Py_ssize_t nl, double *columns,
                             int nlet, unsigned char *bad_line, Py_ssize_t comment_break,
                             int n_index, int g_index)
{
    Py_ssize_t row = nl + 1; /* a column's length in `columns` */
    /* One pass: the pairs are read up to the first BROKEN one (or the comment break), and
     * the words met meanwhile are read at once (those of the line the break falls on
     * too: it is marked bad, and a bad line's words are not read) */
    Py_ssize_t comment_pair = comment_break - 1 >= 0 ? comment_break - 1 : -1;
    Py_ssize_t limit = n - 1; /* pairs k, k + 1 for k < limit */
    if (comment_pair >= 0 && comment_pair < limit)
        limit = comment_pair;
    Py_ssize_t broken = -1;
    Py_ssize_t line = 0;         /* the line of the word being read */
    Py_ssize_t prev_line = -1;   /* the line of the previous word */
    unsigned seen = 0;           /* letters met on `line` */
    Py_ssize_t lp = -1;          /* the letter of the word being read, or -1 */
    unsigned next = n ? (cls ? cls[0] : class_table[buf[0]]) : 0;
    for (Py_ssize_t k = 0; k < limit; k++) {
        unsigned here = next;
        next = cls ? cls[k + 1] : class_table[buf[k + 1]];
        unsigned char flags = pairs[8 * here + next];
        if (!flags)
            continue;
        if (flags & BROKEN) {
            broken = k;
            break;
        }
        if (lp < 0) {
            lp = k;
            continue;
        }
        /* a word: letter at lp, number buf[lp + 1 .. k] */
        Py_ssize_t length = k - lp;
        while (line + 1 < nl && starts[line + 1] <= lp)
            line++;
        int let = letters[buf[lp]];
        int bad = length > MAX_WIDTH;
        if (let >= nlet) { /* not a letter of the table: the class table rules it out */
            bad_line[line] = 1;
            prev_line = line;
            lp = -1;
            continue;
        }
        uint64_t mantissa = 0;
        int ndots = 0, ndigits = 0, frac = 0;
        unsigned char first = buf[lp + 1];
        int negative = first == '-';
        int sign = negative || first == '+';
        if (!bad) {
            for (Py_ssize_t j = lp + 1 + sign; j <= k; j++) {
                unsigned char c = buf[j];
                if (c == '.') {
                    ndots++;
                } else {
                    mantissa = mantissa * 10 + (uint64_t)(c - '0');
                    ndigits++;
                    frac += ndots > 0;
                }
            }
            bad = ndots > 1 || ndigits < 1 || ndigits > MAX_DIGITS;
        }
        double value = NAN;
        if (!bad)
            value = (double)mantissa / (negative ? -POW10[frac] : POW10[frac]);
        if (line != prev_line)
            seen = 0;
        if (bad || (seen >> let) & 1u)
            bad_line[line] = 1;
        seen |= 1u << let;
        if (let == n_index && (line == prev_line || ndots > 0 || sign))
            bad_line[line] = 1;
        if (let == g_index && !(value == 0.0 || value == 1.0 || value == 2.0 || value == 3.0))
            bad_line[line] = 1;
        columns[let * row + line] = value;
        prev_line = line;
        lp = -1;
    }
    if (broken < 0 && comment_pair >= 0)
        broken = comment_pair; /* the comment break came first */
    Py_ssize_t cut_line = broken < 0 ? nl : line_at(starts, nl, broken + 1);
    if (cut_line < 0) /* a break before the first line (the padding rules it out) */
        cut_line = 0;
    Py_ssize_t cut = cut_line >= nl ? n : (Py_ssize_t)starts[cut_line];
    if (lp >= 0 && lp < cut) { /* a letter without its number: the structure check rules it out */
        memset(bad_line, 1, (size_t)(nl + 1));
        return 0;
    }
    for (Py_ssize_t i = cut_line; i <= nl; i++)
        bad_line[i] = 1;
    return cut_line;
}

static PyObject *scan(PyObject *self, PyObject *args)
{
    Py_buffer buf, cls = {0}, table, pairs, letters, starts, columns, bad_line;
    PyObject *cls_obj;
    Py_ssize_t comment_break;
    int n_index, g_index;
    (void)self;
    if (!PyArg_ParseTuple(args, "y*Oy*y*y*y*w*w*nii", &buf, &cls_obj, &table, &pairs, &letters,
                          &starts, &columns, &bad_line, &comment_break, &n_index, &g_index))
        return NULL;
    int have_cls = cls_obj != Py_None;
    PyObject *result = NULL;
    if (have_cls && PyObject_GetBuffer(cls_obj, &cls, PyBUF_SIMPLE) < 0) {
        have_cls = 0;
        goto done;
    }
    Py_ssize_t nl = starts.len / (Py_ssize_t)sizeof(int64_t);
    Py_ssize_t column_bytes = (Py_ssize_t)sizeof(double) * (nl + 1);
    Py_ssize_t nlet = columns.len / column_bytes;
    if ((have_cls && cls.len != buf.len) || table.len != 256 || pairs.len != 256
        || letters.len != 256 || starts.len % (Py_ssize_t)sizeof(int64_t) != 0
        || columns.len != nlet * column_bytes || nlet < 1 || nlet > 32
        || bad_line.len != nl + 1 || n_index < 0 || n_index >= nlet || g_index < 0
        || g_index >= nlet) {
        PyErr_SetString(PyExc_ValueError, "scan: buffers of inconsistent sizes");
    } else if ((uintptr_t)starts.buf % sizeof(int64_t) || (uintptr_t)columns.buf % sizeof(double)) {
        PyErr_SetString(PyExc_ValueError, "scan: starts and columns must be aligned arrays");
    } else {
        Py_ssize_t cut_line = -1;
        int valid = 1;
        const unsigned char *c = have_cls ? cls.buf : table.buf;
        Py_ssize_t nc = have_cls ? cls.len : 256;
        const int64_t *st = starts.buf;
        Py_BEGIN_ALLOW_THREADS
        /* the contract, checked so that no input reads outside the buffers: classes 0-7
         * (they index the 64 pair codes), line starts ascending inside the chunk */
        unsigned char any = 0;
        for (Py_ssize_t k = 0; k < nc; k++)
            any |= c[k];
        valid = any < 8;
        for (Py_ssize_t i = 0; i < nl && valid; i++)
            valid = st[i] >= 0 && st[i] <= buf.len && (i == 0 || st[i] >= st[i - 1]);
        if (valid)
            cut_line = scan_words(buf.buf, have_cls ? cls.buf : NULL, table.buf, buf.len,
                                  pairs.buf, letters.buf, starts.buf, nl, columns.buf,
                                  (int)nlet, bad_line.buf, comment_break, n_index, g_index);
        Py_END_ALLOW_THREADS
        if (valid)
            result = PyLong_FromSsize_t(cut_line);
        else
            PyErr_SetString(PyExc_ValueError,
                            "scan: a class above 7, or line starts not ascending in the chunk");
    }
done:
    if (have_cls)
        PyBuffer_Release(&cls);
    PyBuffer_Release(&buf);
    PyBuffer_Release(&table);
    PyBuffer_Release(&pairs);
    PyBuffer_Release(&letters);
    PyBuffer_Release(&starts);
    PyBuffer_Release(&columns);
    PyBuffer_Release(&bad_line);
    return result;
}

static PyMethodDef methods[] = {
    {"scan", scan, METH_VARARGS, "The words of a chunk of plain lines (see the module's source)."},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT, "_wordscan",
    "The compiled word scan of pkmcheck.gcode.words.", -1, methods,
    NULL, NULL, NULL, NULL,
};

PyMODINIT_FUNC PyInit__wordscan(void)
{
    return PyModule_Create(&module);
}
