/* Explicitly seeded random numbers for the planner core: xoshiro256** seeded by splitmix64.
 * No global state: every planner owns one adp_rng, so two planners never share a stream. */
#ifndef ADP_RNG_H
#define ADP_RNG_H
#include <stdint.h>

typedef struct {
    uint64_t s[4];
    int has_spare;   /* Marsaglia polar method yields normals in pairs */
    double spare;
} adp_rng;

void adp_rng_seed(adp_rng *r, uint64_t seed);
uint64_t adp_rng_next(adp_rng *r);
/* uniform in [0, 1) with 53 random bits */
double adp_rng_uniform(adp_rng *r);
/* standard normal */
double adp_rng_normal(adp_rng *r);

#endif
