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

#define N MODEL_N
#define TIME_TOL 1e-9   /* s, reference row k must be at k * control_period */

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

static int fail(const char *msg, const char *tmp, FILE *out, reference_t *ref, int code) {
  fprintf(stderr, "uwharness: error: %s\n", msg);
  if (out != NULL) fclose(out);
  if (tmp != NULL) remove(tmp);
  if (ref != NULL) reference_close(ref);
  free(table);
  free(p_table);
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
  static reference_t ref;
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
  if (scenario_read(argv[2], &sc, err, sizeof err) != 0) return fail(err, NULL, NULL, NULL, 2);
  if (loop_check_arm(&sc, argv[2], err, sizeof err) != 0) return fail(err, NULL, NULL, NULL, 2);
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
  if (sc.p_star_table > 0) {
    t_table = seconds();
    p_table = malloc((size_t)rows * MODEL_N * sizeof *p_table);
    if (p_table == NULL) return fail("out of memory for the P* table", tmp, out, NULL, 2);
    if (loop_p_star_table(&sc, table, rows, p_table, err, sizeof err) != 0) return fail(err, tmp, out, NULL, 2);
    t_table = seconds() - t_table;
  }
  ctx.out = out;
  ctx.log_every = (long)sc.log_every;
  t_loop = seconds();
  rc = loop_run(&sc, table, p_table, rows, log_row, &ctx, &diverged_at, err, sizeof err);
  if (rc != 0) return fail(err, tmp, out, NULL, 1);
  t_loop = seconds() - t_loop;
  free(table);
  free(p_table);
  table = p_table = NULL;
  if (fclose(out) != 0 || rename(tmp, argv[3]) != 0) {
    snprintf(err, sizeof err, "%s: cannot complete the output", argv[3]);
    remove(tmp);
    return fail(err, NULL, NULL, NULL, 2);
  }
  printf("uwharness: %ld periods, loop %.6f s, total %.6f s", rows, t_loop, seconds() - t_start);
  if (sc.p_star_table > 0) printf(" (P* table before the loop %.6f s)", t_table);
  printf("\n");
  return 0;
}
