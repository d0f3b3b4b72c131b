#include "sampler.h"

#include "sobol.h"

const char *const sampler_names[SAMPLER_KIND_COUNT] = {
    [SAMPLER_SOBOL] = "sobol",
    [SAMPLER_RANDOM] = "random",
};

float sampler_get(Sampler *s, int dim)
{
    if (s->kind == SAMPLER_RANDOM) {
        return rng_uniform(&s->rng);
    }
    /* Each dimension's scramble is its own hash of the sequence seed: dimensions stay
     * independent of each other while every one is a (0, 1)-sequence in the index. */
    uint64_t h = rng_mix64(s->sequence_seed ^ ((uint64_t)(unsigned)dim * 0x9E3779B97F4A7C15ull));
    if (dim < SOBOL_DIMS) {
        return sobol_to_float(sobol_owen_scramble(sobol_u32(s->index, dim), (uint32_t)h));
    }
    return sobol_to_float((uint32_t)(rng_mix64(h ^ (uint64_t)s->index) >> 32));
}
