#include "sampler.h"

const char *const sampler_names[SAMPLER_KIND_COUNT] = {
    [SAMPLER_SOBOL] = "sobol",
    [SAMPLER_RANDOM] = "random",
};

void sampler_points(uint32_t index, uint32_t points[SOBOL_DIMS])
{
    for (int d = 0; d < SOBOL_DIMS; d++) {
        points[d] = sobol_u32_reversed(index, d);
    }
}

void sampler_get2(Sampler *s, int dim, float *u, float *v)
{
    if (s->kind == SAMPLER_RANDOM || dim + 1 >= SOBOL_DIMS || s->points || s->cache) {
        *u = sampler_get(s, dim);
        *v = sampler_get(s, dim + 1);
        return;
    }
    /* Both dimensions' points in one pass over the index bits. */
    const uint32_t *a = sobol_matrices_reversed[dim];
    const uint32_t *b = sobol_matrices_reversed[dim + 1];
    uint32_t x = 0;
    uint32_t y = 0;
    for (uint32_t index = s->index; index != 0; index >>= 1, a++, b++) {
        uint32_t mask = 0u - (index & 1u);
        x ^= *a & mask;
        y ^= *b & mask;
    }
    *u = sobol_to_float(sobol_owen_scramble_reversed(x, sampler_dimension_seed(s, dim)));
    *v = sobol_to_float(sobol_owen_scramble_reversed(y, sampler_dimension_seed(s, dim + 1)));
}
