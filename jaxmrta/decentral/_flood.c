/* One round of CBAA's lossless consensus (Algorithm 11), simulated bid by bid.
 *
 * flood(order, start, width, wk, wj, wv, wd, receivers, y, zkey) -> (rows, k, j, v, d)
 *   order     int64[N * N]: order[k*N : (k+1)*N] lists the robots by hop distance from k;
 *   start     int64[N * width]: start[k*width + d] is where k's ring d begins in order
 *             (start[k*width + d + 1] where it ends), as jaxmrta.decentral.cbaa._Rings;
 *             (order's entries must lie in [0, N): the caller builds it, this does not check);
 *   wk, wj    int64[W]: each live wave's bidder and goal; wv float64[W] its bid; wd int64[W]
 *             the ring it reaches this round (0 <= wd, wd + 1 < width);
 *   receivers bool[N]: the robots that take the consensus (those that have not stopped);
 *   y         float64[N * N], zkey int64[N * N]: every robot's lists, updated in place.
 *
 * Each wave offers (wv, wk) to every robot i of its ring; i takes it when it beats its entry
 * (y[i, j], zkey[i, j]) in that order (lower bid, ties to the lower bidder).  Lists only fall,
 * so writing in place, wave after wave, leaves every entry at the lowest of its old value and
 * its offers: what the synchronous consensus writes.  Returns, as the bytes of int64 (v:
 * float64) arrays, `rows`, the robot of each entry written (once per write), and the waves
 * that go on (k, j, v, d + 1): those that wrote some entry and whose next ring holds robots.
 * Raises RuntimeError when an offer beats the
 * entry of a robot that is not a receiver (the stopping rule's guarantee failed), ValueError
 * on inconsistent sizes or indices out of range (checked before the loop).
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <stdint.h>
#include <stdlib.h>

static int check(Py_buffer *b, Py_ssize_t itemsize, Py_ssize_t n, const char *name) {
    if (b->itemsize != itemsize || !PyBuffer_IsContiguous(b, 'C') || b->len != n * itemsize) {
        PyErr_Format(PyExc_ValueError, "%s: expected a C-contiguous buffer of %zd %zd-byte items",
                     name, n, itemsize);
        return -1;
    }
    return 0;
}

static PyObject *flood(PyObject *self, PyObject *args) {
    Py_buffer order, start, wk, wj, wv, wd, receivers, y, zkey;
    Py_ssize_t width;
    if (!PyArg_ParseTuple(args, "y*y*ny*y*y*y*y*w*w*", &order, &start, &width, &wk, &wj, &wv, &wd,
                          &receivers, &y, &zkey))
        return NULL;
    PyObject *result = NULL, *changed_obj = NULL, *live_obj = NULL;
    PyObject *nk = NULL, *nj = NULL, *nv = NULL, *nd = NULL;
    int64_t *changed = NULL;
    int stopped_beaten = 0;
    Py_ssize_t N = receivers.len, W = wk.len / 8;
    if (check(&order, 8, N * N, "order") || check(&start, 8, N * width, "start")
        || check(&wk, 8, W, "wk") || check(&wj, 8, W, "wj") || check(&wv, 8, W, "wv")
        || check(&wd, 8, W, "wd") || check(&receivers, 1, N, "receivers")
        || check(&y, 8, N * N, "y") || check(&zkey, 8, N * N, "zkey"))
        goto done;
    const int64_t *ord = order.buf, *st = start.buf, *k_p = wk.buf, *j_p = wj.buf, *d_p = wd.buf;
    const double *v_p = wv.buf;
    const char *recv = receivers.buf;
    double *yy = y.buf;
    int64_t *zz = zkey.buf;
    Py_ssize_t cap = 0;
    for (Py_ssize_t w = 0; w < W; w++) {
        if (k_p[w] < 0 || k_p[w] >= N || j_p[w] < 0 || j_p[w] >= N || d_p[w] < 0
            || d_p[w] + 1 >= width) {
            PyErr_SetString(PyExc_ValueError, "a wave's bidder, goal or ring is out of range");
            goto done;
        }
        Py_ssize_t a = k_p[w] * width + d_p[w];
        if (st[a] < 0 || st[a] > st[a + 1] || st[a + 1] > N * N) {
            PyErr_SetString(PyExc_ValueError, "start does not index order");
            goto done;
        }
        cap += st[a + 1] - st[a];
    }
    live_obj = PyBytes_FromStringAndSize(NULL, W);
    nk = PyBytes_FromStringAndSize(NULL, W * 8);
    nj = PyBytes_FromStringAndSize(NULL, W * 8);
    nv = PyBytes_FromStringAndSize(NULL, W * 8);
    nd = PyBytes_FromStringAndSize(NULL, W * 8);
    changed = malloc(sizeof(int64_t) * (size_t)(cap > 0 ? cap : 1));
    if (!live_obj || !nk || !nj || !nv || !nd || !changed) {
        PyErr_NoMemory();
        goto done;
    }
    char *live = PyBytes_AS_STRING(live_obj);
    int64_t *ok = (int64_t *)PyBytes_AS_STRING(nk), *oj = (int64_t *)PyBytes_AS_STRING(nj);
    int64_t *od = (int64_t *)PyBytes_AS_STRING(nd);
    double *ov = (double *)PyBytes_AS_STRING(nv);
    Py_ssize_t kept = 0;
    Py_ssize_t n = 0;
    Py_BEGIN_ALLOW_THREADS
    for (Py_ssize_t w = 0; w < W; w++) {
        Py_ssize_t a = k_p[w] * width + d_p[w];
        int64_t k = k_p[w], j = j_p[w];
        double v = v_p[w];
        char took = 0;
        for (const int64_t *p = ord + st[a], *end = ord + st[a + 1]; p < end; p++) {
            int64_t e = *p * N + j;
            if (v < yy[e] || (v == yy[e] && k < zz[e])) {
                if (!recv[*p]) {
                    stopped_beaten = 1;
                    continue;
                }
                yy[e] = v;
                zz[e] = k;
                changed[n++] = *p;
                took = 1;
            }
        }
        live[w] = took;
        if (took && d_p[w] + 2 < width) { /* ring d + 1 holds robots: the wave goes on */
            ok[kept] = k;
            oj[kept] = j;
            ov[kept] = v;
            od[kept] = d_p[w] + 1;
            kept++;
        }
    }
    Py_END_ALLOW_THREADS
    if (stopped_beaten) {
        PyErr_SetString(PyExc_RuntimeError, "a bid reached a robot that had stopped");
        goto done;
    }
    changed_obj = PyBytes_FromStringAndSize((const char *)changed, n * 8);
    if (!changed_obj || _PyBytes_Resize(&nk, kept * 8) || _PyBytes_Resize(&nj, kept * 8)
        || _PyBytes_Resize(&nv, kept * 8) || _PyBytes_Resize(&nd, kept * 8))
        goto done;
    result = PyTuple_Pack(5, changed_obj, nk, nj, nv, nd);
done:
    Py_XDECREF(changed_obj);
    Py_XDECREF(live_obj);
    Py_XDECREF(nk);
    Py_XDECREF(nj);
    Py_XDECREF(nv);
    Py_XDECREF(nd);
    free(changed);
    PyBuffer_Release(&order);
    PyBuffer_Release(&start);
    PyBuffer_Release(&wk);
    PyBuffer_Release(&wj);
    PyBuffer_Release(&wv);
    PyBuffer_Release(&wd);
    PyBuffer_Release(&receivers);
    PyBuffer_Release(&y);
    PyBuffer_Release(&zkey);
    return result;
}

static PyMethodDef methods[] = {
    {"flood", flood, METH_VARARGS,
     "flood(order, start, width, wk, wj, wv, wd, receivers, y, zkey) -> (rows, k, j, v, d): "
     "one round of the lossless consensus, wave by wave, in place (C)."},
    {NULL, NULL, 0, NULL}};

static struct PyModuleDef module = {PyModuleDef_HEAD_INIT, "_flood",
                                    "CBAA's lossless consensus, bid by bid (C).", -1, methods};

PyMODINIT_FUNC PyInit__flood(void) { return PyModule_Create(&module); }
