/* The original's contacts inside a Chipmunk 7 step: state of one run (engine.c). */
#ifndef VT_ENGINE_H
#define VT_ENGINE_H

#include "original.h"

enum { VT_BOX = 3 };  /* a bare box in the tree, for tests of the tree alone */

typedef struct { uint64_t *keys; int *values; int cap, count; } Map;

typedef struct Record {  /* a shape pair's contacts of the last step it touched */
    long step;
    int count, cap;
    struct cpContact *arr;  /* what the arbiter points at: the solver accumulates its impulses here */
    uint64_t *hashes;
    double *biases;
} Record;

/* a pair's contacts this step: pool[offset .. offset + count), from a and b at these versions */
typedef struct { uint64_t key; Geom *a, *b; unsigned long version_a, version_b; int offset, count, kept; } FrameEntry;
typedef struct {
    void *body_a, *body_b;
    cpVect n;
    double u;
    cpVect surface_vr;
    struct cpContact *contacts;
    int count, state;
} Snapshot;
typedef struct { struct cpArbiter *arb; Snapshot snap; } Restore;
typedef struct { struct cpArbiter *arb; double angle; } Rotation;
typedef struct { uint64_t hash; double jn, jt; } OldImpulse;
/* a body that starts at rest and does not touch these static shapes until it first moves (game/late_contacts.py) */
typedef struct { void *body; cpVect p0; double a0; void **statics; int nstatics; } LateBody;
typedef struct { void *a, *b; } ShapePair;
typedef void (*LateBeginFunc)(void *ctx, struct cpArbiter *arb);

typedef struct Engine {
    Geom **geoms;
    int ngeoms, cap_geoms;
    Tree static_tree, tree;
    Map shapes;              /* cpShape address -> index in geoms (solid shapes only) */
    double dt, slop, bias_coef;
    long persistence;
    double margin;           /* the radius Chipmunk 7 gives every solid polygon (0: left alone) */
    long step, prepared;
    FrameEntry *frame;
    int nframe, cap_frame;
    Map frame_keys;
    Contacts pool;           /* every contact of this step's frame */
    FrameEntry *last_frame;  /* the previous step's, whose contacts a pair that did not move keeps */
    int nlast_frame, cap_last_frame;
    Map last_frame_keys;
    Contacts last_pool;
    Record **records;
    int nrecords, cap_records;
    Map record_keys;
    struct cpArbiter **kept; /* the arbiters given the original's contacts this step, in Chipmunk's order */
    int nkept, cap_kept;
    Record **pending;
    int npending, cap_pending;
    struct cpArbiter **solved;
    int nsolved, cap_solved;
    Restore *restore;
    int nrestore, cap_restore;
    Rotation *rotations;
    int nrotations, cap_rotations;
    OldImpulse *old;
    int cap_old;
    Snapshot *snaps;
    int *target;
    int cap_perm;
    LateBody *late;          /* the original's late contacts: ignored while their body has not moved */
    int nlate, cap_late;
    ShapePair *held;         /* pairs ignored so far, in pymunk's shape order: they begin when first solved */
    int nheld, cap_held;
    LateBeginFunc late_begins;  /* called when a held pair begins (goal contacts, collision noise) */
    void *late_begins_ctx;
    int record_raw;          /* tests: keep the raw pairs the tree reports */
    long *raw;
    int nraw, cap_raw;
    long missed_pairs;       /* pairs the original collided that Chipmunk 7 never handed to the pre-solve */
    char error[200];         /* set once; the run must then fail */
} Engine;

Engine *vt_engine_new(double dt, double slop, double bias_coef, long persistence, double margin);
void vt_engine_free(Engine *e);
int vt_engine_add_geom(Engine *e, Geom *g, int positioned);
void vt_engine_fail(Engine *e, const char *message);
void vt_engine_prepare(Engine *e);
void vt_engine_pre_solve(Engine *e, struct cpArbiter *arb);
int vt_engine_rotate_next(Engine *e, struct cpArbiter *arb, double angle);
int vt_engine_tree_query(Engine *e);
int vt_engine_add_late(Engine *e, void *body, void **statics, int nstatics);
int vt_engine_is_late(Engine *e, const struct cpArbiter *arb);
int vt_engine_release_held(Engine *e, void *a, void *b);
int vt_engine_settle_late(Engine *e);

/* installed into Chipmunk by address (module.c); each finds its engine in the space's user data */
void vt_collision_pre_solve(struct cpArbiter *arb, void *space, void *data);
void vt_hook_pre_solve(void *constraint, void *space);
void vt_hook_post_solve(void *constraint, void *space);

#endif
