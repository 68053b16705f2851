/*
 * uwharness - fixed-step closed loop of a generated underwater-arm model.
 *
 *   uwharness REFERENCE.csv SCENARIO.txt OUT.csv
 *
 * Per control period k (t_k = k Ts, one reference row each): sample the plant (measure),
 * run controller_step, log the row, then advance the plant plant_substeps RK4 steps with the
 * voltage held; k_v and M_fr are scaled from the first period with t_k >= friction_step_time.
 * The Python reference (codegen/simulate.py) does the same with the same CasADi functions.
 * The reference is read and checked whole before the loop (one allocation); the loop's own
 * time is printed on stdout. Output is written to OUT.csv.tmp and renamed when the run
 * completes. Exit codes: 0 success, 1 numerical failure, 2 bad arguments or input files.
 * Nothing is allocated in the loop.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "faults.h"
#include "scenario.h"

#define N MODEL_N
#define TIME_TOL 1e-9   /* s, reference row k must be at k * control_period */
#define NCOLS (1 + 6 * N + 4)
typedef casadi_real real_t;   /* the model's precision (double or float); file I/O is double */

static void write_row(FILE *out, const double *v, int n) {
  int i;
  for (i = 0; i < n; i++) fprintf(out, i ? ",%.17g" : "%.17g", v[i]);
  fputc('\n', out);
}

static void write_header(FILE *out) {
  static const char *const groups[] = {"q", "x2", "I", "u", "P_star", "P_hat"};
  int g, i;
  fputs("t", out);
  for (g = 0; g < 6; g++)
    for (i = 0; i < N; i++) fprintf(out, ",%s%d", groups[g], i);
  fputs(",p_x,p_y,p_z,err_mm\n", out);
}

static double *table;   /* the whole reference, REFERENCE_COLS per row */

static int fail(const char *msg, const char *tmp, FILE *out, reference_t *ref, int code) {
  fprintf(stderr, "uwharness: error: %s\n", msg);
  if (out != NULL) fclose(out);
  if (tmp != NULL) remove(tmp);
  if (ref != NULL) reference_close(ref);
  free(table);
  return code;
}

static double seconds(void) {
  struct timespec t;
  clock_gettime(CLOCK_MONOTONIC, &t);
  return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

/* Read and check every row (time column k * control period); returns the row count or -1. */
static long load_reference(reference_t *ref, const char *path, double period, char *err, size_t errlen) {
  long rows = 0, cap = 0;
  double row[REFERENCE_COLS];
  int rc;
  while ((rc = reference_next(ref, row, err, errlen)) == 1) {
    if (fabs(row[0] - (double)rows * period) > TIME_TOL * (1.0 + fabs(row[0]))) {
      snprintf(err, errlen, "%s line %ld: t = %.17g, expected %.17g (row k at k * control_period %g s)", path,
               ref->line, row[0], (double)rows * period, period);
      return -1;
    }
    if (rows == cap) {
      double *grown;
      cap = cap ? 2 * cap : 4096;
      grown = realloc(table, (size_t)cap * REFERENCE_COLS * sizeof *table);
      if (grown == NULL) {
        snprintf(err, errlen, "%s: out of memory at row %ld", path, rows);
        return -1;
      }
      table = grown;
    }
    memcpy(table + rows * REFERENCE_COLS, row, sizeof row);
    rows++;
  }
  if (rc < 0) return -1;
  if (rows == 0) {
    snprintf(err, errlen, "%s: no data rows after the header", path);
    return -1;
  }
  return rows;
}

int main(int argc, char **argv) {
  static scenario_t sc;
  static reference_t ref;
  static real_t w_ctrl[MODEL_CONTROLLER_WORK_SIZE], w_plant[MODEL_PLANT_WORK_SIZE], w_grip[MODEL_GRIPPER_WORK_SIZE];
  static real_t w_meas[MODEL_MEASURE_WORK_SIZE];
  char err[HARNESS_ERR], tmp[4096];
  double log[NCOLS], t_start, t_loop;
  long rows;
  real_t row_r[REFERENCE_COLS], mode[3];
  real_t x[3 * N], x_next[3 * N], q[N], x2[N], cur[N], u[N], state[3 * N], state_next[3 * N];
  real_t p_star[N], p_hat[N], p[3], scale, dt, step_dt, late, payload, u_limit;
  real_t q_true[N], x2_true[N], cur_true[N], u_prev[N], held_q[N], held_x2[N], held_cur[N];
  int have_prev = 0;
  rng_t rng;
  long k;
  int s, i;
  FILE *out;

  if (argc != 4) {
    fprintf(stderr, "usage: %s REFERENCE.csv SCENARIO.txt OUT.csv\n"
                    "  model %s, %d joints; see c_harness/README.md for the file formats\n",
            argv[0], MODEL_NAME_STR, N);
    return 2;
  }
  if (scenario_read(argv[2], &sc, err, sizeof err) != 0) return fail(err, NULL, NULL, NULL, 2);
  if (strcmp(sc.arm_sha256, MODEL_ARM_SHA256) != 0) {
    snprintf(err, sizeof err, "%s: arm_sha256 %.12s... is not the arm this model was generated from "
             "(%.12s...): regenerate the code for that arm file, or use its scenario", argv[2], sc.arm_sha256,
             MODEL_ARM_SHA256);
    return fail(err, NULL, NULL, NULL, 2);
  }
  t_start = seconds();
  if (reference_open(&ref, argv[1], err, sizeof err) != 0) return fail(err, NULL, NULL, NULL, 2);
  rows = load_reference(&ref, argv[1], sc.control_period, err, sizeof err);
  if (rows < 0) return fail(err, NULL, NULL, &ref, 2);
  reference_close(&ref);
  if (strlen(argv[3]) + 5 > sizeof tmp) return fail("output path too long", NULL, NULL, &ref, 2);
  snprintf(tmp, sizeof tmp, "%s.tmp", argv[3]);
  out = fopen(tmp, "w");
  if (out == NULL) {
    snprintf(err, sizeof err, "%s: cannot write the output", argv[3]);
    return fail(err, NULL, NULL, &ref, 2);
  }
  write_header(out);
  for (i = 0; i < 3 * N; i++) {
    x[i] = (real_t)sc.x0[i];
    state[i] = (real_t)0;
  }
  for (i = 0; i < 3; i++) mode[i] = (real_t)sc.mode[i];
  dt = (real_t)(sc.control_period / sc.plant_substeps);
  u_limit = (real_t)sc.voltage_limit;
  rng_seed(&rng, (uint64_t)sc.seed);

  t_loop = seconds();
  for (k = 0; k < rows; k++) {
    const double *row = table + k * REFERENCE_COLS;
    const double t = row[0], *p_d = row + 1 + 3 * N;
    const real_t *q_d = row_r + 1, *qd_d = row_r + 1 + N, *qdd_d = row_r + 1 + 2 * N;
    double e2 = 0.0;
    for (i = 0; i < REFERENCE_COLS; i++) row_r[i] = (real_t)row[i];
    model_measure(x, q_true, x2_true, cur_true, w_meas);
    /* sensor faults, in the order of codegen/simulate.py */
    for (i = 0; i < N; i++) {
      q[i] = sc.encoder_counts > 0 ? (real_t)quantize((double)q_true[i], (long)sc.encoder_counts) : q_true[i];
      x2[i] = x2_true[i];
      cur[i] = cur_true[i];
    }
    if (sc.noise_x2 > 0)
      for (i = 0; i < N; i++) x2[i] = (real_t)((double)x2[i] + sc.noise_x2 * rng_normal(&rng));
    if (sc.noise_current > 0)
      for (i = 0; i < N; i++) cur[i] = (real_t)((double)cur[i] + sc.noise_current * rng_normal(&rng));
    if (sc.stuck_periods > 0 && k > 0 && sc.stuck_start <= t && t < sc.stuck_start + sc.stuck_periods * sc.control_period) {
      memcpy(q, held_q, sizeof q);
      memcpy(x2, held_x2, sizeof x2);
      memcpy(cur, held_cur, sizeof cur);
    }
    memcpy(held_q, q, sizeof q);
    memcpy(held_x2, x2, sizeof x2);
    memcpy(held_cur, cur, sizeof cur);
    model_controller_step(q, x2, cur, q_d, qd_d, qdd_d, state, mode, &u_limit, u, state_next, p_star, p_hat,
                          w_ctrl);
    memcpy(state, state_next, sizeof state);
    model_gripper(q_true, p, w_grip);
    for (i = 0; i < 3; i++) e2 = e2 + ((double)p[i] - p_d[i]) * ((double)p[i] - p_d[i]);
    log[0] = t;
    for (i = 0; i < N; i++) {
      log[1 + i] = q_true[i];
      log[1 + N + i] = x2_true[i];
      log[1 + 2 * N + i] = cur_true[i];
      log[1 + 3 * N + i] = u[i];
      log[1 + 4 * N + i] = p_star[i];
      log[1 + 5 * N + i] = p_hat[i];
    }
    for (i = 0; i < 3; i++) log[1 + 6 * N + i] = p[i];
    log[NCOLS - 1] = sqrt(e2) * 1e3;
    if (k % (long)sc.log_every == 0) write_row(out, log, NCOLS);
    for (i = 0; i < NCOLS; i++) {
      if (!isfinite(log[i])) {
        snprintf(err, sizeof err, "t = %.6f s: logged value %d is not finite (the loop diverged)", t, i);
        return fail(err, tmp, out, NULL, 1);
      }
    }
    {
      double sc1 = t >= sc.friction_step_time ? sc.friction_step_scale : 1.0;
      if (sc.friction_step2_time > 0 && t >= sc.friction_step2_time) sc1 = sc1 * sc.friction_step2_scale;
      scale = (real_t)sc1;
    }
    payload = (real_t)(sc.payload_mass > 0 && t >= sc.payload_time ? sc.payload_mass : 0.0);
    step_dt = dt;
    if (sc.jitter > 0) {
      late = (real_t)(sc.jitter * rng_uniform(&rng) * sc.control_period);
      model_plant_step(x, have_prev ? u_prev : u, &scale, &late, &payload, x_next, w_plant);
      memcpy(x, x_next, sizeof x);
      step_dt = (real_t)(((real_t)sc.control_period - late) / (real_t)sc.plant_substeps);
    }
    for (s = 0; s < sc.plant_substeps; s++) {
      model_plant_step(x, u, &scale, &step_dt, &payload, x_next, w_plant);
      memcpy(x, x_next, sizeof x);
    }
    memcpy(u_prev, u, sizeof u);
    have_prev = 1;
  }
  t_loop = seconds() - t_loop;
  free(table);
  table = NULL;
  if (fclose(out) != 0 || rename(tmp, argv[3]) != 0) {
    snprintf(err, sizeof err, "%s: cannot complete the output", argv[3]);
    remove(tmp);
    return fail(err, NULL, NULL, NULL, 2);
  }
  printf("uwharness: %ld periods, loop %.6f s, total %.6f s\n", rows, t_loop, seconds() - t_start);
  return 0;
}
