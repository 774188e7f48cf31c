/* Every error path of the safehri C ABI: each gives its own status and a message from
 * safehri_last_error(), changes nothing, and leaves the handle usable (checked by stepping an
 * agent that saw the errors in lockstep with a twin that did not, and comparing bit for bit). */
#include "common.h"

static SafeHriAgent *twin_a;
static SafeHriAgent *twin_b;
static Scene twin_scene;
static int twin_k = 0;

/* Steps both twins on the same observation; their outputs must be identical. */
static void lockstep(int n) {
    int i;
    for (i = 0; i < n; ++i) {
        SafeHriObservation obs = scene_obs(&twin_scene);
        SafeHriOutput oa, ob;
        memset(&oa, 0, sizeof oa);
        memset(&ob, 0, sizeof ob);
        CHECK_OK(safehri_agent_step(twin_a, &obs, &oa));
        CHECK_OK(safehri_agent_step(twin_b, &obs, &ob));
        CHECK(memcmp(&oa, &ob, sizeof oa) == 0);
        scene_advance(&twin_scene, &oa, twin_k++);
    }
}

static void test_version(void) {
    const char *v = safehri_version();
    unsigned major = 0, minor = 0, patch = 0;
    CHECK(strcmp(safehri_last_error(), "") == 0); /* nothing failed yet on this thread */
    CHECK(v != NULL && sscanf(v, "%u.%u.%u", &major, &minor, &patch) == 3);
    CHECK(safehri_abi_version() == SAFEHRI_ABI_VERSION);
    CHECK(SAFEHRI_ABI_VERSION >= 1);
    CHECK(strcmp(safehri_status_name(SAFEHRI_STATUS_OK), "SAFEHRI_STATUS_OK") == 0);
    CHECK(strcmp(safehri_status_name(SAFEHRI_STATUS_PANIC), "SAFEHRI_STATUS_PANIC") == 0);
    CHECK(strcmp(safehri_status_name(12345), "SAFEHRI_STATUS_UNKNOWN") == 0);
    /* Explicit, stable values. */
    CHECK(SAFEHRI_STATUS_OK == 0 && SAFEHRI_STATUS_INVALID_CONFIG == 2);
    CHECK(SAFEHRI_STATUS_INVALID_INPUT == 3 && SAFEHRI_STATUS_PARSE == 4);
    CHECK(SAFEHRI_STATUS_STATE == 5 && SAFEHRI_STATUS_SOLVER == 6);
    CHECK(SAFEHRI_STATUS_WEIGHTS == 7);
    CHECK(strcmp(safehri_status_name(SAFEHRI_STATUS_WEIGHTS), "SAFEHRI_STATUS_WEIGHTS") == 0);
    CHECK(SAFEHRI_STATUS_NULL_POINTER == 100 && SAFEHRI_STATUS_BUFFER_TOO_SMALL == 101);
    CHECK(SAFEHRI_STATUS_WRONG_ORDER == 102 && SAFEHRI_STATUS_INVALID_ARGUMENT == 103);
    CHECK(SAFEHRI_STATUS_PANIC == 199);
    CHECK(SAFEHRI_STRATEGY_RISK_NEUTRAL == 0 && SAFEHRI_STRATEGY_EXTERNAL == 3);
}

static void test_config(void) {
    SafeHriConfig *c = NULL, *d = (SafeHriConfig *)&c; /* d: a non-NULL sentinel */
    double v = 0.0;
    size_t len = 0;
    char small[8];
    char *text;

    CHECK_STATUS(safehri_config_new_default(NULL), SAFEHRI_STATUS_NULL_POINTER, "out");
    CHECK_STATUS(safehri_config_from_toml(NULL, &d), SAFEHRI_STATUS_NULL_POINTER, "text");
    CHECK(d == NULL);
    d = (SafeHriConfig *)&c;
    CHECK_STATUS(safehri_config_from_toml("dt = ", &d), SAFEHRI_STATUS_PARSE, "parse");
    CHECK(d == NULL);
    CHECK_STATUS(safehri_config_from_toml("bogus = 1", &d), SAFEHRI_STATUS_PARSE, "bogus");
    CHECK_STATUS(safehri_config_from_toml("[explore]\nstrategy = \"brave\"", &d),
                 SAFEHRI_STATUS_PARSE, "brave");
    CHECK_STATUS(safehri_config_from_toml("[safety]\nd_min = -1.0", &d),
                 SAFEHRI_STATUS_INVALID_CONFIG, "safety.d_min");
    CHECK_STATUS(safehri_config_from_toml("dt = 0.1 # \xff\xfe", &d), SAFEHRI_STATUS_PARSE,
                 "UTF-8");
    CHECK_STATUS(safehri_config_from_toml("dt = 0.1", NULL), SAFEHRI_STATUS_NULL_POINTER, "out");
    CHECK_STATUS(safehri_config_from_json("{\"dt\": }", &d), SAFEHRI_STATUS_PARSE, "parse");
    CHECK_STATUS(safehri_config_from_json("{\"dim\": 4}", &d), SAFEHRI_STATUS_INVALID_CONFIG,
                 "dim");
    CHECK(d == NULL);

    CHECK_OK(safehri_config_from_json("{\"dt\": 0.05, \"safety\": {\"d_min\": 2.5}}", &c));
    CHECK(c != NULL);
    CHECK_OK(safehri_config_get_number(c, "dt", &v));
    CHECK(v == 0.05);
    CHECK_OK(safehri_config_get_number(c, "safety.d_min", &v));
    CHECK(v == 2.5);
    CHECK_OK(safehri_config_get_number(c, "human.k1_p", &v)); /* defaults fill the rest */
    CHECK(v > 0.0);
    CHECK_STATUS(safehri_config_get_number(c, "safety.nope", &v),
                 SAFEHRI_STATUS_INVALID_ARGUMENT, "safety.nope");
    CHECK_STATUS(safehri_config_get_number(c, "explore.strategy", &v),
                 SAFEHRI_STATUS_INVALID_ARGUMENT, "explore.strategy");
    CHECK_STATUS(safehri_config_get_number(c, "", &v), SAFEHRI_STATUS_INVALID_ARGUMENT,
                 "numeric");
    CHECK_STATUS(safehri_config_get_number(NULL, "dt", &v), SAFEHRI_STATUS_NULL_POINTER,
                 "config");
    CHECK_STATUS(safehri_config_get_number(c, NULL, &v), SAFEHRI_STATUS_NULL_POINTER, "path");
    CHECK_STATUS(safehri_config_get_number(c, "dt", NULL), SAFEHRI_STATUS_NULL_POINTER, "out");

    CHECK_STATUS(safehri_config_set_number(c, "dim", 2.5), SAFEHRI_STATUS_INVALID_ARGUMENT,
                 "integer");
    CHECK_STATUS(safehri_config_set_number(c, "dim", 4.0), SAFEHRI_STATUS_INVALID_CONFIG, "dim");
    CHECK_STATUS(safehri_config_set_number(c, "humans", -1.0), SAFEHRI_STATUS_INVALID_ARGUMENT,
                 "humans");
    CHECK_STATUS(safehri_config_set_number(c, "dt", NAN), SAFEHRI_STATUS_INVALID_CONFIG, "dt");
    CHECK_STATUS(safehri_config_set_number(c, "safety.d_min", INFINITY),
                 SAFEHRI_STATUS_INVALID_CONFIG, "safety.d_min");
    CHECK_STATUS(safehri_config_set_number(c, "estimator.forgetting", 1.5),
                 SAFEHRI_STATUS_INVALID_CONFIG, "estimator.forgetting");
    CHECK_STATUS(safehri_config_set_number(c, "nope", 1.0), SAFEHRI_STATUS_INVALID_ARGUMENT,
                 "nope");
    CHECK_STATUS(safehri_config_set_number(NULL, "dt", 1.0), SAFEHRI_STATUS_NULL_POINTER,
                 "config");
    CHECK_OK(safehri_config_get_number(c, "dt", &v));
    CHECK(v == 0.05); /* nothing changed */
    CHECK_OK(safehri_config_set_number(c, "safety.d_min", 1.5));
    CHECK_OK(safehri_config_get_number(c, "safety.d_min", &v));
    CHECK(v == 1.5);

    CHECK_STATUS(safehri_config_to_toml(c, NULL, 0, &len), SAFEHRI_STATUS_BUFFER_TOO_SMALL,
                 "bytes");
    CHECK(len > 100);
    CHECK_STATUS(safehri_config_to_toml(c, small, sizeof small, &len),
                 SAFEHRI_STATUS_BUFFER_TOO_SMALL, "bytes");
    CHECK_STATUS(safehri_config_to_toml(c, small, sizeof small, NULL),
                 SAFEHRI_STATUS_NULL_POINTER, "len");
    CHECK_STATUS(safehri_config_to_toml(NULL, small, sizeof small, &len),
                 SAFEHRI_STATUS_NULL_POINTER, "config");
    text = malloc(len);
    CHECK_OK(safehri_config_to_toml(c, text, len, &len));
    CHECK(strlen(text) + 1 == len);
    CHECK_OK(safehri_config_from_toml(text, &d));
    CHECK_OK(safehri_config_get_number(d, "safety.d_min", &v));
    CHECK(v == 1.5);
    safehri_config_free(d);
    free(text);

    CHECK_STATUS(safehri_config_to_json(c, NULL, 0, &len), SAFEHRI_STATUS_BUFFER_TOO_SMALL,
                 "bytes");
    text = malloc(len);
    CHECK_OK(safehri_config_to_json(c, text, len, &len));
    CHECK(text[0] == '{' && strlen(text) + 1 == len);
    CHECK_OK(safehri_config_from_json(text, &d));
    CHECK_OK(safehri_config_get_number(d, "dt", &v));
    CHECK(v == 0.05);
    safehri_config_free(d);
    free(text);

    safehri_config_free(c);
    safehri_config_free(NULL);
}

static void test_agent_errors(void) {
    SafeHriConfig *cfg = NULL, *copy = NULL;
    SafeHriAgent *none = (SafeHriAgent *)&cfg;
    SafeHriDims dims;
    SafeHriOutput out;
    SafeHriObservation obs;
    double theta[64], sigma[1024], bad[1024], v;
    unsigned char *state, garbage[16];
    size_t n = 0, len = 0, i;

    CHECK_OK(safehri_config_new_default(&cfg));
    CHECK_STATUS(safehri_agent_new(NULL, &none), SAFEHRI_STATUS_NULL_POINTER, "config");
    CHECK(none == NULL);
    CHECK_STATUS(safehri_agent_new(cfg, NULL), SAFEHRI_STATUS_NULL_POINTER, "out");
    CHECK_OK(safehri_agent_new(cfg, &twin_a));
    CHECK_OK(safehri_agent_new(cfg, &twin_b));
    safehri_config_free(cfg); /* the agents copied it */

    /* The network model: built-in weights step; a weights file that is not there is
     * SAFEHRI_STATUS_WEIGHTS (7), naming the setting. */
    {
        SafeHriConfig *mlp = NULL;
        SafeHriAgent *nn = NULL;
        Scene sc = scene_new(2, 0.0);
        SafeHriObservation o = scene_obs(&sc);
        CHECK_OK(safehri_config_from_toml("model = \"mlp\"\n", &mlp));
        CHECK_OK(safehri_agent_new(mlp, &nn));
        CHECK_OK(safehri_agent_dims(nn, &dims));
        CHECK(dims.theta_cols == 33); /* the last hidden layer (32) and a bias */
        CHECK_OK(safehri_agent_step(nn, &o, &out));
        CHECK(out.steps == 1 && isfinite(out.u[0]) && isfinite(out.predicted[0]));
        safehri_agent_free(nn);
        safehri_config_free(mlp);
        CHECK_OK(safehri_config_from_toml(
            "model = \"mlp\"\n[network]\nweights = \"/nonexistent/safehri-w.json\"\n", &mlp));
        nn = (SafeHriAgent *)&mlp;
        CHECK_STATUS(safehri_agent_new(mlp, &nn), SAFEHRI_STATUS_WEIGHTS, "network.weights");
        CHECK(nn == NULL);
        safehri_config_free(mlp);
    }
    twin_scene = scene_new(2, 0.0);

    CHECK_OK(safehri_agent_dims(twin_a, &dims));
    CHECK(dims.dim == 2 && dims.state_len == 4 && dims.humans == 1 && dims.human_len == 6);
    CHECK(dims.theta_rows == 4 && dims.theta_cols == 8 && dims.sigma_theta_len == 1024);
    CHECK_STATUS(safehri_agent_dims(NULL, &dims), SAFEHRI_STATUS_NULL_POINTER, "agent");
    CHECK_STATUS(safehri_agent_dims(twin_a, NULL), SAFEHRI_STATUS_NULL_POINTER, "out");

    lockstep(3);

    /* NULL pointers in step. */
    obs = scene_obs(&twin_scene);
    CHECK_STATUS(safehri_agent_step(NULL, &obs, &out), SAFEHRI_STATUS_NULL_POINTER, "agent");
    CHECK_STATUS(safehri_agent_step(twin_a, NULL, &out), SAFEHRI_STATUS_NULL_POINTER, "obs");
    CHECK_STATUS(safehri_agent_step(twin_a, &obs, NULL), SAFEHRI_STATUS_NULL_POINTER, "out");
    obs.robot = NULL;
    CHECK_STATUS(safehri_agent_step(twin_a, &obs, &out), SAFEHRI_STATUS_NULL_POINTER, "obs.robot");
    obs = scene_obs(&twin_scene);
    obs.robot_goal = NULL;
    CHECK_STATUS(safehri_agent_step(twin_a, &obs, &out), SAFEHRI_STATUS_NULL_POINTER,
                 "obs.robot_goal");
    obs = scene_obs(&twin_scene);
    obs.humans = NULL;
    CHECK_STATUS(safehri_agent_step(twin_a, &obs, &out), SAFEHRI_STATUS_NULL_POINTER, "obs.humans");
    obs = scene_obs(&twin_scene);
    obs.external_reference_len = 2;
    CHECK_STATUS(safehri_agent_step(twin_a, &obs, &out), SAFEHRI_STATUS_NULL_POINTER,
                 "external_reference");
    lockstep(2);

    /* Wrong lengths. */
    obs = scene_obs(&twin_scene);
    obs.robot_len = 3;
    CHECK_STATUS(safehri_agent_step(twin_a, &obs, &out), SAFEHRI_STATUS_INVALID_INPUT,
                 "`robot`: expected 4 values, got 3");
    obs = scene_obs(&twin_scene);
    obs.robot_goal_len = 3;
    CHECK_STATUS(safehri_agent_step(twin_a, &obs, &out), SAFEHRI_STATUS_INVALID_INPUT,
                 "robot_goal");
    obs = scene_obs(&twin_scene);
    obs.humans_len = 12; /* two humans' worth: the agent has one */
    CHECK_STATUS(safehri_agent_step(twin_a, &obs, &out), SAFEHRI_STATUS_INVALID_INPUT, "humans");
    lockstep(2);

    /* NaN and infinities. */
    {
        Scene s = twin_scene;
        s.robot[2] = NAN;
        obs = scene_obs(&s);
        CHECK_STATUS(safehri_agent_step(twin_a, &obs, &out), SAFEHRI_STATUS_INVALID_INPUT,
                     "robot[2]");
        s = twin_scene;
        s.goal[1] = -INFINITY;
        obs = scene_obs(&s);
        CHECK_STATUS(safehri_agent_step(twin_a, &obs, &out), SAFEHRI_STATUS_INVALID_INPUT,
                     "robot_goal[1]");
        s = twin_scene;
        s.human[1] = NAN;
        obs = scene_obs(&s);
        CHECK_STATUS(safehri_agent_step(twin_a, &obs, &out), SAFEHRI_STATUS_INVALID_INPUT,
                     "human[0].state[1]");
        s = twin_scene;
        s.human[5] = INFINITY;
        obs = scene_obs(&s);
        CHECK_STATUS(safehri_agent_step(twin_a, &obs, &out), SAFEHRI_STATUS_INVALID_INPUT,
                     "human[0].goal[1]");
    }
    lockstep(2);

    /* Bad arguments. */
    CHECK_STATUS(safehri_agent_set_strategy(twin_a, 7), SAFEHRI_STATUS_INVALID_ARGUMENT,
                 "SafeHriStrategy");
    CHECK_STATUS(safehri_agent_set_strategy(twin_a, -1), SAFEHRI_STATUS_INVALID_ARGUMENT,
                 "SafeHriStrategy");
    CHECK_STATUS(safehri_agent_set_strategy(NULL, 0), SAFEHRI_STATUS_NULL_POINTER, "agent");
    CHECK_STATUS(safehri_agent_set_safety_enabled(NULL, true), SAFEHRI_STATUS_NULL_POINTER,
                 "agent");
    CHECK_STATUS(safehri_agent_reset(NULL), SAFEHRI_STATUS_NULL_POINTER, "agent");

    /* theta and Sigma_theta. */
    CHECK_STATUS(safehri_agent_get_theta(twin_a, 0, theta, 5), SAFEHRI_STATUS_BUFFER_TOO_SMALL,
                 "32 values");
    CHECK_STATUS(safehri_agent_get_theta(twin_a, 1, theta, 64), SAFEHRI_STATUS_INVALID_ARGUMENT,
                 "human index 1");
    CHECK_STATUS(safehri_agent_get_theta(twin_a, 0, NULL, 32), SAFEHRI_STATUS_NULL_POINTER,
                 "theta");
    CHECK_OK(safehri_agent_get_theta(twin_a, 0, theta, 64));
    CHECK_STATUS(safehri_agent_set_theta(twin_a, 0, theta, 31), SAFEHRI_STATUS_INVALID_INPUT,
                 "theta");
    CHECK_STATUS(safehri_agent_set_theta(twin_a, 0, NULL, 32), SAFEHRI_STATUS_NULL_POINTER,
                 "values");
    CHECK_STATUS(safehri_agent_set_theta(twin_a, 3, theta, 32), SAFEHRI_STATUS_INVALID_ARGUMENT,
                 "human index 3");
    v = theta[4];
    theta[4] = NAN;
    CHECK_STATUS(safehri_agent_set_theta(twin_a, 0, theta, 32), SAFEHRI_STATUS_INVALID_INPUT,
                 "theta[4]");
    theta[4] = v;
    CHECK_STATUS(safehri_agent_get_sigma_theta(twin_a, 0, sigma, 1023),
                 SAFEHRI_STATUS_BUFFER_TOO_SMALL, "1024 values");
    CHECK_OK(safehri_agent_get_sigma_theta(twin_a, 0, sigma, 1024));
    memcpy(bad, sigma, sizeof bad);
    bad[1] += 0.5; /* breaks symmetry and the block structure */
    CHECK_STATUS(safehri_agent_set_sigma_theta(twin_a, 0, bad, 1024), SAFEHRI_STATUS_INVALID_INPUT,
                 "sigma_theta");
    memcpy(bad, sigma, sizeof bad);
    for (i = 0; i < 32; ++i) {
        bad[i * 32 + i] = -1.0; /* not positive semi-definite */
    }
    CHECK_STATUS(safehri_agent_set_sigma_theta(twin_a, 0, bad, 1024), SAFEHRI_STATUS_INVALID_INPUT,
                 "sigma_theta");
    CHECK_STATUS(safehri_agent_set_sigma_theta(twin_a, 0, sigma, 1000),
                 SAFEHRI_STATUS_INVALID_INPUT, "sigma_theta");
    lockstep(2);

    /* Save and restore. */
    CHECK_OK(safehri_agent_state_size(twin_a, &n));
    CHECK(n > 100);
    CHECK_STATUS(safehri_agent_state_size(twin_a, NULL), SAFEHRI_STATUS_NULL_POINTER, "len");
    CHECK_STATUS(safehri_agent_save(twin_a, NULL, 0, &len), SAFEHRI_STATUS_BUFFER_TOO_SMALL,
                 "bytes");
    CHECK(len == n);
    state = malloc(n);
    CHECK_STATUS(safehri_agent_save(twin_a, state, n - 1, &len), SAFEHRI_STATUS_BUFFER_TOO_SMALL,
                 "bytes");
    CHECK_STATUS(safehri_agent_save(twin_a, state, n, NULL), SAFEHRI_STATUS_NULL_POINTER, "len");
    CHECK_OK(safehri_agent_save(twin_a, state, n, &len));
    memset(garbage, 0x5a, sizeof garbage);
    CHECK_STATUS(safehri_agent_restore(twin_a, garbage, sizeof garbage), SAFEHRI_STATUS_STATE,
                 "not a safehri state");
    CHECK_STATUS(safehri_agent_restore(twin_a, state, n / 2), SAFEHRI_STATUS_STATE, "corrupt");
    CHECK_STATUS(safehri_agent_restore(twin_a, NULL, 0), SAFEHRI_STATUS_NULL_POINTER, "buf");
    state[4] = 99; /* another version */
    CHECK_STATUS(safehri_agent_restore(twin_a, state, n), SAFEHRI_STATUS_STATE, "version");
    none = (SafeHriAgent *)&cfg;
    CHECK_STATUS(safehri_agent_new_from_state(garbage, sizeof garbage, &none), SAFEHRI_STATUS_STATE,
                 "not a safehri state");
    CHECK(none == NULL);
    free(state);
    lockstep(3); /* every failure above changed nothing */

    /* The external strategy needs a reference every step (same change on both twins). */
    CHECK_OK(safehri_agent_set_strategy(twin_a, SAFEHRI_STRATEGY_EXTERNAL));
    CHECK_OK(safehri_agent_set_strategy(twin_b, SAFEHRI_STRATEGY_EXTERNAL));
    obs = scene_obs(&twin_scene);
    CHECK_STATUS(safehri_agent_step(twin_a, &obs, &out), SAFEHRI_STATUS_INVALID_INPUT, "u_ref");
    {
        double ref[3] = {0.5, -0.25, 7.0};
        obs.external_reference = ref;
        obs.external_reference_len = 3;
        CHECK_STATUS(safehri_agent_step(twin_a, &obs, &out), SAFEHRI_STATUS_INVALID_INPUT,
                     "u_ref");
        obs.external_reference_len = 2;
        ref[1] = NAN;
        CHECK_STATUS(safehri_agent_step(twin_a, &obs, &out), SAFEHRI_STATUS_INVALID_INPUT,
                     "u_ref");
        ref[1] = -0.25;
        CHECK_OK(safehri_agent_step(twin_a, &obs, &out));
        CHECK(out.reference[0] == 0.5 && out.reference[1] == -0.25);
        CHECK_OK(safehri_agent_step(twin_b, &obs, &out));
        scene_advance(&twin_scene, &out, twin_k++);
    }
    CHECK_OK(safehri_agent_set_strategy(twin_a, SAFEHRI_STRATEGY_RISK_SEEKING));
    CHECK_OK(safehri_agent_set_strategy(twin_b, SAFEHRI_STRATEGY_RISK_SEEKING));
    obs = scene_obs(&twin_scene);
    CHECK_OK(safehri_agent_step(twin_a, &obs, &out));
    CHECK(!isnan(out.objective)); /* exploring: J(u_ref) is reported */
    CHECK_OK(safehri_agent_step(twin_b, &obs, &out));
    scene_advance(&twin_scene, &out, twin_k++);
    lockstep(2);

    /* The configuration in force reflects the switches. */
    CHECK_OK(safehri_agent_set_safety_enabled(twin_a, false));
    CHECK_OK(safehri_agent_config(twin_a, &copy));
    CHECK_OK(safehri_config_get_number(copy, "dt", &v));
    CHECK(v == 0.1);
    safehri_config_free(copy);
    CHECK_STATUS(safehri_agent_config(twin_a, NULL), SAFEHRI_STATUS_NULL_POINTER, "out");
    CHECK_OK(safehri_agent_set_safety_enabled(twin_a, true));
    lockstep(2);

    /* Reset: back to step 1. */
    CHECK_OK(safehri_agent_reset(twin_a));
    obs = scene_obs(&twin_scene);
    CHECK_OK(safehri_agent_step(twin_a, &obs, &out));
    CHECK(out.steps == 1 && out.interventions <= 1 && out.prediction_error == 0.0);

    safehri_agent_free(twin_a);
    safehri_agent_free(twin_b);
    safehri_agent_free(NULL);
}

static void test_spatial_and_multi_human(void) {
    SafeHriConfig *cfg = NULL;
    SafeHriAgent *a = NULL;
    SafeHriDims dims;
    SafeHriOutput out;
    SafeHriObservation obs;
    Scene s = scene_new(3, 0.0), p = scene_new(2, 0.0);
    double humans[18];
    int k;

    CHECK_OK(safehri_config_new_default(&cfg));
    CHECK_OK(safehri_config_set_number(cfg, "dim", 3.0));
    CHECK_OK(safehri_agent_new(cfg, &a));
    CHECK_OK(safehri_agent_dims(a, &dims));
    CHECK(dims.dim == 3 && dims.state_len == 6 && dims.human_len == 9);
    CHECK(dims.theta_rows == 6 && dims.theta_cols == 12 && dims.sigma_theta_len == 72 * 72);
    obs = scene_obs(&p); /* a planar observation for a spatial agent */
    CHECK_STATUS(safehri_agent_step(a, &obs, &out), SAFEHRI_STATUS_INVALID_INPUT, "robot");
    for (k = 0; k < 20; ++k) {
        obs = scene_obs(&s);
        CHECK_OK(safehri_agent_step(a, &obs, &out));
        scene_advance(&s, &out, k);
    }
    CHECK(out.dim == 3 && out.steps == 20 && isfinite(out.u[2]) && out.prediction_error > 0.0);
    safehri_agent_free(a);

    /* Two humans: 2 x 6 values. */
    CHECK_OK(safehri_config_set_number(cfg, "dim", 2.0));
    CHECK_OK(safehri_config_set_number(cfg, "humans", 2.0));
    CHECK_OK(safehri_agent_new(cfg, &a));
    memcpy(humans, p.human, 6 * sizeof(double));
    memcpy(humans + 6, p.human, 6 * sizeof(double));
    humans[6] = -4.0;
    obs = scene_obs(&p);
    CHECK_STATUS(safehri_agent_step(a, &obs, &out), SAFEHRI_STATUS_INVALID_INPUT, "humans");
    obs.humans = humans;
    obs.humans_len = 12;
    CHECK_OK(safehri_agent_step(a, &obs, &out));
    CHECK(out.steps == 1 && out.distance > 0.0);
    safehri_agent_free(a);

    /* Person 2 constrains the robot: 2.2 m ahead of the resting robot on its way to the goal
     * and walking at it at 1 m/s (phi = 4 + 0.2 - 4.84 + k_phi > 0), while person 1 is far.
     * The two-person agent brakes; the same step without person 2 does not, and its control
     * is another. */
    {
        SafeHriAgent *both = NULL, *alone = NULL;
        SafeHriOutput with2, without2;
        SafeHriHumanOutput h2;
        memcpy(humans, p.human, 6 * sizeof(double));
        memcpy(humans + 6, p.human, 6 * sizeof(double));
        humans[6] = p.robot[0] + 2.2;
        humans[7] = p.robot[1];
        humans[8] = -1.0;
        humans[9] = 0.0;
        humans[10] = -10.0;
        humans[11] = p.robot[1];
        CHECK_OK(safehri_agent_new(cfg, &both));
        obs = scene_obs(&p);
        obs.humans = humans;
        obs.humans_len = 12;
        CHECK_OK(safehri_agent_step(both, &obs, &with2));
        CHECK_OK(safehri_config_set_number(cfg, "humans", 1.0));
        CHECK_OK(safehri_agent_new(cfg, &alone));
        obs.humans_len = 6;
        CHECK_OK(safehri_agent_step(alone, &obs, &without2));
        CHECK(with2.intervention && !without2.intervention);
        CHECK(with2.u[0] != without2.u[0]);
        CHECK(with2.u[0] < without2.u[0]); /* it brakes away from person 2 */
        CHECK_OK(safehri_agent_human_output(both, 1, &h2));
        CHECK(h2.phi > 0.0 && with2.phi == h2.phi && with2.distance == h2.distance);
        CHECK(fabs(h2.distance - 2.2) < 1e-12);
        safehri_agent_free(both);
        safehri_agent_free(alone);
    }
    safehri_config_free(cfg);
}

int main(void) {
    test_version();
    test_config();
    test_agent_errors();
    test_spatial_and_multi_human();
    return report("test_errors");
}
