/* chipmunk-js 6.1's bounding-box tree, replayed to learn the original's pairs and their order.
 *
 * No velocity margin: a leaf is re-inserted whenever its shape's box leaves it; pair lists are
 * threaded through both leaves and cached while neither moves; the static and the moving tree share
 * their time stamps the way the original does (which is what makes a body at rest miss the static
 * shapes under it until it first moves). */
#include <stdlib.h>
#include "original.h"

#define PMIN(a, b) ((b) < (a) ? (b) : (a))
#define PMAX(a, b) ((b) > (a) ? (b) : (a))
#define SLOT 96  /* bytes per tree item */

struct Pair {
    Pair *prev_a; TNode *leaf_a; Pair *next_a;
    Pair *prev_b; TNode *leaf_b; Pair *next_b;
};

struct TNode {
    double l, b, r, t;
    TNode *parent;
    TNode *A, *B;     /* a node's children */
    Geom *obj;        /* a leaf's shape */
    Pair *pairs;
    int is_leaf;
    long stamp;
};

_Static_assert(sizeof(struct TNode) <= SLOT && sizeof(struct Pair) <= SLOT, "tree items must fit a block slot");

/* nodes and pairs come from blocks the tree owns (freed with it), recycled through free lists */
#define BLOCK_ITEMS 256

typedef struct Block { struct Block *next; } Block;

static void *block_item(Tree *t, size_t size)
{
    if (t->block_used == BLOCK_ITEMS || !t->blocks) {
        Block *b = malloc(sizeof(Block) + BLOCK_ITEMS * SLOT);
        if (!b) { t->failed = 1; return NULL; }
        b->next = t->blocks;
        t->blocks = b;
        t->block_used = 0;
    }
    (void)size;  /* every item fits in a slot (checked below) */
    return (char *)(t->blocks + 1) + SLOT * (size_t)t->block_used++;
}

static TNode *node_alloc(Tree *t)
{
    TNode *n = t->free_nodes;
    if (n) t->free_nodes = n->parent;
    else n = block_item(t, sizeof(TNode));
    return n;
}

static void node_release(Tree *t, TNode *n)
{
    n->parent = t->free_nodes;
    t->free_nodes = n;
}

static long get_stamp(const Tree *t)
{
    const Tree *d = t->dynamic_index;
    return (d && d->stamp) ? d->stamp : t->stamp;
}

static void increment_stamp(Tree *t)
{
    Tree *d = t->dynamic_index;
    if (d && d->stamp) d->stamp++;
    else t->stamp++;
}

static TNode *node_new(Tree *t, TNode *a, TNode *b)
{
    TNode *n = node_alloc(t);
    if (!n) return NULL;
    n->l = PMIN(a->l, b->l);
    n->b = PMIN(a->b, b->b);
    n->r = PMAX(a->r, b->r);
    n->t = PMAX(a->t, b->t);
    n->parent = NULL;
    n->is_leaf = 0;
    n->A = a; n->B = b;
    n->obj = NULL; n->pairs = NULL; n->stamp = 0;
    a->parent = n;
    b->parent = n;
    return n;
}

static void set_a(TNode *n, TNode *v) { n->A = v; v->parent = n; }
static void set_b(TNode *n, TNode *v) { n->B = v; v->parent = n; }
static TNode *other_child(TNode *n, TNode *child) { return n->A == child ? n->B : n->A; }

static void replace_child(TNode *n, TNode *child, TNode *value)
{
    if (n->A == child) set_a(n, value);
    else set_b(n, value);
    for (TNode *p = n; p; p = p->parent) {
        p->l = PMIN(p->A->l, p->B->l);
        p->b = PMIN(p->A->b, p->B->b);
        p->r = PMAX(p->A->r, p->B->r);
        p->t = PMAX(p->A->t, p->B->t);
    }
}

/* --- pair lists --------------------------------------------------------------------------- */

static void set_prev(Pair *pair, TNode *leaf, Pair *prev)
{
    if (pair->leaf_a == leaf) pair->prev_a = prev;
    else pair->prev_b = prev;
}

static void unlink_pair(Pair *prev, TNode *leaf, Pair *next)
{
    if (next) set_prev(next, leaf, prev);
    if (prev) {
        if (prev->leaf_a == leaf) prev->next_a = next;
        else prev->next_b = next;
    } else {
        leaf->pairs = next;
    }
}

static int pair_insert(Tree *t, TNode *a, TNode *b)
{
    Pair *pair = t->free_pairs;
    if (pair) t->free_pairs = pair->next_a;
    else pair = block_item(t, sizeof(Pair));
    if (!pair) return -1;
    Pair *next_a = a->pairs, *next_b = b->pairs;
    pair->prev_a = NULL; pair->leaf_a = a; pair->next_a = next_a;
    pair->prev_b = NULL; pair->leaf_b = b; pair->next_b = next_b;
    a->pairs = b->pairs = pair;
    if (next_a) set_prev(next_a, a, pair);
    if (next_b) set_prev(next_b, b, pair);
    return 0;
}

static void clear_pairs(Tree *t, TNode *leaf)
{
    Pair *pair = leaf->pairs;
    leaf->pairs = NULL;
    while (pair) {
        Pair *next;
        if (pair->leaf_a == leaf) {
            next = pair->next_a;
            unlink_pair(pair->prev_b, pair->leaf_b, pair->next_b);
        } else {
            next = pair->next_b;
            unlink_pair(pair->prev_a, pair->leaf_a, pair->next_a);
        }
        pair->next_a = t->free_pairs;
        t->free_pairs = pair;
        pair = next;
    }
}

/* --- queries ------------------------------------------------------------------------------ */

static int grow_stack(Tree *t)
{
    int cap = t->cap_stack ? 2 * t->cap_stack : 64;
    TNode **s = realloc(t->stack, (size_t)cap * sizeof(TNode *));
    if (!s) { t->failed = 1; return -1; }
    t->stack = s;
    t->cap_stack = cap;
    return 0;
}

static inline int push(Tree *t, int *top, TNode *n)
{
    if (*top == t->cap_stack && grow_stack(t)) return -1;
    t->stack[(*top)++] = n;
    return 0;
}

/* the original's markLeafQuery: pair leaf with every leaf of subtree whose box it meets, depth
 * first, A before B (a stack instead of the original's recursion, visiting the same order) */
#define MEETS(n) (lo <= (n)->r && (n)->l <= r && b <= (n)->t && (n)->b <= tp)

static int mark_leaf_query(Tree *t, TNode *subtree, TNode *leaf, int left, PairFunc func, void *ctx)
{
    double lo = leaf->l, b = leaf->b, r = leaf->r, tp = leaf->t;
    int top = 0;
    /* only nodes whose box meets the leaf's go on the stack (the same visits, in the same order) */
    if (!MEETS(subtree)) return 0;
    if (push(t, &top, subtree)) return -1;
    while (top) {
        TNode *n = t->stack[--top];
        if (!n->is_leaf) {
            if (MEETS(n->B) && push(t, &top, n->B)) return -1;
            if (MEETS(n->A) && push(t, &top, n->A)) return -1;
        } else if (left) {
            if (pair_insert(t, leaf, n)) return -1;
        } else {
            if (n->stamp < leaf->stamp && pair_insert(t, n, leaf)) return -1;
            if (func) func(ctx, leaf->obj, n->obj);
        }
    }
    return 0;
}

#undef MEETS

static int leaf_mark_subtree(Tree *t, TNode *leaf, TNode *static_root, PairFunc func, void *ctx)
{
    if (leaf->stamp == get_stamp(t)) {
        if (static_root && mark_leaf_query(t, static_root, leaf, 0, func, ctx)) return -1;
        for (TNode *node = leaf; node->parent; node = node->parent) {
            TNode *parent = node->parent;
            int rc = node == parent->A ? mark_leaf_query(t, parent->B, leaf, 1, func, ctx)
                                       : mark_leaf_query(t, parent->A, leaf, 0, func, ctx);
            if (rc) return -1;
        }
    } else {
        Pair *pair = leaf->pairs;
        while (pair) {
            if (leaf == pair->leaf_b) {
                if (func) func(ctx, pair->leaf_a->obj, leaf->obj);
                pair = pair->next_b;
            } else {
                pair = pair->next_a;
            }
        }
    }
    return 0;
}

static int mark_subtree(Tree *t, TNode *n, TNode *static_root, PairFunc func, void *ctx)
{
    if (n->is_leaf) return leaf_mark_subtree(t, n, static_root, func, ctx);
    if (mark_subtree(t, n->A, static_root, func, ctx)) return -1;
    return mark_subtree(t, n->B, static_root, func, ctx);
}

/* --- insertion and removal ---------------------------------------------------------------- */

static double proximity(const TNode *a, const TNode *b)
{
    double dx = a->l + a->r - b->l - b->r, dy = a->b + a->t - b->b - b->t;
    return (dx < 0 ? -dx : dx) + (dy < 0 ? -dy : dy);
}

/* insert leaf below subtree, descending towards the cheaper child; returns the new subtree root */
static TNode *subtree_insert(Tree *t, TNode *subtree, TNode *leaf)
{
    if (!subtree) return leaf;
    if (subtree->is_leaf) return node_new(t, leaf, subtree);
    double lo = leaf->l, b = leaf->b, r = leaf->r, tp = leaf->t;
    TNode *node = subtree;
    for (;;) {
        TNode *na = node->A, *nb = node->B;
        double area_a = (na->r - na->l) * (na->t - na->b);
        double area_b = (nb->r - nb->l) * (nb->t - nb->b);
        double cost_a = area_b + (PMAX(na->r, r) - PMIN(na->l, lo)) * (PMAX(na->t, tp) - PMIN(na->b, b));
        double cost_b = area_a + (PMAX(nb->r, r) - PMIN(nb->l, lo)) * (PMAX(nb->t, tp) - PMIN(nb->b, b));
        if (cost_a == cost_b) {
            cost_a = proximity(na, leaf);
            cost_b = proximity(nb, leaf);
        }
        node->l = PMIN(node->l, lo);
        node->b = PMIN(node->b, b);
        node->r = PMAX(node->r, r);
        node->t = PMAX(node->t, tp);
        TNode *child = cost_b < cost_a ? nb : na;
        if (child->is_leaf) {
            TNode *pair = node_new(t, leaf, child);
            if (!pair) return NULL;
            if (child == nb) set_b(node, pair);
            else set_a(node, pair);
            return subtree;
        }
        node = child;
    }
}

static TNode *subtree_remove(Tree *t, TNode *subtree, TNode *leaf)
{
    if (leaf == subtree) return NULL;
    TNode *parent = leaf->parent;
    leaf->parent = NULL;
    if (parent == subtree) {
        TNode *other = other_child(parent, leaf);
        other->parent = subtree->parent;
        node_release(t, parent);
        return other;
    }
    replace_child(parent->parent, parent, other_child(parent, leaf));
    node_release(t, parent);
    return subtree;
}

/* --- the tree ----------------------------------------------------------------------------- */

void vt_tree_init(Tree *t, Tree *static_index)
{
    t->static_index = static_index;
    t->dynamic_index = NULL;
    if (static_index) static_index->dynamic_index = t;
    t->root = NULL;
    t->stamp = 0;
    t->leaves = NULL;
    t->nleaves = t->cap_leaves = 0;
    t->stack = NULL;
    t->cap_stack = 0;
    t->free_nodes = NULL;
    t->free_pairs = NULL;
    t->blocks = NULL;
    t->block_used = 0;
    t->failed = 0;
}

void vt_tree_free(Tree *t)
{
    while (t->blocks) { Block *b = t->blocks; t->blocks = b->next; free(b); }
    free(t->leaves);
    free(t->stack);
    t->leaves = NULL; t->stack = NULL; t->root = NULL; t->nleaves = 0;
    t->free_nodes = NULL; t->free_pairs = NULL;
}

int vt_tree_insert(Tree *t, Geom *g)
{
    if (t->nleaves == t->cap_leaves) {
        int cap = t->cap_leaves ? 2 * t->cap_leaves : 16;
        TNode **l = realloc(t->leaves, (size_t)cap * sizeof(TNode *));
        if (!l) { t->failed = 1; return -1; }
        t->leaves = l;
        t->cap_leaves = cap;
    }
    TNode *leaf = block_item(t, sizeof(TNode));
    if (!leaf) return -1;
    leaf->l = g->bb_l; leaf->b = g->bb_b; leaf->r = g->bb_r; leaf->t = g->bb_t;
    leaf->parent = NULL;
    leaf->is_leaf = 1;
    leaf->A = leaf->B = NULL;
    leaf->obj = g;
    leaf->stamp = 1;
    leaf->pairs = NULL;
    /* kept by ascending hash id (a JavaScript object's key order), the order of the re-index */
    int i = t->nleaves++;
    while (i > 0 && t->leaves[i - 1]->obj->hashid > g->hashid) { t->leaves[i] = t->leaves[i - 1]; i--; }
    t->leaves[i] = leaf;
    TNode *root = subtree_insert(t, t->root, leaf);
    if (!root) return -1;
    t->root = root;
    leaf->stamp = get_stamp(t);
    int rc = 0;
    if (t->dynamic_index) {
        if (t->dynamic_index->root) rc = mark_leaf_query(t, t->dynamic_index->root, leaf, 1, NULL, NULL);
    } else {
        rc = leaf_mark_subtree(t, leaf, t->static_index ? t->static_index->root : NULL, NULL, NULL);
    }
    increment_stamp(t);
    return rc;
}

int vt_tree_reindex_query(Tree *t, PairFunc func, void *ctx)
{
    /* re-insert moved leaves, then report every overlapping pair (the moving shape first when its
     * leaf was re-inserted this step, else in the cached pair's order) */
    if (!t->root) return 0;
    for (int i = 0; i < t->nleaves; i++) {
        TNode *leaf = t->leaves[i];
        Geom *o = leaf->obj;
        if (leaf->l <= o->bb_l && leaf->r >= o->bb_r && leaf->b <= o->bb_b && leaf->t >= o->bb_t) continue;
        leaf->l = o->bb_l; leaf->b = o->bb_b; leaf->r = o->bb_r; leaf->t = o->bb_t;
        TNode *root = subtree_remove(t, t->root, leaf);
        root = subtree_insert(t, root, leaf);
        if (!root) return -1;
        t->root = root;
        clear_pairs(t, leaf);
        leaf->stamp = get_stamp(t);
    }
    TNode *static_root = t->static_index ? t->static_index->root : NULL;
    int rc = mark_subtree(t, t->root, static_root, func, ctx);
    increment_stamp(t);
    return rc ? -1 : (t->failed ? -1 : 0);
}
