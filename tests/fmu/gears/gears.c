/* A level driven by discrete inputs, as an FMI 2.0 model-exchange FMU that keeps FMI's modes.
 * Hand-written against FMPy's FMI 2.0 headers for the tests.
 *
 *   x' = u + (on ? gear * rate : 0)      (piecewise linear: every method integrates it exactly)
 *   Real     vr 0 x (output, the state)   1 der(x)   2 u (continuous input)
 *            vr 3 rate (discrete input)   4 stop_at (s)   5 x_stop (parameters)
 *            vr 6 events (output): the event updates since initialization
 *   Integer  vr 0 gear (discrete input)   1 gear_out (output) = gear
 *   Boolean  vr 0 on (discrete input)     1 on_out (output) = on
 *   event indicator  x - x_stop
 *
 * It refuses what FMI 2.0 refuses (section 3.2.3): a discrete input set outside
 * initialization and event mode, a parameter set after initialization, and the mode
 * functions called out of turn; each answers Error with a log message. The event update asks
 * to end the simulation at t = stop_at (a time event it announces) and when x reaches x_stop
 * (a state event).
 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "fmi2Functions.h"

#define GUID "{6a1f0c2e-3b4d-4e5f-8a9b-0c1d2e3f4a51}"
#define NR 7

enum { INSTANTIATED, INITIALIZATION, EVENT, CONTINUOUS };
static const char *MODES[] = {"instantiated", "initialization", "event", "continuous-time"};

typedef struct {
    fmi2Real r[NR];
    fmi2Integer gear;
    fmi2Boolean on;
    fmi2Real time;
    int mode;
    fmi2CallbackFunctions cb;
    char name[64];
} Gears;

static fmi2Status refuse(Gears *g, const char *call, const char *what) {
    char text[256];
    snprintf(text, sizeof text, "%s: %s in %s mode", call, what, MODES[g->mode]);
    if (g->cb.logger) g->cb.logger(g->cb.componentEnvironment, g->name, fmi2Error, "error", text);
    return fmi2Error;
}

static int discrete_allowed(Gears *g) { return g->mode != CONTINUOUS; }

static void derive(Gears *g) { g->r[1] = g->r[2] + (g->on ? g->gear * g->r[3] : 0.0); }

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }
fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String x[]) {
    return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid,
                              fmi2String resources, const fmi2CallbackFunctions *cb,
                              fmi2Boolean visible, fmi2Boolean logging) {
    Gears *g;
    if (!guid || strcmp(guid, GUID) != 0 || type != fmi2ModelExchange) return NULL;
    g = calloc(1, sizeof(Gears));
    if (!g) return NULL;
    g->cb = *cb;
    snprintf(g->name, sizeof g->name, "%s", name ? name : "gears");
    g->r[3] = 1.0;
    g->r[4] = 1e300;
    g->r[5] = 1e300;
    g->gear = 1;
    g->mode = INSTANTIATED;
    return g;
}
void fmi2FreeInstance(fmi2Component c) { free(c); }
fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean a, fmi2Real b, fmi2Real start,
                               fmi2Boolean d, fmi2Real e) {
    ((Gears *)c)->time = start;
    return fmi2OK;
}
fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    Gears *g = c;
    if (g->mode != INSTANTIATED) return refuse(g, "fmi2EnterInitializationMode", "called");
    g->mode = INITIALIZATION;
    return fmi2OK;
}
fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    Gears *g = c;
    if (g->mode != INITIALIZATION) return refuse(g, "fmi2ExitInitializationMode", "called");
    g->mode = EVENT;
    return fmi2OK;
}
fmi2Status fmi2Terminate(fmi2Component c) { return fmi2OK; }
fmi2Status fmi2Reset(fmi2Component c) { return fmi2Error; }

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real v[]) {
    Gears *g = c;
    derive(g);
    for (size_t i = 0; i < n; i++) {
        if (vr[i] >= NR) return fmi2Error;
        v[i] = g->r[vr[i]];
    }
    return fmi2OK;
}
fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                       const fmi2Real v[]) {
    Gears *g = c;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] == 3 && !discrete_allowed(g))
            return refuse(g, "fmi2SetReal", "the discrete input rate set");
        if ((vr[i] == 4 || vr[i] == 5) && g->mode > INITIALIZATION)
            return refuse(g, "fmi2SetReal", "a fixed parameter set");
        if (vr[i] < 2 || vr[i] > 5) return refuse(g, "fmi2SetReal", "a variable that is no input set");
        g->r[vr[i]] = v[i];
    }
    return fmi2OK;
}
fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                          fmi2Integer v[]) {
    for (size_t i = 0; i < n; i++) {
        if (vr[i] > 1) return fmi2Error;
        v[i] = ((Gears *)c)->gear;
    }
    return fmi2OK;
}
fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                          fmi2Boolean v[]) {
    for (size_t i = 0; i < n; i++) {
        if (vr[i] > 1) return fmi2Error;
        v[i] = ((Gears *)c)->on;
    }
    return fmi2OK;
}
fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                         fmi2String v[]) { return n ? fmi2Error : fmi2OK; }
fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                          const fmi2Integer v[]) {
    Gears *g = c;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] != 0) return refuse(g, "fmi2SetInteger", "a variable that is no input set");
        if (!discrete_allowed(g)) return refuse(g, "fmi2SetInteger", "the discrete input gear set");
        g->gear = v[i];
    }
    return fmi2OK;
}
fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                          const fmi2Boolean v[]) {
    Gears *g = c;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] != 0) return refuse(g, "fmi2SetBoolean", "a variable that is no input set");
        if (!discrete_allowed(g)) return refuse(g, "fmi2SetBoolean", "the discrete input on set");
        g->on = v[i];
    }
    return fmi2OK;
}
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

fmi2Status fmi2EnterEventMode(fmi2Component c) {
    Gears *g = c;
    if (g->mode != CONTINUOUS) return refuse(g, "fmi2EnterEventMode", "called");
    g->mode = EVENT;
    return fmi2OK;
}
fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo *e) {
    Gears *g = c;
    if (g->mode != EVENT) return refuse(g, "fmi2NewDiscreteStates", "called");
    memset(e, 0, sizeof(*e));
    g->r[6] += 1;
    if (g->time >= g->r[4] - 1e-12 * (g->r[4] > 1 ? g->r[4] : 1)) {
        e->terminateSimulation = fmi2True;
        if (g->cb.logger)
            g->cb.logger(g->cb.componentEnvironment, g->name, fmi2OK, "log", "t reached stop_at");
    } else if (g->r[4] < 1e300) {
        e->nextEventTimeDefined = fmi2True;
        e->nextEventTime = g->r[4];
    }
    if (g->r[0] >= g->r[5]) {
        e->terminateSimulation = fmi2True;
        if (g->cb.logger)
            g->cb.logger(g->cb.componentEnvironment, g->name, fmi2OK, "log", "x reached x_stop");
    }
    return fmi2OK;
}
fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c) {
    Gears *g = c;
    if (g->mode != EVENT) return refuse(g, "fmi2EnterContinuousTimeMode", "called");
    g->mode = CONTINUOUS;
    return fmi2OK;
}
fmi2Status fmi2CompletedIntegratorStep(fmi2Component c, fmi2Boolean noSet, fmi2Boolean *enter,
                                       fmi2Boolean *terminate) {
    Gears *g = c;
    if (g->mode != CONTINUOUS) return refuse(g, "fmi2CompletedIntegratorStep", "called");
    *enter = fmi2False;
    *terminate = fmi2False;
    return fmi2OK;
}
fmi2Status fmi2SetTime(fmi2Component c, fmi2Real t) {
    ((Gears *)c)->time = t;
    return fmi2OK;
}
fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t nx) {
    Gears *g = c;
    if (nx != 1) return refuse(g, "fmi2SetContinuousStates", "a wrong nx given");
    g->r[0] = x[0];
    return fmi2OK;
}
fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real dx[], size_t nx) {
    Gears *g = c;
    if (nx != 1) return refuse(g, "fmi2GetDerivatives", "a wrong nx given");
    derive(g);
    dx[0] = g->r[1];
    return fmi2OK;
}
fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real z[], size_t nz) {
    Gears *g = c;
    if (nz != 1) return refuse(g, "fmi2GetEventIndicators", "a wrong nz given");
    z[0] = g->r[0] - g->r[5];
    return fmi2OK;
}
fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t nx) {
    Gears *g = c;
    if (nx != 1) return refuse(g, "fmi2GetContinuousStates", "a wrong nx given");
    x[0] = g->r[0];
    return fmi2OK;
}
fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real x[], size_t nx) {
    for (size_t i = 0; i < nx; i++) x[i] = 1.0;
    return fmi2OK;
}
