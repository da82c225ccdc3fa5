/* Test FMU "clag": discrete first-order lag y <- y + a (k u - y) per step. The state y is an
 * output with initial="exact", so its start value can be set before the run.
 * Real vr 0 u input, vr 1 y output (start 0), vr 2 k (default 1), vr 3 a (default 0.5). */
#define N_REAL 4
#define N_INTEGER 0
#define N_BOOLEAN 0
#include "c_fmu.h"

static void defaults(Instance *s) {
    s->r[2] = 1.0;
    s->r[3] = 0.5;
}
static void calculate(Instance *s) {}
static fmi2Status check_integer(Instance *s, fmi2ValueReference vr, fmi2Integer v) {
    return fmi2OK;
}
static fmi2Status step(Instance *s, fmi2Real t, fmi2Real h) {
    s->r[1] = s->r[1] + s->r[3] * (s->r[2] * s->r[0] - s->r[1]);
    return fmi2OK;
}
