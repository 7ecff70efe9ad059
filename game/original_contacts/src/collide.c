/* chipmunk-js 6.1's shape caching and collision functions (circle-circle, circle-segment,
 * circle-polygon, segment-polygon, polygon-polygon; it never collides two segments). */
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include "original.h"

/* Python's min(a, b) and max(a, b): the first argument unless the second is strictly smaller/larger */
#define PMIN(a, b) ((b) < (a) ? (b) : (a))
#define PMAX(a, b) ((b) > (a) ? (b) : (a))

int vt_contacts_push(Contacts *out, double x, double y, double nx, double ny, double dist, uint64_t hash)
{
    if (out->count == out->cap) {
        int cap = out->cap ? 2 * out->cap : 16;
        Contact *items = realloc(out->items, (size_t)cap * sizeof(Contact));
        if (!items) return -1;
        out->items = items;
        out->cap = cap;
    }
    Contact *c = &out->items[out->count++];
    c->x = x; c->y = y; c->nx = nx; c->ny = ny; c->dist = dist; c->hash = hash;
    return 0;
}

Geom *vt_geom_copy(const Geom *g)
{
    /* a geom as its prototype left it, with arrays of its own (NULL when out of memory) */
    Geom *copy = malloc(sizeof(Geom));
    if (!copy) return NULL;
    *copy = *g;
    copy->verts = copy->tverts = NULL;
    copy->planes = copy->tplanes = NULL;
    if (g->kind == VT_POLY) {
        size_t nv = (size_t)g->nverts;
        copy->verts = malloc(nv * sizeof(Vec));
        copy->tverts = malloc(nv * sizeof(Vec));
        copy->planes = malloc(nv * sizeof(Plane));
        copy->tplanes = malloc(nv * sizeof(Plane));
        if (!copy->verts || !copy->tverts || !copy->planes || !copy->tplanes) {
            vt_geom_free(copy);
            return NULL;
        }
        memcpy(copy->verts, g->verts, nv * sizeof(Vec));
        memcpy(copy->tverts, g->tverts, nv * sizeof(Vec));
        memcpy(copy->planes, g->planes, nv * sizeof(Plane));
        memcpy(copy->tplanes, g->tplanes, nv * sizeof(Plane));
    }
    return copy;
}

void vt_geom_free(Geom *g)
{
    if (!g) return;
    free(g->verts); free(g->tverts); free(g->planes); free(g->tplanes); free(g);
}

uint64_t vt_hash_pair(long a, long b)
{
    /* chipmunk-js's order-free "a b" key; never 0 (0 is the circles' contact hash) */
    long lo = a < b ? a : b, hi = a < b ? b : a;
    return ((uint64_t)(lo + 1) << 32) | (uint32_t)hi;
}

void vt_geom_cache(Geom *g, double px, double py, double angle)
{
    vt_geom_cache_turned(g, px, py, cos(angle), sin(angle));
    g->posed = 0;
    g->version++;
}

void vt_geom_cache_turned(Geom *g, double px, double py, double rx, double ry)
{
    if (g->kind == VT_POLY) {
        for (int i = 0; i < g->nverts; i++) {
            double nx0 = g->planes[i].nx, ny0 = g->planes[i].ny, d0 = g->planes[i].d;
            double nx = nx0 * rx - ny0 * ry;
            double ny = nx0 * ry + ny0 * rx;
            g->tplanes[i].nx = nx;
            g->tplanes[i].ny = ny;
            g->tplanes[i].d = px * nx + py * ny + d0;
        }
        for (int i = 0; i < g->nverts; i++) {
            double x = g->verts[i].x, y = g->verts[i].y;
            g->tverts[i].x = px + x * rx - y * ry;
            g->tverts[i].y = py + x * ry + y * rx;
        }
        double l = g->tverts[0].x, r = l, b = g->tverts[0].y, t = b;
        for (int i = 1; i < g->nverts; i++) {
            l = PMIN(l, g->tverts[i].x);
            r = PMAX(r, g->tverts[i].x);
            b = PMIN(b, g->tverts[i].y);
            t = PMAX(t, g->tverts[i].y);
        }
        g->bb_l = l; g->bb_b = b; g->bb_r = r; g->bb_t = t;
    } else if (g->kind == VT_CIRCLE) {
        double cx = g->c.x, cy = g->c.y;
        double x = cx * rx - cy * ry + px, y = cx * ry + cy * rx + py;
        g->tc.x = x; g->tc.y = y;
        g->bb_l = x - g->r; g->bb_b = y - g->r; g->bb_r = x + g->r; g->bb_t = y + g->r;
    } else {
        double ax = g->a.x, ay = g->a.y, bx = g->b.x, by = g->b.y, nx = g->n.x, ny = g->n.y;
        g->ta.x = px + (ax * rx - ay * ry);
        g->ta.y = py + (ax * ry + ay * rx);
        g->tb.x = px + (bx * rx - by * ry);
        g->tb.y = py + (bx * ry + by * rx);
        g->tn.x = nx * rx - ny * ry;
        g->tn.y = nx * ry + ny * rx;
        double left = g->ta.x < g->tb.x ? g->ta.x : g->tb.x, right = g->ta.x < g->tb.x ? g->tb.x : g->ta.x;
        double bottom = g->ta.y < g->tb.y ? g->ta.y : g->tb.y, top = g->ta.y < g->tb.y ? g->tb.y : g->ta.y;
        g->bb_l = left - g->r; g->bb_b = bottom - g->r; g->bb_r = right + g->r; g->bb_t = top + g->r;
    }
}

static int same_bits(double a, double b)
{
    return memcmp(&a, &b, sizeof a) == 0;  /* (not ==: 0.0 and -0.0 transform differently) */
}

void vt_geom_update(Geom *g, long stamp, Pose *last)
{
    /* chipmunk-js's cacheData for this step's body pose (a static shape: once); last holds the pose of the
     * body of the previous call, as a body's shapes come one after the other */
    if (g->stamp == stamp || (g->body == NULL && g->stamp >= 0)) return;
    g->stamp = stamp;
    if (g->body == NULL) {
        vt_geom_cache(g, 0.0, 0.0, 0.0);
        return;
    }
    Pose here, *pose = last ? last : &here;
    if (!last || last->body != g->body || last->stamp != stamp) {
        cpVect p = vt_body_position(g->body);
        pose->body = g->body; pose->stamp = stamp; pose->px = p.x; pose->py = p.y;
        pose->angle = vt_body_angle(g->body);
        pose->turned = 0;
    }
    /* the same pose bit for bit gives the same transformed data: a body at rest costs nothing */
    if (g->posed && same_bits(g->pose_x, pose->px) && same_bits(g->pose_y, pose->py)
        && same_bits(g->pose_angle, pose->angle))
        return;
    if (!pose->turned) {
        pose->rx = cos(pose->angle);
        pose->ry = sin(pose->angle);
        pose->turned = 1;
    }
    vt_geom_cache_turned(g, pose->px, pose->py, pose->rx, pose->ry);
    g->posed = 1;
    g->pose_x = pose->px; g->pose_y = pose->py; g->pose_angle = pose->angle;
    g->version++;
}

/* --- the collision functions -------------------------------------------------------------- */

static int circle_query(Contacts *out, double p1x, double p1y, double p2x, double p2y, double r1, double r2)
{
    double mindist = r1 + r2;
    double dx = p2x - p1x, dy = p2y - p1y;
    double distsq = dx * dx + dy * dy;
    if (distsq >= mindist * mindist) return 0;
    double dist = sqrt(distsq);
    double f = 0.5 + (r1 - 0.5 * mindist) / (dist != 0.0 ? dist : INFINITY);
    double nx = 1.0, ny = 0.0;
    if (dist != 0.0) {
        double inv = 1 / dist;
        nx = dx * inv;
        ny = dy * inv;
    }
    return vt_contacts_push(out, p1x + dx * f, p1y + dy * f, nx, ny, dist - mindist, 0);
}

static int circle2circle(const Geom *a, const Geom *b, Contacts *out)
{
    return circle_query(out, a->tc.x, a->tc.y, b->tc.x, b->tc.y, a->r, b->r);
}

static int circle2segment(const Geom *circ, const Geom *seg, Contacts *out)
{
    double ax = seg->ta.x, ay = seg->ta.y, bx = seg->tb.x, by = seg->tb.y;
    double cx = circ->tc.x, cy = circ->tc.y;
    double dx = bx - ax, dy = by - ay;
    double t = (dx * (cx - ax) + dy * (cy - ay)) / (dx * dx + dy * dy);
    t = PMIN(t, 1.0);
    t = PMAX(0.0, t);
    /* no end-cap tangents in the game: nothing is rejected */
    return circle_query(out, cx, cy, ax + dx * t, ay + dy * t, circ->r, seg->r);
}

static double min_on_axis(const Geom *poly, double nx, double ny)
{
    double m = nx * poly->tverts[0].x + ny * poly->tverts[0].y;
    for (int i = 1; i < poly->nverts; i++) {
        double v = nx * poly->tverts[i].x + ny * poly->tverts[i].y;
        m = PMIN(m, v);
    }
    return m;
}

/* index and value of the axis of least penetration of poly into planes (-1 if apart) */
static int find_msa(const Geom *poly, const Plane *planes, int n, double *value)
{
    int best_i = 0;
    double best = 0.0;
    for (int i = 0; i < n; i++) {
        double v = min_on_axis(poly, planes[i].nx, planes[i].ny) - planes[i].d;
        if (i == 0 || v > best) {
            best = v;
            best_i = i;
            /* best only grows: apart already (the original stops at a separating axis too) */
            if (best > 0) { *value = 0.0; return -1; }
        }
    }
    *value = best;
    return best_i;  /* the first of equal values, as the original's strict '>' */
}

static int contains(const Geom *poly, double vx, double vy)
{
    for (int i = 0; i < poly->nverts; i++) {
        const Plane *p = &poly->tplanes[i];
        if (p->nx * vx + p->ny * vy - p->d > 0) return 0;
    }
    return 1;
}

static int contains_partial(const Geom *poly, double vx, double vy, double n0, double n1)
{
    for (int i = 0; i < poly->nverts; i++) {
        const Plane *p = &poly->tplanes[i];
        if (p->nx * n0 + p->ny * n1 < 0) continue;
        if (p->nx * vx + p->ny * vy - p->d > 0) return 0;
    }
    return 1;
}

static int find_verts(const Geom *p1, const Geom *p2, double nx, double ny, double dist, Contacts *out)
{
    int start = out->count;
    for (int k = 0; k < p1->nverts; k++) {
        double x = p1->tverts[k].x, y = p1->tverts[k].y;
        if (contains(p2, x, y) && vt_contacts_push(out, x, y, nx, ny, dist, vt_hash_pair(p1->hashid, k))) return -1;
    }
    for (int k = 0; k < p2->nverts; k++) {
        double x = p2->tverts[k].x, y = p2->tverts[k].y;
        if (contains(p1, x, y) && vt_contacts_push(out, x, y, nx, ny, dist, vt_hash_pair(p2->hashid, k))) return -1;
    }
    if (out->count > start) return 0;
    /* the degenerate overlap with no vertex inside (hashed on the flat array index 2k, as in the original) */
    for (int k = 0; k < p1->nverts; k++) {
        double x = p1->tverts[k].x, y = p1->tverts[k].y;
        if (contains_partial(p2, x, y, -nx, -ny)
            && vt_contacts_push(out, x, y, nx, ny, dist, vt_hash_pair(p1->hashid, 2 * k))) return -1;
    }
    for (int k = 0; k < p2->nverts; k++) {
        double x = p2->tverts[k].x, y = p2->tverts[k].y;
        if (contains_partial(p1, x, y, nx, ny)
            && vt_contacts_push(out, x, y, nx, ny, dist, vt_hash_pair(p2->hashid, 2 * k))) return -1;
    }
    return 0;
}

static int poly2poly(const Geom *p1, const Geom *p2, Contacts *out)
{
    double min1, min2;
    int mini1 = find_msa(p2, p1->tplanes, p1->nverts, &min1);
    if (mini1 < 0) return 0;
    int mini2 = find_msa(p1, p2->tplanes, p2->nverts, &min2);
    if (mini2 < 0) return 0;
    if (min1 > min2) return find_verts(p1, p2, p1->tplanes[mini1].nx, p1->tplanes[mini1].ny, min1, out);
    return find_verts(p1, p2, -p2->tplanes[mini2].nx, -p2->tplanes[mini2].ny, min2, out);
}

static double seg_value_on_axis(const Geom *seg, double nx, double ny, double d)
{
    double a = nx * seg->ta.x + ny * seg->ta.y - seg->r;
    double b = nx * seg->tb.x + ny * seg->tb.y - seg->r;
    return PMIN(a, b) - d;
}

static int points_behind_seg(Contacts *out, const Geom *seg, const Geom *poly, double dist, double coef)
{
    double tnx = seg->tn.x, tny = seg->tn.y, ax = seg->ta.x, ay = seg->ta.y, bx = seg->tb.x, by = seg->tb.y;
    double dta = tnx * ay - tny * ax;
    double dtb = tnx * by - tny * bx;
    double nx = tnx * coef, ny = tny * coef;
    double limit = (tnx * ax + tny * ay) * coef + seg->r;
    for (int k = 0; k < poly->nverts; k++) {
        double vx = poly->tverts[k].x, vy = poly->tverts[k].y;
        if (vx * nx + vy * ny < limit) {
            double dt = tnx * vy - tny * vx;
            if (dta >= dt && dt >= dtb
                && vt_contacts_push(out, vx, vy, nx, ny, dist, vt_hash_pair(poly->hashid, 2 * k))) return -1;
        }
    }
    return 0;
}

static int seg2poly(const Geom *seg, const Geom *poly, Contacts *out)
{
    const Plane *planes = poly->tplanes;
    double tnx = seg->tn.x, tny = seg->tn.y;
    double seg_d = tnx * seg->ta.x + tny * seg->ta.y;
    double min_norm = (min_on_axis(poly, tnx, tny) - seg_d) - seg->r;
    double min_neg = (min_on_axis(poly, -tnx, -tny) - -seg_d) - seg->r;
    if (min_neg > 0 || min_norm > 0) return 0;
    int mini = 0;
    double poly_min = seg_value_on_axis(seg, planes[0].nx, planes[0].ny, planes[0].d);
    if (poly_min > 0) return 0;
    for (int i = 0; i < poly->nverts; i++) {
        double dist = seg_value_on_axis(seg, planes[i].nx, planes[i].ny, planes[i].d);
        if (dist > 0) return 0;
        if (dist > poly_min) { poly_min = dist; mini = i; }
    }
    double pnx = -planes[mini].nx, pny = -planes[mini].ny;
    int start = out->count;
    double vax = seg->ta.x + pnx * seg->r, vay = seg->ta.y + pny * seg->r;
    double vbx = seg->tb.x + pnx * seg->r, vby = seg->tb.y + pny * seg->r;
    if (contains(poly, vax, vay) && vt_contacts_push(out, vax, vay, pnx, pny, poly_min, vt_hash_pair(seg->hashid, 0)))
        return -1;
    if (contains(poly, vbx, vby) && vt_contacts_push(out, vbx, vby, pnx, pny, poly_min, vt_hash_pair(seg->hashid, 1)))
        return -1;
    if (min_norm >= poly_min || min_neg >= poly_min) {
        int rc = min_norm > min_neg ? points_behind_seg(out, seg, poly, min_norm, 1.0)
                                    : points_behind_seg(out, seg, poly, min_neg, -1.0);
        if (rc) return rc;
    }
    if (out->count == start) {  /* try the end points against the polygon's closest edge's vertices */
        const Vec *pa = &poly->tverts[mini], *pb = &poly->tverts[(mini + 1) % poly->nverts];
        const Vec *ends[4] = {&seg->ta, &seg->tb, &seg->ta, &seg->tb};
        const Vec *corners[4] = {pa, pa, pb, pb};
        for (int i = 0; i < 4; i++) {
            int rc = circle_query(out, ends[i]->x, ends[i]->y, corners[i]->x, corners[i]->y, seg->r, 0.0);
            if (rc || out->count > start) return rc;
        }
    }
    return 0;
}

static int circle2poly(const Geom *circ, const Geom *poly, Contacts *out)
{
    const Plane *planes = poly->tplanes;
    double cx = circ->tc.x, cy = circ->tc.y, r = circ->r;
    int mini = 0;
    double best = planes[0].nx * cx + planes[0].ny * cy - planes[0].d - r;
    for (int i = 0; i < poly->nverts; i++) {
        double dist = planes[i].nx * cx + planes[i].ny * cy - planes[i].d - r;
        if (dist > 0) return 0;
        if (dist > best) { best = dist; mini = i; }
    }
    double nx = planes[mini].nx, ny = planes[mini].ny;
    const Vec *a = &poly->tverts[mini], *b = &poly->tverts[(mini + 1) % poly->nverts];
    double dta = nx * a->y - ny * a->x;
    double dtb = nx * b->y - ny * b->x;
    double dt = nx * cy - ny * cx;
    if (dt < dtb) return circle_query(out, cx, cy, b->x, b->y, r, 0.0);
    if (dt < dta) {
        double f = r + best / 2;
        return vt_contacts_push(out, cx - nx * f, cy - ny * f, -nx, -ny, best, 0);
    }
    return circle_query(out, cx, cy, a->x, a->y, r, 0.0);
}

int vt_collide(const Geom *a, const Geom *b, Contacts *out)
{
    /* a's type code <= b's; the normal points from a to b */
    switch (a->kind * 3 + b->kind) {
    case VT_CIRCLE * 3 + VT_CIRCLE: return circle2circle(a, b, out);
    case VT_CIRCLE * 3 + VT_SEGMENT: return circle2segment(a, b, out);
    case VT_CIRCLE * 3 + VT_POLY: return circle2poly(a, b, out);
    case VT_SEGMENT * 3 + VT_POLY: return seg2poly(a, b, out);
    case VT_POLY * 3 + VT_POLY: return poly2poly(a, b, out);
    default: return 0;  /* chipmunk-js 6.1 has no segment-segment collision */
    }
}
