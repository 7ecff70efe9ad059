/* The parts of Chipmunk 7 (pymunk's Munk2D build) that the original's contacts touch.
 *
 * pymunk ships no C headers, so these are declared here. game/original_contacts/layout.py compares
 * every offset and size below with the layout pymunk's own cffi module was compiled with (at import),
 * and refuses to run on a mismatch: a pymunk whose structs moved fails loudly, never silently.
 * Functions are not linked: their addresses come from pymunk's cffi library (see bind()).
 */
#ifndef VT_CHIPMUNK_ABI_H
#define VT_CHIPMUNK_ABI_H

#include <stddef.h>
#include <stdint.h>

typedef struct cpVect { double x, y; } cpVect;

struct cpContact {
    cpVect r1, r2;
    double nMass, tMass, bounce;
    double jnAcc, jtAcc, jBias;
    double bias;
    uintptr_t hash;
};

struct cpArbiter;
struct cpArbiterThread { struct cpArbiter *next, *prev; };

struct cpArbiter {
    double e;
    double u;
    cpVect surface_vr;
    void *data;
    void *a, *b;           /* struct cpShape * */
    void *body_a, *body_b; /* struct cpBody * */
    struct cpArbiterThread thread_a, thread_b;
    int count;
    struct cpContact *contacts;
    cpVect n;
    void *handlerAB, *handlerBA, *handlerA, *handlerB;
    unsigned char swapped;
    unsigned int stamp;
    int state;             /* enum cpArbiterState */
    unsigned char processCollision;
};

typedef cpVect (*cpBodyGetPositionFn)(void *body);
typedef double (*cpBodyGetAngleFn)(void *body);
typedef void *(*cpSpaceGetUserDataFn)(void *space);
typedef void (*cpPolyShapeSetRadiusFn)(void *shape, double radius);

/* bound once, from pymunk's library (module.c) */
extern cpBodyGetPositionFn vt_body_position;
extern cpBodyGetAngleFn vt_body_angle;
extern cpSpaceGetUserDataFn vt_space_user_data;
extern cpPolyShapeSetRadiusFn vt_poly_set_radius;
extern int vt_state_first_collision, vt_state_normal;

#endif
