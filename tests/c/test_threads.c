/* Independent handles on several threads at once: each thread steps its own agent and must get
 * exactly the outputs a sequential run gets, and each thread's safehri_last_error() is its own. */
#define _POSIX_C_SOURCE 200809L
#include <pthread.h>
#include <stdint.h>

#include "common.h"

#define THREADS 4
#define STEPS 300

typedef struct Job {
    int id;
    uint64_t hash;
    int ok;
    int own_error;
} Job;

static pthread_barrier_t barrier;
static int use_barrier = 0;

static uint64_t fnv(uint64_t h, const void *p, size_t n) {
    const unsigned char *b = (const unsigned char *)p;
    size_t i;
    for (i = 0; i < n; ++i) {
        h = (h ^ b[i]) * 1099511628211ULL;
    }
    return h;
}

static void *run(void *arg) {
    Job *job = (Job *)arg;
    SafeHriConfig *cfg = NULL;
    SafeHriAgent *a = NULL;
    Scene s = scene_new(job->id % 2 == 0 ? 2 : 3, 0.5 * (double)job->id);
    SafeHriOutput out;
    char want[64];
    int k;

    job->hash = 1469598103934665603ULL;
    job->ok = safehri_config_new_default(&cfg) == SAFEHRI_STATUS_OK;
    job->ok = job->ok && safehri_config_set_number(cfg, "dim", (double)s.dim) == SAFEHRI_STATUS_OK;
    job->ok = job->ok && safehri_config_set_number(cfg, "seed", (double)job->id) == SAFEHRI_STATUS_OK;
    job->ok = job->ok && safehri_agent_new(cfg, &a) == SAFEHRI_STATUS_OK;
    job->ok = job->ok && safehri_agent_set_strategy(a, job->id % 3) == SAFEHRI_STATUS_OK;
    /* A failure of this thread's own: its message must survive the other threads' failures. */
    job->ok = job->ok &&
              safehri_agent_set_strategy(a, 1000 + job->id) == SAFEHRI_STATUS_INVALID_ARGUMENT;
    if (use_barrier) {
        pthread_barrier_wait(&barrier); /* every thread has failed once by now */
    }
    sprintf(want, "%d is not a SafeHriStrategy", 1000 + job->id);
    job->own_error = strstr(safehri_last_error(), want) != NULL;
    for (k = 0; k < STEPS && job->ok; ++k) {
        SafeHriObservation obs = scene_obs(&s);
        job->ok = safehri_agent_step(a, &obs, &out) == SAFEHRI_STATUS_OK;
        job->hash = fnv(job->hash, &out, sizeof out);
        scene_advance(&s, &out, k);
        if (k == STEPS / 2) {
            SafeHriObservation bad = obs;
            bad.robot_len = 1;
            job->ok = job->ok && safehri_agent_step(a, &bad, &out) == SAFEHRI_STATUS_INVALID_INPUT;
        }
    }
    if (use_barrier) {
        pthread_barrier_wait(&barrier);
    }
    sprintf(want, "expected %d values, got 1", (int)(2 * s.dim));
    job->own_error = job->own_error && strstr(safehri_last_error(), want) != NULL;
    safehri_agent_free(a);
    safehri_config_free(cfg);
    return NULL;
}

int main(void) {
    Job seq[THREADS], par[THREADS];
    pthread_t threads[THREADS];
    int i;

    memset(seq, 0, sizeof seq);
    memset(par, 0, sizeof par);
    for (i = 0; i < THREADS; ++i) {
        seq[i].id = i;
        run(&seq[i]);
        CHECK(seq[i].ok);
    }
    CHECK(seq[0].hash != seq[1].hash);

    use_barrier = 1;
    CHECK(pthread_barrier_init(&barrier, NULL, THREADS) == 0);
    for (i = 0; i < THREADS; ++i) {
        par[i].id = i;
        CHECK(pthread_create(&threads[i], NULL, run, &par[i]) == 0);
    }
    for (i = 0; i < THREADS; ++i) {
        CHECK(pthread_join(threads[i], NULL) == 0);
        CHECK(par[i].ok);
        CHECK(par[i].own_error);
        CHECK(par[i].hash == seq[i].hash);
    }
    pthread_barrier_destroy(&barrier);

    /* The main thread's own last error is untouched by the workers' failures. */
    CHECK(safehri_agent_set_strategy(NULL, 0) == SAFEHRI_STATUS_NULL_POINTER);
    CHECK(strstr(safehri_last_error(), "`agent` is NULL") != NULL);
    return report("test_threads");
}
