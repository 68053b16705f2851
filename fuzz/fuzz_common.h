/* Shared helpers of the libFuzzer targets: bytes -> doubles, range checks, a loud failure. */
#ifndef FUZZ_COMMON_H
#define FUZZ_COMMON_H
#include <math.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* Fill out[count] from the input bytes (8 per double, missing ones 0); returns how many came
 * from the input. Any bit pattern is allowed: NaN, inf, subnormals, -0. */
static size_t fuzz_doubles(const uint8_t *data, size_t size, double *out, size_t count) {
  size_t k, have = size / sizeof(double);
  for (k = 0; k < count; k++) {
    out[k] = 0.0;
    if (k < have) memcpy(&out[k], data + k * sizeof(double), sizeof(double));
  }
  return have < count ? have : count;
}

static int fuzz_in_range(const double *v, size_t n, double bound) {
  size_t k;
  for (k = 0; k < n; k++)
    if (!isfinite(v[k]) || fabs(v[k]) > bound) return 0;
  return 1;
}

static void fuzz_require_finite(const double *v, size_t n, const char *what) {
  size_t k;
  for (k = 0; k < n; k++) {
    if (!isfinite(v[k])) {
      fprintf(stderr, "non-finite %s[%zu] = %g for inputs within the documented ranges\n", what, k, v[k]);
      abort();
    }
  }
}
#endif
