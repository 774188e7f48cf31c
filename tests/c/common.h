/* Helpers shared by the C tests of the safehri ABI: checks and a tiny planar scene. */
#ifndef SAFEHRI_TEST_COMMON_H
#define SAFEHRI_TEST_COMMON_H

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "safehri.h"

static int failures = 0;
static int checks = 0;

#define CHECK(cond)                                                                        \
    do {                                                                                   \
        ++checks;                                                                          \
        if (!(cond)) {                                                                     \
            ++failures;                                                                    \
            fprintf(stderr, "%s:%d: CHECK failed: %s (last error: %s)\n", __FILE__,        \
                    __LINE__, #cond, safehri_last_error());                                \
        }                                                                                  \
    } while (0)

/* The call returns `want` and the thread's last error mentions `needle`. */
#define CHECK_STATUS(call, want, needle)                                                   \
    do {                                                                                   \
        SafeHriStatus got_ = (call);                                                       \
        ++checks;                                                                          \
        if (got_ != (want) || strstr(safehri_last_error(), (needle)) == NULL) {            \
            ++failures;                                                                    \
            fprintf(stderr, "%s:%d: %s returned %s (want %s), last error \"%s\" (want "    \
                    "\"%s\")\n", __FILE__, __LINE__, #call, safehri_status_name(got_),     \
                    safehri_status_name(want), safehri_last_error(), (needle));            \
        }                                                                                  \
    } while (0)

#define CHECK_OK(call)                                                                     \
    do {                                                                                   \
        SafeHriStatus got_ = (call);                                                       \
        ++checks;                                                                          \
        if (got_ != SAFEHRI_STATUS_OK) {                                                   \
            ++failures;                                                                    \
            fprintf(stderr, "%s:%d: %s returned %s: %s\n", __FILE__, __LINE__, #call,      \
                    safehri_status_name(got_), safehri_last_error());                      \
        }                                                                                  \
    } while (0)

static inline int report(const char *name) {
    if (failures == 0) {
        printf("%s: %d passed, 0 failed\n", name, checks);
        return 0;
    }
    printf("%s: %d passed, %d failed\n", name, checks - failures, failures);
    return 1;
}

/* A planar scene advanced by the test itself: double-integrator robot driven by the agent's
 * control, a person walking on a fixed line (state, then goal). */
typedef struct Scene {
    size_t dim;
    double robot[6];
    double goal[3];
    double human[9]; /* state (2D) then goal (D) */
    double dt;
} Scene;

static inline Scene scene_new(size_t dim, double offset) {
    Scene s;
    size_t i;
    memset(&s, 0, sizeof s);
    s.dim = dim;
    s.dt = 0.1;
    s.robot[0] = -6.0 + offset;
    s.robot[1] = 0.3 * offset;
    s.goal[0] = 6.0;
    s.goal[1] = 0.5;
    s.human[0] = 4.0;
    s.human[1] = -3.0 - offset;
    s.human[dim + 1] = 0.8; /* walking in +y */
    for (i = 0; i < dim; ++i) {
        s.human[2 * dim + i] = (i == 1) ? 6.0 : 4.0;
    }
    return s;
}

static inline SafeHriObservation scene_obs(const Scene *s) {
    SafeHriObservation o;
    o.robot = s->robot;
    o.robot_len = 2 * s->dim;
    o.robot_goal = s->goal;
    o.robot_goal_len = s->dim;
    o.humans = s->human;
    o.humans_len = 3 * s->dim;
    o.external_reference = NULL;
    o.external_reference_len = 0;
    return o;
}

/* Applies the agent's control to the robot; the person keeps walking (with a small wiggle). */
static inline void scene_advance(Scene *s, const SafeHriOutput *out, int k) {
    size_t i, d = s->dim;
    for (i = 0; i < d; ++i) {
        s->robot[i] += s->dt * s->robot[d + i] + 0.5 * s->dt * s->dt * out->u[i];
        s->robot[d + i] += s->dt * out->u[i];
        s->human[i] += s->dt * s->human[d + i];
    }
    s->human[d] = 0.2 * sin(0.3 * (double)k);
}

#endif
