/* The host call of a generated evaluator from CPython, with no per-argument conversion in
   Python: the inputs are taken from the params dict by name through the buffer protocol
   (float64, C-contiguous, the generated shape), the evaluator's host entry point is called on
   their memory with the GIL released, and its return code is returned. Anything the fast path
   does not take (a missing name, a list, another dtype or layout) returns -1 and the Python
   loader takes its own path. One file for every evaluator: the entry point comes as an address.

   call(address, params, names, shapes, out, work) -> int

   A prepared call (codegen.build.Prepared) owns its buffers and made their pointer arrays once:
   call_bound(address, inputs, outputs, work, which) takes those addresses and nothing else.
*/
#define PY_SSIZE_T_CLEAN
#include <Python.h>

#define MAX_INPUTS 64

typedef int (*raw_fn)(const double *const *raw, double *const *out, double *work, int *which);

static int take(PyObject *obj, Py_ssize_t rows, Py_ssize_t cols, Py_buffer *view) {
  if (PyObject_GetBuffer(obj, view, PyBUF_C_CONTIGUOUS | PyBUF_FORMAT) != 0) {
    PyErr_Clear();
    return 0;
  }
  if (view->ndim != 2 || view->shape[0] != rows || view->shape[1] != cols || view->itemsize != 8 ||
      view->format == NULL || view->format[0] != 'd' || view->format[1] != '\0') {
    PyBuffer_Release(view);
    return 0;
  }
  return 1;
}

static PyObject *call(PyObject *self, PyObject *args) {
  unsigned long long address;
  PyObject *params, *names, *shapes, *out_obj, *work_obj;
  Py_buffer views[MAX_INPUTS], out, work;
  const double *raw[MAX_INPUTS];
  Py_ssize_t n, k, taken = 0;
  int rc = -1, which = -1;
  (void)self;
  if (!PyArg_ParseTuple(args, "KO!O!O!OO", &address, &PyDict_Type, &params, &PyTuple_Type, &names,
                        &PyTuple_Type, &shapes, &out_obj, &work_obj))
    return NULL;
  n = PyTuple_GET_SIZE(names);
  if (n > MAX_INPUTS || PyDict_GET_SIZE(params) != n) return PyLong_FromLong(-1);
  for (k = 0; k < n; ++k) {
    PyObject *a = PyDict_GetItemWithError(params, PyTuple_GET_ITEM(names, k));
    PyObject *shape = PyTuple_GET_ITEM(shapes, k);
    if (a == NULL || !take(a, PyLong_AsSsize_t(PyTuple_GET_ITEM(shape, 0)),
                           PyLong_AsSsize_t(PyTuple_GET_ITEM(shape, 1)), &views[k]))
      goto done;
    raw[k] = (const double *)views[k].buf;
    taken = k + 1;
  }
  if (PyObject_GetBuffer(out_obj, &out, PyBUF_WRITABLE | PyBUF_C_CONTIGUOUS) != 0) goto fail;
  if (PyObject_GetBuffer(work_obj, &work, PyBUF_WRITABLE | PyBUF_C_CONTIGUOUS) != 0) {
    PyBuffer_Release(&out);
    goto fail;
  }
  {
    /* the outputs lie one after the other in out: the entry point takes one pointer per
       output, and the offsets come after the address in the tuple's last element */
    PyObject *offsets = PyTuple_GET_ITEM(shapes, n);
    Py_ssize_t m = PyTuple_GET_SIZE(offsets), j;
    double *ptrs[MAX_INPUTS];
    if (m > MAX_INPUTS) m = MAX_INPUTS;
    for (j = 0; j < m; ++j) ptrs[j] = (double *)out.buf + PyLong_AsSsize_t(PyTuple_GET_ITEM(offsets, j));
    Py_BEGIN_ALLOW_THREADS
    rc = ((raw_fn)(uintptr_t)address)(raw, ptrs, (double *)work.buf, &which);
    Py_END_ALLOW_THREADS
  }
  PyBuffer_Release(&work);
  PyBuffer_Release(&out);
  goto done;
fail:
  PyErr_Clear();
  rc = -1;
done:
  for (k = 0; k < taken; ++k) PyBuffer_Release(&views[k]);
  if (rc > 0) return Py_BuildValue("(ii)", rc, which);
  return PyLong_FromLong(rc);
}

static PyObject *call_bound(PyObject *self, PyObject *args) {
  unsigned long long address, inputs, outputs, work, which;
  int rc;
  (void)self;
  if (!PyArg_ParseTuple(args, "KKKKK", &address, &inputs, &outputs, &work, &which)) return NULL;
  Py_BEGIN_ALLOW_THREADS
  rc = ((raw_fn)(uintptr_t)address)((const double *const *)(uintptr_t)inputs, (double *const *)(uintptr_t)outputs,
                                    (double *)(uintptr_t)work, (int *)(uintptr_t)which);
  Py_END_ALLOW_THREADS
  return PyLong_FromLong(rc);
}

static PyMethodDef methods[] = {
    {"call", call, METH_VARARGS, "call(address, params, names, shapes, out, work) -> code"},
    {"call_bound", call_bound, METH_VARARGS, "call_bound(address, inputs, outputs, work, which) -> code"},
    {NULL, NULL, 0, NULL}};

static struct PyModuleDef module = {PyModuleDef_HEAD_INIT, "_fundamental_host", NULL, -1, methods,
                                    NULL, NULL, NULL, NULL};

PyMODINIT_FUNC PyInit__fundamental_host(void) { return PyModule_Create(&module); }
