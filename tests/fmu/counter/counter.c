/* A counter with Integer, Boolean and Enumeration ports, a stop request and misbehaviours,
 * as an FMI 2.0 co-simulation FMU. Hand-written against FMPy's FMI 2.0 headers.
 *
 *   Real     vr 0 u (input)          vr 1 y (output) = integral of u
 *            vr 2 stop_at (s)        vr 3 misbehave_at (s)              parameters
 *   Integer  vr 0 n (input)          vr 1 twice_n (output) = 2 n        vr 2 steps (output)
 *            vr 3 misbehave (parameter: 0 none, 1 segfault, 2 _exit(0), 3 hang, 4 abort,
 *                            5 write a payload into every socket of the process, then step on)
 *            vr 4 mode (Enumeration input)   vr 5 next_mode (Enumeration output) = mode % 3 + 1
 *   Boolean  vr 0 on (input)         vr 1 off (output) = not on
 *
 * doStep from t with t + h > stop_at returns Discard and sets fmi2Terminated: the FMU asks the
 * host to end the simulation. At t >= misbehave_at doStep misbehaves as asked.
 * When the environment variable BLOCKS_TEST_LOADED names a file, loading the library (its
 * constructor) appends a line to that file: the tests see whether the binary was loaded.
 * Before it hangs, the FMU writes its process id into the file BLOCKS_TEST_HANGING names (so a
 * test knows when the hang has begun); misbehaviour 5 writes the bytes of the file
 * BLOCKS_TEST_PAYLOAD names (as an FMU that attacks its host's connections would).
 */
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>
#include "fmi2Functions.h"

#define GUID "{5d0c2a51-7e1b-4f3a-9c8d-2b6e4f1a0c77}"

__attribute__((constructor)) static void loaded(void) {
    const char *path = getenv("BLOCKS_TEST_LOADED");
    if (path && *path) {
        FILE *f = fopen(path, "a");
        if (f) {
            fprintf(f, "loaded by pid %d\n", (int)getpid());
            fclose(f);
        }
    }
}

typedef struct {
    fmi2Real r[4];
    fmi2Integer i[6];
    fmi2Boolean b[2];
    int terminated;
    fmi2CallbackFunctions cb;
    fmi2String name;
} Counter;

static void derive(Counter *c) {
    c->i[1] = 2 * c->i[0];
    c->i[5] = c->i[4] % 3 + 1;
    c->b[1] = !c->b[0];
}

static void say(Counter *c, fmi2Status status, const char *msg) {
    if (c->cb.logger) c->cb.logger(c->cb.componentEnvironment, c->name, status, "log", msg);
}

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }
fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cat[]) {
    return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid,
                              fmi2String resources, const fmi2CallbackFunctions *cb,
                              fmi2Boolean visible, fmi2Boolean logging) {
    if (!guid || strcmp(guid, GUID) != 0) return NULL;
    Counter *c = calloc(1, sizeof(Counter));
    if (!c) return NULL;
    c->cb = *cb;
    c->name = name;
    c->r[2] = 1e300;
    c->r[3] = 1e300;
    c->i[4] = 1;
    derive(c);
    return c;
}
void fmi2FreeInstance(fmi2Component c) { free(c); }
fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tolDefined, fmi2Real tol,
                               fmi2Real start, fmi2Boolean stopDefined, fmi2Real stop) {
    return fmi2OK;
}
fmi2Status fmi2EnterInitializationMode(fmi2Component c) { return fmi2OK; }
fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    derive(c);
    return fmi2OK;
}
fmi2Status fmi2Terminate(fmi2Component c) { return fmi2OK; }
fmi2Status fmi2Reset(fmi2Component c) { return fmi2Error; }

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real v[]) {
    for (size_t k = 0; k < n; k++) {
        if (vr[k] > 3) return fmi2Error;
        v[k] = ((Counter *)c)->r[vr[k]];
    }
    return fmi2OK;
}
fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                       const fmi2Real v[]) {
    for (size_t k = 0; k < n; k++) {
        if (vr[k] == 1 || vr[k] > 3) return fmi2Error;
        ((Counter *)c)->r[vr[k]] = v[k];
    }
    return fmi2OK;
}
fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                          fmi2Integer v[]) {
    derive(c);
    for (size_t k = 0; k < n; k++) {
        if (vr[k] > 5) return fmi2Error;
        v[k] = ((Counter *)c)->i[vr[k]];
    }
    return fmi2OK;
}
fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                          const fmi2Integer v[]) {
    for (size_t k = 0; k < n; k++) {
        if (vr[k] != 0 && vr[k] != 3 && vr[k] != 4) return fmi2Error;
        if (vr[k] == 4 && (v[k] < 1 || v[k] > 3)) return fmi2Error;
        ((Counter *)c)->i[vr[k]] = v[k];
    }
    return fmi2OK;
}
fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                          fmi2Boolean v[]) {
    derive(c);
    for (size_t k = 0; k < n; k++) {
        if (vr[k] > 1) return fmi2Error;
        v[k] = ((Counter *)c)->b[vr[k]];
    }
    return fmi2OK;
}
fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                          const fmi2Boolean v[]) {
    for (size_t k = 0; k < n; k++) {
        if (vr[k] != 0) return fmi2Error;
        ((Counter *)c)->b[0] = v[k];
    }
    return fmi2OK;
}
fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                         fmi2String v[]) { return n ? fmi2Error : fmi2OK; }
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
fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                       const fmi2Integer order[], const fmi2Real v[]) {
    return fmi2Error;
}
fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                        const fmi2Integer order[], fmi2Real v[]) {
    return fmi2Error;
}

static void tell_hanging(void) {
    const char *path = getenv("BLOCKS_TEST_HANGING");
    FILE *f = path && *path ? fopen(path, "w") : NULL;
    if (f) {
        fprintf(f, "%d\n", (int)getpid());
        fclose(f);
    }
}

static void write_payload(void) {
    const char *path = getenv("BLOCKS_TEST_PAYLOAD");
    FILE *f = path && *path ? fopen(path, "rb") : NULL;
    static char data[1 << 16];
    size_t n = 0;
    if (!f) return;
    n = fread(data, 1, sizeof data, f);
    fclose(f);
    for (int fd = 3; fd < 1024; fd++) {
        struct stat st;
        if (fstat(fd, &st) == 0 && S_ISSOCK(st.st_mode) && write(fd, data, n) < 0) continue;
    }
}

static void misbehave(int how) {
    if (how == 1) raise(SIGSEGV);
    if (how == 2) _exit(0);
    if (how == 3) {
        tell_hanging();
        for (;;) pause();
    }
    if (how == 4) abort();
    if (how == 5) write_payload();
}

fmi2Status fmi2DoStep(fmi2Component comp, fmi2Real t, fmi2Real h, fmi2Boolean noSet) {
    Counter *c = comp;
    if (t >= c->r[3]) misbehave(c->i[3]);
    if (t + h > c->r[2] * (1 + 1e-12)) {
        c->terminated = 1;
        say(c, fmi2OK, "the counter has reached stop_at");
        return fmi2Discard;
    }
    c->r[1] += h * c->r[0];
    c->i[2] += 1;
    return fmi2OK;
}
fmi2Status fmi2CancelStep(fmi2Component c) { return fmi2Error; }
fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *v) {
    return fmi2Error;
}
fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *v) {
    return fmi2Error;
}
fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *v) {
    return fmi2Error;
}
fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *v) {
    if (s != fmi2Terminated) return fmi2Error;
    *v = ((Counter *)c)->terminated ? fmi2True : fmi2False;
    return fmi2OK;
}
fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *v) {
    return fmi2Error;
}
