/* FMI 2.0 co-simulation interface of an exported blocks model: the state machine, callbacks
   and status codes around a model core (blocks_model.h). Generic: it knows no model.
   MODEL_GUID comes from the generated model_config.h. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "fmi2Functions.h"
#include "blocks_model.h"
#include "model_config.h"

enum phase { INSTANTIATED, INITIALIZING, STEPPING, TERMINATED, FAILED };

typedef struct {
    fmi2CallbackFunctions cb;
    char *name;
    enum phase phase;
    double time;
    void *model;
} instance;

static void say(instance *c, fmi2Status status, const char *category, const char *message) {
    if (c && c->cb.logger)
        c->cb.logger(c->cb.componentEnvironment, c->name, status, category, "%s", message);
}

static fmi2Status refuse(instance *c, const char *function, const char *why) {
    char text[256];
    snprintf(text, sizeof text, "%s: %s", function, why);
    say(c, fmi2Error, "logStatusError", text);
    return fmi2Error;
}

static int initializing(const instance *c) {
    return c->phase == INSTANTIATED || c->phase == INITIALIZING;
}

static fmi2Status result(instance *c, const char *function, int code, unsigned vr) {
    char text[128];
    if (code == MODEL_OK) return fmi2OK;
    snprintf(text, sizeof text, code == MODEL_UNKNOWN_VR ? "no variable with value reference %u"
             : "variable %u cannot be set now (a parameter is fixed after initialization)", vr);
    return refuse(c, function, text);
}

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n,
                               const fmi2String categories[]) {
    (void)c; (void)on; (void)n; (void)categories;
    return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid,
                              fmi2String resources, const fmi2CallbackFunctions *cb,
                              fmi2Boolean visible, fmi2Boolean logging) {
    (void)resources; (void)visible; (void)logging;
    instance *c;
    if (!cb || !cb->logger) return NULL;
    if (type != fmi2CoSimulation) {
        cb->logger(cb->componentEnvironment, name, fmi2Error, "logStatusError",
                   "fmi2Instantiate: this FMU supports co-simulation only");
        return NULL;
    }
    if (!guid || strcmp(guid, MODEL_GUID) != 0) {
        cb->logger(cb->componentEnvironment, name, fmi2Error, "logStatusError",
                   "fmi2Instantiate: wrong GUID %s, expected %s", guid ? guid : "(null)",
                   MODEL_GUID);
        return NULL;
    }
    c = calloc(1, sizeof *c);
    if (!c) return NULL;
    c->model = calloc(1, model_size());
    c->name = malloc(strlen(name ? name : "") + 1);
    if (!c->model || !c->name) {
        free(c->model);
        free(c->name);
        free(c);
        return NULL;
    }
    strcpy(c->name, name ? name : "");
    c->cb = *cb;
    c->phase = INSTANTIATED;
    model_defaults(c->model);
    return c;
}

void fmi2FreeInstance(fmi2Component c) {
    instance *i = c;
    if (!i) return;
    free(i->model);
    free(i->name);
    free(i);
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined,
                               fmi2Real stopTime) {
    (void)toleranceDefined; (void)tolerance; (void)stopTimeDefined; (void)stopTime;
    instance *i = c;
    if (i->phase != INSTANTIATED) return refuse(i, "fmi2SetupExperiment", "called out of order");
    i->time = startTime;
    model_set_start_time(i->model, startTime);
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    instance *i = c;
    if (i->phase != INSTANTIATED)
        return refuse(i, "fmi2EnterInitializationMode", "called out of order");
    i->phase = INITIALIZING;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    instance *i = c;
    char message[256] = "";
    if (i->phase != INITIALIZING)
        return refuse(i, "fmi2ExitInitializationMode", "called out of order");
    if (model_start(i->model, message, sizeof message) != MODEL_OK) {
        i->phase = FAILED;
        return refuse(i, "fmi2ExitInitializationMode", message);
    }
    i->phase = STEPPING;
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component c) {
    ((instance *)c)->phase = TERMINATED;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c) {
    instance *i = c;
    i->phase = INSTANTIATED;
    i->time = 0.0;
    model_defaults(i->model);
    return fmi2OK;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real v[]) {
    instance *i = c;
    for (size_t k = 0; k < n; ++k) {
        fmi2Status s = result(i, "fmi2GetReal", model_get_real(i->model, vr[k], &v[k]), vr[k]);
        if (s != fmi2OK) return s;
    }
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                       const fmi2Real v[]) {
    instance *i = c;
    for (size_t k = 0; k < n; ++k) {
        int code = model_set_real(i->model, vr[k], v[k], initializing(i));
        fmi2Status s = result(i, "fmi2SetReal", code, vr[k]);
        if (s != fmi2OK) return s;
    }
    return fmi2OK;
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                          fmi2Integer v[]) {
    instance *i = c;
    for (size_t k = 0; k < n; ++k) {
        int value = 0;
        fmi2Status s = result(i, "fmi2GetInteger", model_get_integer(i->model, vr[k], &value),
                              vr[k]);
        if (s != fmi2OK) return s;
        v[k] = value;
    }
    return fmi2OK;
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                          const fmi2Integer v[]) {
    instance *i = c;
    for (size_t k = 0; k < n; ++k) {
        int code = model_set_integer(i->model, vr[k], v[k], initializing(i));
        fmi2Status s = result(i, "fmi2SetInteger", code, vr[k]);
        if (s != fmi2OK) return s;
    }
    return fmi2OK;
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                          fmi2Boolean v[]) {
    instance *i = c;
    for (size_t k = 0; k < n; ++k) {
        int value = 0;
        fmi2Status s = result(i, "fmi2GetBoolean", model_get_boolean(i->model, vr[k], &value),
                              vr[k]);
        if (s != fmi2OK) return s;
        v[k] = value ? fmi2True : fmi2False;
    }
    return fmi2OK;
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                          const fmi2Boolean v[]) {
    instance *i = c;
    for (size_t k = 0; k < n; ++k) {
        int code = model_set_boolean(i->model, vr[k], v[k] != fmi2False, initializing(i));
        fmi2Status s = result(i, "fmi2SetBoolean", code, vr[k]);
        if (s != fmi2OK) return s;
    }
    return fmi2OK;
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                         fmi2String v[]) {
    (void)vr; (void)v;
    return n ? refuse(c, "fmi2GetString", "the model has no string variables") : fmi2OK;
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                         const fmi2String v[]) {
    (void)vr; (void)v;
    return n ? refuse(c, "fmi2SetString", "the model has no string variables") : fmi2OK;
}

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *s) {
    (void)s;
    return refuse(c, "fmi2GetFMUstate", "not supported");
}
fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s) {
    (void)s;
    return refuse(c, "fmi2SetFMUstate", "not supported");
}
fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *s) {
    (void)s;
    return refuse(c, "fmi2FreeFMUstate", "not supported");
}
fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t *n) {
    (void)s; (void)n;
    return refuse(c, "fmi2SerializedFMUstateSize", "not supported");
}
fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte b[], size_t n) {
    (void)s; (void)b; (void)n;
    return refuse(c, "fmi2SerializeFMUstate", "not supported");
}
fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t n,
                                   fmi2FMUstate *s) {
    (void)b; (void)n; (void)s;
    return refuse(c, "fmi2DeSerializeFMUstate", "not supported");
}
fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[], size_t nu,
                                        const fmi2ValueReference z[], size_t nz,
                                        const fmi2Real dv[], fmi2Real dz[]) {
    (void)u; (void)nu; (void)z; (void)nz; (void)dv; (void)dz;
    return refuse(c, "fmi2GetDirectionalDerivative", "not supported");
}

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                       const fmi2Integer order[], const fmi2Real v[]) {
    (void)vr; (void)n; (void)order; (void)v;
    return refuse(c, "fmi2SetRealInputDerivatives", "not supported (inputs are held)");
}
fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                        const fmi2Integer order[], fmi2Real v[]) {
    (void)vr; (void)n; (void)order; (void)v;
    return refuse(c, "fmi2GetRealOutputDerivatives", "not supported");
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean noSetPrior) {
    (void)noSetPrior;
    instance *i = c;
    char message[256] = "";
    if (i->phase != STEPPING) return refuse(i, "fmi2DoStep", "called before initialization");
    if (!(h > 0)) return refuse(i, "fmi2DoStep", "the communication step must be positive");
    if (model_step(i->model, h, message, sizeof message) != MODEL_OK) {
        i->phase = FAILED;
        return refuse(i, "fmi2DoStep", message);
    }
    i->time = t + h;
    return fmi2OK;
}

fmi2Status fmi2CancelStep(fmi2Component c) {
    return refuse(c, "fmi2CancelStep", "steps are synchronous");
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *v) {
    if (s != fmi2DoStepStatus) return refuse(c, "fmi2GetStatus", "status kind not supported");
    *v = ((instance *)c)->phase == FAILED ? fmi2Error : fmi2OK;
    return fmi2OK;
}
fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *v) {
    if (s != fmi2LastSuccessfulTime) return refuse(c, "fmi2GetRealStatus", "not supported");
    *v = ((instance *)c)->time;
    return fmi2OK;
}
fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *v) {
    (void)s; (void)v;
    return refuse(c, "fmi2GetIntegerStatus", "not supported");
}
fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *v) {
    if (s != fmi2Terminated) return refuse(c, "fmi2GetBooleanStatus", "not supported");
    *v = fmi2False;
    return fmi2OK;
}
fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *v) {
    (void)s; (void)v;
    return refuse(c, "fmi2GetStringStatus", "not supported");
}
