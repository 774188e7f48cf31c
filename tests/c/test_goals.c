/* People whose goal nobody knows (ABI 5): safehri_agent_set_goal_known. A slot whose goal is
 * unknown does not read its goal values (NaN is accepted there, and only there), and its person
 * is predicted as if their goal were where they stand: every step equals, byte for byte, the
 * step of an agent given that goal, and differs from one given a goal far away. */
#include "common.h"

static SafeHriAgent *nominal_pair(void) {
    SafeHriConfig *cfg = NULL;
    SafeHriAgent *agent = NULL;
    /* The nominal model as the prior, so that a goal pulls from the first step on. */
    CHECK_OK(safehri_config_from_toml("humans = 2\n[estimator]\ninitial = { scaled = 1.0 }\n",
                                      &cfg));
    CHECK_OK(safehri_agent_new(cfg, &agent));
    safehri_config_free(cfg);
    return agent;
}

static SafeHriObservation observe(const double *robot, const double *goal, const double *people) {
    SafeHriObservation o;
    o.robot = robot;
    o.robot_len = 4;
    o.robot_goal = goal;
    o.robot_goal_len = 2;
    o.humans = people;
    o.humans_len = 12;
    o.external_reference = NULL;
    o.external_reference_len = 0;
    return o;
}

int main(void) {
    SafeHriAgent *unknown = nominal_pair(), *here = nominal_pair(), *far = nominal_pair();
    SafeHriOutput a, b, c;
    SafeHriHumanOutput hu, hh, hf;
    SafeHriObservation obs;
    double robot[4] = {-5.0, 0.2, 0.0, 0.0};
    double goal[2] = {5.0, 0.0};
    double with_nan[12], at_person[12], far_goal[12];
    bool known = false;
    int k, i, differs = 0;
    CHECK(SAFEHRI_ABI_VERSION >= 5);
    CHECK(safehri_abi_version() >= 5);

    CHECK_OK(safehri_agent_get_goal_known(unknown, 1, &known));
    CHECK(known); /* every goal starts known */
    CHECK_OK(safehri_agent_set_goal_known(unknown, 1, false));
    CHECK_OK(safehri_agent_get_goal_known(unknown, 1, &known));
    CHECK(!known);
    CHECK_OK(safehri_agent_get_goal_known(unknown, 0, &known));
    CHECK(known);

    memset(&a, 0, sizeof a);
    memset(&b, 0, sizeof b);
    memset(&c, 0, sizeof c);
    for (k = 0; k < 40; ++k) {
        double t = 0.1 * k;
        /* Person 1 walks up to the robot's lane with a known goal; person 2 crosses it. */
        double p1[6] = {3.0, -2.0 + 0.7 * t, 0.0, 0.7, 3.0, 6.0};
        double p2[4] = {1.5 - 0.4 * t, 3.0 - 0.6 * t, -0.4, -0.6};
        memcpy(with_nan, p1, sizeof p1);
        memcpy(with_nan + 6, p2, sizeof p2);
        with_nan[10] = NAN;
        with_nan[11] = INFINITY;
        memcpy(at_person, with_nan, sizeof with_nan);
        at_person[10] = p2[0];
        at_person[11] = p2[1];
        memcpy(far_goal, with_nan, sizeof with_nan);
        far_goal[10] = -9.0;
        far_goal[11] = -9.0;
        obs = observe(robot, goal, with_nan);
        CHECK_OK(safehri_agent_step(unknown, &obs, &a));
        obs = observe(robot, goal, at_person);
        CHECK_OK(safehri_agent_step(here, &obs, &b));
        obs = observe(robot, goal, far_goal);
        CHECK_OK(safehri_agent_step(far, &obs, &c));
        CHECK(memcmp(&a, &b, sizeof a) == 0);
        CHECK_OK(safehri_agent_human_output(unknown, 1, &hu));
        CHECK_OK(safehri_agent_human_output(here, 1, &hh));
        CHECK_OK(safehri_agent_human_output(far, 1, &hf));
        CHECK(memcmp(&hu, &hh, sizeof hu) == 0);
        if (memcmp(hu.predicted, hf.predicted, sizeof hu.predicted) != 0) ++differs;
        for (i = 0; i < 2; ++i) {
            robot[i] += 0.1 * robot[2 + i] + 0.005 * a.u[i];
            robot[2 + i] += 0.1 * a.u[i];
        }
    }
    CHECK(differs > 30); /* a far goal pulls the prediction: the comparison can tell */

    /* Errors: an index out of range, NULL handles and pointers; nothing changes. */
    CHECK_STATUS(safehri_agent_set_goal_known(unknown, 2, true), SAFEHRI_STATUS_INVALID_ARGUMENT,
                 "out of range");
    CHECK_STATUS(safehri_agent_get_goal_known(unknown, 2, &known),
                 SAFEHRI_STATUS_INVALID_ARGUMENT, "out of range");
    CHECK_STATUS(safehri_agent_set_goal_known(NULL, 0, false), SAFEHRI_STATUS_NULL_POINTER,
                 "agent");
    CHECK_STATUS(safehri_agent_get_goal_known(NULL, 0, &known), SAFEHRI_STATUS_NULL_POINTER,
                 "agent");
    CHECK_STATUS(safehri_agent_get_goal_known(unknown, 0, NULL), SAFEHRI_STATUS_NULL_POINTER,
                 "out");
    CHECK_OK(safehri_agent_get_goal_known(unknown, 1, &known));
    CHECK(!known);

    /* Known again: the NaN goal is refused, naming it; an unknown goal does not excuse a NaN
     * in the person's state. */
    CHECK_OK(safehri_agent_set_goal_known(unknown, 1, true));
    obs = observe(robot, goal, with_nan);
    CHECK_STATUS(safehri_agent_step(unknown, &obs, &a), SAFEHRI_STATUS_INVALID_INPUT,
                 "human[1].goal");
    CHECK_OK(safehri_agent_set_goal_known(unknown, 1, false));
    with_nan[7] = NAN;
    CHECK_STATUS(safehri_agent_step(unknown, &obs, &a), SAFEHRI_STATUS_INVALID_INPUT,
                 "human[1].state");

    /* Reset: every goal known again. */
    CHECK_OK(safehri_agent_reset(unknown));
    CHECK_OK(safehri_agent_get_goal_known(unknown, 1, &known));
    CHECK(known);

    safehri_agent_free(unknown);
    safehri_agent_free(here);
    safehri_agent_free(far);
    return report("test_goals");
}
