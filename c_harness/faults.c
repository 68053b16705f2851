#include "faults.h"

#include <math.h>

void rng_seed(rng_t *r, uint64_t seed) { r->state = seed != 0u ? seed : 1u; }

double rng_uniform(rng_t *r) {
  uint64_t x = r->state;
  x ^= x >> 12;
  x ^= x << 25;
  x ^= x >> 27;
  r->state = x;
  return (double)((x * 0x2545F4914F6CDD1DULL) >> 11) * (1.0 / 9007199254740992.0) + (1.0 / 9007199254740992.0);
}

double rng_normal(rng_t *r) {
  const double u1 = rng_uniform(r);
  const double u2 = rng_uniform(r);
  return sqrt(-2.0 * log(u1)) * cos(6.283185307179586 * u2);
}

double quantize(double q, long counts) {
  const double step = 6.283185307179586 / (double)counts;
  return step * floor(q / step + 0.5);
}
