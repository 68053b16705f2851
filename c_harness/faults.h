/* Closed-loop faults: the same pseudo-random numbers and quantisation as codegen/faults.py. */
#ifndef HARNESS_FAULTS_H
#define HARNESS_FAULTS_H
#include <stdint.h>

typedef struct { uint64_t state; } rng_t;

void rng_seed(rng_t *r, uint64_t seed);
double rng_uniform(rng_t *r);   /* (0, 1] */
double rng_normal(rng_t *r);    /* standard normal, Box-Muller */
double quantize(double q, long counts);

#endif
