/* The interface between the generic FMI glue (fmi2_glue.c, fmi3_glue.c) and the model
   core of an exported diagram (diagram_model.c). A model core owns its variables by value
   reference; the glue owns the FMI state machine, callbacks and status codes.
   Part of the blocks FMU exporter; shipped inside every exported FMU's sources/. */
#ifndef BLOCKS_MODEL_H
#define BLOCKS_MODEL_H

#include <stddef.h>

/* Result codes of the model core. */
#define MODEL_OK 0
#define MODEL_UNKNOWN_VR 1    /* no variable of that type has this value reference */
#define MODEL_NOT_SETTABLE 2  /* the variable cannot be set now (a parameter after init) */
#define MODEL_FAILED 3        /* the model failed: message written */

size_t model_size(void);
void model_defaults(void *m);
/* The time of the first tick (s): the experiment's start time. */
void model_set_start_time(void *m, double start_time);
int model_set_real(void *m, unsigned vr, double value, int initializing);
int model_get_real(void *m, unsigned vr, double *value);
int model_set_integer(void *m, unsigned vr, int value, int initializing);
int model_get_integer(void *m, unsigned vr, int *value);
int model_set_boolean(void *m, unsigned vr, int value, int initializing);
int model_get_boolean(void *m, unsigned vr, int *value);
/* Leave initialization: check the parameters, set the initial state. */
int model_start(void *m, char *message, size_t size);
/* Advance by h seconds with the inputs as set. */
int model_step(void *m, double h, char *message, size_t size);

#endif
