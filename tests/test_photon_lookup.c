/* The FLANN-backed radius search is exact: the same points as brute force, in index order. */
#include <criterion/criterion.h>
#include <math.h>
#include <stdlib.h>

#include "diag.h"
#include "photon_lookup.h"
#include "rng.h"

Test(photon_lookup, matches_brute_force)
{
    const int n = 20000;
    float *points = malloc(sizeof(float) * 3 * (size_t)n);
    Rng rng = rng_seed(4, 0, 0, 0);
    /* Clustered points on two planes and in a box, with exact duplicates, like photons. */
    for (int i = 0; i < n; i++) {
        float a = rng_uniform(&rng), b = rng_uniform(&rng), c = rng_uniform(&rng);
        if (i % 3 == 0) {
            points[3 * i] = a;
            points[3 * i + 1] = 0.0f;
            points[3 * i + 2] = b;
        } else if (i % 3 == 1) {
            points[3 * i] = 0.0f;
            points[3 * i + 1] = a;
            points[3 * i + 2] = b;
        } else {
            points[3 * i] = a;
            points[3 * i + 1] = b;
            points[3 * i + 2] = c;
        }
        if (i % 97 == 0 && i > 0) {
            for (int k = 0; k < 3; k++) {
                points[3 * i + k] = points[3 * (i - 1) + k];
            }
        }
    }
    Diag diag;
    diag_init(&diag);
    PointIndex *index = plook_build(points, n, &diag);
    cr_assert_not_null(index, "%s", diag.error);
    PlookScratch scratch = {NULL, NULL, 0};
    char *inside = malloc((size_t)n);
    long total = 0;
    for (int q = 0; q < 400; q++) {
        /* Queries at points (radius boundary through neighbours), random spots, large radii
         * (more results than the first buffer holds). */
        float query[3];
        int at = (int)(rng_next_u32(&rng) % (uint32_t)n);
        for (int k = 0; k < 3; k++) {
            query[k] = q % 2 ? points[3 * at + k] : rng_uniform(&rng);
        }
        float radius = q % 10 == 0 ? 0.3f : 0.002f + 0.05f * rng_uniform(&rng);
        if (q % 7 == 0) {
            /* Exactly the distance to another point: that point is not strictly inside. */
            int other = (at + 1) % n;
            double d2 = 0.0;
            for (int k = 0; k < 3; k++) {
                double d = (double)points[3 * other + k] - (double)query[k];
                d2 += d * d;
            }
            radius = (float)sqrt(d2);
        }
        double r2 = (double)radius * (double)radius;
        int expected = 0;
        for (int i = 0; i < n; i++) {
            double d2 = 0.0;
            for (int k = 0; k < 3; k++) {
                double d = (double)points[3 * i + k] - (double)query[k];
                d2 += d * d;
            }
            inside[i] = d2 < r2;
            expected += inside[i];
        }
        int found = plook_within(index, query, radius, &scratch);
        cr_assert_eq(found, expected, "query %d: %d found, %d inside", q, found, expected);
        for (int k = 0; k < found; k++) {
            cr_assert(inside[scratch.indices[k]], "query %d: %d is not inside", q,
                      scratch.indices[k]);
            if (k > 0) {
                cr_assert_lt(scratch.indices[k - 1], scratch.indices[k]);
            }
        }
        total += found;
    }
    cr_assert_gt(total, 100000);   /* the big queries did overflow the first buffer */
    /* Zero radius and an empty index find nothing. */
    float origin[3] = {0.5f, 0.0f, 0.5f};
    cr_assert_eq(plook_within(index, origin, 0.0f, &scratch), 0);
    PointIndex *empty = plook_build(points, 0, &diag);
    cr_assert_not_null(empty);
    cr_assert_eq(plook_within(empty, origin, 10.0f, &scratch), 0);
    plook_destroy(empty);
    plook_destroy(index);
    plook_scratch_free(&scratch);
    free(inside);
    free(points);
}
