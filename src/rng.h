/* rng: PCG32 random streams (O'Neill 2014, pcg32 XSH-RR) and seed hashing.
 *
 * Contract: header-only value type. A stream is a pure function of its (state, sequence) seed:
 * rng_seed(seed, a, b, c) derives both from a 64-bit user seed and up to three indices (pixel,
 * sample, pass, ...), so every sample's random numbers are independent of the thread that
 * draws them. Not shared between threads.
 */
#ifndef SRC_RNG_H
#define SRC_RNG_H

#include "common.h"

typedef struct Rng {
    uint64_t state;
    uint64_t inc;     /* odd */
} Rng;

/* SplitMix64 finaliser: a bijective avalanche of 64 bits. */
static inline uint64_t rng_mix64(uint64_t z)
{
    z += 0x9E3779B97F4A7C15ull;
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
}

/* FNV-1a over `bytes` bytes, continuing from `h` (start with RNG_HASH_START): a fingerprint of
 * data (a scene file, a checkpoint), not a random stream. */
#define RNG_HASH_START 0xCBF29CE484222325ull

static inline uint64_t rng_hash_bytes(uint64_t h, const void *data, size_t bytes)
{
    const unsigned char *p = data;
    for (size_t i = 0; i < bytes; i++) {
        h = (h ^ p[i]) * 0x100000001B3ull;
    }
    return h;
}

static inline uint32_t rng_next_u32(Rng *rng)
{
    uint64_t old = rng->state;
    rng->state = old * 6364136223846793005ull + rng->inc;
    uint32_t xorshifted = (uint32_t)(((old >> 18u) ^ old) >> 27u);
    uint32_t rot = (uint32_t)(old >> 59u);
    return (xorshifted >> rot) | (xorshifted << ((32u - rot) & 31u));
}

/* PCG's reference seeding (pcg32_srandom_r): stream `init_seq`, position `init_state`. */
static inline Rng rng_init(uint64_t init_state, uint64_t init_seq)
{
    Rng rng;
    rng.state = 0;
    rng.inc = (init_seq << 1u) | 1u;
    rng_next_u32(&rng);
    rng.state += init_state;
    rng_next_u32(&rng);
    return rng;
}

/* Stream for (seed, a, b, c): both the position and the stream selector are hashes of all four,
 * so neighbouring pixels or samples get unrelated streams. */
static inline Rng rng_seed(uint64_t seed, uint64_t a, uint64_t b, uint64_t c)
{
    uint64_t h = rng_mix64(seed);
    h = rng_mix64(h ^ a);
    h = rng_mix64(h ^ b);
    h = rng_mix64(h ^ c);
    return rng_init(h, rng_mix64(h ^ 0xDA3E39CB94B95BDBull));
}

/* A valid stream that nothing is meant to draw from, for a path whose numbers all come from
 * elsewhere (it spares seeding one it will not use). */
#define RNG_UNSEEDED ((Rng){0u, 1u})

/* Uniform float in [0, 1): 24 random bits, so the largest value is 1 - 2^-24. */
static inline float rng_uniform(Rng *rng)
{
    return (float)(rng_next_u32(rng) >> 8) * 0x1p-24f;
}

#endif
