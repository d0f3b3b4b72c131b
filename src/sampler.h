/* sampler: the numbers a path consumes — a low-discrepancy sequence over every path dimension
 * (Owen-scrambled Sobol', sobol.h) or independent PCG32 numbers (rng.h).
 *
 * Contract: a Sampler is a small value owned by one path (one camera sample, eye path or
 * photon); it is a pure function of what sampler_init is given, so results never depend on the
 * thread. Dimensions are assigned explicitly, the same for every path of a sequence:
 *
 *     camera paths (pt):  0, 1 pixel jitter; 2 .. 2+W-1 the W wavelength numbers (when the
 *                         wavelength sequence is `sampler`); then per vertex
 *     ppm eye paths:      0, 1 pixel jitter (wavelengths are per pass); then per vertex,
 *                         from pt's first vertex dimension (integ_first_vertex_dim: the W
 *                         wavelength dimensions stay unused)
 *     ppm photons:        0 light choice, 1-2 point on the light, 3-4 emitted direction; then
 *                         per vertex
 *     per vertex k:       first + k * SLOT_COUNT + slot, the slots below
 *
 * Sobol' points are taken at `index` (the sample index of the pixel, the pass, or the photon
 * within its pass) in a sequence whose Owen scrambling is seeded by `sequence_seed` (per pixel,
 * or per pass for photons), each dimension with its own hash of it. Dimensions past the table's
 * SOBOL_DIMS get a hash of (sequence_seed, index, dimension): still a function of the sample,
 * no longer low-discrepancy. With SAMPLER_RANDOM every request, whatever its dimension, is the
 * next number of the path's PCG32 stream, in request order: plain independent numbers, against
 * which the Sobol' sampler is compared (bench section 5) and tested (`make test` runs the
 * render tests with both).
 */
#ifndef SRC_SAMPLER_H
#define SRC_SAMPLER_H

#include "common.h"
#include "rng.h"
#include "sobol.h"

typedef enum SamplerKind {
    SAMPLER_SOBOL,     /* Owen-scrambled Sobol' over every dimension (Burley 2020) */
    SAMPLER_RANDOM,    /* independent PCG32 numbers */
    SAMPLER_KIND_COUNT
} SamplerKind;

extern const char *const sampler_names[SAMPLER_KIND_COUNT];

/* What a vertex draws, in its block of SLOT_COUNT dimensions. */
typedef enum SampleSlot {
    SLOT_LIGHT_CHOICE,   /* next-event estimation: which light */
    SLOT_LIGHT_U,        /* ... and the point on it (2D) */
    SLOT_LIGHT_V,
    SLOT_BSDF_U,         /* the BSDF direction (2D; delta events choose reflection with U) */
    SLOT_BSDF_V,
    SLOT_ROULETTE,       /* Russian roulette after the vertex */
    SLOT_SPLIT,          /* the lane kept where a bundle cannot split in full */
    SLOT_COUNT
} SampleSlot;

/* Fixed dimensions at the start of a sequence. */
enum {
    SAMPLE_DIM_PIXEL = 0,          /* camera and eye paths: 2 dimensions */
    SAMPLE_DIM_CAMERA_END = 2,     /* wavelength numbers (pt) follow */
    SAMPLE_DIM_PHOTON_LIGHT = 0,   /* photons: light choice */
    SAMPLE_DIM_PHOTON_POINT = 1,   /* 2 dimensions */
    SAMPLE_DIM_PHOTON_DIR = 3,     /* 2 dimensions */
    SAMPLE_DIM_PHOTON_END = 5
};

/* The unscrambled points a worker last took in each table dimension, for samplers that walk
 * consecutive indices of one sequence's dimensions (a chunk's photons): a natural-order Sobol'
 * point is linear in the index bits, P(i) = P(k) ^ P(i ^ k), so from P(k) of the last index k
 * the next one costs the few bits where i and k differ instead of all of i's. Owned by one
 * worker; any state gives the same numbers (zeroed: P(0) = 0 everywhere), only faster. */
typedef struct SamplerPointCache {
    uint32_t index[SOBOL_DIMS];
    uint32_t point[SOBOL_DIMS];   /* sobol_u32_reversed(index[d], d) */
} SamplerPointCache;

typedef struct Sampler {
    SamplerKind kind;
    uint32_t index;            /* the point of the sequence */
    uint64_t sequence_seed;    /* scrambles the sequence */
    uint32_t sequence_seed32;  /* its two halves folded, for the per-dimension hashes */
    int first_vertex_dim;      /* dimension of vertex 0's first slot */
    const uint32_t *points;    /* NULL, or sobol_u32_reversed(index, d) for every d < SOBOL_DIMS */
    SamplerPointCache *cache;  /* NULL, or (without `points`) where table points come from */
    Rng rng;                   /* SAMPLER_RANDOM's stream; sampler_random's in both kinds */
} Sampler;

/* The unscrambled points of `index` in every table dimension (bit-reversed, as Owen scrambling
 * takes them). Every pixel of a pass shares its index, so a pass computes them once and its
 * samplers read them (sampler_init's `points`) instead of walking the index bits per request. */
void sampler_points(uint32_t index, uint32_t points[SOBOL_DIMS]);

/* Start sample `index` of the sequence `sequence_seed`; `rng` is the sample's own stream (the
 * random kind's numbers, and sampler_random's; RNG_UNSEEDED where a Sobol' path never asks
 * sampler_random). Vertex blocks start at `first_vertex_dim`.
 * `points` is NULL or sampler_points(index) (borrowed; it must outlive the sampler): the same
 * numbers either way, only faster. */
static inline Sampler sampler_init(SamplerKind kind, uint64_t sequence_seed, uint64_t index,
                                   Rng rng, int first_vertex_dim, const uint32_t *points)
{
    Sampler s;
    s.kind = kind;
    s.index = (uint32_t)index;
    s.sequence_seed = sequence_seed;
    s.sequence_seed32 = (uint32_t)(sequence_seed >> 32) ^ (uint32_t)sequence_seed;
    s.first_vertex_dim = first_vertex_dim;
    s.points = points;
    s.cache = NULL;
    s.rng = rng;
    return s;
}

/* Take table points through `cache` (borrowed; it must outlive the sampler) when the sampler
 * has no `points`: the same numbers, faster when consecutive samplers sharing the cache have
 * nearby indices. */
static inline void sampler_use_cache(Sampler *s, SamplerPointCache *cache)
{
    s->cache = cache;
}

/* A 32-bit avalanche (the "lowbias32" constants of Wellons' hash prospector). */
static inline uint32_t sampler_hash32(uint32_t x)
{
    x ^= x >> 16;
    x *= 0x7feb352du;
    x ^= x >> 15;
    x *= 0x846ca68bu;
    x ^= x >> 16;
    return x;
}

/* The scramble seed of dimension `dim`: its own hash of the sequence seed, so dimensions stay
 * independent of each other while every one is a (0, 1)-sequence in the index. A 32-bit
 * avalanche is enough: the 64-bit seed was mixed by the caller. */
static inline uint32_t sampler_dimension_seed(const Sampler *s, int dim)
{
    return sampler_hash32(s->sequence_seed32 ^ ((uint32_t)dim * 0x9E3779B9u));
}

/* Each byte value with its 8 bits in reverse order. */
extern const uint8_t sampler_reverse_byte[256];

/* sobol_to_float(sobol_reverse_bits(r)): the top 24 bits of the reversed value are r's low 24
 * bits reversed, put together from three bytes of a table in fewer steps than the full
 * 32-bit reversal. */
static inline float sampler_reversed_to_float(uint32_t r)
{
    uint32_t top24 = (uint32_t)sampler_reverse_byte[r & 0xFFu] << 16 |
                     (uint32_t)sampler_reverse_byte[(r >> 8) & 0xFFu] << 8 |
                     (uint32_t)sampler_reverse_byte[(r >> 16) & 0xFFu];
    return (float)top24 * 0x1p-24f;
}

/* The value in table dimension `dim` from its unscrambled point `x` (bit-reversed). */
static inline float sampler_scrambled(const Sampler *s, uint32_t x, int dim)
{
    uint32_t seed = sampler_dimension_seed(s, dim);
    return sampler_reversed_to_float(sobol_owen_permute_reversed(x, seed));
}

/* sampler_get for every case but the common one (a Sobol' table dimension with the pass's
 * `points`), out of line so that the inline part stays small. */
float sampler_get_general(Sampler *s, int dim);

/* The sample's value in dimension `dim`, in [0, 1). Inline: a path asks a few dozen times. */
static inline float sampler_get(Sampler *s, int dim)
{
    if (s->kind == SAMPLER_SOBOL && s->points && dim < SOBOL_DIMS) {
        return sampler_scrambled(s, s->points[dim], dim);
    }
    return sampler_get_general(s, dim);
}

/* sampler_get where `needed`; elsewhere 0, not computed by the Sobol' sampler (a number that
 * cannot change the result, such as the choice among one light), still drawn by the random
 * one (whose numbers follow the order of requests, which must not change). */
static inline float sampler_get_if(Sampler *s, int dim, bool needed)
{
    return needed || s->kind == SAMPLER_RANDOM ? sampler_get(s, dim) : 0.0f;
}

/* sampler_get2 for every case but the common one, out of line. */
void sampler_get2_general(Sampler *s, int dim, float *u, float *v);

/* Dimensions `dim` and `dim + 1` at once (the same numbers as two sampler_get calls, in that
 * order, for less work). */
static inline void sampler_get2(Sampler *s, int dim, float *u, float *v)
{
    if (s->kind == SAMPLER_SOBOL && s->points && dim + 1 < SOBOL_DIMS) {
        *u = sampler_scrambled(s, s->points[dim], dim);
        *v = sampler_scrambled(s, s->points[dim + 1], dim + 1);
        return;
    }
    sampler_get2_general(s, dim, u, v);
}

/* The value of `slot` at the path's vertex `depth` (surface interactions before it). */
static inline float sampler_vertex(Sampler *s, int depth, SampleSlot slot)
{
    return sampler_get(s, s->first_vertex_dim + depth * SLOT_COUNT + (int)slot);
}

/* sampler_vertex where `needed`; elsewhere 0 (see sampler_get_if). */
static inline float sampler_vertex_if(Sampler *s, int depth, SampleSlot slot, bool needed)
{
    return sampler_get_if(s, s->first_vertex_dim + depth * SLOT_COUNT + (int)slot, needed);
}

/* The 2D slot pair starting at `slot` (SLOT_LIGHT_U or SLOT_BSDF_U) at vertex `depth`. */
static inline void sampler_vertex2(Sampler *s, int depth, SampleSlot slot, float *u, float *v)
{
    sampler_get2(s, s->first_vertex_dim + depth * SLOT_COUNT + (int)slot, u, v);
}

/* An independent number from the sample's stream, whatever the kind (for what is deliberately
 * not low-discrepancy, e.g. the `random` wavelength sequence). */
static inline float sampler_random(Sampler *s)
{
    return rng_uniform(&s->rng);
}

#endif
