/* Save and restore through the C ABI: continuing a restored agent gives bit-identical outputs
 * (into a new agent, into the same agent after it moved on, and into an agent of the other
 * dimension), saved bytes round-trip exactly, and theta / Sigma_theta read back what was set. */
#include "common.h"

#define WARMUP 25
#define CONTINUE 40

typedef struct Run {
    size_t humans;
    Scene scenes[CONTINUE];
    SafeHriOutput out[CONTINUE];
} Run;

/* The observation of scene `s` with `humans` people: the scene's person, then copies of it
 * shifted by 3 m along x. `all` holds 3 * 9 values. */
static SafeHriObservation obs_of(const Scene *s, size_t humans, double *all) {
    SafeHriObservation obs = scene_obs(s);
    size_t h, w = 3 * s->dim;
    for (h = 0; h < humans; ++h) {
        memcpy(all + h * w, s->human, w * sizeof(double));
        all[h * w] += 3.0 * (double)h;
    }
    obs.humans = all;
    obs.humans_len = humans * w;
    return obs;
}

static unsigned char *save(const SafeHriAgent *a, size_t *n) {
    size_t size = 0, len = 0;
    unsigned char *buf;
    CHECK_OK(safehri_agent_state_size(a, &size));
    buf = malloc(size);
    CHECK_OK(safehri_agent_save(a, buf, size, &len));
    CHECK(len == size);
    *n = len;
    return buf;
}

/* Steps `a` on the observations of `run`, comparing every output bit for bit. */
static void replay(SafeHriAgent *a, const Run *run) {
    int k, same = 1;
    for (k = 0; k < CONTINUE; ++k) {
        SafeHriOutput out;
        double all[27];
        SafeHriObservation obs = obs_of(&run->scenes[k], run->humans, all);
        memset(&out, 0, sizeof out);
        CHECK_OK(safehri_agent_step(a, &obs, &out));
        same = same && memcmp(&out, &run->out[k], sizeof out) == 0;
    }
    CHECK(same);
}

static void round_trip(size_t dim, int strategy, size_t humans) {
    SafeHriConfig *cfg = NULL;
    SafeHriAgent *a = NULL, *b = NULL, *other = NULL;
    Scene s = scene_new(dim, 1.0);
    static Run run;
    SafeHriOutput out;
    SafeHriObservation obs;
    unsigned char *bytes, *again, *after_a, *after_b;
    size_t n = 0, n2 = 0, na = 0, nb = 0;
    double all[27];
    int k;

    CHECK_OK(safehri_config_new_default(&cfg));
    CHECK_OK(safehri_config_set_number(cfg, "dim", (double)dim));
    CHECK_OK(safehri_config_set_number(cfg, "humans", (double)humans));
    CHECK_OK(safehri_agent_new(cfg, &a));
    CHECK_OK(safehri_agent_set_strategy(a, strategy));
    for (k = 0; k < WARMUP; ++k) {
        obs = obs_of(&s, humans, all);
        CHECK_OK(safehri_agent_step(a, &obs, &out));
        scene_advance(&s, &out, k);
    }
    run.humans = humans;
    bytes = save(a, &n);
    for (k = 0; k < CONTINUE; ++k) {
        run.scenes[k] = s;
        obs = obs_of(&s, humans, all);
        CHECK_OK(safehri_agent_step(a, &obs, &run.out[k]));
        scene_advance(&s, &run.out[k], WARMUP + k);
    }
    CHECK(run.out[CONTINUE - 1].steps == WARMUP + CONTINUE);

    /* Into a new agent. */
    CHECK_OK(safehri_agent_new_from_state(bytes, n, &b));
    again = save(b, &n2);
    CHECK(n2 == n && memcmp(again, bytes, n) == 0);
    free(again);
    replay(b, &run);

    /* Into the same agent, which has moved on. */
    CHECK_OK(safehri_agent_restore(a, bytes, n));
    replay(a, &run);
    after_a = save(a, &na);
    after_b = save(b, &nb);
    CHECK(na == nb && memcmp(after_a, after_b, na) == 0);
    free(after_a);
    free(after_b);

    /* Into an agent of the other dimension: it takes the saved configuration. */
    CHECK_OK(safehri_config_set_number(cfg, "dim", dim == 2 ? 3.0 : 2.0));
    CHECK_OK(safehri_agent_new(cfg, &other));
    CHECK_OK(safehri_agent_restore(other, bytes, n));
    {
        SafeHriDims d;
        CHECK_OK(safehri_agent_dims(other, &d));
        CHECK(d.dim == dim && d.humans == humans);
    }
    replay(other, &run);

    free(bytes);
    safehri_agent_free(a);
    safehri_agent_free(b);
    safehri_agent_free(other);
    safehri_config_free(cfg);
}

static void parameters(void) {
    SafeHriConfig *cfg = NULL;
    SafeHriAgent *a = NULL, *b = NULL;
    SafeHriOutput oa, ob;
    SafeHriObservation obs;
    Scene s = scene_new(2, 0.0);
    double theta[32], back[32], sigma[1024], sback[1024];
    size_t i;
    int k;

    CHECK_OK(safehri_config_new_default(&cfg));
    CHECK_OK(safehri_agent_new(cfg, &a));
    CHECK_OK(safehri_agent_new(cfg, &b));
    for (k = 0; k < 10; ++k) {
        obs = scene_obs(&s);
        CHECK_OK(safehri_agent_step(a, &obs, &oa));
        CHECK_OK(safehri_agent_step(b, &obs, &ob));
        scene_advance(&s, &oa, k);
    }
    CHECK_OK(safehri_agent_get_theta(a, 0, theta, 32));
    for (i = 0; i < 32; ++i) {
        theta[i] += 0.01 * (double)i;
    }
    CHECK_OK(safehri_agent_set_theta(a, 0, theta, 32));
    CHECK_OK(safehri_agent_get_theta(a, 0, back, 32));
    CHECK(memcmp(theta, back, sizeof theta) == 0);

    CHECK_OK(safehri_agent_get_sigma_theta(a, 0, sigma, 1024));
    for (i = 0; i < 1024; ++i) {
        sigma[i] *= 3.0;
    }
    CHECK_OK(safehri_agent_set_sigma_theta(a, 0, sigma, 1024));
    CHECK_OK(safehri_agent_get_sigma_theta(a, 0, sback, 1024));
    for (i = 0; i < 1024; ++i) {
        CHECK(fabs(sback[i] - sigma[i]) <= 1e-15 * (1.0 + fabs(sigma[i])));
    }
    /* The new parameters are in force: the next predictions differ from the twin's. */
    obs = scene_obs(&s);
    CHECK_OK(safehri_agent_step(a, &obs, &oa));
    CHECK_OK(safehri_agent_step(b, &obs, &ob));
    CHECK(memcmp(oa.predicted, ob.predicted, sizeof oa.predicted) != 0);
    CHECK(oa.theta_uncertainty > ob.theta_uncertainty);
    safehri_agent_free(a);
    safehri_agent_free(b);
    safehri_config_free(cfg);
}

int main(void) {
    round_trip(2, SAFEHRI_STRATEGY_RISK_NEUTRAL, 1);
    round_trip(2, SAFEHRI_STRATEGY_RISK_SEEKING, 1);
    round_trip(3, SAFEHRI_STRATEGY_RISK_AVERSE, 1);
    round_trip(2, SAFEHRI_STRATEGY_RISK_SEEKING, 3);
    parameters();
    return report("test_state");
}
