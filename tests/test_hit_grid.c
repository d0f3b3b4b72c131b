/* hit_grid: every ball that holds a position is found exactly once (listings that pass the exact
 * test, with the position's cell tag or from the wide list), against brute force, for radii
 * around the median, far larger ones (the wide list), excluded balls (0, negative, NaN, or a
 * non-finite centre), duplicates, and after hgrid_shrink. */
#include <criterion/criterion.h>
#include <math.h>
#include <stdlib.h>

#include "../src/diag.h"
#include "../src/hit_grid.h"
#include "../src/rng.h"

/* The exact test the caller applies (ppm_deposit.c's deposit): |q - centre| < radius in double. */
static bool holds(const HgridItem *item, const float q[3])
{
    double d2 = 0.0;
    for (int k = 0; k < 3; k++) {
        double d = (double)q[k] - (double)item->centre[k];
        d2 += d * d;
    }
    return d2 < (double)item->radius * (double)item->radius;
}

/* How many times each ball is found for q, into found[] (zeroed first). */
static void find(const HitGrid *grid, const float q[3], int n, int *found)
{
    for (int i = 0; i < n; i++) {
        found[i] = 0;
    }
    HgridCandidates c = hgrid_candidates(grid, q);
    for (int k = 0; k < c.cell_count; k++) {
        if (holds(&c.cell[k], q) && c.cell_tag[k] == c.tag) {
            found[c.cell_ball[k]]++;
        }
    }
    for (int k = 0; k < c.wide_count; k++) {
        if (holds(&c.wide[k], q)) {
            found[c.wide_ball[k]]++;
        }
    }
}

static void expect_brute_force(const HitGrid *grid, const float *centres, const float *radii,
                               int n, const float q[3], int *found, const char *what)
{
    find(grid, q, n, found);
    for (int i = 0; i < n; i++) {
        const float *c = centres + 3 * i;
        double d2 = 0.0;
        for (int k = 0; k < 3; k++) {
            double d = (double)q[k] - (double)c[k];
            d2 += d * d;
        }
        bool included = radii[i] > 0.0f && isfinite(radii[i]) && isfinite(c[0]) &&
                        isfinite(c[1]) && isfinite(c[2]);
        int want = included && d2 < (double)radii[i] * (double)radii[i] ? 1 : 0;
        cr_assert_eq(found[i], want, "%s: ball %d found %d times, holds: %d (r %g)", what, i,
                     found[i], want, (double)radii[i]);
    }
}

Test(hit_grid, finds_every_ball_that_holds_a_position_once)
{
    const int n = 4000;
    Rng rng = rng_seed(11, 0, 0, 0);
    float *centres = malloc(sizeof(float) * 3 * (size_t)n);
    float *radii = malloc(sizeof(float) * (size_t)n);
    int *found = malloc(sizeof(int) * (size_t)n);
    cr_assert(centres && radii && found);
    for (int i = 0; i < n; i++) {
        /* Hit-point-like: on two planes and in a box, radii about 0.02, some much larger. */
        float a = rng_uniform(&rng), b = rng_uniform(&rng), c = rng_uniform(&rng);
        float p[3] = {a, i % 3 == 0 ? 0.0f : b, i % 3 == 1 ? 0.0f : c};
        for (int k = 0; k < 3; k++) {
            centres[3 * i + k] = p[k];
        }
        radii[i] = 0.01f + 0.02f * rng_uniform(&rng);
        if (i % 101 == 0) {
            radii[i] = 0.6f;   /* wide */
        }
        if (i % 97 == 0 && i > 0) {
            for (int k = 0; k < 3; k++) {
                centres[3 * i + k] = centres[3 * (i - 1) + k];   /* a duplicate */
            }
        }
    }
    radii[5] = 0.0f;
    radii[7] = -1.0f;
    radii[9] = nanf("");
    centres[3 * 11] = INFINITY;
    Diag diag;
    diag_init(&diag);
    HitGrid *grid = hgrid_create(&diag);
    cr_assert_not_null(grid, "%s", diag.error);
    cr_assert(hgrid_build(grid, centres, radii, n, &diag), "%s", diag.error);
    cr_assert_gt(hgrid_cell(grid), 0.0f);
    cr_assert_gt(hgrid_bytes(grid), 0);
    Rng qrng = rng_seed(12, 0, 0, 0);
    for (int q = 0; q < 400; q++) {
        int at = (int)(rng_next_u32(&qrng) % (uint32_t)n);
        float query[3];
        for (int k = 0; k < 3; k++) {
            /* At a centre, near one, or anywhere (also outside the balls' box). */
            float jitter = q % 3 == 1 ? 0.01f * (rng_uniform(&qrng) - 0.5f) : 0.0f;
            query[k] = q % 3 == 2 ? 1.5f * rng_uniform(&qrng) - 0.25f
                                  : centres[3 * at + k] + jitter;
        }
        if (!isfinite(query[0])) {
            query[0] = 0.5f;
        }
        expect_brute_force(grid, centres, radii, n, query, found, "built");
    }
    /* Shrunk radii: the listings take them, and still find each holder once. */
    for (int i = 0; i < n; i += 2) {
        if (radii[i] > 0.0f) {
            radii[i] *= 0.5f;
        }
    }
    hgrid_shrink(grid, radii);
    for (int q = 0; q < 200; q++) {
        int at = (int)(rng_next_u32(&qrng) % (uint32_t)n);
        float query[3] = {centres[3 * at], centres[3 * at + 1], centres[3 * at + 2] + 0.004f};
        if (!isfinite(query[0])) {
            query[0] = 0.5f;
        }
        expect_brute_force(grid, centres, radii, n, query, found, "shrunk");
    }
    hgrid_destroy(grid);
    free(centres);
    free(radii);
    free(found);
}

Test(hit_grid, empty_and_all_excluded_find_nothing)
{
    Diag diag;
    diag_init(&diag);
    HitGrid *grid = hgrid_create(&diag);
    cr_assert_not_null(grid);
    const float q[3] = {0.0f, 0.0f, 0.0f};
    HgridCandidates c = hgrid_candidates(grid, q);
    cr_assert_eq(c.cell_count + c.wide_count, 0);
    cr_assert(hgrid_build(grid, NULL, NULL, 0, &diag));
    c = hgrid_candidates(grid, q);
    cr_assert_eq(c.cell_count + c.wide_count, 0);
    const float centres[6] = {0.0f, 0.0f, 0.0f, 1.0f, 0.0f, 0.0f};
    const float radii[2] = {0.0f, -2.0f};
    cr_assert(hgrid_build(grid, centres, radii, 2, &diag));
    c = hgrid_candidates(grid, q);
    cr_assert_eq(c.cell_count + c.wide_count, 0);
    cr_assert_eq(hgrid_cell(grid), 0.0f);
    cr_assert_eq(hgrid_bytes(grid), 0);
    hgrid_destroy(grid);
    hgrid_destroy(NULL);
}
