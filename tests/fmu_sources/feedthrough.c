/* Test FMU "feedthrough" (after the Modelica Reference FMU Feedthrough): every output equals
 * its input at all times, one pair per type, so each output depends on its own input only
 * (ModelStructure lists that). The Enumeration input accepts 1..3 only: any other value
 * makes fmi2SetInteger log and return fmi2Error.
 *
 * Real    vr 0 real_in   input      vr 1 real_out  output
 * Real    vr 2 fixed_parameter (fixed)   vr 3 tunable_parameter (tunable)
 * Integer vr 0 int_in    input      vr 1 int_out   output
 * Integer vr 2 enum_in   input (Enumeration 1..3)   vr 3 enum_out output
 * Boolean vr 0 bool_in   input      vr 1 bool_out  output
 */
#define N_REAL 4
#define N_INTEGER 4
#define N_BOOLEAN 2
#include "c_fmu.h"

static void defaults(Instance *s) { s->i[2] = s->i[3] = 1; }
static void calculate(Instance *s) {
    s->r[1] = s->r[0];
    s->i[1] = s->i[0];
    s->i[3] = s->i[2];
    s->b[1] = s->b[0];
}
static fmi2Status check_integer(Instance *s, fmi2ValueReference vr, fmi2Integer v) {
    if (vr == 2 && (v < 1 || v > 3)) {
        LOG(s, fmi2Error, "enum_in = %d is not an item of the enumeration (1, 2, 3)", (int)v);
        return fmi2Error;
    }
    return fmi2OK;
}
static fmi2Status step(Instance *s, fmi2Real t, fmi2Real h) { return fmi2OK; }
