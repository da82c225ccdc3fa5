/* Shared body of the small C co-simulation FMUs of the tests (stair, feedthrough, csource,
 * clag, cgain): life cycle, batched getters and setters by value reference, the status
 * queries, and stubs for the optional FMI 2.0 functions.
 *
 * A model file defines N_REAL, N_INTEGER, N_BOOLEAN (how many value references of each type
 * it uses, numbered from 0 per type) and these hooks, then includes this file:
 *
 *   static void defaults(Instance *s);                  start values
 *   static void calculate(Instance *s);                 outputs computed from inputs (any time)
 *   static fmi2Status check_integer(Instance *s, fmi2ValueReference vr, fmi2Integer v);
 *   static fmi2Status step(Instance *s, fmi2Real t, fmi2Real h);
 *
 * Messages go to the host's logger as printf-style strings (the host must format them).
 * Built by the tests (tests/c_fmus.py) with the host C compiler and FMPy's FMI 2.0 headers.
 */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

typedef struct {
    fmi2CallbackLogger logger;
    fmi2ComponentEnvironment env;
    char name[128];
    fmi2Real time, stop_time;
    fmi2Boolean terminated;
    fmi2Real r[N_REAL + 1];
    fmi2Integer i[N_INTEGER + 1];
    fmi2Boolean b[N_BOOLEAN + 1];
} Instance;

static void defaults(Instance *s);
static void calculate(Instance *s);
static fmi2Status check_integer(Instance *s, fmi2ValueReference vr, fmi2Integer v);
static fmi2Status step(Instance *s, fmi2Real t, fmi2Real h);

#define LOG(s, status, ...)                                                            \
    do {                                                                               \
        if ((s)->logger) (s)->logger((s)->env, (s)->name, (status), "logStatusError", \
                                     __VA_ARGS__);                                     \
    } while (0)

static void reset_instance(Instance *s) {
    s->time = 0.0;
    s->stop_time = INFINITY;
    s->terminated = fmi2False;
    memset(s->r, 0, sizeof(s->r));
    memset(s->i, 0, sizeof(s->i));
    memset(s->b, 0, sizeof(s->b));
    defaults(s);
}

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cat[]) {
    return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String res,
                              const fmi2CallbackFunctions *cb, fmi2Boolean visible,
                              fmi2Boolean loggingOn) {
    if (type != fmi2CoSimulation) return NULL;
    Instance *s = (Instance *)calloc(1, sizeof(Instance));
    if (!s) return NULL;
    s->logger = cb ? cb->logger : NULL;
    s->env = cb ? cb->componentEnvironment : NULL;
    strncpy(s->name, name ? name : "fmu", sizeof(s->name) - 1);
    reset_instance(s);
    return s;
}

void fmi2FreeInstance(fmi2Component c) { free(c); }

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean td, fmi2Real tol, fmi2Real t0,
                               fmi2Boolean sd, fmi2Real t1) {
    Instance *s = (Instance *)c;
    s->time = t0;
    s->stop_time = sd ? t1 : INFINITY;
    return fmi2OK;
}
fmi2Status fmi2EnterInitializationMode(fmi2Component c) { return fmi2OK; }
fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    calculate((Instance *)c);
    return fmi2OK;
}
fmi2Status fmi2Terminate(fmi2Component c) { return fmi2OK; }
fmi2Status fmi2Reset(fmi2Component c) {
    reset_instance((Instance *)c);
    return fmi2OK;
}

#define CHECK_VR(s, vr, n, what)                                                   \
    if ((vr) >= (n)) {                                                             \
        LOG(s, fmi2Error, "%s: no %s variable with value reference %u", (s)->name, \
            what, (unsigned)(vr));                                                 \
        return fmi2Error;                                                          \
    }

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real v[]) {
    Instance *s = (Instance *)c;
    calculate(s);
    for (size_t k = 0; k < n; k++) {
        CHECK_VR(s, vr[k], N_REAL, "Real");
        v[k] = s->r[vr[k]];
    }
    return fmi2OK;
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                          fmi2Integer v[]) {
    Instance *s = (Instance *)c;
    calculate(s);
    for (size_t k = 0; k < n; k++) {
        CHECK_VR(s, vr[k], N_INTEGER, "Integer");
        v[k] = s->i[vr[k]];
    }
    return fmi2OK;
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                          fmi2Boolean v[]) {
    Instance *s = (Instance *)c;
    calculate(s);
    for (size_t k = 0; k < n; k++) {
        CHECK_VR(s, vr[k], N_BOOLEAN, "Boolean");
        v[k] = s->b[vr[k]];
    }
    return fmi2OK;
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                         fmi2String v[]) {
    return n ? fmi2Error : fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                       const fmi2Real v[]) {
    Instance *s = (Instance *)c;
    for (size_t k = 0; k < n; k++) {
        CHECK_VR(s, vr[k], N_REAL, "Real");
        s->r[vr[k]] = v[k];
    }
    return fmi2OK;
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                          const fmi2Integer v[]) {
    Instance *s = (Instance *)c;
    for (size_t k = 0; k < n; k++) {
        CHECK_VR(s, vr[k], N_INTEGER, "Integer");
        if (check_integer(s, vr[k], v[k]) != fmi2OK) return fmi2Error;
        s->i[vr[k]] = v[k];
    }
    return fmi2OK;
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                          const fmi2Boolean v[]) {
    Instance *s = (Instance *)c;
    for (size_t k = 0; k < n; k++) {
        CHECK_VR(s, vr[k], N_BOOLEAN, "Boolean");
        s->b[vr[k]] = v[k];
    }
    return fmi2OK;
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                         const fmi2String v[]) {
    return n ? fmi2Error : fmi2OK;
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean noPrior) {
    Instance *s = (Instance *)c;
    if (s->terminated) {
        LOG(s, fmi2Error, "%s: doStep after the FMU terminated", s->name);
        return fmi2Error;
    }
    fmi2Status status = step(s, t, h);
    if (status <= fmi2Warning) s->time = t + h;
    return status;
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind k, fmi2Status *v) {
    return fmi2Discard;
}
fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind k, fmi2Real *v) {
    if (k != fmi2LastSuccessfulTime) return fmi2Discard;
    *v = ((Instance *)c)->time;
    return fmi2OK;
}
fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind k, fmi2Integer *v) {
    return fmi2Discard;
}
fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind k, fmi2Boolean *v) {
    if (k != fmi2Terminated) return fmi2Discard;
    *v = ((Instance *)c)->terminated;
    return fmi2OK;
}
fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind k, fmi2String *v) {
    return fmi2Discard;
}

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *st) { return fmi2Error; }
fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate st) { return fmi2Error; }
fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *st) { return fmi2Error; }
fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate st, size_t *n) {
    return fmi2Error;
}
fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate st, fmi2Byte b[], size_t n) {
    return fmi2Error;
}
fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t n,
                                   fmi2FMUstate *st) {
    return fmi2Error;
}
fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[], size_t nu,
                                        const fmi2ValueReference z[], size_t nz,
                                        const fmi2Real dz[], fmi2Real du[]) {
    return fmi2Error;
}
fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                       const fmi2Integer o[], const fmi2Real v[]) {
    return fmi2Error;
}
fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                        const fmi2Integer o[], fmi2Real v[]) {
    return fmi2Error;
}
fmi2Status fmi2CancelStep(fmi2Component c) { return fmi2Error; }
