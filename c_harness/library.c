/* libuwh: the closed loop as a library for campaigns (codegen/campaign/library.py loads it with
 * ctypes). One call of uwh_run is one closed-loop run fully in memory: the reference table and the
 * scenario come from the caller, the summary numbers go back; no file I/O, no allocation, no static
 * state (reentrant: callers may run it from several threads). */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>

#include "loop.h"

typedef struct {
  double max_mm;        /* mm, largest gripper error at t >= settle (over the finite periods) */
  double median_mm;     /* mm, median of the same (NaN when there is none) */
  double max_abs_u;     /* V, largest |u| of any joint over the run */
  double saturated_s;   /* s, time with |u| at the voltage limit on some joint (0 without a limit) */
  double finite;        /* 1: every logged value finite to the end; 0: the loop diverged */
  double diverged_at;   /* s, time of the first non-finite value (NaN when finite) */
  double periods;       /* control periods completed */
} uwh_summary_t;

typedef struct {
  const scenario_t *sc;
  double settle, *errors, max_abs_u;
  long count, saturated, periods;
} summary_ctx_t;

static int collect(void *ctx, long k, const double *row) {
  summary_ctx_t *c = (summary_ctx_t *)ctx;
  int i;
  (void)k;
  for (i = 0; i < LOOP_COLS; i++)
    if (!isfinite(row[i])) return 0;   /* the loop stops on this row: it is not counted */
  c->periods++;
  if (row[0] >= c->settle) c->errors[c->count++] = row[LOOP_COLS - 1];
  {
    int at_limit = 0;
    for (i = 0; i < MODEL_N; i++) {
      const double a = fabs(row[LOOP_U + i]);
      if (a > c->max_abs_u) c->max_abs_u = a;
      if (c->sc->voltage_limit > 0 && a >= c->sc->voltage_limit) at_limit = 1;
    }
    c->saturated += at_limit;
  }
  return 0;
}

static int by_value(const void *a, const void *b) {
  const double x = *(const double *)a, y = *(const double *)b;
  return (x > y) - (x < y);
}

/* Sizes the caller's declarations must match: returns MODEL_N and fills the others (p_size and
 * plant_p_size: the runtime parameter vectors, 0 when the model has none). */
long uwh_abi(long *scenario_size, long *summary_size, long *reference_cols, long *is_double, long *p_size,
             long *plant_p_size) {
  *scenario_size = (long)sizeof(scenario_t);
  *summary_size = (long)sizeof(uwh_summary_t);
  *reference_cols = REFERENCE_COLS;
  *is_double = MODEL_REAL_IS_DOUBLE;
  *p_size = MODEL_P_SIZE;
  *plant_p_size = MODEL_PLANT_P_SIZE;
  return MODEL_N;
}

/* The P* of every reference row (reference_load with the scenario's p): p_table[k * MODEL_N + i],
 * `rows` * MODEL_N doubles, for uwh_run's p_table (made once, used by every run of the same p).
 * Returns 0, or 2 with a message in err. */
int uwh_p_star_table(const double *reference, long rows, const scenario_t *sc, double *p_table, char *err,
                     long errlen) {
  if (rows < 1) {
    snprintf(err, (size_t)errlen, "rows %ld: expected a positive count", rows);
    return 2;
  }
  return loop_p_star_table(sc, reference, rows, p_table, err, (size_t)errlen) != 0 ? 2 : 0;
}

/* One closed loop over reference[rows][REFERENCE_COLS] (row k at k * control_period) with scenario
 * *sc; errors count from t >= settle (s). work: `rows` * (1 + MODEL_N) doubles of scratch (the errors,
 * then the P* table when sc->p_star_table). p_table: NULL, or the P* of every row (uwh_p_star_table):
 * controller_law with it each period instead of controller_step (the same numbers for load_from =
 * "reference": controller_step computes that P* from the reference row). Returns 0 when the run
 * was made (finite or not, see out->finite), 2 on bad input (message in err). */
int uwh_run(const double *reference, long rows, const scenario_t *sc, double settle, double *work,
            const double *p_table, uwh_summary_t *out, char *err, long errlen) {
  summary_ctx_t c;
  double diverged_at = NAN;
  int rc;
  if (scenario_check(sc, err, (size_t)errlen) != 0 || loop_check_arm(sc, "scenario", err, (size_t)errlen) != 0)
    return 2;
  if (rows < 1 || sc->plant_substeps < 1 || !(sc->control_period > 0)) {
    snprintf(err, (size_t)errlen, "rows %ld, plant_substeps %d, control_period %g: expected positive values", rows,
             sc->plant_substeps, sc->control_period);
    return 2;
  }
  c.sc = sc;
  c.settle = settle;
  c.errors = work;
  c.max_abs_u = 0.0;
  c.count = c.saturated = c.periods = 0;
  if (p_table == NULL && sc->p_star_table > 0) {
    if (loop_p_star_table(sc, reference, rows, work + rows, err, (size_t)errlen) != 0) return 2;
    p_table = work + rows;
  }
  rc = loop_run(sc, reference, p_table, rows, collect, &c, &diverged_at, err, (size_t)errlen);
  qsort(work, (size_t)c.count, sizeof *work, by_value);
  out->max_mm = c.count > 0 ? work[c.count - 1] : NAN;
  out->median_mm = c.count == 0 ? NAN : c.count % 2 ? work[c.count / 2]
                                                    : (work[c.count / 2 - 1] + work[c.count / 2]) / 2.0;
  out->max_abs_u = c.max_abs_u;
  out->saturated_s = (double)c.saturated * sc->control_period;
  out->finite = rc == 0 ? 1.0 : 0.0;
  out->diverged_at = diverged_at;
  out->periods = (double)c.periods;
  return 0;
}
