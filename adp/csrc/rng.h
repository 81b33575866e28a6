/* Explicitly seeded random numbers for the planner core: xoshiro256** seeded by splitmix64.
 * No global state: every planner owns one adp_rng, so two planners never share a stream.
 * The generator step and the uniform are inline: the planners draw ~10^4 numbers per plan. */
#ifndef ADP_RNG_H
#define ADP_RNG_H
#include <stdint.h>

typedef struct {
    uint64_t s[4];
    int has_spare;   /* Marsaglia polar method yields normals in pairs */
    double spare;
} adp_rng;

void adp_rng_seed(adp_rng *r, uint64_t seed);

static inline uint64_t adp_rng_rotl(uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }

/* next 64 random bits (xoshiro256**, Blackman and Vigna) */
static inline uint64_t adp_rng_next(adp_rng *r) {
    uint64_t *s = r->s;
    const uint64_t result = adp_rng_rotl(s[1] * 5, 7) * 9;
    const uint64_t t = s[1] << 17;
    s[2] ^= s[0];
    s[3] ^= s[1];
    s[1] ^= s[2];
    s[0] ^= s[3];
    s[2] ^= t;
    s[3] = adp_rng_rotl(s[3], 45);
    return result;
}

/* uniform in [0, 1) with 53 random bits */
static inline double adp_rng_uniform(adp_rng *r) {
    return (double)(adp_rng_next(r) >> 11) * 0x1.0p-53;
}

/* standard normal */
double adp_rng_normal(adp_rng *r);

#endif
