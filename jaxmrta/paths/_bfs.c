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
 *
 * near(indptr, indices, sources, start_at, radius) -> (robots, columns, depths) as bytes
 *   the same search from each source, stopped below depth `radius` (the vertices within
 *   `radius` are labelled, none beyond); start_at int32[V] is the robot starting on each vertex
 *   (-1: none).  Every labelled vertex v with start_at[v] = i >= 0 gives one entry
 *   (i, s, depth), s the source's position in `sources`: three int32 arrays, source by source,
 *   each source's in search order.  The GIL is released.
 *
 * path(indptr, indices, goal, start, scratch, removed) -> tuple of vertices, or None
 *   the canonical shortest path from `start` to `goal` on the graph less the undirected edges
 *   `removed` (int32[2k]: k pairs u, v, either order; both arcs of each are skipped): at each
 *   vertex the first arc in CSR order (the lowest-index neighbour, for sorted lists) to a vertex
 *   one step closer to `goal`.  The search from `goal` stops once every vertex within
 *   d(start, goal) is labelled, which is all the walk reads.  scratch int32[V] must hold -1
 *   everywhere and is left so.
 *
 * matching_size(n, indptr, indices) -> int
 *   the size of a maximum matching of the bipartite graph whose row r (0..n-1) is adjacent
 *   to the columns indices[indptr[r]:indptr[r+1]] (0..n-1): Hopcroft-Karp (a greedy start,
 *   then phases of a breadth-first layering from the free rows and depth-first augmentations
 *   along it, the depth-first search iterative).  The GIL is released.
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

/* The CSR arrays' shapes; with `deep` also every pointer and index (O(V + E)). */
static int check_csr(Py_buffer *indptr, Py_buffer *indices, Py_ssize_t *V, Py_ssize_t *E,
                     int deep) {
    if (check_buffer(indptr, 4, "indptr") || check_buffer(indices, 4, "indices")) return -1;
    *V = indptr->len / 4 - 1;
    *E = indices->len / 4;
    const int32_t *ip = indptr->buf, *ix = indices->buf;
    if (*V < 0 || ip[0] != 0 || ip[*V] != *E) {
        PyErr_SetString(PyExc_ValueError, "indptr does not span indices");
        return -1;
    }
    if (!deep) return 0;
    for (Py_ssize_t u = 0; u < *V; u++)
        if (ip[u] > ip[u + 1]) {
            PyErr_SetString(PyExc_ValueError, "indptr is not increasing");
            return -1;
        }
    for (Py_ssize_t k = 0; k < *E; k++)
        if (ix[k] < 0 || ix[k] >= *V) {
            PyErr_SetString(PyExc_ValueError, "an index is out of range");
            return -1;
        }
    return 0;
}

typedef struct {
    int32_t *data;
    Py_ssize_t n, cap;
} growing;

static int push(growing *g, int32_t x) {
    if (g->n == g->cap) {
        Py_ssize_t cap = g->cap ? 2 * g->cap : 1024;
        int32_t *d = realloc(g->data, sizeof(int32_t) * (size_t)cap);
        if (!d) return -1;
        g->data = d;
        g->cap = cap;
    }
    g->data[g->n++] = x;
    return 0;
}

static PyObject *near(PyObject *self, PyObject *args) {
    Py_buffer indptr, indices, sources, start_at;
    long radius;
    if (!PyArg_ParseTuple(args, "y*y*y*y*l", &indptr, &indices, &sources, &start_at, &radius))
        return NULL;
    PyObject *result = NULL;
    int32_t *queue = NULL, *label = NULL;
    growing rob = {0}, col = {0}, dep = {0};
    int failed = 0;
    Py_ssize_t V, E;
    if (check_csr(&indptr, &indices, &V, &E, 1) || check_buffer(&sources, 4, "sources")
        || check_buffer(&start_at, 4, "start_at"))
        goto done;
    if (start_at.len / 4 != V) {
        PyErr_SetString(PyExc_ValueError, "start_at: expected int32[V]");
        goto done;
    }
    Py_ssize_t S = sources.len / 4;
    const int32_t *ip = indptr.buf, *ix = indices.buf, *src_p = sources.buf, *at = start_at.buf;
    for (Py_ssize_t s = 0; s < S; s++)
        if (src_p[s] < 0 || src_p[s] >= V) {
            PyErr_SetString(PyExc_ValueError, "a source is out of range");
            goto done;
        }
    queue = malloc(sizeof(int32_t) * (size_t)(V > 0 ? V : 1));
    label = malloc(sizeof(int32_t) * (size_t)(V > 0 ? V : 1));
    if (!queue || !label) {
        PyErr_NoMemory();
        goto done;
    }
    memset(label, 0xff, sizeof(int32_t) * (size_t)V);
    Py_BEGIN_ALLOW_THREADS
    for (Py_ssize_t s = 0; s < S && !failed; s++) {
        Py_ssize_t head = 0, tail = 0;
        int32_t src = src_p[s];
        queue[tail++] = src;
        label[src] = 0;
        while (head < tail) {
            int32_t u = queue[head++];
            if (at[u] >= 0 && (push(&rob, at[u]) || push(&col, (int32_t)s)
                               || push(&dep, label[u]))) {
                failed = 1;
                break;
            }
            if (label[u] >= radius) continue;
            int32_t du = label[u] + 1;
            for (const int32_t *p = ix + ip[u], *end = ix + ip[u + 1]; p < end; p++) {
                int32_t w = *p;
                if (label[w] < 0) {
                    label[w] = du;
                    queue[tail++] = w;
                }
            }
        }
        for (Py_ssize_t q = 0; q < tail; q++) label[queue[q]] = -1;
    }
    Py_END_ALLOW_THREADS
    if (failed) {
        PyErr_NoMemory();
        goto done;
    }
    static char empty[1];
    result = Py_BuildValue("(y#y#y#)", rob.n ? (char *)rob.data : empty, rob.n * 4,
                           col.n ? (char *)col.data : empty, col.n * 4,
                           dep.n ? (char *)dep.data : empty, dep.n * 4);
done:
    free(queue);
    free(label);
    free(rob.data);
    free(col.data);
    free(dep.data);
    PyBuffer_Release(&indptr);
    PyBuffer_Release(&indices);
    PyBuffer_Release(&sources);
    PyBuffer_Release(&start_at);
    return result;
}

/* Whether the arc u -> w is one of the k removed edges (pairs in rm). */
static inline int is_removed(const int32_t *rm, Py_ssize_t k, int32_t u, int32_t w) {
    for (Py_ssize_t q = 0; q < k; q++)
        if ((rm[2 * q] == u && rm[2 * q + 1] == w) || (rm[2 * q] == w && rm[2 * q + 1] == u))
            return 1;
    return 0;
}

static PyObject *path(PyObject *self, PyObject *args) {
    Py_buffer indptr, indices, scratch, removed;
    long goal, start;
    if (!PyArg_ParseTuple(args, "y*y*llw*y*", &indptr, &indices, &goal, &start, &scratch,
                          &removed))
        return NULL;
    PyObject *result = NULL;
    int32_t *queue = NULL;
    Py_ssize_t V, E;
    if (check_csr(&indptr, &indices, &V, &E, 0) || check_buffer(&scratch, 4, "scratch")
        || check_buffer(&removed, 4, "removed"))
        goto done;
    const int32_t *rm = removed.buf;
    Py_ssize_t k = removed.len / 8;
    if (scratch.len / 4 != V || goal < 0 || goal >= V || start < 0 || start >= V) {
        PyErr_SetString(PyExc_ValueError, "scratch: expected int32[V]; goal, start: vertices");
        goto done;
    }
    const int32_t *ip = indptr.buf, *ix = indices.buf;
    int32_t *label = scratch.buf;
    queue = malloc(sizeof(int32_t) * (size_t)V);
    if (!queue) {
        PyErr_NoMemory();
        goto done;
    }
    Py_ssize_t head = 0, tail = 0;
    int bad = 0;
    queue[tail++] = (int32_t)goal;
    label[goal] = 0;
    while (head < tail) {
        int32_t u = queue[head++];
        if (label[start] >= 0 && label[u] >= label[start]) break;  /* within d(start) labelled */
        int32_t du = label[u] + 1;
        if (ip[u] > ip[u + 1] || ip[u] < 0 || ip[u + 1] > E) {
            bad = 1;
            break;
        }
        for (const int32_t *p = ix + ip[u], *end = ix + ip[u + 1]; p < end; p++) {
            int32_t w = *p;
            if (w < 0 || w >= V) {
                bad = 1;
                break;
            }
            if (label[w] < 0 && !(k && is_removed(rm, k, u, w))) {
                label[w] = du;
                queue[tail++] = w;
            }
        }
        if (bad) break;
    }
    int32_t d = bad ? -1 : label[start];
    if (d < 0) {
        result = Py_None;
        Py_INCREF(result);
    } else {
        result = PyTuple_New(d + 1);
        int32_t v = (int32_t)start;
        for (int32_t step = 0; result && step <= d; step++) {
            PyObject *x = PyLong_FromLong(v);
            if (!x) {
                Py_CLEAR(result);
                break;
            }
            PyTuple_SET_ITEM(result, step, x);
            if (step == d) break;
            for (const int32_t *p = ix + ip[v], *end = ix + ip[v + 1]; p < end; p++)
                if (label[*p] == d - step - 1 && !(k && is_removed(rm, k, v, *p))) {
                    v = *p;
                    break;
                }
        }
    }
    for (Py_ssize_t q = 0; q < tail; q++) label[queue[q]] = -1;
    if (bad) {
        Py_CLEAR(result);
        PyErr_SetString(PyExc_ValueError, "the CSR arrays are inconsistent");
    }
done:
    free(queue);
    PyBuffer_Release(&indptr);
    PyBuffer_Release(&indices);
    PyBuffer_Release(&scratch);
    PyBuffer_Release(&removed);
    return result;
}

static PyObject *matching_size(PyObject *self, PyObject *args) {
    Py_buffer indptr, indices;
    Py_ssize_t n;
    if (!PyArg_ParseTuple(args, "ny*y*", &n, &indptr, &indices)) return NULL;
    PyObject *result = NULL;
    int32_t *mr = NULL, *mc = NULL, *dist = NULL, *queue = NULL, *it = NULL, *stack = NULL;
    if (check_buffer(&indptr, 4, "indptr") || check_buffer(&indices, 4, "indices")) goto done;
    Py_ssize_t E = indices.len / 4;
    const int32_t *ip = indptr.buf, *ix = indices.buf;
    if (n < 0 || indptr.len / 4 != n + 1 || ip[0] != 0 || ip[n] != E) {
        PyErr_SetString(PyExc_ValueError, "indptr: expected int32[n + 1] spanning indices");
        goto done;
    }
    for (Py_ssize_t r = 0; r < n; r++)
        if (ip[r] > ip[r + 1]) {
            PyErr_SetString(PyExc_ValueError, "indptr is not increasing");
            goto done;
        }
    for (Py_ssize_t k = 0; k < E; k++)
        if (ix[k] < 0 || ix[k] >= n) {
            PyErr_SetString(PyExc_ValueError, "a column is out of range");
            goto done;
        }
    size_t m = (size_t)(n > 0 ? n : 1);
    mr = malloc(4 * m), mc = malloc(4 * m), dist = malloc(4 * m), queue = malloc(4 * m);
    it = malloc(4 * m), stack = malloc(4 * m);
    if (!mr || !mc || !dist || !queue || !it || !stack) {
        PyErr_NoMemory();
        goto done;
    }
    Py_ssize_t size = 0;
    const int32_t INF = INT32_MAX;
    Py_BEGIN_ALLOW_THREADS
    for (Py_ssize_t v = 0; v < n; v++) mr[v] = mc[v] = -1;
    for (Py_ssize_t r = 0; r < n; r++)  /* greedy start */
        for (int32_t k = ip[r]; k < ip[r + 1]; k++)
            if (mc[ix[k]] < 0) {
                mc[ix[k]] = (int32_t)r;
                mr[r] = ix[k];
                size++;
                break;
            }
    while (size < n) {
        Py_ssize_t head = 0, tail = 0;
        for (Py_ssize_t r = 0; r < n; r++) {
            if (mr[r] < 0) {
                dist[r] = 0;
                queue[tail++] = (int32_t)r;
            } else {
                dist[r] = INF;
            }
        }
        int found = 0;
        while (head < tail) {
            int32_t r = queue[head++];
            for (int32_t k = ip[r]; k < ip[r + 1]; k++) {
                int32_t r2 = mc[ix[k]];
                if (r2 < 0) {
                    found = 1;
                } else if (dist[r2] == INF) {
                    dist[r2] = dist[r] + 1;
                    queue[tail++] = r2;
                }
            }
        }
        if (!found) break;
        for (Py_ssize_t r = 0; r < n; r++) it[r] = ip[r];
        for (Py_ssize_t root = 0; root < n; root++) {
            if (mr[root] >= 0) continue;
            Py_ssize_t top = 0;
            stack[top++] = (int32_t)root;
            while (top > 0) {
                int32_t r = stack[top - 1];
                if (it[r] == ip[r + 1]) {
                    dist[r] = INF;  /* a dead end for this phase */
                    top--;
                    continue;
                }
                int32_t c = ix[it[r]++];
                int32_t r2 = mc[c];
                if (r2 < 0) {  /* augment along the stack */
                    for (Py_ssize_t q = top - 1; q >= 0; q--) {
                        int32_t rr = stack[q], cc = ix[it[rr] - 1];
                        mr[rr] = cc;
                        mc[cc] = rr;
                    }
                    size++;
                    break;
                }
                if (dist[r2] == dist[r] + 1) stack[top++] = r2;
            }
        }
    }
    Py_END_ALLOW_THREADS
    result = PyLong_FromSsize_t(size);
done:
    free(mr);
    free(mc);
    free(dist);
    free(queue);
    free(it);
    free(stack);
    PyBuffer_Release(&indptr);
    PyBuffer_Release(&indices);
    return result;
}

static PyMethodDef methods[] = {
    {"fill", fill, METH_VARARGS,
     "fill(indptr, indices, sources, out, unreachable): breadth-first depths from each source "
     "into the rows of out (int16 or int32 [S, V]), without the GIL."},
    {"near", near, METH_VARARGS,
     "near(indptr, indices, sources, start_at, radius): (robots, columns, depths) int32 bytes "
     "of the starts within radius of each source, without the GIL."},
    {"matching_size", matching_size, METH_VARARGS,
     "matching_size(n, indptr, indices): the size of a maximum bipartite matching (rows to "
     "columns 0..n-1, CSR), without the GIL."},
    {"path", path, METH_VARARGS,
     "path(indptr, indices, goal, start, scratch, removed): the canonical shortest path from "
     "start to goal on the graph less the removed edges, as a tuple, or None."},
    {NULL, NULL, 0, NULL}};

static struct PyModuleDef module = {PyModuleDef_HEAD_INIT, "_bfs",
                                    "Breadth-first depths on CSR arrays (C).", -1, methods};

PyMODINIT_FUNC PyInit__bfs(void) { return PyModule_Create(&module); }
