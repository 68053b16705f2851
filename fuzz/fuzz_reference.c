/* libFuzzer target: the harness's reference-table reader (c_harness/scenario.c) on arbitrary
 * bytes. Any input: no crash, no sanitizer finding; a refusal has a message naming the file;
 * every row read has REFERENCE_COLS finite numbers. */
#define _POSIX_C_SOURCE 200809L   /* fmemopen */
#include <math.h>

#include "fuzz_parser.h"

static void fuzz_require_finite_row(const double *row, size_t n) {
  size_t k;
  for (k = 0; k < n; k++) {
    if (!isfinite(row[k])) {
      fprintf(stderr, "reference_next returned a row with column %zu = %g\n", k + 1, row[k]);
      abort();
    }
  }
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
  static reference_t r;   /* its line buffer is 16 KiB: not on the stack */
  double row[REFERENCE_COLS];
  char err[HARNESS_ERR] = "";
  int rc = reference_attach(&r, fuzz_open(data, size), FUZZ_PATH, err, sizeof err);
  if (rc == 0) {
    while ((rc = reference_next(&r, row, err, sizeof err)) == 1) fuzz_require_finite_row(row, REFERENCE_COLS);
    reference_close(&r);
  }
  fuzz_require_message(rc, err);
  return 0;
}
