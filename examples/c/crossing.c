/* A robot crosses a room while a person walks across its path, through the C ABI: the same
 * scene as examples/crossing.rs. One safehri_agent_step per control period; the loop is the
 * simulator (a double integrator for the robot, a person walking at 1 m/s who stops at the
 * goal). Exits with 1 if the robot came closer than d_min, 2 on an API error.
 *
 * From the repository, against the static library of `cargo build --release`:
 *   cc -std=c99 -Iinclude examples/c/crossing.c target/release/libsafehri.a -lm -lpthread -ldl \
 *      -o crossing && ./crossing
 * or, with the library installed (`cargo xtask install`, docs/c-abi.md):
 *   cc examples/c/crossing.c $(pkg-config --cflags --libs safehri) -lm -o crossing */
#include <math.h>
#include <stdio.h>
#include "safehri.h"

static int check(enum SafeHriStatus s, const char *what) {
    if (s != SAFEHRI_STATUS_OK) {
        fprintf(stderr, "%s: %s (%s)\n", what, safehri_status_name(s), safehri_last_error());
        return 1;
    }
    return 0;
}

int main(void) {
    struct SafeHriConfig *cfg = NULL;
    struct SafeHriAgent *agent = NULL;
    double dt = 0.0, d_min = 0.0;
    if (check(safehri_config_new_default(&cfg), "config") ||
        check(safehri_config_get_number(cfg, "dt", &dt), "dt") ||
        check(safehri_config_get_number(cfg, "safety.d_min", &d_min), "d_min") ||
        check(safehri_agent_new(cfg, &agent), "agent")) {
        safehri_config_free(cfg);
        return 2;
    }
    safehri_config_free(cfg); /* the agent keeps its own copy */

    double robot[4] = {-6.0, 0.0, 0.0, 0.0}, robot_goal[2] = {6.0, 0.0};
    double humans[6] = {0.0, -4.0, 0.0, 1.0, /* goal: */ 0.0, 6.0}; /* state, then goal */
    double closest = INFINITY;
    struct SafeHriOutput out;
    for (int k = 0; k < 120; k++) {
        struct SafeHriObservation obs = {robot, 4, robot_goal, 2, humans, 6, NULL, 0};
        if (check(safehri_agent_step(agent, &obs, &out), "step")) {
            safehri_agent_free(agent);
            return 2;
        }
        for (int i = 0; i < 2; i++) { /* apply u for one period */
            robot[i] += robot[2 + i] * dt + 0.5 * out.u[i] * dt * dt;
            robot[2 + i] += out.u[i] * dt;
        }
        double vy = humans[1] < humans[5] ? 1.0 : 0.0;
        humans[1] += vy * dt;
        humans[3] = vy;
        double d = hypot(robot[0] - humans[0], robot[1] - humans[1]);
        if (d < closest) closest = d;
        if (k % 10 == 0)
            printf("t = %4.1f s  robot (%5.2f, %5.2f)  d = %5.2f m  phi = %7.2f  %s\n", k * dt,
                   robot[0], robot[1], d, out.phi, out.intervention ? "monitor acted" : "");
    }
    printf("closest approach %.2f m (d_min %g m), %llu interventions, robot at (%.2f, %.2f)\n",
           closest, d_min, (unsigned long long)out.interventions, robot[0], robot[1]);
    safehri_agent_free(agent);
    return closest < d_min ? 1 : 0;
}
