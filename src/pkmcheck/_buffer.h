/* The check every compiled pass of pkmcheck makes of the buffers numpy hands it
 * (planner/_lines.c, planner/_bisect.c, validate/_spatial.c), and the taking and
 * releasing of a call's buffers in one go (planner/_chain.c, planner/_naivecam.c,
 * mechanisms/_orthoglide.c): one definition. */
#ifndef PKMCHECK_BUFFER_H
#define PKMCHECK_BUFFER_H

#define PY_SSIZE_T_CLEAN
#include <Python.h>

/* a ValueError unless the buffer holds n items of size bytes */
static int check(Py_buffer *b, Py_ssize_t n, Py_ssize_t size, const char *name)
{
    if (b->len != n * size) {
        PyErr_Format(PyExc_ValueError, "%s: expected %zd items, got %zd bytes", name, n,
                     b->len);
        return -1;
    }
    return 0;
}

/* the first n_in + n_out items of args as buffers, the inputs read-only and the outputs
 * writable (contiguous either way); -1 with an exception set, none kept, otherwise */
static inline int buffers(PyObject *args, Py_ssize_t n_in, Py_ssize_t n_out, Py_buffer *b)
{
    if (!PyTuple_Check(args) || PyTuple_GET_SIZE(args) < n_in + n_out) {
        PyErr_Format(PyExc_TypeError, "expected %zd buffers", n_in + n_out);
        return -1;
    }
    for (Py_ssize_t i = 0; i < n_in + n_out; i++) {
        if (PyObject_GetBuffer(PyTuple_GET_ITEM(args, i), &b[i],
                               i < n_in ? PyBUF_SIMPLE : PyBUF_WRITABLE) < 0) {
            while (i-- > 0)
                PyBuffer_Release(&b[i]);
            return -1;
        }
    }
    return 0;
}

/* the buffers released; None, or NULL when the call failed (its exception set) */
static inline PyObject *released(Py_buffer *b, Py_ssize_t count, int failed)
{
    for (Py_ssize_t i = 0; i < count; i++)
        PyBuffer_Release(&b[i]);
    if (failed)
        return NULL;
    Py_RETURN_NONE;
}

#endif
