/* Three levels driven by discrete inputs, as an FMI 3.0 model-exchange FMU with array states
 * that keeps FMI's modes. Hand-written against FMPy's FMI 3.0 headers for the tests.
 *
 *   x[i]' = u + (on ? gear * rate * i : 0),  i = 1, 2, 3   (piecewise linear)
 *   Float64  vr 0 time   1 x[3] (output, the states)   2 der(x)[3]   3 u (continuous input)
 *            vr 4 rate (discrete input)   5 stop_at (s)   6 x_stop (parameters)
 *            vr 7 events (output): the event updates since initialization
 *            vr 12 z[3] = x - x_stop (local): the event indicators
 *   Int32    vr 8 gear (discrete input)    9 gear_out (output) = gear
 *   Boolean  vr 10 on (discrete input)    11 on_out (output) = on
 *
 * It refuses what FMI 3.0 refuses: a discrete input set outside initialization and event
 * mode (fmi3Set<Type> in continuous-time mode is for continuous inputs only), a parameter set
 * after initialization, the mode functions called out of turn, and a number of states or
 * indicators other than 3; each answers Error with a log message. The event update asks to
 * end the simulation at t = stop_at (a time event it announces) and when an x reaches x_stop
 * (a state event).
 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "fmi3Functions.h"

#define TOKEN "{c3d9e1f2-0a4b-4c5d-9e8f-7a6b5c4d3e21}"
#define N 3

enum { INSTANTIATED, INITIALIZATION, EVENT, CONTINUOUS };
static const char *MODES[] = {"instantiated", "initialization", "event", "continuous-time"};

typedef struct {
    double time, x[N], dx[N], u, rate, stop_at, x_stop, events;
    int gear;
    bool on;
    int mode;
    fmi3InstanceEnvironment env;
    fmi3LogMessageCallback log;
} Gears;

static fmi3Status refuse(Gears *g, const char *call, const char *what) {
    char text[256];
    snprintf(text, sizeof text, "%s: %s in %s mode", call, what, MODES[g->mode]);
    if (g->log) g->log(g->env, fmi3Error, "error", text);
    return fmi3Error;
}

static void derive(Gears *g) {
    for (int i = 0; i < N; i++) g->dx[i] = g->u + (g->on ? g->gear * g->rate * (i + 1) : 0.0);
}

const char *fmi3GetVersion(void) { return fmi3Version; }
fmi3Status fmi3SetDebugLogging(fmi3Instance c, fmi3Boolean on, size_t n,
                               const fmi3String categories[]) { return fmi3OK; }

fmi3Instance fmi3InstantiateModelExchange(
    fmi3String name, fmi3String token, fmi3String resources, fmi3Boolean visible,
    fmi3Boolean loggingOn, fmi3InstanceEnvironment env, fmi3LogMessageCallback log) {
    Gears *g;
    if (!token || strcmp(token, TOKEN) != 0) return NULL;
    g = calloc(1, sizeof(Gears));
    if (!g) return NULL;
    g->env = env;
    g->log = log;
    g->rate = 1.0;
    g->stop_at = 1e300;
    g->x_stop = 1e300;
    g->gear = 1;
    g->mode = INSTANTIATED;
    return g;
}
fmi3Instance fmi3InstantiateCoSimulation(
    fmi3String name, fmi3String token, fmi3String resources, fmi3Boolean visible,
    fmi3Boolean loggingOn, fmi3Boolean eventModeUsed, fmi3Boolean earlyReturnAllowed,
    const fmi3ValueReference required[], size_t nRequired, fmi3InstanceEnvironment env,
    fmi3LogMessageCallback log, fmi3IntermediateUpdateCallback intermediateUpdate) {
    return NULL;
}
fmi3Instance fmi3InstantiateScheduledExecution(
    fmi3String name, fmi3String token, fmi3String resources, fmi3Boolean visible,
    fmi3Boolean loggingOn, fmi3InstanceEnvironment env, fmi3LogMessageCallback log,
    fmi3ClockUpdateCallback clockUpdate, fmi3LockPreemptionCallback lock,
    fmi3UnlockPreemptionCallback unlock) { return NULL; }
void fmi3FreeInstance(fmi3Instance c) { free(c); }

fmi3Status fmi3EnterInitializationMode(fmi3Instance c, fmi3Boolean tolDefined, fmi3Float64 tol,
                                       fmi3Float64 start, fmi3Boolean stopDefined,
                                       fmi3Float64 stop) {
    Gears *g = c;
    if (g->mode != INSTANTIATED) return refuse(g, "fmi3EnterInitializationMode", "called");
    g->time = start;
    g->mode = INITIALIZATION;
    return fmi3OK;
}
fmi3Status fmi3ExitInitializationMode(fmi3Instance c) {
    Gears *g = c;
    if (g->mode != INITIALIZATION) return refuse(g, "fmi3ExitInitializationMode", "called");
    g->mode = EVENT;
    return fmi3OK;
}
fmi3Status fmi3EnterEventMode(fmi3Instance c) {
    Gears *g = c;
    if (g->mode != CONTINUOUS) return refuse(g, "fmi3EnterEventMode", "called");
    g->mode = EVENT;
    return fmi3OK;
}
fmi3Status fmi3Terminate(fmi3Instance c) { return fmi3OK; }
fmi3Status fmi3Reset(fmi3Instance c) { return fmi3Error; }
fmi3Status fmi3EnterStepMode(fmi3Instance c) { return fmi3Error; }

fmi3Status fmi3GetFloat64(fmi3Instance c, const fmi3ValueReference vr[], size_t n,
                          fmi3Float64 v[], size_t nValues) {
    Gears *g = c;
    size_t k = 0;
    derive(g);
    for (size_t i = 0; i < n; i++) {
        int width = (vr[i] == 1 || vr[i] == 2 || vr[i] == 12) ? N : 1;
        if (k + width > nValues) return refuse(g, "fmi3GetFloat64", "too few values given");
        for (int j = 0; j < width; j++) {
            switch (vr[i]) {
            case 0: v[k] = g->time; break;
            case 1: v[k] = g->x[j]; break;
            case 2: v[k] = g->dx[j]; break;
            case 3: v[k] = g->u; break;
            case 4: v[k] = g->rate; break;
            case 5: v[k] = g->stop_at; break;
            case 6: v[k] = g->x_stop; break;
            case 7: v[k] = g->events; break;
            case 12: v[k] = g->x[j] - g->x_stop; break;
            default: return refuse(g, "fmi3GetFloat64", "an unknown variable read");
            }
            k++;
        }
    }
    return fmi3OK;
}
fmi3Status fmi3SetFloat64(fmi3Instance c, const fmi3ValueReference vr[], size_t n,
                          const fmi3Float64 v[], size_t nValues) {
    Gears *g = c;
    if (n != nValues) return refuse(g, "fmi3SetFloat64", "an array or a wrong count given");
    for (size_t i = 0; i < n; i++) {
        switch (vr[i]) {
        case 3: g->u = v[i]; break;
        case 4:
            if (g->mode == CONTINUOUS)
                return refuse(g, "fmi3SetFloat64", "the discrete input rate set");
            g->rate = v[i];
            break;
        case 5: case 6:
            if (g->mode > INITIALIZATION)
                return refuse(g, "fmi3SetFloat64", "a fixed parameter set");
            if (vr[i] == 5) g->stop_at = v[i]; else g->x_stop = v[i];
            break;
        default: return refuse(g, "fmi3SetFloat64", "a variable that is no input set");
        }
    }
    return fmi3OK;
}
fmi3Status fmi3GetInt32(fmi3Instance c, const fmi3ValueReference vr[], size_t n,
                        fmi3Int32 v[], size_t nValues) {
    Gears *g = c;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] != 8 && vr[i] != 9) return refuse(g, "fmi3GetInt32", "an unknown variable read");
        v[i] = g->gear;
    }
    return fmi3OK;
}
fmi3Status fmi3SetInt32(fmi3Instance c, const fmi3ValueReference vr[], size_t n,
                        const fmi3Int32 v[], size_t nValues) {
    Gears *g = c;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] != 8) return refuse(g, "fmi3SetInt32", "a variable that is no input set");
        if (g->mode == CONTINUOUS) return refuse(g, "fmi3SetInt32", "the discrete input gear set");
        g->gear = v[i];
    }
    return fmi3OK;
}
fmi3Status fmi3GetBoolean(fmi3Instance c, const fmi3ValueReference vr[], size_t n,
                          fmi3Boolean v[], size_t nValues) {
    Gears *g = c;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] != 10 && vr[i] != 11)
            return refuse(g, "fmi3GetBoolean", "an unknown variable read");
        v[i] = g->on;
    }
    return fmi3OK;
}
fmi3Status fmi3SetBoolean(fmi3Instance c, const fmi3ValueReference vr[], size_t n,
                          const fmi3Boolean v[], size_t nValues) {
    Gears *g = c;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] != 10) return refuse(g, "fmi3SetBoolean", "a variable that is no input set");
        if (g->mode == CONTINUOUS) return refuse(g, "fmi3SetBoolean", "the discrete input on set");
        g->on = v[i];
    }
    return fmi3OK;
}

fmi3Status fmi3UpdateDiscreteStates(fmi3Instance c, fmi3Boolean *needed, fmi3Boolean *terminate,
                                    fmi3Boolean *nominalsChanged, fmi3Boolean *valuesChanged,
                                    fmi3Boolean *nextDefined, fmi3Float64 *next) {
    Gears *g = c;
    if (g->mode != EVENT) return refuse(g, "fmi3UpdateDiscreteStates", "called");
    *needed = *terminate = *nominalsChanged = *valuesChanged = *nextDefined = fmi3False;
    *next = 0.0;
    g->events += 1;
    if (g->time >= g->stop_at - 1e-12 * (g->stop_at > 1 ? g->stop_at : 1)) {
        *terminate = fmi3True;
        if (g->log) g->log(g->env, fmi3OK, "log", "t reached stop_at");
    } else if (g->stop_at < 1e300) {
        *nextDefined = fmi3True;
        *next = g->stop_at;
    }
    for (int i = 0; i < N; i++) {
        if (g->x[i] >= g->x_stop) {
            *terminate = fmi3True;
            if (g->log) g->log(g->env, fmi3OK, "log", "an x reached x_stop");
            break;
        }
    }
    return fmi3OK;
}
fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance c) {
    Gears *g = c;
    if (g->mode != EVENT) return refuse(g, "fmi3EnterContinuousTimeMode", "called");
    g->mode = CONTINUOUS;
    return fmi3OK;
}
fmi3Status fmi3CompletedIntegratorStep(fmi3Instance c, fmi3Boolean noSet, fmi3Boolean *enter,
                                       fmi3Boolean *terminate) {
    Gears *g = c;
    if (g->mode != CONTINUOUS) return refuse(g, "fmi3CompletedIntegratorStep", "called");
    *enter = *terminate = fmi3False;
    return fmi3OK;
}
fmi3Status fmi3SetTime(fmi3Instance c, fmi3Float64 t) {
    ((Gears *)c)->time = t;
    return fmi3OK;
}
fmi3Status fmi3SetContinuousStates(fmi3Instance c, const fmi3Float64 x[], size_t nx) {
    Gears *g = c;
    if (nx != N) return refuse(g, "fmi3SetContinuousStates", "a number of states other than 3 given");
    memcpy(g->x, x, sizeof g->x);
    return fmi3OK;
}
fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance c, fmi3Float64 dx[], size_t nx) {
    Gears *g = c;
    if (nx != N) return refuse(g, "fmi3GetContinuousStateDerivatives", "a number of states other than 3 given");
    derive(g);
    memcpy(dx, g->dx, sizeof g->dx);
    return fmi3OK;
}
fmi3Status fmi3GetEventIndicators(fmi3Instance c, fmi3Float64 z[], size_t nz) {
    Gears *g = c;
    if (nz != N) return refuse(g, "fmi3GetEventIndicators", "a number of indicators other than 3 given");
    for (int i = 0; i < N; i++) z[i] = g->x[i] - g->x_stop;
    return fmi3OK;
}
fmi3Status fmi3GetContinuousStates(fmi3Instance c, fmi3Float64 x[], size_t nx) {
    Gears *g = c;
    if (nx != N) return refuse(g, "fmi3GetContinuousStates", "a number of states other than 3 given");
    memcpy(x, g->x, sizeof g->x);
    return fmi3OK;
}
fmi3Status fmi3GetNominalsOfContinuousStates(fmi3Instance c, fmi3Float64 x[], size_t nx) {
    for (size_t i = 0; i < nx; i++) x[i] = 1.0;
    return fmi3OK;
}
fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance c, size_t *n) {
    *n = N;
    return fmi3OK;
}
fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance c, size_t *n) {
    *n = N;
    return fmi3OK;
}
fmi3Status fmi3DoStep(fmi3Instance c, fmi3Float64 t, fmi3Float64 h, fmi3Boolean noSet,
                      fmi3Boolean *event, fmi3Boolean *terminate, fmi3Boolean *early,
                      fmi3Float64 *last) { return fmi3Error; }

/* not supported */
fmi3Status fmi3GetFloat32(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, fmi3Float32 values[], size_t nValues) { return fmi3Error; }
fmi3Status fmi3GetInt8(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, fmi3Int8 values[], size_t nValues) { return fmi3Error; }
fmi3Status fmi3GetUInt8(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, fmi3UInt8 values[], size_t nValues) { return fmi3Error; }
fmi3Status fmi3GetInt16(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, fmi3Int16 values[], size_t nValues) { return fmi3Error; }
fmi3Status fmi3GetUInt16(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, fmi3UInt16 values[], size_t nValues) { return fmi3Error; }
fmi3Status fmi3GetUInt32(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, fmi3UInt32 values[], size_t nValues) { return fmi3Error; }
fmi3Status fmi3GetInt64(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, fmi3Int64 values[], size_t nValues) { return fmi3Error; }
fmi3Status fmi3GetUInt64(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, fmi3UInt64 values[], size_t nValues) { return fmi3Error; }
fmi3Status fmi3GetString(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, fmi3String values[], size_t nValues) { return fmi3Error; }
fmi3Status fmi3GetBinary(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, size_t valueSizes[], fmi3Binary values[], size_t nValues) { return fmi3Error; }
fmi3Status fmi3GetClock(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, fmi3Clock values[]) { return fmi3Error; }
fmi3Status fmi3SetFloat32(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, const fmi3Float32 values[], size_t nValues) { return fmi3Error; }
fmi3Status fmi3SetInt8(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, const fmi3Int8 values[], size_t nValues) { return fmi3Error; }
fmi3Status fmi3SetUInt8(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, const fmi3UInt8 values[], size_t nValues) { return fmi3Error; }
fmi3Status fmi3SetInt16(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, const fmi3Int16 values[], size_t nValues) { return fmi3Error; }
fmi3Status fmi3SetUInt16(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, const fmi3UInt16 values[], size_t nValues) { return fmi3Error; }
fmi3Status fmi3SetUInt32(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, const fmi3UInt32 values[], size_t nValues) { return fmi3Error; }
fmi3Status fmi3SetInt64(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, const fmi3Int64 values[], size_t nValues) { return fmi3Error; }
fmi3Status fmi3SetUInt64(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, const fmi3UInt64 values[], size_t nValues) { return fmi3Error; }
fmi3Status fmi3SetString(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, const fmi3String values[], size_t nValues) { return fmi3Error; }
fmi3Status fmi3SetBinary(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, const size_t valueSizes[], const fmi3Binary values[], size_t nValues) { return fmi3Error; }
fmi3Status fmi3SetClock(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, const fmi3Clock values[]) { return fmi3Error; }
fmi3Status fmi3GetNumberOfVariableDependencies(fmi3Instance instance, fmi3ValueReference valueReference, size_t* nDependencies) { return fmi3Error; }
fmi3Status fmi3GetVariableDependencies(fmi3Instance instance, fmi3ValueReference dependent, size_t elementIndicesOfDependent[], fmi3ValueReference independents[], size_t elementIndicesOfIndependents[], fmi3DependencyKind dependencyKinds[], size_t nDependencies) { return fmi3Error; }
fmi3Status fmi3GetFMUState(fmi3Instance instance, fmi3FMUState* FMUState) { return fmi3Error; }
fmi3Status fmi3SetFMUState(fmi3Instance instance, fmi3FMUState FMUState) { return fmi3Error; }
fmi3Status fmi3FreeFMUState(fmi3Instance instance, fmi3FMUState* FMUState) { return fmi3Error; }
fmi3Status fmi3SerializedFMUStateSize(fmi3Instance instance, fmi3FMUState FMUState, size_t* size) { return fmi3Error; }
fmi3Status fmi3SerializeFMUState(fmi3Instance instance, fmi3FMUState FMUState, fmi3Byte serializedState[], size_t size) { return fmi3Error; }
fmi3Status fmi3DeserializeFMUState(fmi3Instance instance, const fmi3Byte serializedState[], size_t size, fmi3FMUState* FMUState) { return fmi3Error; }
fmi3Status fmi3GetDirectionalDerivative(fmi3Instance instance, const fmi3ValueReference unknowns[], size_t nUnknowns, const fmi3ValueReference knowns[], size_t nKnowns, const fmi3Float64 seed[], size_t nSeed, fmi3Float64 sensitivity[], size_t nSensitivity) { return fmi3Error; }
fmi3Status fmi3GetAdjointDerivative(fmi3Instance instance, const fmi3ValueReference unknowns[], size_t nUnknowns, const fmi3ValueReference knowns[], size_t nKnowns, const fmi3Float64 seed[], size_t nSeed, fmi3Float64 sensitivity[], size_t nSensitivity) { return fmi3Error; }
fmi3Status fmi3EnterConfigurationMode(fmi3Instance instance) { return fmi3Error; }
fmi3Status fmi3ExitConfigurationMode(fmi3Instance instance) { return fmi3Error; }
fmi3Status fmi3GetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, fmi3Float64 intervals[], fmi3IntervalQualifier qualifiers[]) { return fmi3Error; }
fmi3Status fmi3GetIntervalFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, fmi3UInt64 counters[], fmi3UInt64 resolutions[], fmi3IntervalQualifier qualifiers[]) { return fmi3Error; }
fmi3Status fmi3GetShiftDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, fmi3Float64 shifts[]) { return fmi3Error; }
fmi3Status fmi3GetShiftFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, fmi3UInt64 counters[], fmi3UInt64 resolutions[]) { return fmi3Error; }
fmi3Status fmi3SetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, const fmi3Float64 intervals[]) { return fmi3Error; }
fmi3Status fmi3SetIntervalFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, const fmi3UInt64 counters[], const fmi3UInt64 resolutions[]) { return fmi3Error; }
fmi3Status fmi3SetShiftDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, const fmi3Float64 shifts[]) { return fmi3Error; }
fmi3Status fmi3SetShiftFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, const fmi3UInt64 counters[], const fmi3UInt64 resolutions[]) { return fmi3Error; }
fmi3Status fmi3EvaluateDiscreteStates(fmi3Instance instance) { return fmi3Error; }
fmi3Status fmi3GetOutputDerivatives(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, const fmi3Int32 orders[], fmi3Float64 values[], size_t nValues) { return fmi3Error; }
fmi3Status fmi3ActivateModelPartition(fmi3Instance instance, fmi3ValueReference clockReference, fmi3Float64 activationTime) { return fmi3Error; }
