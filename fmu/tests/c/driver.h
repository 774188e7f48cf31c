/* What both FMU drivers under valgrind share (valgrind_driver.c for fmi2, valgrind_driver3.c
 * for fmi3): loading the binary by path as an importer does, and counting unexpected
 * results. Each driver lists its functions in an X-macro FUNCTIONS(X) of (ret, name, args). */
#ifndef SAFEHRI_FMU_DRIVER_H
#define SAFEHRI_FMU_DRIVER_H
#include <dlfcn.h>
#include <stdio.h>

#define DECLARE(ret, name, args) static ret(*name) args;

/* Opens `path` and loads every function of FUNCTIONS; 0 (with the reason) if one is missing. */
#define DEFINE_LOAD(FUNCTIONS)                                               \
    static int load(const char *path) {                                      \
        void *lib = dlopen(path, RTLD_NOW | RTLD_LOCAL);                     \
        if (!lib) {                                                          \
            fprintf(stderr, "dlopen %s: %s\n", path, dlerror());             \
            return 0;                                                        \
        }                                                                    \
        FUNCTIONS(LOAD_ONE)                                                  \
        return 1;                                                            \
    }
#define LOAD_ONE(ret, name, args)                                            \
    *(void **)(&name) = dlsym(lib, #name);                                   \
    if (!name) {                                                             \
        fprintf(stderr, "%s: no symbol %s\n", path, #name);                  \
        return 0;                                                            \
    }

static int failures = 0;
/* A call whose status is not `want` counts as a failure, with where and what it returned. */
#define EXPECT(call, want)                                                                  \
    do {                                                                                    \
        int got_ = (int)(call);                                                             \
        if (got_ != (int)(want)) {                                                          \
            fprintf(stderr, "%s:%d: %s returned %d, expected %d\n", __FILE__, __LINE__, #call, \
                    got_, (int)(want));                                                     \
            failures++;                                                                     \
        }                                                                                   \
    } while (0)

#endif
