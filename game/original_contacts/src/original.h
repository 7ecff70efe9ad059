/* The original engine's (chipmunk-js 6.1) broad and narrow phase: shared types.
 *
 * Every function here repeats the arithmetic of chipmunk-js expression by expression (same operand
 * order, Python's min/max tie rules where the reference implementation used them), so that a run
 * gives the same doubles as the original engine up to its own rounding. Build without fast-math
 * or FMA contraction (setup.py).
 */
#ifndef VT_ORIGINAL_H
#define VT_ORIGINAL_H

#include <stdint.h>
#include "chipmunk_abi.h"

enum { VT_CIRCLE = 0, VT_SEGMENT = 1, VT_POLY = 2 };

typedef struct { double x, y; } Vec;
typedef struct { double nx, ny, d; } Plane;

/* one contact as chipmunk-js makes it; hash 0 is the circles' "0", any other value a vertex pair */
typedef struct { double x, y, nx, ny, dist; uint64_t hash; } Contact;

struct Leaf;

typedef struct Geom {
    int kind;
    long hashid;
    void *body;            /* NULL: static (chipmunk-js's static body: at the origin, unrotated) */
    void *shape;           /* the cpShape */
    int sensor;
    double r;
    Vec c, a, b, n;
    int nverts;
    Vec *verts, *tverts;   /* clockwise, in the original's order */
    Plane *planes, *tplanes;
    long stamp;
    /* the body pose (bit for bit) the transformed data below were computed from, and a counter that
     * changes whenever they change: a shape whose body did not move keeps them, and so do its contacts */
    int posed;
    double pose_x, pose_y, pose_angle;
    unsigned long version;
    Vec tc, ta, tb, tn;
    double bb_l, bb_b, bb_r, bb_t;
} Geom;

/* contact list with a growable buffer */
typedef struct { Contact *items; int count, cap; } Contacts;

int vt_contacts_push(Contacts *out, double x, double y, double nx, double ny, double dist, uint64_t hash);

/* a body's pose at one step, and its rotation once a shape needed it (turned) */
typedef struct { void *body; long stamp; double px, py, angle, rx, ry; int turned; } Pose;

/* geometry (collide.c) */
Geom *vt_geom_copy(const Geom *g);
void vt_geom_free(Geom *g);
void vt_geom_cache(Geom *g, double px, double py, double angle);
void vt_geom_cache_turned(Geom *g, double px, double py, double rx, double ry);
void vt_geom_update(Geom *g, long stamp, Pose *last);
uint64_t vt_hash_pair(long a, long b);
int vt_collide(const Geom *a, const Geom *b, Contacts *out);  /* appends; returns -1 on allocation failure */

/* the bounding-box tree (bbtree.c) */
typedef struct TNode TNode;
typedef struct Pair Pair;
typedef void (*PairFunc)(void *ctx, Geom *a, Geom *b);

typedef struct Tree {
    struct Tree *static_index, *dynamic_index;
    TNode *root;
    long stamp;
    TNode **leaves;  /* in insertion order (ascending hash id) */
    int nleaves, cap_leaves;
    TNode **stack;
    int cap_stack;
    TNode *free_nodes;
    Pair *free_pairs;
    struct Block *blocks;
    int block_used;
    int failed;      /* an allocation failed: the tree is no longer the original's */
} Tree;

void vt_tree_init(Tree *t, Tree *static_index);
void vt_tree_free(Tree *t);
int vt_tree_insert(Tree *t, Geom *g);
int vt_tree_reindex_query(Tree *t, PairFunc func, void *ctx);

#endif
