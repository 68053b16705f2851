/* Harness input files: the scenario (key = value) and the reference table (CSV), strictly parsed.
 * Every error message names the file, the line and what was expected. */
#ifndef HARNESS_SCENARIO_H
#define HARNESS_SCENARIO_H

#include <stdio.h>

#include "model_config.h"

#define HARNESS_MAX_LINE 16384
#define HARNESS_ERR 512
#define SCENARIO_FORMAT "uwcodegen-scenario-1"
#define REFERENCE_COLS (1 + 3 * MODEL_N + 3)   /* t, q_d, qd_d, qdd_d, p_d (x, y, z) */
/* arrays of runtime parameters keep at least one element (C99 has no empty arrays) */
#define SCENARIO_P_CAP (MODEL_P_SIZE > 0 ? MODEL_P_SIZE : 1)
#define SCENARIO_PLANT_P_CAP (MODEL_PLANT_P_SIZE > 0 ? MODEL_PLANT_P_SIZE : 1)

/* Every field's key, unit, bounds and meaning: codegen/simulation/scenario_fields.py, which checks this
 * struct and KEYS[] (scenario.c) against its table field by field (tests/test_scenario_fields.py). */
typedef struct {
  double control_period;        /* s */
  int plant_substeps;           /* plant integrator steps per control period */
  double friction_step_time;    /* s */
  double friction_step_scale;   /* - */
  double mode[3];               /* sacd, observer, extended flags */
  double x0[3 * MODEL_N];       /* initial plant state q, qd, I */
  char arm_sha256[65];          /* of the arm file the run is for */
  /* faults (optional keys; defaults: none), see codegen/simulation/faults.py */
  double seed;                  /* PRNG seed */
  double noise_x2;              /* rad/s, sigma of motor-speed noise */
  double noise_current;         /* A, sigma of current noise */
  double encoder_counts;        /* counts per output revolution, 0: ideal */
  double payload_mass;          /* kg at the gripper from payload_time */
  double payload_time;          /* s */
  double friction_step2_time;   /* s, 0: none */
  double friction_step2_scale;  /* - */
  double voltage_limit;         /* V, 0: none */
  double stuck_start;           /* s */
  double stuck_periods;         /* control periods, 0: never */
  double jitter;                /* command delay, fraction of a period (uniform 0..jitter) */
  double log_every;             /* write every k-th period to the output (1: all) */
  double p_star_table;          /* 1: P* of every reference row from a table made before the loop
                                   (reference_load), controller_law each period; 0: controller_step */
  double jitter_mean;           /* 1: under jitter, one plant step of the period with the period's mean voltage
                                   (late x previous + rest x new, per period); 0: the late part and the rest as
                                   two steps (exact zero-order hold) */
  double p[SCENARIO_P_CAP];     /* the controller's runtime parameters (MODEL_P_SIZE; default nominal) */
  double plant_p[SCENARIO_PLANT_P_CAP];   /* the plant's true coefficients (MODEL_PLANT_P_SIZE; default the
                                             scenario's, the header's PLANT_P_NOMINAL) */
} scenario_t;

typedef struct {
  FILE *file;
  const char *path;
  long line;
  char buf[HARNESS_MAX_LINE];
} reference_t;

/* Sets p and plant_p to the header's nominal values (scenario_parse does it before reading). */
void scenario_default_parameters(scenario_t *s);
/* 0 on success; on failure -1 with a message in err. scenario_parse reads an open file (named
 * `path` in messages; the caller closes it); both end with scenario_check. */
int scenario_read(const char *path, scenario_t *s, char *err, size_t errlen);
int scenario_parse(FILE *f, const char *path, scenario_t *s, char *err, size_t errlen);
/* Every number of *s finite, within the bounds of its key and whole where it counts, arm_sha256 64 hex
 * digits: 0, else -1 with "scenario: 'key' = v is outside [lo, hi]" (or "must be an integer") in err. */
int scenario_check(const scenario_t *s, char *err, size_t errlen);
/* reference_attach reads the header from an open file, which reference_close closes. */
int reference_open(reference_t *r, const char *path, char *err, size_t errlen);
int reference_attach(reference_t *r, FILE *f, const char *path, char *err, size_t errlen);
/* 1: a row was read into row[REFERENCE_COLS]; 0: end of file; -1: error (message in err). */
int reference_next(reference_t *r, double *row, char *err, size_t errlen);
void reference_close(reference_t *r);
/* Row i of the key table (scenario.c KEYS[]) for the layout check of codegen/simulation/scenario_fields.py:
 * 1 and its name, offset and size (B) in scenario_t, count of numbers (0: text), bounds, kind (0 text, 1 real, 2 whole,
 * 3 int) and whether it is required; 0 past the last row. */
int scenario_key_info(int i, const char **name, long *offset, long *size, int *count, double *lo, double *hi, int *kind,
                      int *required);

#endif
