/* A bouncing ball with a kick, as an FMI 2.0 model-exchange FMU, hand-written for the tests.
 *
 *   h' = v, v' = -g; when h crosses 0 downwards: v := -e v, h := 0 (a state event);
 *   at t = t_kick: v := v + kick (a time event, announced through nextEventTime).
 *   vr 0 h (output, state)  1 v (output, state)  2 der(h)  3 der(v)
 *   vr 4 g  5 e  6 t_kick  7 kick (parameters)  8 bounces (output, counts state events)
 *   vr 9 max_bounces (parameter): the event update asks to end the simulation at that bounce
 */
#include <stdlib.h>
#include <string.h>
#include "fmi2Functions.h"

#define GUID "{b0a11e4d-7c1e-4f3a-9a55-0c0ffee0ba11}"
#define NVR 10

typedef struct {
    double r[NVR];
    double time;
    int kicked;
} Ball;

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }
fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String x[]) {
    return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid,
                              fmi2String resources, const fmi2CallbackFunctions *cb,
                              fmi2Boolean visible, fmi2Boolean logging) {
    Ball *b;
    if (!guid || strcmp(guid, GUID) != 0 || type != fmi2ModelExchange) return NULL;
    b = calloc(1, sizeof(Ball));
    if (!b) return NULL;
    b->r[0] = 1.0;
    b->r[4] = 9.81;
    b->r[5] = 0.8;
    b->r[6] = 0.1234;
    b->r[7] = 1.0;
    b->r[9] = 1e300;
    return b;
}
void fmi2FreeInstance(fmi2Component c) { free(c); }
fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean a, fmi2Real b, fmi2Real start,
                               fmi2Boolean d, fmi2Real e) {
    ((Ball *)c)->time = start;
    return fmi2OK;
}
fmi2Status fmi2EnterInitializationMode(fmi2Component c) { return fmi2OK; }
fmi2Status fmi2ExitInitializationMode(fmi2Component c) { return fmi2OK; }
fmi2Status fmi2Terminate(fmi2Component c) { return fmi2OK; }
fmi2Status fmi2Reset(fmi2Component c) { return fmi2Error; }

static void derive(Ball *b) {
    b->r[2] = b->r[1];
    b->r[3] = -b->r[4];
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real v[]) {
    Ball *b = c;
    derive(b);
    for (size_t i = 0; i < n; i++) {
        if (vr[i] >= NVR) return fmi2Error;
        v[i] = b->r[vr[i]];
    }
    return fmi2OK;
}
fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                       const fmi2Real v[]) {
    Ball *b = c;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] < 4 || vr[i] == 8 || vr[i] > 9) return fmi2Error;
        b->r[vr[i]] = v[i];
    }
    return fmi2OK;
}
fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                          fmi2Integer v[]) { return n ? fmi2Error : fmi2OK; }
fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                          fmi2Boolean v[]) { return n ? fmi2Error : fmi2OK; }
fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                         fmi2String v[]) { return n ? fmi2Error : fmi2OK; }
fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                          const fmi2Integer v[]) { return n ? fmi2Error : fmi2OK; }
fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                          const fmi2Boolean v[]) { return n ? fmi2Error : fmi2OK; }
fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                         const fmi2String v[]) { return n ? fmi2Error : fmi2OK; }
fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *s) { return fmi2Error; }
fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s) { return fmi2Error; }
fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *s) { return fmi2Error; }
fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t *n) {
    return fmi2Error;
}
fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte b[], size_t n) {
    return fmi2Error;
}
fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t n,
                                   fmi2FMUstate *s) { return fmi2Error; }
fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[], size_t nu,
                                        const fmi2ValueReference z[], size_t nz,
                                        const fmi2Real dv[], fmi2Real dz[]) { return fmi2Error; }

fmi2Status fmi2EnterEventMode(fmi2Component c) { return fmi2OK; }
fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo *e) {
    Ball *b = c;
    memset(e, 0, sizeof(*e));
    if (b->r[0] <= 0 && b->r[1] < 0) { /* the bounce */
        b->r[0] = 0.0;
        b->r[1] = -b->r[5] * b->r[1];
        b->r[8] += 1;
        e->valuesOfContinuousStatesChanged = fmi2True;
        if (b->r[8] >= b->r[9]) e->terminateSimulation = fmi2True;
    }
    if (!b->kicked && b->time >= b->r[6]) {
        b->r[1] += b->r[7];
        b->kicked = 1;
        e->valuesOfContinuousStatesChanged = fmi2True;
    }
    if (!b->kicked) {
        e->nextEventTimeDefined = fmi2True;
        e->nextEventTime = b->r[6];
    }
    return fmi2OK;
}
fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c) { return fmi2OK; }
fmi2Status fmi2CompletedIntegratorStep(fmi2Component c, fmi2Boolean noSet, fmi2Boolean *enter,
                                       fmi2Boolean *terminate) {
    *enter = fmi2False;
    *terminate = fmi2False;
    return fmi2OK;
}
fmi2Status fmi2SetTime(fmi2Component c, fmi2Real t) {
    ((Ball *)c)->time = t;
    return fmi2OK;
}
fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t nx) {
    if (nx != 2) return fmi2Error;
    ((Ball *)c)->r[0] = x[0];
    ((Ball *)c)->r[1] = x[1];
    return fmi2OK;
}
fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real dx[], size_t nx) {
    if (nx != 2) return fmi2Error;
    derive(c);
    dx[0] = ((Ball *)c)->r[2];
    dx[1] = ((Ball *)c)->r[3];
    return fmi2OK;
}
fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real z[], size_t nz) {
    if (nz != 1) return fmi2Error;
    z[0] = ((Ball *)c)->r[0];
    return fmi2OK;
}
fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t nx) {
    if (nx != 2) return fmi2Error;
    x[0] = ((Ball *)c)->r[0];
    x[1] = ((Ball *)c)->r[1];
    return fmi2OK;
}
fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real x[], size_t nx) {
    for (size_t i = 0; i < nx; i++) x[i] = 1.0;
    return fmi2OK;
}
