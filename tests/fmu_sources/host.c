/* A minimal FMI 2.0 co-simulation host, as a C tool would be: load the FMU's library,
 * instantiate, set up, initialise, step, read one Real, terminate, free, exit.
 *
 *   host LIBRARY GUID RESOURCE_URI STEPS STEP VR
 *
 * Prints "stepped N steps; vr VR = VALUE" and exits 0 when every call succeeds. FMI log
 * messages go to stderr; logging is enabled only when HOST_LOGGING is set (as FMPy enables
 * it only with debug_logging).
 *
 * After the last fmi2FreeInstance it calls the library's finalizePythonInterpreter() when
 * the library has one (a pythonfmu FMU): pythonfmu 0.7 resets its interpreter state twice at
 * exit (a namespace-scope shared_ptr, destroyed by the C++ static destructors and reset again
 * by the library's destructor function), which corrupts the heap and aborts the process
 * (glibc: "free(): corrupted unsorted chunks"). Releasing that state before exit avoids it;
 * HOST_NO_FINALIZE leaves the call out. */
#include <dlfcn.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>

#include "fmi2Functions.h"

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status,
                   fmi2String category, fmi2String message, ...) {
    va_list args;
    (void)env;
    va_start(args, message);
    fprintf(stderr, "FMI log %s [%s] status %d: ", name ? name : "", category ? category : "",
            (int)status);
    vfprintf(stderr, message, args);
    fputc('\n', stderr);
    va_end(args);
}

#define LOAD(f)                                              \
    f##TYPE *f = (f##TYPE *)dlsym(lib, #f);                  \
    if (!f) {                                                \
        fprintf(stderr, "host: %s is missing\n", #f);        \
        return 3;                                            \
    }

#define CHECK(call, code)                                    \
    if ((call) > fmi2Warning) {                              \
        fprintf(stderr, "host: %s failed\n", #call);         \
        return code;                                         \
    }

int main(int argc, char **argv) {
    if (argc != 7) {
        fprintf(stderr, "usage: host LIBRARY GUID RESOURCE_URI STEPS STEP VR\n");
        return 2;
    }
    void *lib = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
    if (!lib) {
        fprintf(stderr, "host: dlopen: %s\n", dlerror());
        return 3;
    }
    LOAD(fmi2Instantiate)
    LOAD(fmi2SetupExperiment)
    LOAD(fmi2EnterInitializationMode)
    LOAD(fmi2ExitInitializationMode)
    LOAD(fmi2DoStep)
    LOAD(fmi2GetReal)
    LOAD(fmi2Terminate)
    LOAD(fmi2FreeInstance)
    fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};
    fmi2Component c = fmi2Instantiate("host", fmi2CoSimulation, argv[2], argv[3], &callbacks,
                                      fmi2False, getenv("HOST_LOGGING") != NULL);
    if (!c) {
        fprintf(stderr, "host: fmi2Instantiate failed\n");
        return 4;
    }
    int steps = atoi(argv[4]);
    double h = atof(argv[5]);
    fmi2ValueReference vr = (fmi2ValueReference)strtoul(argv[6], NULL, 10);
    fmi2Real value = 0.0;
    CHECK(fmi2SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2False, 0.0), 5)
    CHECK(fmi2EnterInitializationMode(c), 5)
    CHECK(fmi2ExitInitializationMode(c), 5)
    for (int n = 0; n < steps; n++) CHECK(fmi2DoStep(c, n * h, h, fmi2True), 6)
    CHECK(fmi2GetReal(c, &vr, 1, &value), 7)
    CHECK(fmi2Terminate(c), 8)
    fmi2FreeInstance(c);
    if (!getenv("HOST_NO_FINALIZE")) {
        void (*finalize)(void) = (void (*)(void))dlsym(lib, "finalizePythonInterpreter");
        if (finalize) finalize();
    }
    printf("stepped %d steps; vr %u = %.17g\n", steps, (unsigned)vr, value);
    return 0;
}
