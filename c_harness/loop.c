/* Per control period k (t_k = k Ts, one reference row each): sample the plant (measure), apply the
 * sensor faults, run controller_step, log the row, then advance the plant plant_substeps integrator
 * steps with the voltage held (plant_step_unloaded while the payload is 0) (after the late part of the previous
 * command under jitter, or with the period's mean voltage under jitter_mean); with a P* table, controller_law
 * with the row's P* instead of controller_step; k_v and M_fr are scaled from the first period with
 * t_k >= friction_step_time. codegen/simulation/closed_loop.py
 * does the same with the same CasADi functions, in the same order. */
#include "loop.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

#include "faults.h"

#define N MODEL_N
typedef model_real real_t;   /* the model's precision (double or float); the log is double */

#ifdef LOOP_PROFILE
/* A benchmark build only (bench/profile.py, -DLOOP_PROFILE): seconds spent per part of the loop,
 * summed over every loop_run of the process (static state: not for the product's builds). */
#include <time.h>
double loop_profile[LOOP_PARTS];
static double tick(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}
#define PART(k) do { const double now_ = tick(); loop_profile[k] += now_ - mark_; mark_ = now_; } while (0)
#else
#define PART(k) do { } while (0)
#endif

int loop_check_arm(const scenario_t *sc, const char *where, char *err, size_t errlen) {
  if (strcmp(sc->arm_sha256, MODEL_ARM_SHA256) == 0) return 0;
  snprintf(err, errlen, "%s: arm_sha256 %.12s... is not the arm this model was generated from "
           "(%.12s...): regenerate the code for that arm file, or use its scenario", where, sc->arm_sha256,
           MODEL_ARM_SHA256);
  return -1;
}

/* the scenario's runtime parameters in the model's precision */
static void parameters(const scenario_t *sc, real_t *p, real_t *plant_p) {
  int i;
  for (i = 0; i < SCENARIO_P_CAP; i++) p[i] = (real_t)sc->p[i];
  for (i = 0; i < SCENARIO_PLANT_P_CAP; i++) plant_p[i] = (real_t)sc->plant_p[i];
}

int loop_p_star_table(const scenario_t *sc, const double *table, long rows, double *p_table, char *err,
                      size_t errlen) {
#ifdef HARNESS_ST_CONTROLLER
  (void)sc;
  (void)table;
  (void)rows;
  (void)p_table;
  snprintf(err, errlen, "p_star_table = 1: the PLC harness runs the ST controller_step only; set p_star_table = 0");
  return -1;
#else
  real_t row_r[REFERENCE_COLS], p[N], p_ctrl[SCENARIO_P_CAP];
  real_t p_plant[SCENARIO_PLANT_P_CAP];
  long k;
  int i;
  (void)err;
  (void)errlen;
  parameters(sc, p_ctrl, p_plant);
  (void)p_plant;
  for (k = 0; k < rows; k++) {
    for (i = 0; i < REFERENCE_COLS; i++) row_r[i] = (real_t)table[k * REFERENCE_COLS + i];
    model_reference_load(row_r + 1, row_r + 1 + N, row_r + 1 + 2 * N MODEL_LOAD_P(p_ctrl), p);
    for (i = 0; i < N; i++) p_table[k * N + i] = (double)p[i];
  }
  return 0;
#endif
}

/* plant_step, or plant_step_unloaded (no gripper Jacobian) while no payload is held */
static void advance(const real_t *x, const real_t *u, const real_t *scale, const real_t *dt, const real_t *payload,
                    const real_t *p_plant, real_t *x_next) {
  (void)p_plant;
  if (*payload > 0)
    model_plant_step(x, u, scale, dt, payload MODEL_PLANT_P(p_plant), x_next);
  else
    model_plant_step_unloaded(x, u, scale, dt MODEL_PLANT_P(p_plant), x_next);
}

int loop_run(const scenario_t *sc, const double *table, const double *p_table, long rows, loop_row_fn on_row,
             void *ctx, double *diverged_at, char *err, size_t errlen) {
  double log[LOOP_COLS];
  real_t row_r[REFERENCE_COLS], mode[3];
  real_t x[3 * N], x_next[3 * N], q[N], x2[N], cur[N], u[N], state[MODEL_STATE_SIZE], state_next[MODEL_STATE_SIZE];
  real_t p_star[N], p_hat[N], p[3], scale, dt, step_dt, late, payload, u_limit;
  real_t q_true[N], x2_true[N], cur_true[N], u_prev[N], u_step[N], held_q[N], held_x2[N], held_cur[N];
  real_t p_ctrl[SCENARIO_P_CAP], p_plant[SCENARIO_PLANT_P_CAP];
  int have_prev = 0, s, i, rc;
  rng_t rng;
  long k;

  for (i = 0; i < 3 * N; i++) x[i] = (real_t)sc->x0[i];
  for (i = 0; i < MODEL_STATE_SIZE; i++) state[i] = (real_t)0;   /* the start, with or without adapt */
#ifdef HARNESS_ST_CONTROLLER
  (void)p_table;   /* loop_p_star_table refuses a table with the PLC controller */
#endif
  for (i = 0; i < 3; i++) mode[i] = (real_t)sc->mode[i];
  parameters(sc, p_ctrl, p_plant);
  (void)p_ctrl;
  dt = (real_t)(sc->control_period / sc->plant_substeps);
  u_limit = (real_t)sc->voltage_limit;
  rng_seed(&rng, (uint64_t)sc->seed);

#ifdef LOOP_PROFILE
  double mark_ = tick();
#endif
  for (k = 0; k < rows; k++) {
    const double *row = table + k * REFERENCE_COLS;
    const double t = row[0], *p_d = row + 1 + 3 * N;
    const real_t *q_d = row_r + 1, *qd_d = row_r + 1 + N, *qdd_d = row_r + 1 + 2 * N;
    double e2 = 0.0;
    for (i = 0; i < REFERENCE_COLS; i++) row_r[i] = (real_t)row[i];
    model_measure(x, q_true, x2_true, cur_true);
    /* sensor faults, in the order of codegen/simulation/closed_loop.py */
    for (i = 0; i < N; i++) {
      q[i] = sc->encoder_counts > 0 ? (real_t)quantize((double)q_true[i], (long)sc->encoder_counts) : q_true[i];
      x2[i] = x2_true[i];
      cur[i] = cur_true[i];
    }
    if (sc->noise_x2 > 0)
      for (i = 0; i < N; i++) x2[i] = (real_t)((double)x2[i] + sc->noise_x2 * rng_normal(&rng));
    if (sc->noise_current > 0)
      for (i = 0; i < N; i++) cur[i] = (real_t)((double)cur[i] + sc->noise_current * rng_normal(&rng));
    if (sc->stuck_periods > 0 && k > 0 && sc->stuck_start <= t &&
        t < sc->stuck_start + sc->stuck_periods * sc->control_period) {
      memcpy(q, held_q, sizeof q);
      memcpy(x2, held_x2, sizeof x2);
      memcpy(cur, held_cur, sizeof cur);
    }
    memcpy(held_q, q, sizeof q);
    memcpy(held_x2, x2, sizeof x2);
    memcpy(held_cur, cur, sizeof cur);
    PART(LOOP_PART_SENSORS);
#ifndef HARNESS_ST_CONTROLLER
    if (p_table != NULL) {
      for (i = 0; i < N; i++) p_star[i] = (real_t)p_table[k * N + i];
      model_controller_law(q, x2, cur, q_d, qd_d, qdd_d, p_star, state, mode, &u_limit MODEL_LAW_P(p_ctrl), u,
                           state_next, p_hat);
    } else
#endif
      model_controller_step(q, x2, cur, q_d, qd_d, qdd_d, state, mode, &u_limit MODEL_STEP_P(p_ctrl), u, state_next,
                            p_star, p_hat);
    memcpy(state, state_next, sizeof state);
    PART(LOOP_PART_CONTROLLER);
    model_gripper(q_true, p);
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
    log[LOOP_COLS - 1] = sqrt(e2) * 1e3;
    PART(LOOP_PART_ROW);
    if (on_row != NULL && (rc = on_row(ctx, k, log)) != 0) return rc;
    PART(LOOP_PART_CALLBACK);
    for (i = 0; i < LOOP_COLS; i++) {
      if (!isfinite(log[i])) {
        snprintf(err, errlen, "t = %.6f s: logged value %d is not finite (the loop diverged)", t, i);
        *diverged_at = t;
        return 1;
      }
    }
    {
      double sc1 = t >= sc->friction_step_time ? sc->friction_step_scale : 1.0;
      if (sc->friction_step2_time > 0 && t >= sc->friction_step2_time) sc1 = sc1 * sc->friction_step2_scale;
      scale = (real_t)sc1;
    }
    payload = (real_t)(sc->payload_mass > 0 && t >= sc->payload_time ? sc->payload_mass : 0.0);
    step_dt = dt;
    memcpy(u_step, u, sizeof u);
    if (sc->jitter > 0) {
      late = (real_t)(sc->jitter * rng_uniform(&rng) * sc->control_period);
      if (sc->jitter_mean > 0) {
        /* one step: the period's mean voltage (late s of the previous command, the rest of the new) */
        const real_t ts = (real_t)sc->control_period;
        for (i = 0; i < N; i++) u_step[i] = (late * (have_prev ? u_prev[i] : u[i]) + (ts - late) * u[i]) / ts;
      } else {
        advance(x, have_prev ? u_prev : u, &scale, &late, &payload, p_plant, x_next);
        memcpy(x, x_next, sizeof x);
        step_dt = (real_t)(((real_t)sc->control_period - late) / (real_t)sc->plant_substeps);
      }
    }
    for (s = 0; s < sc->plant_substeps; s++) {
      advance(x, u_step, &scale, &step_dt, &payload, p_plant, x_next);
      memcpy(x, x_next, sizeof x);
    }
    memcpy(u_prev, u, sizeof u);
    have_prev = 1;
    PART(LOOP_PART_PLANT);
  }
  return 0;
}
