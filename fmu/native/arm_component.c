/* Model core of the exported two-link arm: variables by value reference around the generated
   arm kernel (arm_model.h/.c, generated from blocks/library/arm/symbolic.py). The dynamics are
   not written here: each communication step calls arm_advance.
   Value references (the exporter's modelDescription.xml uses the same table):
     0-1 Fa (input)   2-3 q  4-5 qd  6-7 x  8-9 x_dot  10-11 F (outputs)
     12 l1 13 l2 14 m1 15 m2 16 g 17 x1e 18 ke 19 be 20-21 q0 22-23 qd0 24 min_det (parameters)
     25 substeps (Integer)  26 wall (Boolean) */
#include <stdio.h>
#include "arm_model.h"
#include "blocks_model.h"
#include "model_config.h"

#define N_REAL 25
#define VR_FA 0
#define VR_OUT 2
#define VR_PARAM 12
#define VR_SUBSTEPS 25
#define VR_WALL 26

typedef struct {
    double r[N_REAL];
    int substeps, wall;
    double x[4];
} arm_component;

static const double default_reals[N_REAL] = MODEL_DEFAULT_REALS;

size_t model_size(void) { return sizeof(arm_component); }

static void params_of(const arm_component *a, arm_params *p) {
    p->l1 = a->r[12]; p->l2 = a->r[13]; p->m1 = a->r[14]; p->m2 = a->r[15];
    p->g = a->r[16]; p->x1e = a->r[17]; p->ke = a->r[18]; p->be = a->r[19];
    p->wall = a->wall;
}

static void refresh_outputs(arm_component *a) {
    arm_params p;
    params_of(a, &p);
    arm_outputs(&p, a->x, &a->r[2], &a->r[4], &a->r[6], &a->r[8], &a->r[10]);
}

static void initial_state(arm_component *a) {
    a->x[0] = a->r[20]; a->x[1] = a->r[21]; a->x[2] = a->r[22]; a->x[3] = a->r[23];
}

void model_defaults(void *m) {
    arm_component *a = m;
    for (int i = 0; i < N_REAL; ++i) a->r[i] = default_reals[i];
    a->substeps = MODEL_DEFAULT_SUBSTEPS;
    a->wall = MODEL_DEFAULT_WALL;
    initial_state(a);
    refresh_outputs(a);
}

int model_set_real(void *m, unsigned vr, double value, int initializing) {
    arm_component *a = m;
    if (vr >= N_REAL) return MODEL_UNKNOWN_VR;
    if (vr >= VR_OUT && vr < VR_PARAM) return MODEL_NOT_SETTABLE;
    if (vr >= VR_PARAM && !initializing) return MODEL_NOT_SETTABLE;
    a->r[vr] = value;
    if (vr >= VR_PARAM) {
        initial_state(a);
        refresh_outputs(a);
    }
    return MODEL_OK;
}

int model_get_real(void *m, unsigned vr, double *value) {
    arm_component *a = m;
    if (vr >= N_REAL) return MODEL_UNKNOWN_VR;
    *value = a->r[vr];
    return MODEL_OK;
}

int model_set_integer(void *m, unsigned vr, int value, int initializing) {
    if (vr != VR_SUBSTEPS) return MODEL_UNKNOWN_VR;
    if (!initializing) return MODEL_NOT_SETTABLE;
    ((arm_component *)m)->substeps = value;
    return MODEL_OK;
}

int model_get_integer(void *m, unsigned vr, int *value) {
    if (vr != VR_SUBSTEPS) return MODEL_UNKNOWN_VR;
    *value = ((arm_component *)m)->substeps;
    return MODEL_OK;
}

int model_set_boolean(void *m, unsigned vr, int value, int initializing) {
    arm_component *a = m;
    if (vr != VR_WALL) return MODEL_UNKNOWN_VR;
    if (!initializing) return MODEL_NOT_SETTABLE;
    a->wall = value != 0;
    refresh_outputs(a);
    return MODEL_OK;
}

int model_get_boolean(void *m, unsigned vr, int *value) {
    if (vr != VR_WALL) return MODEL_UNKNOWN_VR;
    *value = ((arm_component *)m)->wall;
    return MODEL_OK;
}

int model_start(void *m, char *message, size_t size) {
    arm_component *a = m;
    arm_params p;
    for (int i = 12; i < 16; ++i) {
        if (!(a->r[i] > 0)) {
            snprintf(message, size, "l1, l2, m1 and m2 must be positive");
            return MODEL_FAILED;
        }
    }
    if (a->substeps < 1) {
        snprintf(message, size, "substeps must be at least 1, got %d", a->substeps);
        return MODEL_FAILED;
    }
    initial_state(a);
    params_of(a, &p);
    double det = arm_det_jacobian(&p, a->x);
    if ((det < 0 ? -det : det) < a->r[24]) {
        snprintf(message, size, "the initial configuration is singular (|det J| = %g m^2)", det);
        return MODEL_FAILED;
    }
    refresh_outputs(a);
    return MODEL_OK;
}

int model_step(void *m, double h, char *message, size_t size) {
    arm_component *a = m;
    arm_params p;
    params_of(a, &p);
    if (arm_advance(&p, a->x, &a->r[VR_FA], h, a->substeps, a->r[24])) {
        snprintf(message, size,
                 "the arm reached a singular configuration (|det J| < min_det = %g m^2): "
                 "stretched out or folded", a->r[24]);
        return MODEL_FAILED;
    }
    refresh_outputs(a);
    return MODEL_OK;
}
