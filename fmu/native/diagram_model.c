/* Model core of any exported blocks diagram (one block or a sub-diagram): the FMU's
   variables by value reference around the generated tick programs (model_program.c,
   generated from the diagram's traced programs). Generic: the tables of model_config.h
   say what a variable is; no model's equations are written here.

   A tick at time t = start + k * MODEL_BASE_STEP runs program p(k) on the states X, the
   held values V (the inputs are held values the FMU's input variables write) and the
   constants C (the bound parameters write them). A communication step of h seconds runs
   h / MODEL_BASE_STEP ticks with the inputs as set. An output read between steps is the
   output of the next tick for the inputs as set now (a direct-feedthrough block's output
   follows its inputs), computed on a copy W of V, so that reading changes nothing.
   Part of the blocks FMU exporter; shipped inside every exported FMU's sources/. */
#include <math.h>
#include <stdio.h>
#include <string.h>
#include "blocks_model.h"
#include "model_config.h"

int blocks_program_tick(int p, double t, double *X, double *V, const double *C, double *S,
                        int commit);

#define AT_LEAST_ONE(n) ((n) > 0 ? (n) : 1)

enum { IN_VALUES = 0, IN_CONSTANTS = 1, IN_STATES = 2 };
enum { VARIABLE_INPUT = 0, VARIABLE_OUTPUT = 1, VARIABLE_FIXED = 2, VARIABLE_TUNABLE = 3 };

typedef struct { int kind, first, count; double start; } variable_row;
typedef struct { int array, index; } target_row;

static const double state_start[AT_LEAST_ONE(MODEL_STATES)] = MODEL_STATE_START;
static const double value_start[AT_LEAST_ONE(MODEL_VALUES)] = MODEL_VALUE_START;
static const double constant_start[AT_LEAST_ONE(MODEL_CONSTANTS)] = MODEL_CONSTANT_START;
static const int startup_program[AT_LEAST_ONE(MODEL_STARTUP)] = MODEL_STARTUP_PROGRAMS;
static const int phase_program[AT_LEAST_ONE(MODEL_PHASES)] = MODEL_PHASE_PROGRAMS;
static const variable_row variables[AT_LEAST_ONE(MODEL_VARIABLES)] = MODEL_VARIABLE_TABLE;
static const target_row targets[AT_LEAST_ONE(MODEL_TARGETS)] = MODEL_TARGET_TABLE;
static const char *const faults[AT_LEAST_ONE(MODEL_FAULTS)] = MODEL_FAULT_TEXTS;

typedef struct {
    double X[AT_LEAST_ONE(MODEL_STATES)];
    double V[AT_LEAST_ONE(MODEL_VALUES)];
    double W[AT_LEAST_ONE(MODEL_VALUES)];
    double C[AT_LEAST_ONE(MODEL_CONSTANTS)];
    double S[AT_LEAST_ONE(MODEL_SCRATCH)]; /* the programs' array values (a delay line's shift) */
    double value[AT_LEAST_ONE(MODEL_VARIABLES)]; /* inputs and parameters as last set */
    double start_time;
    long long k;   /* the next tick */
    int fresh;     /* W holds the outputs of tick k for the inputs as set */
} diagram_model;

size_t model_size(void) { return sizeof(diagram_model); }

void model_defaults(void *m) {
    diagram_model *d = m;
    memcpy(d->X, state_start, sizeof d->X);
    memcpy(d->V, value_start, sizeof d->V);
    memcpy(d->C, constant_start, sizeof d->C);
    for (int i = 0; i < MODEL_VARIABLES; ++i) d->value[i] = variables[i].start;
    d->start_time = 0.0;
    d->k = 0;
    d->fresh = 0;
}

void model_set_start_time(void *m, double start_time) {
    diagram_model *d = m;
    d->start_time = start_time;
    d->fresh = 0;
}

static int program_at(long long k) {
    if (k < MODEL_STARTUP) return startup_program[k];
    return phase_program[k % MODEL_PHASES];
}

static double time_of(const diagram_model *d, long long k) {
    return d->start_time + (double)k * MODEL_BASE_STEP;
}

static void write_targets(diagram_model *d, const variable_row *v, double value) {
    for (int j = v->first; j < v->first + v->count; ++j) {
        const target_row *t = &targets[j];
        if (t->array == IN_VALUES) d->V[t->index] = value;
        else if (t->array == IN_CONSTANTS) d->C[t->index] = value;
        else d->X[t->index] = value;
    }
}

int model_set_real(void *m, unsigned vr, double value, int initializing) {
    diagram_model *d = m;
    if (vr >= MODEL_VARIABLES) return MODEL_UNKNOWN_VR;
    const variable_row *v = &variables[vr];
    if (v->kind == VARIABLE_OUTPUT) return MODEL_NOT_SETTABLE;
    if (v->kind == VARIABLE_FIXED && !initializing) return MODEL_NOT_SETTABLE;
    d->value[vr] = value;
    write_targets(d, v, value);
    d->fresh = 0;
    return MODEL_OK;
}

static void evaluate_outputs(diagram_model *d) {
    memcpy(d->W, d->V, sizeof d->W);
    /* A fault here leaves W at the held values; the step that runs this tick reports it. */
    blocks_program_tick(program_at(d->k), time_of(d, d->k), d->X, d->W, d->C, d->S, 0);
    d->fresh = 1;
}

int model_get_real(void *m, unsigned vr, double *value) {
    diagram_model *d = m;
    if (vr >= MODEL_VARIABLES) return MODEL_UNKNOWN_VR;
    const variable_row *v = &variables[vr];
    if (v->kind != VARIABLE_OUTPUT) {
        *value = d->value[vr];
        return MODEL_OK;
    }
    if (!d->fresh) evaluate_outputs(d);
    *value = d->W[targets[v->first].index];
    return MODEL_OK;
}

int model_set_integer(void *m, unsigned vr, int value, int initializing) {
    (void)m; (void)vr; (void)value; (void)initializing;
    return MODEL_UNKNOWN_VR;
}

int model_get_integer(void *m, unsigned vr, int *value) {
    (void)m; (void)vr; (void)value;
    return MODEL_UNKNOWN_VR;
}

int model_set_boolean(void *m, unsigned vr, int value, int initializing) {
    (void)m; (void)vr; (void)value; (void)initializing;
    return MODEL_UNKNOWN_VR;
}

int model_get_boolean(void *m, unsigned vr, int *value) {
    (void)m; (void)vr; (void)value;
    return MODEL_UNKNOWN_VR;
}

int model_start(void *m, char *message, size_t size) {
    diagram_model *d = m;
    for (int i = 0; i < MODEL_VARIABLES; ++i) {
        if (variables[i].kind != VARIABLE_OUTPUT && !isfinite(d->value[i])) {
            snprintf(message, size, "variable %d is not finite", i);
            return MODEL_FAILED;
        }
    }
    d->k = 0;
    d->fresh = 0;
    return MODEL_OK;
}

int model_step(void *m, double h, char *message, size_t size) {
    diagram_model *d = m;
    double ratio = h / MODEL_BASE_STEP;
    long long n = (long long)floor(ratio + 0.5);
    if (n < 1 || fabs((double)n - ratio) > 1e-6) {
        snprintf(message, size, "the communication step %.17g s is not a whole multiple of "
                 "the model's base step %.17g s", h, (double)MODEL_BASE_STEP);
        return MODEL_FAILED;
    }
    for (long long i = 0; i < n; ++i) {
        double t = time_of(d, d->k);
        int code = blocks_program_tick(program_at(d->k), t, d->X, d->V, d->C, d->S, 1);
        if (code != 0) {
            const char *what = code > 0 && code <= MODEL_FAULTS ? faults[code - 1]
                                                                : "an unknown fault";
            snprintf(message, size, "at t = %.10g s: %s", t, what);
            return MODEL_FAILED;
        }
        d->k += 1;
    }
    d->fresh = 0;
    return MODEL_OK;
}
