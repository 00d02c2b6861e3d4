/* Breadth-first depths on CSR arrays, one search per source, without the GIL.
 *
 * fill(indptr, indices, sources, out, unreachable)
 *   indptr   int32[V + 1], indices int32[E]: the directed arcs u -> indices[indptr[u]:indptr[u+1]]
 *            (an arc u -> u, a self-loop, reaches nothing new);
 *   sources  int32[S];
 *   out      int16 or int32 [S, V], C-contiguous, written: out[s, v] = the number of arcs on a
 *            shortest path from sources[s] to v, `unreachable` where there is none (an int16
 *            table must reach every vertex: ValueError otherwise).
 *
 * The plain first-in first-out search: every vertex is labelled when first reached, one more
 * than the vertex it was reached from (the row itself, -1 before, marks what is reached).  The GIL is released for the whole loop, so that threads
 * may fill disjoint blocks of one table at once.  Raises ValueError on inconsistent shapes or an
 * index out of range (checked before the loop).
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

static int check_buffer(Py_buffer *b, Py_ssize_t itemsize, const char *name) {
    if (b->itemsize != itemsize || !PyBuffer_IsContiguous(b, 'C')) {
        PyErr_Format(PyExc_ValueError, "%s: expected a C-contiguous buffer of %zd-byte items",
                     name, itemsize);
        return -1;
    }
    return 0;
}

/* One search per source; the row itself marks what is reached (-1 before), so that the inner
 * loop reads one array. */
#define SEARCH(T)                                                                         \
    for (Py_ssize_t s = 0; s < S; s++) {                                                  \
        T *row = (T *)out_p + s * V;                                                      \
        int32_t src = src_p[s];                                                           \
        memset(row, 0xff, sizeof(T) * (size_t)V);                                         \
        Py_ssize_t head = 0, tail = 0;                                                    \
        queue[tail++] = src;                                                              \
        row[src] = 0;                                                                     \
        while (head < tail) {                                                             \
            int32_t u = queue[head++];                                                    \
            T du = (T)(row[u] + 1);                                                       \
            for (const int32_t *p = ix + ip[u], *end = ix + ip[u + 1]; p < end; p++) {    \
                int32_t w = *p;                                                           \
                if (row[w] < 0) {                                                         \
                    row[w] = du;                                                          \
                    queue[tail++] = w;                                                    \
                }                                                                         \
            }                                                                             \
        }                                                                                 \
        if (tail < V) {                                                                   \
            if (sizeof(T) == 2) {                                                         \
                short_unreached = 1;                                                      \
                break;                                                                    \
            }                                                                             \
            for (Py_ssize_t v = 0; v < V; v++)                                            \
                if (row[v] < 0) row[v] = (T)unreachable;                                  \
        }                                                                                 \
    }

static PyObject *fill(PyObject *self, PyObject *args) {
    Py_buffer indptr, indices, sources, out;
    long unreachable;
    if (!PyArg_ParseTuple(args, "y*y*y*w*l", &indptr, &indices, &sources, &out, &unreachable))
        return NULL;
    PyObject *result = NULL;
    int32_t *queue = NULL;
    int short_unreached = 0;
    if (check_buffer(&indptr, 4, "indptr") || check_buffer(&indices, 4, "indices")
        || check_buffer(&sources, 4, "sources"))
        goto done;
    Py_ssize_t V = indptr.len / 4 - 1, E = indices.len / 4, S = sources.len / 4;
    Py_ssize_t width = out.itemsize;
    if (V < 0 || (width != 2 && width != 4) || !PyBuffer_IsContiguous(&out, 'C')
        || out.len != S * V * width) {
        PyErr_SetString(PyExc_ValueError, "out: expected a C-contiguous int16 or int32 [S, V]");
        goto done;
    }
    const int32_t *ip = indptr.buf, *ix = indices.buf, *src_p = sources.buf;
    if (V >= 0 && (ip[0] != 0 || ip[V] != E)) {
        PyErr_SetString(PyExc_ValueError, "indptr does not span indices");
        goto done;
    }
    for (Py_ssize_t u = 0; u < V; u++)
        if (ip[u] > ip[u + 1]) {
            PyErr_SetString(PyExc_ValueError, "indptr is not increasing");
            goto done;
        }
    for (Py_ssize_t k = 0; k < E; k++)
        if (ix[k] < 0 || ix[k] >= V) {
            PyErr_SetString(PyExc_ValueError, "an index is out of range");
            goto done;
        }
    for (Py_ssize_t s = 0; s < S; s++)
        if (src_p[s] < 0 || src_p[s] >= V) {
            PyErr_SetString(PyExc_ValueError, "a source is out of range");
            goto done;
        }
    queue = malloc(sizeof(int32_t) * (size_t)(V > 0 ? V : 1));
    if (!queue) {
        PyErr_NoMemory();
        goto done;
    }
    void *out_p = out.buf;
    Py_BEGIN_ALLOW_THREADS
    if (width == 2) {
        SEARCH(int16_t)
    } else {
        SEARCH(int32_t)
    }
    Py_END_ALLOW_THREADS
    if (short_unreached) {
        PyErr_SetString(PyExc_ValueError, "a vertex is unreachable: an int16 table cannot hold it");
        goto done;
    }
    result = Py_None;
    Py_INCREF(result);
done:
    free(queue);
    PyBuffer_Release(&indptr);
    PyBuffer_Release(&indices);
    PyBuffer_Release(&sources);
    PyBuffer_Release(&out);
    return result;
}

static PyMethodDef methods[] = {
    {"fill", fill, METH_VARARGS,
     "fill(indptr, indices, sources, out, unreachable): breadth-first depths from each source "
     "into the rows of out (int16 or int32 [S, V]), without the GIL."},
    {NULL, NULL, 0, NULL}};

static struct PyModuleDef module = {PyModuleDef_HEAD_INIT, "_bfs",
                                    "Breadth-first depths on CSR arrays (C).", -1, methods};

PyMODINIT_FUNC PyInit__bfs(void) { return PyModule_Create(&module); }
