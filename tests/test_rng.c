#include <criterion/criterion.h>
#include <math.h>

#include "rng.h"

Test(rng, pcg32_reference_vector)
{
    /* pcg32-demo from the PCG reference implementation: pcg32_srandom_r(&rng, 42u, 54u). */
    static const uint32_t expected[6] = {0xa15c02b7u, 0x7b47f409u, 0xba1d3330u,
                                         0x83d2f293u, 0xbfa4784bu, 0xcbed606eu};
    Rng rng = rng_init(42u, 54u);
    for (int i = 0; i < 6; i++) {
        cr_assert_eq(rng_next_u32(&rng), expected[i], "output %d", i);
    }
}

Test(rng, streams_are_reproducible_and_distinct)
{
    Rng a = rng_seed(7, 123, 4, 0);
    Rng b = rng_seed(7, 123, 4, 0);
    Rng c = rng_seed(7, 124, 4, 0);
    Rng d = rng_seed(8, 123, 4, 0);
    int same_ac = 0;
    int same_ad = 0;
    for (int i = 0; i < 1000; i++) {
        uint32_t x = rng_next_u32(&a);
        cr_assert_eq(x, rng_next_u32(&b));
        same_ac += x == rng_next_u32(&c);
        same_ad += x == rng_next_u32(&d);
    }
    cr_assert_leq(same_ac, 1);
    cr_assert_leq(same_ad, 1);
}

Test(rng, uniform_moments)
{
    Rng rng = rng_seed(1, 2, 3, 4);
    const int n = 1000000;
    double sum = 0.0;
    double sum2 = 0.0;
    float lo = 1.0f;
    float hi = 0.0f;
    for (int i = 0; i < n; i++) {
        float u = rng_uniform(&rng);
        lo = fminf(lo, u);
        hi = fmaxf(hi, u);
        sum += (double)u;
        sum2 += (double)u * (double)u;
    }
    /* Mean 1/2 (sd of the mean 0.289/sqrt(n)), second moment 1/3 (sd 0.298/sqrt(n)). */
    cr_assert_lt(fabs(sum / n - 0.5), 5.0 * 0.2887 / sqrt(n));
    cr_assert_lt(fabs(sum2 / n - 1.0 / 3.0), 5.0 * 0.2981 / sqrt(n));
    cr_assert_geq(lo, 0.0f);
    cr_assert_lt(hi, 1.0f);
    /* The largest value the 24-bit construction can produce is 1 - 2^-24. */
    cr_assert_eq((float)(0xFFFFFFFFu >> 8) * 0x1p-24f, 1.0f - 0x1p-24f);
}
