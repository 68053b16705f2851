/*
 * uwharness - fixed-step closed loop of a generated underwater-arm model.
 *
 *   uwharness REFERENCE.csv SCENARIO.txt OUT.csv
 *
 * The loop itself is loop.c (shared with the campaign library, library.c); this file reads the
 * inputs and writes the log. The Python reference (codegen/simulation/closed_loop.py) does the same
 * with the same CasADi functions.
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

#include "loop.h"
#include "scenario.h"
#include "table.h"

#define N MODEL_N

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

static double *table;     /* the whole reference, REFERENCE_COLS per row */
static double *p_table;   /* P* per row (MODEL_N each) when the scenario asks for p_star_table */

static int fail(const char *msg, const char *tmp, FILE *out, int code) {
  fprintf(stderr, "uwharness: error: %s\n", msg);
  if (out != NULL) fclose(out);
  if (tmp != NULL) remove(tmp);
  free(table);
  free(p_table);
  return code;
}

typedef struct {
  FILE *out;
  long log_every;
} log_ctx_t;

static int log_row(void *ctx, long k, const double *row) {
  const log_ctx_t *c = (const log_ctx_t *)ctx;
  if (k % c->log_every == 0) write_row(c->out, row, LOOP_COLS);
  return 0;
}

int main(int argc, char **argv) {
  static scenario_t sc;
  char err[HARNESS_ERR], tmp[4096];
  double t_start, t_loop, t_table = 0.0, diverged_at;
  long rows;
  int rc;
  log_ctx_t ctx;
  FILE *out;

  if (argc != 4) {
    fprintf(stderr, "usage: %s REFERENCE.csv SCENARIO.txt OUT.csv\n"
                    "  model %s, %d joints; the file formats: codegen/simulation/harness_io.py\n",
            argv[0], MODEL_NAME_STR, MODEL_N);
    return 2;
  }
  if (scenario_read(argv[2], &sc, err, sizeof err) != 0) return fail(err, NULL, NULL, 2);
  if (loop_check_arm(&sc, argv[2], err, sizeof err) != 0) return fail(err, NULL, NULL, 2);
  t_start = seconds();
  rows = reference_table(argv[1], sc.control_period, &table, err, sizeof err);
  if (rows < 0) return fail(err, NULL, NULL, 2);
  if ((out = output_open(argv[3], tmp, sizeof tmp, err, sizeof err)) == NULL) return fail(err, NULL, NULL, 2);
  write_header(out);
  if (sc.p_star_table > 0) {
    t_table = seconds();
    p_table = malloc((size_t)rows * MODEL_N * sizeof *p_table);
    if (p_table == NULL) return fail("out of memory for the P* table", tmp, out, 2);
    if (loop_p_star_table(&sc, table, rows, p_table, err, sizeof err) != 0) return fail(err, tmp, out, 2);
    t_table = seconds() - t_table;
  }
  ctx.out = out;
  ctx.log_every = (long)sc.log_every;
  t_loop = seconds();
  rc = loop_run(&sc, table, p_table, rows, log_row, &ctx, &diverged_at, err, sizeof err);
  if (rc != 0) return fail(err, tmp, out, 1);
  t_loop = seconds() - t_loop;
  free(table);
  free(p_table);
  table = p_table = NULL;
  if (fclose(out) != 0 || rename(tmp, argv[3]) != 0) {
    snprintf(err, sizeof err, "%s: cannot complete the output", argv[3]);
    remove(tmp);
    return fail(err, NULL, NULL, 2);
  }
  printf("uwharness: %ld periods, loop %.6f s, total %.6f s", rows, t_loop, seconds() - t_start);
  if (sc.p_star_table > 0) printf(" (P* table before the loop %.6f s)", t_table);
  printf("\n");
#ifdef LOOP_PROFILE
  printf("loop_profile sensors %.6f controller %.6f row %.6f callback %.6f plant %.6f\n", loop_profile[0],
         loop_profile[1], loop_profile[2], loop_profile[3], loop_profile[4]);
#endif
  return 0;
}
