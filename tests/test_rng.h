// The tests' random numbers, one stream per test program: xorshift64 (Marsaglia 2003, "Xorshift RNGs", shifts
// 13, 7, 17), uniform doubles in [0, 1) from its top 53 bits, and uniform directions on the sphere (z uniform in
// [-1, 1], Archimedes). A test that wants its own stream defines TEST_RNG_SEED before including this header.
#pragma once
#include <math.h>
#include <stdint.h>

#ifndef TEST_RNG_SEED
#define TEST_RNG_SEED 0x243f6a8885a308d3ull
#endif

static uint64_t g_rng = TEST_RNG_SEED;
static inline uint64_t rng_next(void)
{
    g_rng ^= g_rng << 13, g_rng ^= g_rng >> 7, g_rng ^= g_rng << 17;
    return g_rng;
}
static inline double urand(void) { return (double)(rng_next() >> 11) / 9007199254740992.0; }
static inline void random_dir(double d[3])
{
    double z = 2 * urand() - 1, phi = 2 * M_PI * urand(), r = sqrt(1 - z * z);
    d[0] = r * cos(phi), d[1] = z, d[2] = r * sin(phi);
}
