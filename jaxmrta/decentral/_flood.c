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

/* lossy(indptr, indices, k_idx, j_idx, back_pos, back_j, arrives, receivers, y, zkey, mark)
 *       -> (rows, cols, back_pos, back_j)
 *
 * One round of the consensus under message loss, neighbour by neighbour, as
 * jaxmrta.decentral.cbaa._consensus with `lossy`: the offers are the entries (k, j) changed
 * since the last consensus (k_idx, j_idx int64, an entry possibly twice), to every position p
 * of k's row of the compressed rows (indptr int64[N+1], indices int64[nnz]: k's row lists k
 * and its neighbours), and the backlog (back_pos, back_j int64: distinct offers (p, j)), each
 * (p, j) once; an offer of a stopped sender (receivers[k] false) is dropped.  Robot
 * i = indices[p] takes (y[k, j], zkey[k, j]), both read before any write, when it is a
 * receiver and the offer beats its entry; an offer that beats it but whose link does not
 * deliver this round (arrives bool[nnz] false at p) goes to the new backlog.  Every entry ends
 * at the lowest of its old value and its delivered offers.  `mark` (uint8[N * N]) is
 * all-zero scratch, left all-zero.  Returns the entries written (rows, cols), each once, and
 * the new backlog, as bytes of int64 arrays.
 */
static PyObject *lossy(PyObject *self, PyObject *args) {
    Py_buffer indptr, indices, kb, jb, bp, bj, arrives, receivers, y, zkey, mark;
    if (!PyArg_ParseTuple(args, "y*y*y*y*y*y*y*y*w*w*w*", &indptr, &indices, &kb, &jb, &bp, &bj,
                          &arrives, &receivers, &y, &zkey, &mark))
        return NULL;
    PyObject *result = NULL, *o_rows = NULL, *o_cols = NULL, *o_bp = NULL, *o_bj = NULL;
    int64_t *ck = NULL, *cj = NULL, *op = NULL, *oj = NULL, *ok_ = NULL, *oz = NULL, *oi = NULL;
    double *ov = NULL;
    char *st = NULL;
    Py_ssize_t N = receivers.len, nnz = indices.len / 8, C = kb.len / 8, B = bp.len / 8;
    if (check(&indptr, 8, N + 1, "indptr") || check(&indices, 8, nnz, "indices")
        || check(&kb, 8, C, "k_idx") || check(&jb, 8, C, "j_idx") || check(&bp, 8, B, "back_pos")
        || check(&bj, 8, B, "back_j") || check(&arrives, 1, nnz, "arrives")
        || check(&receivers, 1, N, "receivers") || check(&y, 8, N * N, "y")
        || check(&zkey, 8, N * N, "zkey") || check(&mark, 1, N * N, "mark"))
        goto done;
    const int64_t *ip = indptr.buf, *ix = indices.buf, *k_p = kb.buf, *j_p = jb.buf;
    const int64_t *bp_p = bp.buf, *bj_p = bj.buf;
    const char *arr = arrives.buf, *recv = receivers.buf;
    double *yy = y.buf;
    int64_t *zz = zkey.buf;
    unsigned char *mk = mark.buf;
    if (ip[0] != 0 || ip[N] != nnz) {
        PyErr_SetString(PyExc_ValueError, "indptr does not span indices");
        goto done;
    }
    for (Py_ssize_t c = 0; c < C; c++)
        if (k_p[c] < 0 || k_p[c] >= N || j_p[c] < 0 || j_p[c] >= N) {
            PyErr_SetString(PyExc_ValueError, "a changed entry is out of range");
            goto done;
        }
    for (Py_ssize_t b = 0; b < B; b++)
        if (bp_p[b] < 0 || bp_p[b] >= nnz || bj_p[b] < 0 || bj_p[b] >= N) {
            PyErr_SetString(PyExc_ValueError, "a backlog entry is out of range");
            goto done;
        }
    ck = malloc(sizeof(int64_t) * (size_t)(C > 0 ? C : 1));
    cj = malloc(sizeof(int64_t) * (size_t)(C > 0 ? C : 1));
    if (!ck || !cj) {
        PyErr_NoMemory();
        goto done;
    }
    /* the changed entries, each once */
    Py_ssize_t nc = 0, cap = B;
    for (Py_ssize_t c = 0; c < C; c++) {
        size_t e = (size_t)k_p[c] * (size_t)N + (size_t)j_p[c];
        if (!mk[e]) {
            mk[e] = 1;
            ck[nc] = k_p[c];
            cj[nc++] = j_p[c];
            cap += ip[k_p[c] + 1] - ip[k_p[c]];
        }
    }
    size_t m = (size_t)(cap > 0 ? cap : 1);
    op = malloc(sizeof(int64_t) * m);
    oj = malloc(sizeof(int64_t) * m);
    ok_ = malloc(sizeof(int64_t) * m); /* the sender */
    oi = malloc(sizeof(int64_t) * m);
    oz = malloc(sizeof(int64_t) * m);
    ov = malloc(sizeof(double) * m);
    st = malloc(m);
    if (!op || !oj || !ok_ || !oi || !oz || !ov || !st) {
        PyErr_NoMemory();
        goto done;
    }
    Py_ssize_t n = 0;
    for (Py_ssize_t c = 0; c < nc; c++)
        for (int64_t q = ip[ck[c]]; q < ip[ck[c] + 1]; q++) {
            op[n] = q;
            oj[n] = cj[c];
            ok_[n++] = ck[c];
        }
    for (Py_ssize_t b = 0; b < B; b++) { /* a backlog offer not offered again already */
        Py_ssize_t lo = 0, hi = N; /* the sender: ip[lo] <= p < ip[hi] */
        while (hi - lo > 1) {
            Py_ssize_t mid = (lo + hi) / 2;
            if (ip[mid] <= bp_p[b]) lo = mid; else hi = mid;
        }
        if (mk[(size_t)lo * (size_t)N + (size_t)bj_p[b]]) continue;
        op[n] = bp_p[b];
        oj[n] = bj_p[b];
        ok_[n++] = lo;
    }
    for (Py_ssize_t c = 0; c < nc; c++)
        mk[(size_t)ck[c] * (size_t)N + (size_t)cj[c]] = 0;
    /* read every offer and the entry it is offered to before any write */
    Py_ssize_t nb = 0, kept = 0;
    for (Py_ssize_t o = 0; o < n; o++) {
        int64_t k = ok_[o], i = ix[op[o]], j = oj[o];
        st[o] = 0;
        if (i < 0 || i >= N) {
            PyErr_SetString(PyExc_ValueError, "an index is out of range");
            goto done;
        }
        if (!recv[k]) continue; /* a stopped robot sends nothing more */
        double v = yy[k * N + j], old_y = yy[i * N + j];
        int64_t z = zz[k * N + j], old_z = zz[i * N + j];
        if (!recv[i] || !(v < old_y || (v == old_y && z < old_z))) continue;
        if (!arr[op[o]]) { /* missed: to the backlog */
            st[o] = 2;
            nb++;
            continue;
        }
        st[o] = 1;
        oi[o] = i;
        ov[o] = v;
        oz[o] = z;
        kept++;
    }
    o_rows = PyBytes_FromStringAndSize(NULL, kept * 8);
    o_cols = PyBytes_FromStringAndSize(NULL, kept * 8);
    o_bp = PyBytes_FromStringAndSize(NULL, nb * 8);
    o_bj = PyBytes_FromStringAndSize(NULL, nb * 8);
    if (!o_rows || !o_cols || !o_bp || !o_bj)
        goto done;
    int64_t *rows = (int64_t *)PyBytes_AS_STRING(o_rows);
    int64_t *cols = (int64_t *)PyBytes_AS_STRING(o_cols);
    int64_t *nbp = (int64_t *)PyBytes_AS_STRING(o_bp), *nbj = (int64_t *)PyBytes_AS_STRING(o_bj);
    Py_ssize_t w = 0, u = 0;
    for (Py_ssize_t o = 0; o < n; o++) {
        if (st[o] == 2) {
            nbp[u] = op[o];
            nbj[u++] = oj[o];
        } else if (st[o] == 1) {
            size_t e = (size_t)oi[o] * (size_t)N + (size_t)oj[o];
            if (ov[o] < yy[e] || (ov[o] == yy[e] && oz[o] < zz[e])) {
                yy[e] = ov[o];
                zz[e] = oz[o];
            }
            if (!mk[e]) {
                mk[e] = 1;
                rows[w] = oi[o];
                cols[w++] = oj[o];
            }
        }
    }
    for (Py_ssize_t q = 0; q < w; q++)
        mk[(size_t)rows[q] * (size_t)N + (size_t)cols[q]] = 0;
    if (_PyBytes_Resize(&o_rows, w * 8) || _PyBytes_Resize(&o_cols, w * 8))
        goto done;
    result = PyTuple_Pack(4, o_rows, o_cols, o_bp, o_bj);
done:
    Py_XDECREF(o_rows);
    Py_XDECREF(o_cols);
    Py_XDECREF(o_bp);
    Py_XDECREF(o_bj);
    free(ck);
    free(cj);
    free(op);
    free(oj);
    free(ok_);
    free(oi);
    free(oz);
    free(ov);
    free(st);
    PyBuffer_Release(&indptr);
    PyBuffer_Release(&indices);
    PyBuffer_Release(&kb);
    PyBuffer_Release(&jb);
    PyBuffer_Release(&bp);
    PyBuffer_Release(&bj);
    PyBuffer_Release(&arrives);
    PyBuffer_Release(&receivers);
    PyBuffer_Release(&y);
    PyBuffer_Release(&zkey);
    PyBuffer_Release(&mark);
    return result;
}

static PyMethodDef methods[] = {
    {"flood", flood, METH_VARARGS,
     "flood(order, start, width, wk, wj, wv, wd, receivers, y, zkey) -> (rows, k, j, v, d): "
     "one round of the lossless consensus, wave by wave, in place (C)."},
    {"lossy", lossy, METH_VARARGS,
     "lossy(indptr, indices, k_idx, j_idx, back_pos, back_j, arrives, receivers, y, zkey, mark) "
     "-> (rows, cols, back_pos, back_j): one round of the consensus under message "
     "loss, neighbour by neighbour, in place (C)."},
    {NULL, NULL, 0, NULL}};

static struct PyModuleDef module = {PyModuleDef_HEAD_INIT, "_flood",
                                    "CBAA's consensus: lossless bid by bid, lossy neighbour by neighbour (C).", -1, methods};

PyMODINIT_FUNC PyInit__flood(void) { return PyModule_Create(&module); }
