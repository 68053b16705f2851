/* The closed loop itself, shared by the uwharness executable (harness.c, file I/O) and the
 * in-memory library entry uwh_run (library.c, one call per campaign run): no file I/O, no
 * allocation and no static state, so it is reentrant. */
#ifndef HARNESS_LOOP_H
#define HARNESS_LOOP_H

#include <stddef.h>

#include "scenario.h"

#define LOOP_COLS (1 + 6 * MODEL_N + 4)   /* one logged row: t, q, x2, I, u, P_star, P_hat, p, err_mm */
#define LOOP_U (1 + 3 * MODEL_N)          /* first u column of a row */

/* The parts of a period a benchmark build (-DLOOP_PROFILE) times, into loop_profile[part] (s): the
 * sensors and their faults, the controller, the gripper point and the logged row, the row's callback
 * (uwharness: the CSV line; libuwh: the summary statistics), the plant's steps. */
enum { LOOP_PART_SENSORS, LOOP_PART_CONTROLLER, LOOP_PART_ROW, LOOP_PART_CALLBACK, LOOP_PART_PLANT, LOOP_PARTS };
#ifdef LOOP_PROFILE
extern double loop_profile[LOOP_PARTS];
#endif

/* Called once per control period with the logged row (LOOP_COLS doubles, err_mm last), before the
 * row is checked for non-finite values; a non-zero return stops the loop with that code. */
typedef int (*loop_row_fn)(void *ctx, long k, const double *row);

/* Refuse a scenario made for another arm file: 0, or -1 with a message naming `where`. */
int loop_check_arm(const scenario_t *sc, const char *where, char *err, size_t errlen);

/* The load P* of every reference row (reference_load of q_d, qd_d, qdd_d): p_table[k * MODEL_N + i],
 * `rows` * MODEL_N doubles, made before the loop when the scenario asks for p_star_table. 0, or -1
 * with a message (the PLC harness has only controller_step). */
int loop_p_star_table(const scenario_t *sc, const double *table, long rows, double *p_table, char *err,
                      size_t errlen);

/* Runs `rows` periods over `table` (REFERENCE_COLS doubles per row, row k at k * control_period);
 * with p_table (from loop_p_star_table; NULL: none) each period calls controller_law with the row's
 * P*, else controller_step computes it. Returns 0 when every period completed, 1 when a logged value
 * was not finite (message in err, *diverged_at = its time in s), or the callback's non-zero code. */
int loop_run(const scenario_t *sc, const double *table, const double *p_table, long rows, loop_row_fn on_row,
             void *ctx, double *diverged_at, char *err, size_t errlen);

#endif
