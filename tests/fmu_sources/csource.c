/* Test FMU "csource": y = amplitude sin(2 pi frequency t), t the FMU's time (no inputs).
 * Real vr 0 y output, vr 1 amplitude, vr 2 frequency (tunable parameters, default 1). */
#define N_REAL 3
#define N_INTEGER 0
#define N_BOOLEAN 0
#include "c_fmu.h"

static void defaults(Instance *s) { s->r[1] = s->r[2] = 1.0; }
static void calculate(Instance *s) { s->r[0] = s->r[1] * sin(2.0 * M_PI * s->r[2] * s->time); }
static fmi2Status check_integer(Instance *s, fmi2ValueReference vr, fmi2Integer v) {
    return fmi2OK;
}
static fmi2Status step(Instance *s, fmi2Real t, fmi2Real h) { return fmi2OK; }
