/* Drives the FMU's shared library through its fmi2 functions under valgrind
 * (scripts/test.d/35-fmu-valgrind.sh): a run of steps, states got, serialized, corrupted (refused),
 * restored, refused calls (an output set, a stop time before the start, a wrong step), every
 * instance freed. Exit 0 when every call returned what it should; valgrind adds memory errors
 * and leaks. Usage: valgrind_driver LIBRARY GUID VR_ROBOT_X VR_U_X VR_D_MIN */
#define _POSIX_C_SOURCE 200809L
#include "driver.h"
#include <dlfcn.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

typedef void *fmi2Component;
typedef void *fmi2FMUstate;
typedef unsigned int fmi2ValueReference;
typedef double fmi2Real;
typedef int fmi2Boolean;
typedef char fmi2Byte;
typedef enum { fmi2OK, fmi2Warning, fmi2Discard, fmi2Error, fmi2Fatal, fmi2Pending } fmi2Status;
typedef struct {
    void (*logger)(void *, const char *, fmi2Status, const char *, const char *, ...);
    void *(*allocateMemory)(size_t, size_t);
    void (*freeMemory)(void *);
    void (*stepFinished)(void *, fmi2Status);
    void *componentEnvironment;
} fmi2CallbackFunctions;

/* The functions, loaded by dlopen from the path given, as an importer loads an FMU's binary. */
#define FMI2_FUNCTIONS(X)                                                                      \
    X(fmi2Component, fmi2Instantiate, (const char *, int, const char *, const char *,          \
                                       const fmi2CallbackFunctions *, fmi2Boolean, fmi2Boolean)) \
    X(void, fmi2FreeInstance, (fmi2Component))                                                 \
    X(fmi2Status, fmi2SetupExperiment,                                                         \
      (fmi2Component, fmi2Boolean, fmi2Real, fmi2Real, fmi2Boolean, fmi2Real))                 \
    X(fmi2Status, fmi2EnterInitializationMode, (fmi2Component))                                \
    X(fmi2Status, fmi2ExitInitializationMode, (fmi2Component))                                 \
    X(fmi2Status, fmi2DoStep, (fmi2Component, fmi2Real, fmi2Real, fmi2Boolean))                \
    X(fmi2Status, fmi2SetReal,                                                                 \
      (fmi2Component, const fmi2ValueReference *, size_t, const fmi2Real *))                   \
    X(fmi2Status, fmi2GetReal, (fmi2Component, const fmi2ValueReference *, size_t, fmi2Real *)) \
    X(fmi2Status, fmi2GetFMUstate, (fmi2Component, fmi2FMUstate *))                            \
    X(fmi2Status, fmi2SetFMUstate, (fmi2Component, fmi2FMUstate))                              \
    X(fmi2Status, fmi2FreeFMUstate, (fmi2Component, fmi2FMUstate *))                           \
    X(fmi2Status, fmi2SerializedFMUstateSize, (fmi2Component, fmi2FMUstate, size_t *))         \
    X(fmi2Status, fmi2SerializeFMUstate, (fmi2Component, fmi2FMUstate, fmi2Byte *, size_t))    \
    X(fmi2Status, fmi2DeSerializeFMUstate,                                                     \
      (fmi2Component, const fmi2Byte *, size_t, fmi2FMUstate *))                               \
    X(fmi2Status, fmi2Reset, (fmi2Component))

FMI2_FUNCTIONS(DECLARE)
DEFINE_LOAD(FMI2_FUNCTIONS)

static void logger(void *env, const char *name, fmi2Status status, const char *category,
                   const char *message, ...) {
    (void)env;
    (void)name;
    (void)status;
    (void)category;
    (void)message; /* formatting is the FMU's: messages are complete strings */
}

int main(int argc, char **argv) {
    if (argc != 6) {
        fprintf(stderr, "usage: %s LIBRARY GUID VR_ROBOT_X VR_U_X VR_D_MIN\n", argv[0]);
        return 2;
    }
    if (!load(argv[1])) return 1;
    const char *guid = argv[2];
    fmi2ValueReference vr_robot_x = (fmi2ValueReference)atoi(argv[3]);
    fmi2ValueReference vr_u_x = (fmi2ValueReference)atoi(argv[4]);
    fmi2ValueReference vr_d_min = (fmi2ValueReference)atoi(argv[5]);
    fmi2CallbackFunctions cb = {logger, calloc, free, NULL, NULL};
    fmi2Component c = fmi2Instantiate("valgrind", 1 /* CoSimulation */, guid, NULL, &cb, 0, 1);
    if (!c) {
        fprintf(stderr, "fmi2Instantiate failed\n");
        return 1;
    }
    /* A stop time before the start is refused; then a proper experiment. */
    EXPECT(fmi2SetupExperiment(c, 0, 0.0, 1.0, 1, 0.5), fmi2Error);
    EXPECT(fmi2Reset(c), fmi2OK);
    EXPECT(fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0), fmi2OK);
    EXPECT(fmi2EnterInitializationMode(c), fmi2OK);
    fmi2Real seven = 7.0, bad_d_min = -1.0;
    EXPECT(fmi2SetReal(c, &vr_u_x, 1, &seven), fmi2Error); /* outputs are not set */
    EXPECT(fmi2Reset(c), fmi2OK);
    EXPECT(fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0), fmi2OK);
    EXPECT(fmi2EnterInitializationMode(c), fmi2OK);
    EXPECT(fmi2ExitInitializationMode(c), fmi2OK);
    double t = 0.0;
    for (int k = 0; k < 20; k++) {
        fmi2Real x = -5.0 + 0.1 * k;
        EXPECT(fmi2SetReal(c, &vr_robot_x, 1, &x), fmi2OK);
        EXPECT(fmi2DoStep(c, t, 0.1, 1), fmi2OK);
        t += 0.1;
    }
    fmi2Real u = 0.0;
    EXPECT(fmi2GetReal(c, &vr_u_x, 1, &u), fmi2OK);
    /* State: get, serialize, corrupt one byte (refused), restore the good bytes. */
    fmi2FMUstate s = NULL, r = NULL;
    size_t size = 0;
    EXPECT(fmi2GetFMUstate(c, &s), fmi2OK);
    EXPECT(fmi2SerializedFMUstateSize(c, s, &size), fmi2OK);
    fmi2Byte *bytes = malloc(size);
    EXPECT(fmi2SerializeFMUstate(c, s, bytes, size), fmi2OK);
    bytes[size / 2] ^= 0x20;
    EXPECT(fmi2DeSerializeFMUstate(c, bytes, size, &r), fmi2Error);
    EXPECT(fmi2SetFMUstate(c, s), fmi2OK); /* leaves the Error state */
    bytes[size / 2] ^= 0x20;
    EXPECT(fmi2DeSerializeFMUstate(c, bytes, size, &r), fmi2OK);
    EXPECT(fmi2SetFMUstate(c, r), fmi2OK);
    EXPECT(fmi2DeSerializeFMUstate(c, bytes, size - 3, &r), fmi2Error);
    EXPECT(fmi2SetFMUstate(c, s), fmi2OK);
    EXPECT(fmi2SetReal(c, &vr_d_min, 1, &bad_d_min), fmi2Error);
    EXPECT(fmi2SetFMUstate(c, s), fmi2OK);
    EXPECT(fmi2DoStep(c, t, 0.03, 1), fmi2Error); /* does not divide dt */
    EXPECT(fmi2SetFMUstate(c, s), fmi2OK);
    for (int k = 0; k < 5; k++) {
        EXPECT(fmi2DoStep(c, t, 0.1, 1), fmi2OK);
        t += 0.1;
    }
    EXPECT(fmi2FreeFMUstate(c, &s), fmi2OK);
    EXPECT(fmi2FreeFMUstate(c, &r), fmi2OK);
    free(bytes);
    fmi2FreeInstance(c);
    if (failures) {
        fprintf(stderr, "%d unexpected results\n", failures);
        return 1;
    }
    printf("FMU glue under valgrind: all calls as expected\n");
    return 0;
}
