/* The original's contacts inside a Chipmunk 7 step.
 *
 * Each step, before the first pre-solve (or in the hook when Chipmunk 7 found no pair), the
 * original's tree is re-indexed over the shapes' boxes and reports the overlapping pairs in the
 * original's order and with its first shape; each pair's contacts are generated then. A Chipmunk 7
 * arbiter whose pair the original does not report this step is ignored for the step; the others
 * are pointed at an array of exactly the original's contacts, with the impulses carried over by the
 * original's hashes. A zero-strength constraint's pre-solve hook (run after every arbiter's
 * pre-step) writes the original's position bias and permutes the arbiters' solver data into the
 * original's order; its post-solve hook puts them back. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "engine.h"

#define GROW(e, ptr, n, cap, type)                                                     \
    ((n) < (cap) ? 0 : grow_array((e), (void **)&(ptr), &(cap), sizeof(type)))

static int grow_array(Engine *e, void **ptr, int *cap, size_t size)
{
    int n = *cap ? 2 * *cap : 16;
    void *p = realloc(*ptr, (size_t)n * size);
    if (!p) { vt_engine_fail(e, "out of memory"); return -1; }
    *ptr = p;
    *cap = n;
    return 0;
}

void vt_engine_fail(Engine *e, const char *message)
{
    if (!e->error[0]) snprintf(e->error, sizeof e->error, "%s", message);
}

/* --- a small open-addressing map from non-zero 64-bit keys to ints ------------------------- */

static uint64_t mix(uint64_t k)
{
    k ^= k >> 33; k *= 0xff51afd7ed558ccdULL; k ^= k >> 33; k *= 0xc4ceb9fe1a85ec53ULL; k ^= k >> 33;
    return k;
}

static int map_get(const Map *m, uint64_t key)
{
    if (!m->cap) return -1;
    for (uint64_t i = mix(key) & (uint64_t)(m->cap - 1);; i = (i + 1) & (uint64_t)(m->cap - 1)) {
        if (m->keys[i] == key) return m->values[i];
        if (m->keys[i] == 0) return -1;
    }
}

static int map_put(Engine *e, Map *m, uint64_t key, int value)
{
    if (2 * (m->count + 1) > m->cap) {
        int cap = m->cap ? 2 * m->cap : 64;
        Map bigger = {calloc((size_t)cap, sizeof(uint64_t)), malloc((size_t)cap * sizeof(int)), cap, 0};
        if (!bigger.keys || !bigger.values) {
            free(bigger.keys); free(bigger.values);
            vt_engine_fail(e, "out of memory");
            return -1;
        }
        for (int i = 0; i < m->cap; i++)
            if (m->keys[i]) map_put(e, &bigger, m->keys[i], m->values[i]);
        free(m->keys); free(m->values);
        *m = bigger;
    }
    uint64_t i = mix(key) & (uint64_t)(m->cap - 1);
    while (m->keys[i] && m->keys[i] != key) i = (i + 1) & (uint64_t)(m->cap - 1);
    if (!m->keys[i]) m->count++;
    m->keys[i] = key;
    m->values[i] = value;
    return 0;
}

static void map_clear(Map *m)
{
    if (m->count) memset(m->keys, 0, (size_t)m->cap * sizeof(uint64_t));
    m->count = 0;
}

static void map_free(Map *m) { free(m->keys); free(m->values); m->keys = NULL; m->values = NULL; m->cap = 0; }

/* --- the run ------------------------------------------------------------------------------- */

Engine *vt_engine_new(double dt, double slop, double bias_coef, long persistence, double margin)
{
    Engine *e = calloc(1, sizeof(Engine));
    if (!e) return NULL;
    vt_tree_init(&e->static_tree, NULL);
    vt_tree_init(&e->tree, &e->static_tree);
    e->dt = dt;
    e->slop = slop;
    e->bias_coef = bias_coef;
    e->persistence = persistence;
    e->margin = margin;
    e->prepared = -1;
    return e;
}

void vt_engine_free(Engine *e)
{
    if (!e) return;
    for (int i = 0; i < e->ngeoms; i++) vt_geom_free(e->geoms[i]);
    for (int i = 0; i < e->nrecords; i++) {
        Record *r = e->records[i];
        free(r->arr); free(r->hashes); free(r->biases); free(r);
    }
    vt_tree_free(&e->tree);
    vt_tree_free(&e->static_tree);
    map_free(&e->shapes); map_free(&e->frame_keys); map_free(&e->last_frame_keys); map_free(&e->record_keys);
    free(e->geoms); free(e->frame); free(e->pool.items); free(e->last_frame); free(e->last_pool.items);
    free(e->records); free(e->kept); free(e->pending);
    free(e->solved); free(e->restore); free(e->rotations); free(e->old); free(e->snaps); free(e->target);
    for (int i = 0; i < e->nlate; i++) free(e->late[i].statics);
    free(e->late); free(e->held);
    free(e->raw);
    free(e);
}

int vt_engine_add_geom(Engine *e, Geom *g, int positioned)
{
    /* the geom is the engine's from here on; inserted in the original's order (its hash id), with
     * the box the original indexed it with (see game/original_contacts/shapes.py) */
    if (GROW(e, e->geoms, e->ngeoms, e->cap_geoms, Geom *)) return -1;
    e->geoms[e->ngeoms++] = g;
    g->stamp = -1;
    if (g->kind != VT_BOX) {
        if (positioned) vt_geom_update(g, 0, NULL);
        else vt_geom_cache(g, 0.0, 0.0, 0.0);  /* indexed at the origin; the first step re-caches it */
        if (!g->sensor && map_put(e, &e->shapes, (uint64_t)(uintptr_t)g->shape, e->ngeoms - 1)) return -1;
        /* Chipmunk 7 looks at a pair only if its shapes' boxes overlap: pairs exactly touching in the original
         * can be a rounding error apart here, so every solid polygon gets a hair of radius (its box and mass
         * stay as they are: Chipmunk only sets the radius) */
        if (g->kind == VT_POLY && !g->sensor && e->margin > 0.0) vt_poly_set_radius(g->shape, e->margin);
    }
    if (vt_tree_insert(g->body == NULL ? &e->static_tree : &e->tree, g)) {
        vt_engine_fail(e, "out of memory in the bounding-box tree");
        return -1;
    }
    return 0;
}

static void raw_pair(Engine *e, Geom *a, Geom *b)
{
    if (GROW(e, e->raw, e->nraw + 1, e->cap_raw, long)) return;
    e->raw[e->nraw++] = a->hashid;
    e->raw[e->nraw++] = b->hashid;
}

/* a pair in the same order whose shapes kept their transformed data since the last step has the
 * same contacts (the collision functions read nothing else): copy them instead of colliding again.
 * Returns whether it did; on an allocation failure it did not, and the collision fails the same way */
static int reuse_contacts(Engine *e, uint64_t key, const Geom *a, const Geom *b)
{
    int i = map_get(&e->last_frame_keys, key);
    if (i < 0) return 0;
    const FrameEntry *last = &e->last_frame[i];
    if (last->a != a || last->b != b || last->version_a != a->version || last->version_b != b->version) return 0;
    if (e->pool.count + last->count > e->pool.cap) {
        int cap = e->pool.cap ? e->pool.cap : 16;
        while (cap < e->pool.count + last->count) cap *= 2;
        Contact *items = realloc(e->pool.items, (size_t)cap * sizeof(Contact));
        if (!items) return 0;
        e->pool.items = items;
        e->pool.cap = cap;
    }
    memcpy(&e->pool.items[e->pool.count], &e->last_pool.items[last->offset], (size_t)last->count * sizeof(Contact));
    e->pool.count += last->count;
    return 1;
}

/* the original's collideShapes up to its narrow phase, for one pair the tree reports */
static void on_pair(void *ctx, Geom *a, Geom *b)
{
    Engine *e = ctx;
    if (e->record_raw) raw_pair(e, a, b);
    if (a->kind == VT_BOX || b->kind == VT_BOX) return;
    if (!(a->bb_l <= b->bb_r && b->bb_l <= a->bb_r && a->bb_b <= b->bb_t && b->bb_b <= a->bb_t)) return;
    if (a->body == b->body || a->sensor || b->sensor) return;
    if (a->kind > b->kind) { Geom *t = a; a = b; b = t; }
    uint64_t key = vt_hash_pair(a->hashid, b->hashid);
    if (map_get(&e->frame_keys, key) >= 0) return;
    int offset = e->pool.count;
    if (!reuse_contacts(e, key, a, b) && vt_collide(a, b, &e->pool)) {
        vt_engine_fail(e, "out of memory in the collision functions");
        return;
    }
    int count = e->pool.count - offset;
    if (!count) return;
    if (GROW(e, e->frame, e->nframe, e->cap_frame, FrameEntry)) return;
    if (map_put(e, &e->frame_keys, key, e->nframe)) return;
    FrameEntry *f = &e->frame[e->nframe++];
    f->key = key; f->a = a; f->b = b; f->version_a = a->version; f->version_b = b->version;
    f->offset = offset; f->count = count; f->kept = -1;
}

static void swap_frames(Engine *e)
{
    /* this step's frame becomes the last one; the new one starts empty */
    FrameEntry *frame = e->frame; e->frame = e->last_frame; e->last_frame = frame;
    int cap = e->cap_frame; e->cap_frame = e->cap_last_frame; e->cap_last_frame = cap;
    e->nlast_frame = e->nframe;
    e->nframe = 0;
    Map keys = e->frame_keys; e->frame_keys = e->last_frame_keys; e->last_frame_keys = keys;
    map_clear(&e->frame_keys);
    Contacts pool = e->pool; e->pool = e->last_pool; e->last_pool = pool;
    e->pool.count = 0;
}

void vt_engine_prepare(Engine *e)
{
    /* the original's broad phase, once per step */
    if (e->prepared == e->step) return;
    e->prepared = e->step;
    Pose last = {NULL, -1, 0.0, 0.0, 0.0, 0.0, 0.0, 0};
    for (int i = 0; i < e->ngeoms; i++) {
        Geom *g = e->geoms[i];
        if (g->body != NULL && g->kind != VT_BOX) vt_geom_update(g, e->step, &last);
    }
    swap_frames(e);
    if (vt_tree_reindex_query(&e->tree, on_pair, e)) vt_engine_fail(e, "out of memory in the bounding-box tree");
}

int vt_engine_tree_query(Engine *e)
{
    return vt_tree_reindex_query(&e->tree, on_pair, e);
}

static Record *record_for(Engine *e, uint64_t key, int *existed)
{
    int i = map_get(&e->record_keys, key);
    *existed = i >= 0;
    if (i >= 0) return e->records[i];
    if (GROW(e, e->records, e->nrecords, e->cap_records, Record *)) return NULL;
    Record *r = calloc(1, sizeof(Record));
    if (!r || map_put(e, &e->record_keys, key, e->nrecords)) {
        free(r);
        vt_engine_fail(e, "out of memory");
        return NULL;
    }
    e->records[e->nrecords++] = r;
    return r;
}

int vt_engine_rotate_next(Engine *e, struct cpArbiter *arb, double angle)
{
    /* collision noise: rotate this arbiter's normal this step */
    for (int i = 0; i < e->nrotations; i++)
        if (e->rotations[i].arb == arb) { e->rotations[i].angle = angle; return 0; }
    if (GROW(e, e->rotations, e->nrotations, e->cap_rotations, Rotation)) return -1;
    e->rotations[e->nrotations].arb = arb;
    e->rotations[e->nrotations++].angle = angle;
    return 0;
}

static int take_rotation(Engine *e, struct cpArbiter *arb, double *angle)
{
    for (int i = 0; i < e->nrotations; i++) {
        if (e->rotations[i].arb == arb) {
            *angle = e->rotations[i].angle;
            e->rotations[i] = e->rotations[--e->nrotations];
            return 1;
        }
    }
    return 0;
}

/* --- the original's late contacts (game/late_contacts.py) ------------------------------------ */

int vt_engine_add_late(Engine *e, void *body, void **statics, int nstatics)
{
    /* the body's pose now is its start: it is late for these shapes while it keeps it bit for bit */
    if (GROW(e, e->late, e->nlate, e->cap_late, LateBody)) return -1;
    void **copy = malloc((size_t)(nstatics ? nstatics : 1) * sizeof(void *));
    if (!copy) { vt_engine_fail(e, "out of memory"); return -1; }
    memcpy(copy, statics, (size_t)nstatics * sizeof(void *));
    LateBody *l = &e->late[e->nlate++];
    l->body = body;
    l->p0 = vt_body_position(body);
    l->a0 = vt_body_angle(body);
    l->statics = copy;
    l->nstatics = nstatics;
    return 0;
}

static int unmoved(const LateBody *l)
{
    cpVect p = vt_body_position(l->body);
    return p.x == l->p0.x && p.y == l->p0.y && vt_body_angle(l->body) == l->a0;
}

static int late_for(const Engine *e, void *body, void *other)
{
    for (int i = 0; i < e->nlate; i++) {
        const LateBody *l = &e->late[i];
        if (l->body != body) continue;
        for (int j = 0; j < l->nstatics; j++)
            if (l->statics[j] == other) return unmoved(l);
        return 0;
    }
    return 0;
}

int vt_engine_is_late(Engine *e, const struct cpArbiter *arb)
{
    return late_for(e, arb->body_a, arb->b) || late_for(e, arb->body_b, arb->a);
}

static int find_held(const Engine *e, void *a, void *b)
{
    for (int i = 0; i < e->nheld; i++)
        if (e->held[i].a == a && e->held[i].b == b) return i;
    return -1;
}

static void drop_held(Engine *e, int i)
{
    memmove(&e->held[i], &e->held[i + 1], (size_t)(e->nheld - i - 1) * sizeof(ShapePair));
    e->nheld--;
}

int vt_engine_release_held(Engine *e, void *a, void *b)
{
    /* a pair that separates without having begun: forget it (in either order) */
    int i = find_held(e, a, b), j = find_held(e, b, a);
    if (i < 0 && j < 0) return 0;
    if (i >= 0) drop_held(e, i);
    j = find_held(e, b, a);
    if (j >= 0) drop_held(e, j);
    return 1;
}

int vt_engine_settle_late(Engine *e)
{
    /* after a frame: a body that has moved is never late again; returns the bodies still late */
    int kept = 0;
    for (int i = 0; i < e->nlate; i++) {
        if (unmoved(&e->late[i])) e->late[kept++] = e->late[i];
        else free(e->late[i].statics);
    }
    e->nlate = kept;
    return kept;
}

/* whether the original ignores this arbiter this step as a late contact; a held pair that is no longer late
 * begins here */
static int held_late(Engine *e, struct cpArbiter *arb)
{
    void *a = arb->swapped ? arb->b : arb->a, *b = arb->swapped ? arb->a : arb->b;  /* pymunk's order */
    if (vt_engine_is_late(e, arb)) {
        arb->processCollision = 0;
        if (find_held(e, a, b) < 0) {
            if (GROW(e, e->held, e->nheld, e->cap_held, ShapePair)) return 1;
            e->held[e->nheld].a = a;
            e->held[e->nheld++].b = b;
        }
        return 1;
    }
    int i = find_held(e, a, b);
    if (i >= 0) {
        drop_held(e, i);
        arb->processCollision = 1;
        if (e->late_begins) e->late_begins(e->late_begins_ctx, arb);
    }
    return 0;
}

/* --- the pre-solve ------------------------------------------------------------------------------ */

void vt_engine_pre_solve(Engine *e, struct cpArbiter *arb)
{
    if (e->error[0]) return;
    if ((e->nlate || e->nheld) && held_late(e, arb)) return;
    if (e->error[0]) return;  /* (the begin callback failed) */
    int ia = map_get(&e->shapes, (uint64_t)(uintptr_t)arb->a), ib = map_get(&e->shapes, (uint64_t)(uintptr_t)arb->b);
    if (ia < 0 || ib < 0) return;
    Geom *ga = e->geoms[ia], *gb = e->geoms[ib];
    vt_engine_prepare(e);
    uint64_t key = vt_hash_pair(ga->hashid, gb->hashid);
    int fi = map_get(&e->frame_keys, key);
    if (fi < 0) {  /* the original does not collide this pair this step */
        arb->processCollision = 0;
        return;
    }
    arb->processCollision = 1;
    FrameEntry *f = &e->frame[fi];
    int flipped = f->a != ga;
    int existed;
    Record *rec = record_for(e, key, &existed);
    if (!rec) return;
    int nold = 0;
    if (existed && e->step - rec->step <= e->persistence) {
        /* swapping the bodies flips the normal and the tangent together, so the accumulated impulses
         * read the same in either engine's frame (and the original copies them unchanged even when
         * its first shape changes between steps) */
        if (rec->count > e->cap_old) {
            OldImpulse *o = realloc(e->old, (size_t)rec->count * sizeof(OldImpulse));
            if (!o) { vt_engine_fail(e, "out of memory"); return; }
            e->old = o;
            e->cap_old = rec->count;
        }
        for (int i = 0; i < rec->count; i++) {
            e->old[i].hash = rec->hashes[i];
            e->old[i].jn = rec->arr[i].jnAcc;
            e->old[i].jt = rec->arr[i].jtAcc;
        }
        nold = rec->count;
    }
    int k = f->count;
    if (k > rec->cap) {
        struct cpContact *arr = realloc(rec->arr, (size_t)k * sizeof(struct cpContact));
        if (arr) rec->arr = arr;
        uint64_t *hashes = realloc(rec->hashes, (size_t)k * sizeof(uint64_t));
        if (hashes) rec->hashes = hashes;
        double *biases = realloc(rec->biases, (size_t)k * sizeof(double));
        if (biases) rec->biases = biases;
        if (!arr || !hashes || !biases) { vt_engine_fail(e, "out of memory"); return; }
        rec->cap = k;
    }
    memset(rec->arr, 0, (size_t)k * sizeof(struct cpContact));
    cpVect pa = vt_body_position(arb->body_a), pb = vt_body_position(arb->body_b);
    double sign = flipped ? -1.0 : 1.0;  /* the original's normal is from its first shape to its second */
    const Contact *contacts = &e->pool.items[f->offset];
    for (int j = 0; j < k; j++) {
        const Contact *c = &contacts[j];
        struct cpContact *con = &rec->arr[j];
        con->r1.x = c->x - pa.x; con->r1.y = c->y - pa.y;
        con->r2.x = c->x - pb.x; con->r2.y = c->y - pb.y;
        double jn = 0.0, jt = 0.0;
        for (int i = 0; i < nold; i++) {  /* the last matching old contact wins, as in the original */
            if (e->old[i].hash == c->hash) { jn = e->old[i].jn; jt = e->old[i].jt; }
        }
        con->jnAcc = jn;
        con->jtAcc = jt;
        double depth = c->dist + e->slop;
        double m = depth < 0.0 ? depth : 0.0;  /* Python's min(0.0, depth) */
        rec->biases[j] = -e->bias_coef * m / e->dt;
        rec->hashes[j] = c->hash;
    }
    double nx = contacts[0].nx, ny = contacts[0].ny, angle;
    if (e->nrotations && take_rotation(e, arb, &angle)) {
        double cs = cos(angle), sn = sin(angle);
        double rx = nx * cs - ny * sn, ry = nx * sn + ny * cs;
        nx = rx; ny = ry;
    }
    arb->n.x = nx * sign;
    arb->n.y = ny * sign;
    arb->contacts = rec->arr;
    arb->count = k;
    /* the original skips the cached impulses on an arbiter that is new or was idle last step (its
     * jnAcc/jtAcc still start from the old contacts' values) */
    int fresh = !existed || rec->step != e->step - 1;
    arb->state = fresh ? vt_state_first_collision : vt_state_normal;
    rec->step = e->step;
    rec->count = k;
    if (GROW(e, e->pending, e->npending, e->cap_pending, Record *)) return;
    e->pending[e->npending++] = rec;
    if (GROW(e, e->kept, e->nkept, e->cap_kept, struct cpArbiter *)) return;
    f->kept = e->nkept;
    e->kept[e->nkept++] = arb;
}

static void snapshot(const struct cpArbiter *h, Snapshot *s)
{
    /* the fields of an arbiter the solver reads */
    s->body_a = h->body_a; s->body_b = h->body_b; s->n = h->n; s->u = h->u; s->surface_vr = h->surface_vr;
    s->contacts = h->contacts; s->count = h->count; s->state = h->state;
}

static void write_snapshot(struct cpArbiter *h, const Snapshot *s)
{
    h->body_a = s->body_a; h->body_b = s->body_b; h->n = s->n; h->u = s->u; h->surface_vr = s->surface_vr;
    h->contacts = s->contacts; h->count = s->count; h->state = s->state;
}

static void after_pre_step(Engine *e)
{
    /* runs after every arbiter's pre-step: the original's depth bias, then its order */
    vt_engine_prepare(e);  /* a step in which Chipmunk 7 found no pair still re-indexes the tree */
    for (int i = 0; i < e->npending; i++) {
        Record *r = e->pending[i];
        for (int j = 0; j < r->count; j++) r->arr[j].bias = r->biases[j];
    }
    e->npending = 0;
    /* a pair the original collides this step whose arbiter Chipmunk 7 did not pre-solve: a sleeping
     * body's (Chipmunk does not collide two sleeping bodies), otherwise a pair its broad phase missed */
    for (int i = 0; i < e->nframe; i++) e->missed_pairs += e->frame[i].kept < 0;
    int n = e->nkept;
    e->nsolved = 0;
    while (n > e->cap_solved)
        if (grow_array(e, (void **)&e->solved, &e->cap_solved, sizeof(struct cpArbiter *))) return;
    memcpy(e->solved, e->kept, (size_t)n * sizeof(struct cpArbiter *));
    e->nsolved = n;
    if (n > 1) {
        if (n > e->cap_perm) {
            int *t = realloc(e->target, (size_t)n * sizeof(int));
            if (t) e->target = t;
            Snapshot *s = realloc(e->snaps, (size_t)n * sizeof(Snapshot));
            if (s) e->snaps = s;
            if (!t || !s) { vt_engine_fail(e, "out of memory"); return; }
            e->cap_perm = n;
        }
        int m = 0;
        for (int i = 0; i < e->nframe; i++)
            if (e->frame[i].kept >= 0) e->target[m++] = e->frame[i].kept;
        if (m < n) {  /* (every kept arbiter has its frame entry; kept for safety) */
            for (int i = 0; i < n; i++) {
                int chosen = 0;
                for (int j = 0; j < m && !chosen; j++) chosen = e->target[j] == i;
                if (!chosen) e->target[m++] = i;
            }
        }
        int moved = 0;
        for (int i = 0; i < n; i++) moved |= e->target[i] != i;
        if (moved) {
            for (int i = 0; i < n; i++) snapshot(e->kept[i], &e->snaps[i]);
            for (int slot = 0; slot < n; slot++) {
                int src = e->target[slot];
                if (slot == src) continue;
                write_snapshot(e->kept[slot], &e->snaps[src]);
                if (GROW(e, e->restore, e->nrestore, e->cap_restore, Restore)) return;
                e->restore[e->nrestore].arb = e->kept[slot];
                e->restore[e->nrestore++].snap = e->snaps[slot];
            }
        }
    }
    e->nkept = 0;
    e->nrotations = 0;  /* noise is drawn when a contact begins and applies to that step only */
    e->step++;
}

static void after_solve(Engine *e)
{
    /* give every permuted arbiter its own data back before Chipmunk 7's bookkeeping */
    for (int i = 0; i < e->nrestore; i++) write_snapshot(e->restore[i].arb, &e->restore[i].snap);
    e->nrestore = 0;
    /* Chipmunk keeps at most two contacts per arbiter in its own buffers: when a sleeping body wakes,
     * it copies its arbiters' contacts back into them. From here on nothing reads more than these
     * (the next step's contacts come from the records), so show Chipmunk at most two. */
    for (int i = 0; i < e->nsolved; i++)
        if (e->solved[i]->count > 2) e->solved[i]->count = 2;
    e->nsolved = 0;
}

void vt_collision_pre_solve(struct cpArbiter *arb, void *space, void *data)
{
    (void)data;
    Engine *e = vt_space_user_data(space);
    if (e) vt_engine_pre_solve(e, arb);
}

void vt_hook_pre_solve(void *constraint, void *space)
{
    (void)constraint;
    Engine *e = vt_space_user_data(space);
    if (e && !e->error[0]) after_pre_step(e);
}

void vt_hook_post_solve(void *constraint, void *space)
{
    (void)constraint;
    Engine *e = vt_space_user_data(space);
    if (e) after_solve(e);  /* (also after an error: the arbiters get their own data back) */
}
