/* game.original_contacts._native: the Python face of the original's contacts (engine.c). */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <stddef.h>
#include "engine.h"

cpBodyGetPositionFn vt_body_position = NULL;
cpBodyGetAngleFn vt_body_angle = NULL;
cpSpaceGetUserDataFn vt_space_user_data = NULL;
cpPolyShapeSetRadiusFn vt_poly_set_radius = NULL;
typedef void (*cpSpaceStepFn)(void *space, double dt);
static cpSpaceStepFn vt_space_step = NULL;
int vt_state_first_collision = -1, vt_state_normal = -1;

typedef struct { PyObject_HEAD Engine *engine; PyObject *late_begins; } EngineObject;

static int read_vec(PyObject *o, Vec *v)
{
    return PyArg_ParseTuple(o, "dd", &v->x, &v->y);
}

static void *read_address(PyObject *o)
{
    return o == Py_None ? NULL : PyLong_AsVoidPtr(o);
}

/* a Geom from (kind, hashid, body, shape, sensor, r, c, a, b, n, verts, planes) */
static Geom *geom_from(PyObject *args)
{
    int kind, sensor;
    long hashid;
    double r;
    PyObject *body, *shape, *c, *a, *b, *n, *verts, *planes;
    if (!PyArg_ParseTuple(args, "ilOOpdOOOOOO", &kind, &hashid, &body, &shape, &sensor, &r, &c, &a, &b, &n,
                          &verts, &planes))
        return NULL;
    if (kind < VT_CIRCLE || kind > VT_POLY) {
        PyErr_Format(PyExc_ValueError, "unknown shape kind %d", kind);
        return NULL;
    }
    Geom *g = calloc(1, sizeof(Geom));
    if (!g) { PyErr_NoMemory(); return NULL; }
    g->kind = kind;
    g->hashid = hashid;
    g->sensor = sensor;
    g->r = r;
    g->body = read_address(body);
    g->shape = read_address(shape);
    if (PyErr_Occurred() || !read_vec(c, &g->c) || !read_vec(a, &g->a) || !read_vec(b, &g->b) || !read_vec(n, &g->n))
        goto fail;
    g->tc = g->c; g->ta = g->a; g->tb = g->b; g->tn = g->n;
    if (kind == VT_POLY) {
        Py_ssize_t nv = PySequence_Size(verts), np = PySequence_Size(planes);
        if (nv < 3 || np != nv) {
            PyErr_SetString(PyExc_ValueError, "a polygon needs at least 3 vertices and one plane per vertex");
            goto fail;
        }
        g->nverts = (int)nv;
        g->verts = malloc((size_t)nv * sizeof(Vec));
        g->tverts = malloc((size_t)nv * sizeof(Vec));
        g->planes = malloc((size_t)nv * sizeof(Plane));
        g->tplanes = malloc((size_t)nv * sizeof(Plane));
        if (!g->verts || !g->tverts || !g->planes || !g->tplanes) { PyErr_NoMemory(); goto fail; }
        for (Py_ssize_t i = 0; i < nv; i++) {
            PyObject *v = PySequence_GetItem(verts, i), *p = PySequence_GetItem(planes, i);
            int ok = v && p && read_vec(v, &g->verts[i])
                     && PyArg_ParseTuple(p, "ddd", &g->planes[i].nx, &g->planes[i].ny, &g->planes[i].d);
            Py_XDECREF(v);
            Py_XDECREF(p);
            if (!ok) goto fail;
            g->tverts[i] = g->verts[i];
            g->tplanes[i] = g->planes[i];
        }
    }
    return g;
fail:
    vt_geom_free(g);
    return NULL;
}

static int ensure_bound(void)
{
    if (vt_body_position && vt_body_angle && vt_space_user_data && vt_poly_set_radius) return 0;
    PyErr_SetString(PyExc_RuntimeError, "game.original_contacts._native.bind() was not called");
    return -1;
}

static PyObject *engine_error(Engine *e)
{
    if (!e->error[0]) Py_RETURN_NONE;
    return PyUnicode_FromString(e->error);
}

/* --- Shapes: a level's shapes parsed once, added to every run's engine ---------------------- */

typedef struct { PyObject_HEAD Geom **geoms; char *positioned; int n; } ShapesObject;

static void Shapes_clear(ShapesObject *self)
{
    for (int i = 0; i < self->n; i++) vt_geom_free(self->geoms[i]);
    free(self->geoms);
    free(self->positioned);
    self->geoms = NULL;
    self->positioned = NULL;
    self->n = 0;
}

static int Shapes_init(ShapesObject *self, PyObject *args, PyObject *kwds)
{
    static char *names[] = {"specs", NULL};
    PyObject *specs;
    if (!PyArg_ParseTupleAndKeywords(args, kwds, "O", names, &specs)) return -1;
    PyObject *items = PySequence_Fast(specs, "Shapes(specs) needs a sequence of (spec, positioned)");
    if (!items) return -1;
    Shapes_clear(self);
    Py_ssize_t n = PySequence_Fast_GET_SIZE(items);
    self->geoms = calloc((size_t)(n ? n : 1), sizeof(Geom *));
    self->positioned = calloc((size_t)(n ? n : 1), 1);
    if (!self->geoms || !self->positioned) { Py_DECREF(items); PyErr_NoMemory(); return -1; }
    for (Py_ssize_t i = 0; i < n; i++) {
        PyObject *spec;
        int positioned;
        if (!PyArg_ParseTuple(PySequence_Fast_GET_ITEM(items, i), "O!p", &PyTuple_Type, &spec, &positioned)) break;
        Geom *g = geom_from(spec);
        if (!g) break;
        self->geoms[self->n] = g;
        self->positioned[self->n++] = (char)positioned;
    }
    Py_DECREF(items);
    return PyErr_Occurred() ? -1 : 0;
}

static void Shapes_dealloc(ShapesObject *self)
{
    Shapes_clear(self);
    Py_TYPE(self)->tp_free((PyObject *)self);
}

static Py_ssize_t Shapes_len(ShapesObject *self)
{
    return self->n;
}

static PySequenceMethods Shapes_sequence = {.sq_length = (lenfunc)Shapes_len};

static PyTypeObject ShapesType = {
    PyVarObject_HEAD_INIT(NULL, 0)
    .tp_name = "game.original_contacts._native.Shapes",
    .tp_basicsize = sizeof(ShapesObject),
    .tp_flags = Py_TPFLAGS_DEFAULT,
    .tp_doc = "Shapes(specs): shapes as Engine.add takes them, [(spec, positioned)], parsed once; "
              "Engine.add_shapes gives a run's engine copies of them with that run's addresses.",
    .tp_new = PyType_GenericNew,
    .tp_init = (initproc)Shapes_init,
    .tp_dealloc = (destructor)Shapes_dealloc,
    .tp_as_sequence = &Shapes_sequence,
};

/* --- Engine ------------------------------------------------------------------------------ */

static int Engine_init(EngineObject *self, PyObject *args, PyObject *kwds)
{
    static char *names[] = {"dt", "slop", "bias_coef", "persistence", "margin", NULL};
    double dt, slop, bias_coef, margin = 0.0;
    long persistence;
    if (!PyArg_ParseTupleAndKeywords(args, kwds, "dddl|d", names, &dt, &slop, &bias_coef, &persistence, &margin))
        return -1;
    if (self->engine) { PyErr_SetString(PyExc_RuntimeError, "Engine initialised twice"); return -1; }
    self->engine = vt_engine_new(dt, slop, bias_coef, persistence, margin);
    if (!self->engine) { PyErr_NoMemory(); return -1; }
    return 0;
}

static int Engine_traverse(EngineObject *self, visitproc visit, void *arg)
{
    Py_VISIT(self->late_begins);  /* (a run's callback refers back to the run, which holds this engine) */
    return 0;
}

static int Engine_clear(EngineObject *self)
{
    if (self->engine) self->engine->late_begins = NULL;
    Py_CLEAR(self->late_begins);
    return 0;
}

static void Engine_dealloc(EngineObject *self)
{
    PyObject_GC_UnTrack(self);
    Engine_clear(self);
    vt_engine_free(self->engine);
    Py_TYPE(self)->tp_free((PyObject *)self);
}

static PyObject *Engine_add(EngineObject *self, PyObject *args)
{
    PyObject *spec;
    int positioned;
    if (!PyArg_ParseTuple(args, "O!p", &PyTuple_Type, &spec, &positioned)) return NULL;
    if (ensure_bound()) return NULL;
    Geom *g = geom_from(spec);
    if (!g) return NULL;
    if (vt_engine_add_geom(self->engine, g, positioned)) {
        PyErr_Format(PyExc_MemoryError, "%s", self->engine->error);
        return NULL;
    }
    Py_RETURN_NONE;
}

static PyObject *Engine_add_shapes(EngineObject *self, PyObject *args)
{
    ShapesObject *shapes;
    PyObject *addresses;
    long first;
    if (!PyArg_ParseTuple(args, "O!Ol", &ShapesType, &shapes, &addresses, &first)) return NULL;
    if (ensure_bound()) return NULL;
    PyObject *items = PySequence_Fast(addresses, "add_shapes needs a sequence of addresses");
    if (!items) return NULL;
    if (PySequence_Fast_GET_SIZE(items) != 2 * (Py_ssize_t)shapes->n) {
        PyErr_Format(PyExc_ValueError, "add_shapes: %d shapes need %d addresses (body or 0, shape), got %zd",
                     shapes->n, 2 * shapes->n, PySequence_Fast_GET_SIZE(items));
        Py_DECREF(items);
        return NULL;
    }
    PyObject **address = PySequence_Fast_ITEMS(items);
    for (int i = 0; i < shapes->n; i++) {
        const Geom *proto = shapes->geoms[i];
        void *body = PyLong_AsVoidPtr(address[2 * i]), *shape = PyLong_AsVoidPtr(address[2 * i + 1]);
        if (PyErr_Occurred()) break;
        if ((body == NULL) != (proto->body == NULL) || !shape) {
            PyErr_Format(PyExc_ValueError, "add_shapes: shape %d needs %s body and a shape address", i,
                         proto->body == NULL ? "no (0)" : "a");
            break;
        }
        Geom *g = vt_geom_copy(proto);
        if (!g) { PyErr_NoMemory(); break; }
        g->body = body;
        g->shape = shape;
        g->hashid = proto->hashid + first;
        if (vt_engine_add_geom(self->engine, g, shapes->positioned[i])) {
            PyErr_Format(PyExc_MemoryError, "%s", self->engine->error);
            break;
        }
    }
    Py_DECREF(items);
    if (PyErr_Occurred()) return NULL;
    Py_RETURN_NONE;
}

static Geom *find_box(Engine *e, long hashid)
{
    for (int i = 0; i < e->ngeoms; i++)
        if (e->geoms[i]->hashid == hashid && e->geoms[i]->kind == VT_BOX) return e->geoms[i];
    return NULL;
}

static PyObject *Engine_add_box(EngineObject *self, PyObject *args)
{
    long hashid;
    int is_static;
    double l, b, r, t;
    if (!PyArg_ParseTuple(args, "lpdddd", &hashid, &is_static, &l, &b, &r, &t)) return NULL;
    Geom *g = calloc(1, sizeof(Geom));
    if (!g) return PyErr_NoMemory();
    g->kind = VT_BOX;
    g->hashid = hashid;
    g->body = is_static ? NULL : (void *)self;  /* any non-NULL marker: boxes are never cached */
    g->bb_l = l; g->bb_b = b; g->bb_r = r; g->bb_t = t;
    if (vt_engine_add_geom(self->engine, g, 1)) {
        PyErr_Format(PyExc_MemoryError, "%s", self->engine->error);
        return NULL;
    }
    Py_RETURN_NONE;
}

static PyObject *Engine_set_box(EngineObject *self, PyObject *args)
{
    long hashid;
    double l, b, r, t;
    if (!PyArg_ParseTuple(args, "ldddd", &hashid, &l, &b, &r, &t)) return NULL;
    Geom *g = find_box(self->engine, hashid);
    if (!g) return PyErr_Format(PyExc_KeyError, "no box %ld", hashid);
    g->bb_l = l; g->bb_b = b; g->bb_r = r; g->bb_t = t;
    Py_RETURN_NONE;
}

static PyObject *raw_pairs(Engine *e)
{
    PyObject *out = PyList_New(0);
    for (int i = 0; out && i + 1 < e->nraw; i += 2) {
        PyObject *pair = Py_BuildValue("(ll)", e->raw[i], e->raw[i + 1]);
        if (!pair || PyList_Append(out, pair)) { Py_XDECREF(pair); Py_CLEAR(out); break; }
        Py_DECREF(pair);
    }
    e->nraw = 0;
    return out;
}

static PyObject *Engine_tree_query(EngineObject *self, PyObject *unused)
{
    (void)unused;
    Engine *e = self->engine;
    e->record_raw = 1;
    e->nraw = 0;
    int rc = vt_engine_tree_query(e);
    e->record_raw = 0;
    if (rc) return PyErr_NoMemory();
    return raw_pairs(e);
}

static PyObject *Engine_prepare(EngineObject *self, PyObject *unused)
{
    (void)unused;
    Engine *e = self->engine;
    if (ensure_bound()) return NULL;
    e->record_raw = 1;
    e->nraw = 0;
    vt_engine_prepare(e);
    e->record_raw = 0;
    return raw_pairs(e);
}

static PyObject *Engine_boxes(EngineObject *self, PyObject *unused)
{
    (void)unused;
    Engine *e = self->engine;
    PyObject *out = PyList_New(0);
    for (int i = 0; out && i < e->ngeoms; i++) {
        Geom *g = e->geoms[i];
        PyObject *item = Py_BuildValue("(lOdddd)", g->hashid, g->body == NULL ? Py_True : Py_False,
                                       g->bb_l, g->bb_b, g->bb_r, g->bb_t);
        if (!item || PyList_Append(out, item)) Py_CLEAR(out);
        Py_XDECREF(item);
    }
    return out;
}

static PyObject *Engine_pre_solve(EngineObject *self, PyObject *arg)
{
    void *arb = PyLong_AsVoidPtr(arg);
    if (!arb) { if (!PyErr_Occurred()) PyErr_SetString(PyExc_ValueError, "NULL arbiter"); return NULL; }
    if (ensure_bound()) return NULL;
    vt_engine_pre_solve(self->engine, arb);
    Py_RETURN_NONE;
}

static void *arbiter_from(PyObject *arg)
{
    void *arb = PyLong_AsVoidPtr(arg);
    if (!arb && !PyErr_Occurred()) PyErr_SetString(PyExc_ValueError, "NULL arbiter");
    return arb;
}

static PyObject *Engine_add_late(EngineObject *self, PyObject *args)
{
    PyObject *body, *statics;
    if (!PyArg_ParseTuple(args, "OO", &body, &statics)) return NULL;
    if (ensure_bound()) return NULL;
    void *b = PyLong_AsVoidPtr(body);
    if (!b) { if (!PyErr_Occurred()) PyErr_SetString(PyExc_ValueError, "NULL body"); return NULL; }
    PyObject *items = PySequence_Fast(statics, "add_late needs a sequence of shape addresses");
    if (!items) return NULL;
    Py_ssize_t n = PySequence_Fast_GET_SIZE(items);
    void **shapes = malloc((size_t)(n ? n : 1) * sizeof(void *));
    if (!shapes) { Py_DECREF(items); return PyErr_NoMemory(); }
    for (Py_ssize_t i = 0; i < n && !PyErr_Occurred(); i++) shapes[i] = PyLong_AsVoidPtr(PySequence_Fast_GET_ITEM(items, i));
    Py_DECREF(items);
    int failed = PyErr_Occurred() ? 1 : vt_engine_add_late(self->engine, b, shapes, (int)n);
    free(shapes);
    if (failed) {
        if (!PyErr_Occurred()) PyErr_Format(PyExc_MemoryError, "%s", self->engine->error);
        return NULL;
    }
    Py_RETURN_NONE;
}

static PyObject *Engine_is_late(EngineObject *self, PyObject *arg)
{
    struct cpArbiter *arb = arbiter_from(arg);
    if (!arb) return NULL;
    if (ensure_bound()) return NULL;
    return PyBool_FromLong(vt_engine_is_late(self->engine, arb));
}

static PyObject *Engine_release_held(EngineObject *self, PyObject *args)
{
    PyObject *a, *b;
    if (!PyArg_ParseTuple(args, "OO", &a, &b)) return NULL;
    void *sa = PyLong_AsVoidPtr(a), *sb = PyLong_AsVoidPtr(b);
    if (PyErr_Occurred()) return NULL;
    return PyBool_FromLong(vt_engine_release_held(self->engine, sa, sb));
}

static PyObject *Engine_settle_late(EngineObject *self, PyObject *unused)
{
    (void)unused;
    if (ensure_bound()) return NULL;
    return PyLong_FromLong(vt_engine_settle_late(self->engine));
}

/* a held pair begins: the run's Python callback (taken with the GIL, as the steps run without it) */
static void late_begins(void *ctx, struct cpArbiter *arb)
{
    EngineObject *self = ctx;
    PyGILState_STATE gil = PyGILState_Ensure();
    PyObject *result = PyObject_CallFunction(self->late_begins, "N", PyLong_FromVoidPtr(arb));
    if (!result) {
        PyObject *type, *value, *traceback;
        PyErr_Fetch(&type, &value, &traceback);
        PyObject *text = value ? PyObject_Repr(value) : NULL;
        const char *message = text ? PyUnicode_AsUTF8(text) : NULL;
        char error[200];
        snprintf(error, sizeof error, "the late contacts' begin callback raised %s", message ? message : "an error");
        vt_engine_fail(self->engine, error);
        Py_XDECREF(text); Py_XDECREF(type); Py_XDECREF(value); Py_XDECREF(traceback);
        PyErr_Clear();
    }
    Py_XDECREF(result);
    PyGILState_Release(gil);
}

static PyObject *Engine_get_late_begins(EngineObject *self, void *closure)
{
    (void)closure;
    PyObject *f = self->late_begins ? self->late_begins : Py_None;
    Py_INCREF(f);
    return f;
}

static int Engine_set_late_begins(EngineObject *self, PyObject *value, void *closure)
{
    (void)closure;
    if (value != NULL && value != Py_None && !PyCallable_Check(value)) {
        PyErr_SetString(PyExc_TypeError, "late_begins must be callable or None");
        return -1;
    }
    PyObject *f = value == Py_None ? NULL : value;
    Py_XINCREF(f);
    Py_XSETREF(self->late_begins, f);
    self->engine->late_begins = f ? late_begins : NULL;
    self->engine->late_begins_ctx = self;
    return 0;
}

static PyObject *Engine_rotate_next(EngineObject *self, PyObject *args)
{
    PyObject *address;
    double angle;
    if (!PyArg_ParseTuple(args, "Od", &address, &angle)) return NULL;
    void *arb = PyLong_AsVoidPtr(address);
    if (!arb) { if (!PyErr_Occurred()) PyErr_SetString(PyExc_ValueError, "NULL arbiter"); return NULL; }
    if (vt_engine_rotate_next(self->engine, arb, angle)) return PyErr_NoMemory();
    Py_RETURN_NONE;
}

static PyObject *Engine_fail(EngineObject *self, PyObject *arg)
{
    const char *message = PyUnicode_AsUTF8(arg);
    if (!message) return NULL;
    vt_engine_fail(self->engine, message);
    Py_RETURN_NONE;
}

static PyObject *Engine_get_address(EngineObject *self, void *closure)
{
    (void)closure;
    return PyLong_FromVoidPtr(self->engine);
}

static PyObject *Engine_get_error(EngineObject *self, void *closure)
{
    (void)closure;
    return engine_error(self->engine);
}

static PyObject *Engine_get_step(EngineObject *self, void *closure)
{
    (void)closure;
    return PyLong_FromLong(self->engine->step);
}

static PyObject *Engine_get_missed_pairs(EngineObject *self, void *closure)
{
    (void)closure;
    return PyLong_FromLong(self->engine->missed_pairs);
}

static PyMethodDef Engine_methods[] = {
    {"add", (PyCFunction)Engine_add, METH_VARARGS,
     "add(spec, positioned): a shape (kind, hashid, body, shape, sensor, r, c, a, b, n, verts, planes), in the "
     "original's creation order; positioned: indexed at its body's pose, else at the origin"},
    {"add_shapes", (PyCFunction)Engine_add_shapes, METH_VARARGS,
     "add_shapes(shapes, addresses, first): copies of a Shapes' shapes, their hash ids counted from first, with "
     "this run's addresses [body or 0 (static), shape, ...]; as add() of each spec in turn"},
    {"add_box", (PyCFunction)Engine_add_box, METH_VARARGS, "add_box(hashid, static, l, b, r, t): a bare box (tests)"},
    {"set_box", (PyCFunction)Engine_set_box, METH_VARARGS, "set_box(hashid, l, b, r, t): move a bare box (tests)"},
    {"tree_query", (PyCFunction)Engine_tree_query, METH_NOARGS,
     "re-index the tree and return the pairs it reports, as (hash id, hash id) (tests)"},
    {"prepare", (PyCFunction)Engine_prepare, METH_NOARGS,
     "this step's broad phase now (once per step); the raw pairs the tree reported, as hash ids (tests)"},
    {"boxes", (PyCFunction)Engine_boxes, METH_NOARGS,
     "[(hash id, static, l, b, r, t)]: every shape's box as the original last computed it (tests)"},
    {"pre_solve", (PyCFunction)Engine_pre_solve, METH_O, "pre_solve(arbiter address): the collision pre-solve"},
    {"rotate_next", (PyCFunction)Engine_rotate_next, METH_VARARGS,
     "rotate_next(arbiter address, angle): rotate that arbiter's normal this step (collision noise)"},
    {"add_late", (PyCFunction)Engine_add_late, METH_VARARGS,
     "add_late(body, [static shape]): the original does not touch these shapes with this body until it first moves "
     "(its pose now is its start); while late, the pre-solve ignores such a pair and holds it"},
    {"is_late", (PyCFunction)Engine_is_late, METH_O, "is_late(arbiter address): whether its pair is late now"},
    {"release_held", (PyCFunction)Engine_release_held, METH_VARARGS,
     "release_held(shape a, shape b): forget a held pair (either order) that separates; whether it was held"},
    {"settle_late", (PyCFunction)Engine_settle_late, METH_NOARGS,
     "after a frame: forget the late bodies that have moved; the number still late"},
    {"fail", (PyCFunction)Engine_fail, METH_O, "fail(message): mark the run as failed (its first error is kept)"},
    {NULL, NULL, 0, NULL},
};

static PyGetSetDef Engine_getset[] = {
    {"address", (getter)Engine_get_address, NULL, "the engine's address (the space's user data)", NULL},
    {"error", (getter)Engine_get_error, NULL, "the first error of the run, or None", NULL},
    {"step", (getter)Engine_get_step, NULL, "steps completed", NULL},
    {"missed_pairs", (getter)Engine_get_missed_pairs, NULL,
     "pair-steps the original collided whose arbiter Chipmunk 7 did not hand to the pre-solve (a sleeping "
     "body's, or a broad-phase miss)", NULL},
    {"late_begins", (getter)Engine_get_late_begins, (setter)Engine_set_late_begins,
     "called with the arbiter's address when a held late pair begins (None: nothing to call)", NULL},
    {NULL, NULL, NULL, NULL, NULL},
};

static PyTypeObject EngineType = {
    PyVarObject_HEAD_INIT(NULL, 0)
    .tp_name = "game.original_contacts._native.Engine",
    .tp_basicsize = sizeof(EngineObject),
    .tp_flags = Py_TPFLAGS_DEFAULT | Py_TPFLAGS_HAVE_GC,
    .tp_traverse = (traverseproc)Engine_traverse,
    .tp_clear = (inquiry)Engine_clear,
    .tp_doc = "The original engine's broad and narrow phase for one run (see engine.c).",
    .tp_new = PyType_GenericNew,
    .tp_init = (initproc)Engine_init,
    .tp_dealloc = (destructor)Engine_dealloc,
    .tp_methods = Engine_methods,
    .tp_getset = Engine_getset,
};

/* --- module functions --------------------------------------------------------------------- */

static PyObject *bind(PyObject *self, PyObject *args)
{
    (void)self;
    PyObject *pos, *angle, *user_data, *step, *radius;
    int first, normal;
    if (!PyArg_ParseTuple(args, "OOOOOii", &pos, &angle, &user_data, &step, &radius, &first, &normal)) return NULL;
    void *p = PyLong_AsVoidPtr(pos), *a = PyLong_AsVoidPtr(angle), *u = PyLong_AsVoidPtr(user_data);
    void *st = PyLong_AsVoidPtr(step), *r = PyLong_AsVoidPtr(radius);
    if (PyErr_Occurred()) return NULL;
    if (!p || !a || !u || !st || !r) {
        PyErr_SetString(PyExc_ValueError, "bind() needs five function addresses");
        return NULL;
    }
    vt_space_step = (cpSpaceStepFn)st;
    vt_poly_set_radius = (cpPolyShapeSetRadiusFn)r;
    vt_body_position = (cpBodyGetPositionFn)p;
    vt_body_angle = (cpBodyGetAngleFn)a;
    vt_space_user_data = (cpSpaceGetUserDataFn)u;
    vt_state_first_collision = first;
    vt_state_normal = normal;
    Py_RETURN_NONE;
}

#define FIELD(st, f) Py_BuildValue("(sn)", #f, (Py_ssize_t)offsetof(struct st, f))

static PyObject *struct_layout(const char *name, Py_ssize_t size, PyObject **fields, int n)
{
    PyObject *d = PyDict_New();
    for (int i = 0; d && i < n; i++) {
        if (!fields[i]) { Py_CLEAR(d); break; }
        PyObject *k = PyTuple_GetItem(fields[i], 0), *v = PyTuple_GetItem(fields[i], 1);
        if (PyDict_SetItem(d, k, v)) Py_CLEAR(d);
    }
    for (int i = 0; i < n; i++) Py_XDECREF(fields[i]);
    if (!d) return NULL;
    return Py_BuildValue("(snN)", name, size, d);
}

static PyObject *layout(PyObject *self, PyObject *unused)
{
    (void)self; (void)unused;
    PyObject *arb[] = {
        FIELD(cpArbiter, e), FIELD(cpArbiter, u), FIELD(cpArbiter, surface_vr), FIELD(cpArbiter, a),
        FIELD(cpArbiter, b), FIELD(cpArbiter, body_a), FIELD(cpArbiter, body_b), FIELD(cpArbiter, count),
        FIELD(cpArbiter, contacts), FIELD(cpArbiter, n), FIELD(cpArbiter, swapped), FIELD(cpArbiter, state),
        FIELD(cpArbiter, processCollision),
    };
    PyObject *con[] = {
        FIELD(cpContact, r1), FIELD(cpContact, r2), FIELD(cpContact, nMass), FIELD(cpContact, tMass),
        FIELD(cpContact, bounce), FIELD(cpContact, jnAcc), FIELD(cpContact, jtAcc), FIELD(cpContact, jBias),
        FIELD(cpContact, bias), FIELD(cpContact, hash),
    };
    PyObject *a = struct_layout("cpArbiter", sizeof(struct cpArbiter), arb, (int)(sizeof arb / sizeof *arb));
    PyObject *c = struct_layout("cpContact", sizeof(struct cpContact), con, (int)(sizeof con / sizeof *con));
    if (!a || !c) { Py_XDECREF(a); Py_XDECREF(c); return NULL; }
    return Py_BuildValue("[NN]", a, c);
}

static PyObject *decode_hash(uint64_t h)
{
    if (!h) return PyLong_FromLong(0);
    return Py_BuildValue("(ll)", (long)(h >> 32) - 1, (long)(uint32_t)h);
}

static PyObject *collide(PyObject *self, PyObject *args)
{
    (void)self;
    PyObject *sa, *sb;
    if (!PyArg_ParseTuple(args, "O!O!", &PyTuple_Type, &sa, &PyTuple_Type, &sb)) return NULL;
    Geom *a = geom_from(sa);
    if (!a) return NULL;
    Geom *b = geom_from(sb);
    PyObject *out = NULL;
    Contacts contacts = {NULL, 0, 0};
    if (b) {
        if (a->kind > b->kind) PyErr_SetString(PyExc_ValueError, "collide(a, b) needs a's kind <= b's");
        else if (vt_collide(a, b, &contacts)) PyErr_NoMemory();
        else out = PyList_New(0);
        for (int i = 0; out && i < contacts.count; i++) {
            Contact *c = &contacts.items[i];
            PyObject *item = Py_BuildValue("(dddddN)", c->x, c->y, c->nx, c->ny, c->dist, decode_hash(c->hash));
            if (!item || PyList_Append(out, item)) Py_CLEAR(out);
            Py_XDECREF(item);
        }
    }
    free(contacts.items);
    Geom *gs[2] = {a, b};
    for (int i = 0; i < 2; i++) vt_geom_free(gs[i]);
    return out;
}

static PyObject *step_space(PyObject *self, PyObject *args)
{
    (void)self;
    PyObject *address;
    double dt;
    int n;
    if (!PyArg_ParseTuple(args, "Odi", &address, &dt, &n)) return NULL;
    void *space = PyLong_AsVoidPtr(address);
    if (!space) { if (!PyErr_Occurred()) PyErr_SetString(PyExc_ValueError, "NULL space"); return NULL; }
    if (!vt_space_step) { PyErr_SetString(PyExc_RuntimeError, "bind() was not called"); return NULL; }
    /* as pymunk's own calls into Chipmunk: without the GIL (its Python callbacks take it back) */
    Py_BEGIN_ALLOW_THREADS
    for (int i = 0; i < n; i++) vt_space_step(space, dt);
    Py_END_ALLOW_THREADS
    Py_RETURN_NONE;
}

static PyMethodDef module_methods[] = {
    {"bind", bind, METH_VARARGS,
     "bind(cpBodyGetPosition, cpBodyGetAngle, cpSpaceGetUserData, cpSpaceStep, cpPolyShapeSetRadius, "
     "FIRST_COLLISION, NORMAL): pymunk's functions and two of its enum values"},
    {"step_space", step_space, METH_VARARGS, "step_space(space address, dt, n): n Chipmunk steps of dt"},
    {"layout", layout, METH_NOARGS, "[(struct, size, {field: offset})] of the Chipmunk structs this module touches"},
    {"collide", collide, METH_VARARGS, "collide(spec_a, spec_b): chipmunk-js's contacts of two shapes as given"},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT, "game.original_contacts._native",
    "chipmunk-js 6.1's broad and narrow phase in C, run inside pymunk's Chipmunk 7 step.", -1, module_methods,
    NULL, NULL, NULL, NULL,
};

PyMODINIT_FUNC PyInit__native(void)
{
    if (PyType_Ready(&EngineType) < 0 || PyType_Ready(&ShapesType) < 0) return NULL;
    PyObject *m = PyModule_Create(&module);
    if (!m) return NULL;
    Py_INCREF(&EngineType);
    Py_INCREF(&ShapesType);
    if (PyModule_AddObject(m, "Engine", (PyObject *)&EngineType) < 0
        || PyModule_AddObject(m, "Shapes", (PyObject *)&ShapesType) < 0
        || PyModule_AddObject(m, "COLLISION_PRE_SOLVE", PyLong_FromVoidPtr((void *)vt_collision_pre_solve)) < 0
        || PyModule_AddObject(m, "HOOK_PRE_SOLVE", PyLong_FromVoidPtr((void *)vt_hook_pre_solve)) < 0
        || PyModule_AddObject(m, "HOOK_POST_SOLVE", PyLong_FromVoidPtr((void *)vt_hook_post_solve)) < 0) {
        Py_DECREF(m);
        return NULL;
    }
    return m;
}
