/* The Sobol' table against SciPy's generator, Owen scrambling that keeps the (0, m, 2)-net,
 * uniformity per dimension and across pixels, and the random sampler's stream order. */
#include <criterion/criterion.h>
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "rng.h"
#include "sampler.h"
#include "sobol.h"

Test(sobol, first_points_match_joe_kuo_as_scipy_generates_them)
{
    FILE *f = fopen("tests/data/sobol_golden.csv", "r");
    cr_assert_not_null(f);
    char line[256];
    int checked = 0;
    while (fgets(line, sizeof(line), f)) {
        unsigned point, dim;
        unsigned long long value;
        if (sscanf(line, "%u,%u,%llu", &point, &dim, &value) != 3) {
            continue;   /* the comment and the header */
        }
        /* SciPy enumerates in Gray-code order; point i there is natural-order point i ^ i/2. */
        uint32_t ours = sobol_u32(point ^ (point >> 1), (int)dim);
        cr_assert_eq(ours, (uint32_t)value, "point %u, dimension %u: %08x != %08llx", point, dim,
                     ours, value);
        checked++;
    }
    fclose(f);
    cr_assert_eq(checked, 64 * 9);
    /* The first four points for d = 2, as scipy.stats.qmc.Sobol(2, scramble=False) gives them. */
    const double expected[4][2] = {{0, 0}, {0.5, 0.5}, {0.75, 0.25}, {0.25, 0.75}};
    for (uint32_t i = 0; i < 4; i++) {
        for (int d = 0; d < 2; d++) {
            cr_assert_eq(sobol_u32(i ^ (i >> 1), d) * 0x1p-32, expected[i][d]);
        }
    }
}

Test(sobol, owen_scrambling_is_a_bijection_that_keeps_prefixes)
{
    /* Nested uniform scrambling maps values sharing their top k bits to values sharing their
     * top k bits. */
    for (uint32_t seed = 1; seed < 200; seed += 37) {
        for (uint32_t x = 0; x < 4096; x++) {
            uint32_t a = x << 20;
            uint32_t b = a | 0x000FFFFFu;
            cr_assert_eq(sobol_owen_scramble(a, seed) >> 20, sobol_owen_scramble(b, seed) >> 20);
        }
    }
    uint32_t seen[256];
    memset(seen, 0, sizeof(seen));
    for (uint32_t x = 0; x < 256; x++) {
        seen[sobol_owen_scramble(x << 24, 12345u) >> 24]++;
    }
    for (int i = 0; i < 256; i++) {
        cr_assert_eq(seen[i], 1u, "the top 8 bits are permuted");
    }
}

/* Every elementary interval of the (0, m, 2)-net holds exactly one of the first 2^m points. */
static void assert_net(uint64_t sequence_seed, int m)
{
    int n = 1 << m;
    static float u[1 << 10][2];
    for (int i = 0; i < n; i++) {
        Sampler s = sampler_init(SAMPLER_SOBOL, sequence_seed, (uint64_t)i, rng_seed(1, 2, 3, 4),
                                 SAMPLE_DIM_CAMERA_END, NULL);
        u[i][0] = sampler_get(&s, SAMPLE_DIM_PIXEL);
        u[i][1] = sampler_get(&s, SAMPLE_DIM_PIXEL + 1);
    }
    static int count[1 << 10];
    for (int a = 0; a <= m; a++) {
        int b = m - a;
        memset(count, 0, sizeof(count));
        for (int i = 0; i < n; i++) {
            int cx = (int)(u[i][0] * (float)(1 << a));
            int cy = (int)(u[i][1] * (float)(1 << b));
            count[cx * (1 << b) + cy]++;
        }
        for (int c = 0; c < n; c++) {
            cr_assert_eq(count[c], 1, "seed %llx, m %d, intervals 2^%d x 2^%d: cell %d holds %d",
                         (unsigned long long)sequence_seed, m, a, b, c, count[c]);
        }
    }
}

Test(sampler, scrambled_pixel_dimensions_are_a_0_m_2_net)
{
    const uint64_t seeds[] = {0, 1, 0xDEADBEEFull, 0x9E3779B97F4A7C15ull};
    for (size_t k = 0; k < sizeof(seeds) / sizeof(seeds[0]); k++) {
        for (int m = 1; m <= 10; m++) {
            assert_net(seeds[k], m);
        }
    }
}

/* Pearson's statistic for `n` values in `bins` equal bins. */
static double chi_square(const float *values, int n, int bins)
{
    static int count[1024];
    memset(count, 0, sizeof(count));
    for (int i = 0; i < n; i++) {
        cr_assert(values[i] >= 0.0f && values[i] < 1.0f, "%g outside [0, 1)", (double)values[i]);
        count[(int)(values[i] * (float)bins)]++;
    }
    double expected = (double)n / bins;
    double chi2 = 0.0;
    for (int b = 0; b < bins; b++) {
        chi2 += (count[b] - expected) * (count[b] - expected) / expected;
    }
    return chi2;
}

/* 64 bins: the 0.1 % critical value of chi-square with 63 degrees of freedom. */
#define CHI2_63_CRITICAL 103.4

Test(sampler, every_dimension_is_uniform_along_the_sequence_and_across_pixels)
{
    const int dims[] = {0, 1, 2, 5, 17, 100, SOBOL_DIMS - 1, SOBOL_DIMS, SOBOL_DIMS + 300};
    static float values[4096];
    for (size_t k = 0; k < sizeof(dims) / sizeof(dims[0]); k++) {
        /* Along one pixel's samples: a scrambled Sobol' dimension fills the 64 bins exactly. */
        for (int i = 0; i < 4096; i++) {
            Sampler s = sampler_init(SAMPLER_SOBOL, 77, (uint64_t)i, rng_seed(0, 0, 0, 0), 0, NULL);
            values[i] = sampler_get(&s, dims[k]);
        }
        double along = chi_square(values, 4096, 64);
        cr_assert_lt(along, CHI2_63_CRITICAL, "dimension %d along the sequence: %g", dims[k],
                     along);
        if (dims[k] < SOBOL_DIMS) {
            cr_assert_eq(along, 0.0, "dimension %d: 4096 points, 64 per bin", dims[k]);
        }
        /* Across pixels at one sample index: the scrambles make it uniform, so every sample
         * of every pixel is unbiased. */
        for (int index = 0; index < 3; index++) {
            for (int p = 0; p < 4096; p++) {
                uint64_t seed = rng_mix64((uint64_t)p + 1000);
                Sampler s = sampler_init(SAMPLER_SOBOL, seed, (uint64_t)index,
                                         rng_seed(0, 0, 0, 0), 0, NULL);
                values[p] = sampler_get(&s, dims[k]);
            }
            double across = chi_square(values, 4096, 64);
            cr_assert_lt(across, CHI2_63_CRITICAL, "dimension %d at index %d across pixels: %g",
                         dims[k], index, across);
        }
    }
}

Test(sampler, dimensions_are_uncorrelated_across_pixels)
{
    const int pairs[][2] = {{0, 1}, {2, 3}, {2, 9}, {7, 14}, {40, 41}};
    for (size_t k = 0; k < sizeof(pairs) / sizeof(pairs[0]); k++) {
        double sx = 0, sy = 0, sxx = 0, syy = 0, sxy = 0;
        int n = 8192;
        for (int p = 0; p < n; p++) {
            Sampler s = sampler_init(SAMPLER_SOBOL, rng_mix64((uint64_t)p), 5,
                                     rng_seed(0, 0, 0, 0), 0, NULL);
            double x = sampler_get(&s, pairs[k][0]);
            double y = sampler_get(&s, pairs[k][1]);
            sx += x;
            sy += y;
            sxx += x * x;
            syy += y * y;
            sxy += x * y;
        }
        double cov = sxy / n - (sx / n) * (sy / n);
        double r = cov / sqrt((sxx / n - (sx / n) * (sx / n)) * (syy / n - (sy / n) * (sy / n)));
        cr_assert_lt(fabs(r), 4.0 / sqrt(n), "dimensions %d, %d: correlation %g", pairs[k][0],
                     pairs[k][1], r);
    }
}

Test(sampler, random_kind_is_the_stream_in_request_order)
{
    Rng rng = rng_seed(9, 8, 7, 6);
    Sampler s = sampler_init(SAMPLER_RANDOM, 123, 4, rng, 2, NULL);
    Rng reference = rng;
    cr_assert_eq(sampler_get(&s, 40), rng_uniform(&reference));
    cr_assert_eq(sampler_vertex(&s, 3, SLOT_BSDF_V), rng_uniform(&reference));
    cr_assert_eq(sampler_random(&s), rng_uniform(&reference));
    cr_assert_eq(sampler_get(&s, 0), rng_uniform(&reference));
}

Test(sampler, precomputed_points_and_pairs_give_the_same_numbers)
{
    static uint32_t points[SOBOL_DIMS];
    for (uint32_t index = 0; index < 300; index += 13) {
        sampler_points(index, points);
        Sampler plain = sampler_init(SAMPLER_SOBOL, 99, index, rng_seed(0, 0, 0, 0), 2, NULL);
        Sampler fast = sampler_init(SAMPLER_SOBOL, 99, index, rng_seed(0, 0, 0, 0), 2, points);
        for (int d = 0; d < SOBOL_DIMS + 20; d++) {
            cr_assert_eq(sampler_get(&plain, d), sampler_get(&fast, d), "index %u dim %d", index,
                         d);
        }
        for (int d = 0; d < SOBOL_DIMS + 4; d += 3) {
            float u;
            float v;
            float pu;
            float pv;
            sampler_get2(&plain, d, &u, &v);
            sampler_get2(&fast, d, &pu, &pv);
            cr_assert(u == sampler_get(&plain, d) && v == sampler_get(&plain, d + 1));
            cr_assert(pu == u && pv == v);
        }
    }
}

Test(sampler, the_byte_table_float_is_the_reversed_values_float)
{
    for (uint64_t r = 0; r <= 0xFFFFFFFFull; r += 65521) {
        uint32_t x = (uint32_t)r;
        cr_assert_eq(sampler_reversed_to_float(x), sobol_to_float(sobol_reverse_bits(x)),
                     "%08x", x);
    }
    for (uint32_t x = 0; x < (1u << 24); x += 97) {
        cr_assert_eq(sampler_reversed_to_float(x), sobol_to_float(sobol_reverse_bits(x)),
                     "%08x", x);
    }
}

Test(sampler, a_point_cache_gives_the_same_numbers_in_any_index_order)
{
    /* Consecutive indices (a photon chunk), then jumps back and forth. */
    static const uint32_t indices[] = {0, 1, 2, 3, 4, 5, 6, 7, 8, 4095, 4096, 4097, 77, 76,
                                       1u << 20, 5, 0xFFFFFFFFu, 3};
    static SamplerPointCache cache;
    memset(&cache, 0, sizeof(cache));
    for (size_t i = 0; i < sizeof(indices) / sizeof(indices[0]); i++) {
        Sampler plain = sampler_init(SAMPLER_SOBOL, 7, indices[i], rng_seed(0, 0, 0, 0), 5, NULL);
        Sampler cached = plain;
        sampler_use_cache(&cached, &cache);
        for (int d = 0; d < SOBOL_DIMS + 4; d += 1 + (int)(i % 3)) {
            cr_assert_eq(sampler_get(&plain, d), sampler_get(&cached, d), "index %u dim %d",
                         indices[i], d);
        }
        float u;
        float v;
        sampler_get2(&cached, 3, &u, &v);
        cr_assert(u == sampler_get(&plain, 3) && v == sampler_get(&plain, 4));
    }
}

Test(sampler, vertex_slots_are_fixed_dimensions)
{
    Sampler s = sampler_init(SAMPLER_SOBOL, 42, 17, rng_seed(0, 0, 0, 0), 5, NULL);
    Sampler t = s;
    for (int depth = 0; depth < 4; depth++) {
        for (int slot = 0; slot < SLOT_COUNT; slot++) {
            float a = sampler_vertex(&s, depth, (SampleSlot)slot);
            float b = sampler_get(&t, 5 + depth * SLOT_COUNT + slot);
            cr_assert_eq(a, b);
            /* Asking again gives the same number: nothing is consumed. */
            cr_assert_eq(sampler_vertex(&s, depth, (SampleSlot)slot), a);
        }
    }
}
