/* Test FMU "stair" (after the Modelica Reference FMU Stair): an Integer output ``counter``
 * that starts at 1 and goes up by one at every whole second. The step in which it would
 * reach ``terminate_at`` is not taken: doStep returns fmi2Discard and
 * fmi2GetBooleanStatus(fmi2Terminated) reports true, the FMI 2.0 way of ending a
 * simulation from inside the FMU (as the Reference FMU does at counter = 10).
 *
 * Integer vr 0 counter       output
 * Integer vr 1 terminate_at  parameter (fixed), default 10
 */
#define N_REAL 0
#define N_INTEGER 2
#define N_BOOLEAN 0
#include "c_fmu.h"

static void defaults(Instance *s) {
    s->i[0] = 1;
    s->i[1] = 10;
}
static void calculate(Instance *s) {}
static fmi2Status check_integer(Instance *s, fmi2ValueReference vr, fmi2Integer v) {
    return fmi2OK;
}
static fmi2Status step(Instance *s, fmi2Real t, fmi2Real h) {
    /* whole seconds passed by the end of the step (1e-9: steps that land on a second) */
    int next = (int)floor(t + h + 1e-9) + 1;
    if (next >= s->i[1]) {
        s->terminated = fmi2True;
        LOG(s, fmi2Discard, "counter reaches %d at t=%g: simulation terminated", next, t + h);
        return fmi2Discard;
    }
    s->i[0] = next;
    return fmi2OK;
}
