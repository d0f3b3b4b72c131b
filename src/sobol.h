/* sobol: Sobol' points with hash-based Owen scrambling (nested uniform scrambling in the
 * practical form of Burley 2020, "Practical Hash-based Owen Scrambling").
 *
 * Contract: pure functions and one constant table (no state; thread-safe). The generator
 * matrices come from Joe and Kuo's direction numbers new-joe-kuo-6.21201, generated into
 * sobol_matrices.c by scripts/make_sobol.py and checked there against SciPy. Points are in the
 * natural (not Gray-code) order: point i of dimension d is the XOR of the direction numbers of
 * d selected by the set bits of i, so the first 2^m points of any dimension set are a (t, m, s)
 * net. Indices are taken modulo 2^32.
 */
#ifndef SRC_SOBOL_H
#define SRC_SOBOL_H

#include "common.h"

#define SOBOL_DIMS 256   /* dimensions in the table; the sampler hashes past it */
#define SOBOL_BITS 32

/* The generator matrices: sobol_matrices[d][k] is direction number k + 1 of dimension d, as a
 * 0.32 fixed-point fraction. */
extern const uint32_t sobol_matrices[SOBOL_DIMS][SOBOL_BITS];

/* The same, each direction number bit-reversed. */
extern const uint32_t sobol_matrices_reversed[SOBOL_DIMS][SOBOL_BITS];

/* Unscrambled point `index` of dimension `dim` (< SOBOL_DIMS) as a 0.32 fixed-point value. */
static inline uint32_t sobol_u32(uint32_t index, int dim)
{
    uint32_t x = 0;
    /* Branch-free: the bits of a sample index are as good as random to a branch predictor. */
    for (const uint32_t *v = sobol_matrices[dim]; index != 0; index >>= 1, v++) {
        x ^= *v & (0u - (index & 1u));
    }
    return x;
}

/* The same point with its 32 bits in reverse order (bit 0 is the most significant). */
static inline uint32_t sobol_u32_reversed(uint32_t index, int dim)
{
    uint32_t x = 0;
    for (const uint32_t *v = sobol_matrices_reversed[dim]; index != 0; index >>= 1, v++) {
        x ^= *v & (0u - (index & 1u));
    }
    return x;
}

static inline uint32_t sobol_reverse_bits(uint32_t x)
{
    x = ((x >> 1) & 0x55555555u) | ((x & 0x55555555u) << 1);
    x = ((x >> 2) & 0x33333333u) | ((x & 0x33333333u) << 2);
    x = ((x >> 4) & 0x0F0F0F0Fu) | ((x & 0x0F0F0F0Fu) << 4);
#if defined(__GNUC__)
    return __builtin_bswap32(x);   /* one instruction for the last three steps */
#else
    x = ((x >> 8) & 0x00FF00FFu) | ((x & 0x00FF00FFu) << 8);
    return (x >> 16) | (x << 16);
#endif
}

/* Nested uniform (Owen) scrambling of a 0.32 fixed-point value: each bit is flipped by a hash
 * of the bits above it, so stratification in every elementary interval survives. Burley's
 * construction: reverse the bits, apply a Laine-Karras style permutation (which only lets
 * lower bits influence higher ones), reverse back; the constants are Burley's improved ones.
 * sobol_owen_scramble_reversed takes the input already reversed (sobol_u32_reversed);
 * sobol_owen_permute_reversed stops before the last reversal (the scrambled value, reversed). */
static inline uint32_t sobol_owen_permute_reversed(uint32_t reversed, uint32_t seed)
{
    uint32_t x = reversed + seed;
    x ^= x * 0x6c50b47cu;
    x ^= x * 0xb82f1e52u;
    x ^= x * 0xc7afe638u;
    x ^= x * 0x8d22f6e6u;
    return x;
}

static inline uint32_t sobol_owen_scramble_reversed(uint32_t reversed, uint32_t seed)
{
    return sobol_reverse_bits(sobol_owen_permute_reversed(reversed, seed));
}

static inline uint32_t sobol_owen_scramble(uint32_t x, uint32_t seed)
{
    return sobol_owen_scramble_reversed(sobol_reverse_bits(x), seed);
}

/* A 0.32 fixed-point value as a float in [0, 1): the top 24 bits, so at most 1 - 2^-24. */
static inline float sobol_to_float(uint32_t x)
{
    return (float)(x >> 8) * 0x1p-24f;
}

#endif
