/* Test FMU "cgain": y = k u at all times (direct feedthrough).
 * Real vr 0 u input, vr 1 y output, vr 2 k (tunable parameter, default 1). */
#define N_REAL 3
#define N_INTEGER 0
#define N_BOOLEAN 0
#include "c_fmu.h"

static void defaults(Instance *s) { s->r[2] = 1.0; }
static void calculate(Instance *s) { s->r[1] = s->r[2] * s->r[0]; }
static fmi2Status check_integer(Instance *s, fmi2ValueReference vr, fmi2Integer v) {
    return fmi2OK;
}
static fmi2Status step(Instance *s, fmi2Real t, fmi2Real h) { return fmi2OK; }
