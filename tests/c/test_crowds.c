/* Several people through the C ABI: every person's outputs (safehri_agent_human_output), any
 * channel by name (safehri_output_value), and the step-level values as the aggregates of the
 * per-person ones. */
#include "common.h"

int main(void) {
    SafeHriConfig *cfg = NULL;
    SafeHriAgent *agent = NULL;
    SafeHriOutput out;
    SafeHriHumanOutput h[3];
    double people[18];
    double robot[4] = {-5.0, 0.0, 1.0, 0.0};
    double goal[2] = {6.0, 0.0};
    double v = 0.0, smallest, largest_phi;
    int k, p, i;
    SafeHriObservation obs;
    CHECK(SAFEHRI_ABI_VERSION >= 2);
    CHECK_OK(safehri_config_from_toml("humans = 3\n", &cfg));
    CHECK_OK(safehri_agent_new(cfg, &agent));
    memset(&out, 0, sizeof out);
    for (k = 0; k < 40; ++k) {
        for (p = 0; p < 3; ++p) {
            double *x = people + 6 * p;
            x[0] = 2.0 * p - 1.0;
            x[1] = 4.0 - 0.15 * k + p;
            x[2] = 0.0;
            x[3] = -1.5;
            x[4] = x[0];
            x[5] = -8.0;
        }
        obs.robot = robot;
        obs.robot_len = 4;
        obs.robot_goal = goal;
        obs.robot_goal_len = 2;
        obs.humans = people;
        obs.humans_len = 18;
        obs.external_reference = NULL;
        obs.external_reference_len = 0;
        CHECK_OK(safehri_agent_step(agent, &obs, &out));
        smallest = 1e300;
        largest_phi = -1e300;
        for (p = 0; p < 3; ++p) {
            CHECK_OK(safehri_agent_human_output(agent, (uint32_t)p, &h[p]));
            if (h[p].distance < smallest) smallest = h[p].distance;
            if (h[p].phi > largest_phi) largest_phi = h[p].phi;
            for (i = 0; i < 4; ++i) {
                CHECK_OK(safehri_output_value(agent, "human_pred", (uint32_t)p, (uint32_t)i, &v));
                CHECK(v == h[p].predicted[i]);
                CHECK(h[p].predicted_std[i] == sqrt(h[p].covariance[i * 4 + i]));
            }
            CHECK_OK(safehri_output_value(agent, "distance", (uint32_t)p, 0, &v));
            CHECK(v == h[p].distance);
        }
        /* Person 0 is also in the step output (the first release's fields). */
        CHECK(memcmp(out.predicted, h[0].predicted, sizeof h[0].predicted) == 0);
        CHECK(out.prediction_error == h[0].prediction_error);
        /* The step-level values aggregate the people. */
        CHECK(out.distance == smallest);
        CHECK(out.phi == largest_phi);
        CHECK_OK(safehri_output_value(agent, "distance", SAFEHRI_ALL_HUMANS, 0, &v));
        CHECK(v == out.distance);
        CHECK_OK(safehri_output_value(agent, "u", SAFEHRI_ALL_HUMANS, 1, &v));
        CHECK(v == out.u[1]);
        CHECK_OK(safehri_output_value(agent, "backstop_phi", SAFEHRI_ALL_HUMANS, 0, &v));
        CHECK(!isnan(v));
        for (i = 0; i < 2; ++i) {
            robot[i] += 0.1 * robot[2 + i] + 0.005 * out.u[i];
            robot[2 + i] += 0.1 * out.u[i];
        }
    }
    CHECK(out.interventions > 0); /* the people cross the robot's path */
    /* Errors: an unknown channel, a person or an index out of range. */
    CHECK_STATUS(safehri_output_value(agent, "bogus", 0, 0, &v), SAFEHRI_STATUS_INVALID_ARGUMENT,
                 "no output channel");
    CHECK_STATUS(safehri_output_value(agent, "human_pred", 3, 0, &v),
                 SAFEHRI_STATUS_INVALID_ARGUMENT, "out of range");
    CHECK_STATUS(safehri_output_value(agent, "u", SAFEHRI_ALL_HUMANS, 2, &v),
                 SAFEHRI_STATUS_INVALID_ARGUMENT, "has 2 values");
    CHECK_STATUS(safehri_agent_human_output(agent, 7, &h[0]), SAFEHRI_STATUS_INVALID_ARGUMENT,
                 "out of range");
    CHECK_STATUS(safehri_agent_human_output(agent, 0, NULL), SAFEHRI_STATUS_NULL_POINTER, "out");
    CHECK_STATUS(safehri_output_value(agent, NULL, 0, 0, &v), SAFEHRI_STATUS_NULL_POINTER,
                 "channel");

    /* Presence (ABI 4): slot 1 marked absent holds NaN and is skipped; it reports phi = -inf
     * and distance = +inf, and the step's distance is the smallest of the others. */
    CHECK(SAFEHRI_ABI_VERSION >= 4 && SAFEHRI_MAX_HUMANS == 128);
    {
        bool here = false;
        CHECK_OK(safehri_agent_get_present(agent, 1, &here));
        CHECK(here);
        CHECK_OK(safehri_agent_set_present(agent, 1, false));
        CHECK_OK(safehri_agent_get_present(agent, 1, &here));
        CHECK(!here);
        CHECK_STATUS(safehri_agent_set_present(agent, 3, false), SAFEHRI_STATUS_INVALID_ARGUMENT,
                     "out of range");
        CHECK_STATUS(safehri_agent_get_present(agent, 0, NULL), SAFEHRI_STATUS_NULL_POINTER,
                     "out");
        CHECK_STATUS(safehri_agent_set_present(NULL, 0, false), SAFEHRI_STATUS_NULL_POINTER,
                     "agent");
        for (i = 0; i < 6; ++i) people[6 + i] = NAN;
        CHECK_OK(safehri_agent_step(agent, &obs, &out));
        CHECK_OK(safehri_agent_human_output(agent, 1, &h[1]));
        CHECK(isinf(h[1].phi) && h[1].phi < 0 && isinf(h[1].distance) && h[1].distance > 0);
        CHECK_OK(safehri_agent_human_output(agent, 0, &h[0]));
        CHECK_OK(safehri_agent_human_output(agent, 2, &h[2]));
        CHECK(out.distance == (h[0].distance < h[2].distance ? h[0].distance : h[2].distance));
        /* Present again with NaN: refused, naming the person. */
        CHECK_OK(safehri_agent_set_present(agent, 1, true));
        CHECK_STATUS(safehri_agent_step(agent, &obs, &out), SAFEHRI_STATUS_INVALID_INPUT,
                     "human[1]");
        /* Reset: every slot present again. */
        CHECK_OK(safehri_agent_set_present(agent, 2, false));
        CHECK_OK(safehri_agent_reset(agent));
        CHECK_OK(safehri_agent_get_present(agent, 2, &here));
        CHECK(here);
    }
    safehri_agent_free(agent);
    safehri_config_free(cfg);
    return report("test_crowds");
}
