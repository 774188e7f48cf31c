/* Drives SafeHri3.fmu's shared library through its fmi3 functions under valgrind
 * (scripts/test.d/35-fmu-valgrind.sh), as valgrind_driver.c drives the fmi2 one: instantiation
 * refused (event mode, a wrong token), the structural parameter `humans` and the `config` string
 * set, a run of steps with the people as arrays, states got, serialized, corrupted (refused),
 * restored, refused calls (a wrong nValues, an output set, event mode, a step that does not
 * divide dt), every instance freed. Exit 0 when every call returned what it should; valgrind adds
 * memory errors and leaks.
 * Usage: valgrind_driver3 LIBRARY TOKEN VR_HUMANS VR_HUMAN_X VR_U_X VR_D_MIN VR_CONFIG */
#define _POSIX_C_SOURCE 200809L
#include "driver.h"
#include <dlfcn.h>
#include <stdbool.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

typedef void *fmi3Instance;
typedef void *fmi3FMUState;
typedef uint32_t fmi3ValueReference;
typedef double fmi3Float64;
typedef bool fmi3Boolean;
typedef uint8_t fmi3Byte;
typedef const char *fmi3String;
typedef enum { fmi3OK, fmi3Warning, fmi3Discard, fmi3Error, fmi3Fatal } fmi3Status;
typedef void (*fmi3LogMessageCallback)(void *, fmi3Status, fmi3String, fmi3String);
typedef void (*fmi3IntermediateUpdateCallback)(void *, fmi3Float64, fmi3Boolean, fmi3Boolean,
                                               fmi3Boolean, fmi3Boolean, fmi3Boolean *,
                                               fmi3Float64 *);

#define FMI3_FUNCTIONS(X)                                                                      \
    X(fmi3Instance, fmi3InstantiateCoSimulation,                                               \
      (fmi3String, fmi3String, fmi3String, fmi3Boolean, fmi3Boolean, fmi3Boolean, fmi3Boolean, \
       const fmi3ValueReference *, size_t, void *, fmi3LogMessageCallback,                     \
       fmi3IntermediateUpdateCallback))                                                        \
    X(void, fmi3FreeInstance, (fmi3Instance))                                                  \
    X(fmi3Status, fmi3EnterInitializationMode,                                                 \
      (fmi3Instance, fmi3Boolean, fmi3Float64, fmi3Float64, fmi3Boolean, fmi3Float64))         \
    X(fmi3Status, fmi3ExitInitializationMode, (fmi3Instance))                                  \
    X(fmi3Status, fmi3EnterEventMode, (fmi3Instance))                                          \
    X(fmi3Status, fmi3Terminate, (fmi3Instance))                                               \
    X(fmi3Status, fmi3Reset, (fmi3Instance))                                                   \
    X(fmi3Status, fmi3DoStep,                                                                  \
      (fmi3Instance, fmi3Float64, fmi3Float64, fmi3Boolean, fmi3Boolean *, fmi3Boolean *,      \
       fmi3Boolean *, fmi3Float64 *))                                                          \
    X(fmi3Status, fmi3SetFloat64,                                                              \
      (fmi3Instance, const fmi3ValueReference *, size_t, const fmi3Float64 *, size_t))         \
    X(fmi3Status, fmi3GetFloat64,                                                              \
      (fmi3Instance, const fmi3ValueReference *, size_t, fmi3Float64 *, size_t))               \
    X(fmi3Status, fmi3SetUInt64,                                                               \
      (fmi3Instance, const fmi3ValueReference *, size_t, const uint64_t *, size_t))            \
    X(fmi3Status, fmi3SetString,                                                               \
      (fmi3Instance, const fmi3ValueReference *, size_t, const fmi3String *, size_t))          \
    X(fmi3Status, fmi3GetFMUState, (fmi3Instance, fmi3FMUState *))                             \
    X(fmi3Status, fmi3SetFMUState, (fmi3Instance, fmi3FMUState))                               \
    X(fmi3Status, fmi3FreeFMUState, (fmi3Instance, fmi3FMUState *))                            \
    X(fmi3Status, fmi3SerializedFMUStateSize, (fmi3Instance, fmi3FMUState, size_t *))          \
    X(fmi3Status, fmi3SerializeFMUState, (fmi3Instance, fmi3FMUState, fmi3Byte *, size_t))     \
    X(fmi3Status, fmi3DeserializeFMUState,                                                     \
      (fmi3Instance, const fmi3Byte *, size_t, fmi3FMUState *))

FMI3_FUNCTIONS(DECLARE)
DEFINE_LOAD(FMI3_FUNCTIONS)

static int messages = 0;
static void logger(void *env, fmi3Status status, fmi3String category, fmi3String message) {
    (void)env;
    (void)status;
    /* Read every byte, so that valgrind sees a message that is not a live C string. */
    messages += (int)(strlen(category) > 0) + (int)(strlen(message) > 0);
}

#define HUMANS 3

static fmi3Status step(fmi3Instance c, double t, double h) {
    fmi3Boolean event = true, terminate = true, early = true;
    fmi3Float64 last = -1.0;
    fmi3Status s = fmi3DoStep(c, t, h, true, &event, &terminate, &early, &last);
    if (s == fmi3OK && (event || terminate || early || last != t + h)) {
        fprintf(stderr, "fmi3DoStep at %g: flags %d %d %d, last %g\n", t, event, terminate,
                early, last);
        failures++;
    }
    return s;
}

int main(int argc, char **argv) {
    if (argc != 8) {
        fprintf(stderr, "usage: %s LIBRARY TOKEN VR_HUMANS VR_HUMAN_X VR_U_X VR_D_MIN VR_CONFIG\n",
                argv[0]);
        return 2;
    }
    if (!load(argv[1])) return 1;
    const char *token = argv[2];
    fmi3ValueReference vr_humans = (fmi3ValueReference)atoi(argv[3]);
    fmi3ValueReference vr_human_x = (fmi3ValueReference)atoi(argv[4]);
    fmi3ValueReference vr_u_x = (fmi3ValueReference)atoi(argv[5]);
    fmi3ValueReference vr_d_min = (fmi3ValueReference)atoi(argv[6]);
    fmi3ValueReference vr_config = (fmi3ValueReference)atoi(argv[7]);

    /* Refused at instantiation, with a message: event mode, a wrong token. */
    fmi3Instance refused = fmi3InstantiateCoSimulation("ev", token, NULL, false, true, true,
                                                       false, NULL, 0, NULL, logger, NULL);
    if (refused) {
        fprintf(stderr, "eventModeUsed = true was accepted\n");
        failures++;
        fmi3FreeInstance(refused);
    }
    refused = fmi3InstantiateCoSimulation("tok", "{not-the-token}", NULL, false, true, false,
                                          false, NULL, 0, NULL, logger, NULL);
    if (refused) {
        fprintf(stderr, "a wrong token was accepted\n");
        failures++;
        fmi3FreeInstance(refused);
    }

    fmi3Instance c = fmi3InstantiateCoSimulation("valgrind", token, NULL, false, true, false,
                                                 true, NULL, 0, NULL, logger, NULL);
    if (!c) {
        fprintf(stderr, "fmi3InstantiateCoSimulation failed\n");
        return 1;
    }
    uint64_t humans = HUMANS;
    EXPECT(fmi3SetUInt64(c, &vr_humans, 1, &humans, 1), fmi3OK);
    fmi3String config = "[safety]\nd_min = 1.5\n";
    EXPECT(fmi3SetString(c, &vr_config, 1, &config, 1), fmi3OK);
    EXPECT(fmi3EnterInitializationMode(c, false, 0.0, 0.0, false, 0.0), fmi3OK);
    fmi3Float64 seven = 7.0, bad_d_min = -1.0;
    EXPECT(fmi3SetFloat64(c, &vr_u_x, 1, &seven, 1), fmi3Error); /* outputs are not set */
    EXPECT(fmi3Reset(c), fmi3OK);
    EXPECT(fmi3SetUInt64(c, &vr_humans, 1, &humans, 1), fmi3OK);
    EXPECT(fmi3EnterInitializationMode(c, false, 0.0, 0.0, false, 0.0), fmi3OK);
    EXPECT(fmi3ExitInitializationMode(c), fmi3OK);
    fmi3Float64 xs[HUMANS + 1] = {0};
    EXPECT(fmi3SetFloat64(c, &vr_human_x, 1, xs, HUMANS + 1), fmi3Error); /* one too many */
    EXPECT(fmi3Reset(c), fmi3OK);
    EXPECT(fmi3SetUInt64(c, &vr_humans, 1, &humans, 1), fmi3OK);
    EXPECT(fmi3EnterInitializationMode(c, false, 0.0, 0.0, false, 0.0), fmi3OK);
    EXPECT(fmi3ExitInitializationMode(c), fmi3OK);
    EXPECT(fmi3EnterEventMode(c), fmi3Error); /* no event mode */
    EXPECT(fmi3Reset(c), fmi3OK);
    EXPECT(fmi3SetUInt64(c, &vr_humans, 1, &humans, 1), fmi3OK);
    EXPECT(fmi3EnterInitializationMode(c, false, 0.0, 0.0, false, 0.0), fmi3OK);
    EXPECT(fmi3ExitInitializationMode(c), fmi3OK);
    double t = 0.0;
    for (int k = 0; k < 20; k++) {
        for (int i = 0; i < HUMANS; i++) xs[i] = 1.0 + i - 0.05 * k;
        EXPECT(fmi3SetFloat64(c, &vr_human_x, 1, xs, HUMANS), fmi3OK);
        EXPECT(step(c, t, 0.1), fmi3OK);
        t += 0.1;
    }
    fmi3Float64 u = 0.0, back[HUMANS] = {0};
    EXPECT(fmi3GetFloat64(c, &vr_u_x, 1, &u, 1), fmi3OK);
    EXPECT(fmi3GetFloat64(c, &vr_human_x, 1, back, HUMANS), fmi3OK);
    /* State: get, serialize, corrupt one byte (refused), restore the good bytes. */
    fmi3FMUState s = NULL, r = NULL;
    size_t size = 0;
    EXPECT(fmi3GetFMUState(c, &s), fmi3OK);
    EXPECT(fmi3SerializedFMUStateSize(c, s, &size), fmi3OK);
    fmi3Byte *bytes = malloc(size);
    EXPECT(fmi3SerializeFMUState(c, s, bytes, size), fmi3OK);
    bytes[size / 2] ^= 0x20;
    EXPECT(fmi3DeserializeFMUState(c, bytes, size, &r), fmi3Error);
    EXPECT(fmi3SetFMUState(c, s), fmi3OK); /* leaves the Error state */
    bytes[size / 2] ^= 0x20;
    EXPECT(fmi3DeserializeFMUState(c, bytes, size, &r), fmi3OK);
    EXPECT(fmi3SetFMUState(c, r), fmi3OK);
    EXPECT(fmi3DeserializeFMUState(c, bytes, size - 3, &r), fmi3Error);
    EXPECT(fmi3SetFMUState(c, s), fmi3OK);
    EXPECT(fmi3SetFloat64(c, &vr_d_min, 1, &bad_d_min, 1), fmi3Error);
    EXPECT(fmi3SetFMUState(c, s), fmi3OK);
    EXPECT(step(c, t, 0.03), fmi3Error); /* does not divide dt */
    EXPECT(fmi3SetFMUState(c, s), fmi3OK);
    for (int k = 0; k < 5; k++) {
        EXPECT(step(c, t, 0.1), fmi3OK);
        t += 0.1;
    }
    EXPECT(fmi3FreeFMUState(c, &s), fmi3OK);
    EXPECT(fmi3FreeFMUState(c, &r), fmi3OK);
    free(bytes);
    EXPECT(fmi3Terminate(c), fmi3OK);
    fmi3FreeInstance(c);
    if (messages == 0) {
        fprintf(stderr, "no message was logged for the refused calls\n");
        failures++;
    }
    if (failures) {
        fprintf(stderr, "%d unexpected results\n", failures);
        return 1;
    }
    printf("FMI 3.0 glue under valgrind: all calls as expected\n");
    return 0;
}
