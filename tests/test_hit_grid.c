/* hit_grid: every ball that holds a position is found exactly once (listings that pass the exact
 * test, with the position's cell tag or from the wide list), against brute force, for radii
 * around the median, far larger ones (the wide list), excluded balls (0, negative, NaN, or a
 * non-finite centre), duplicates, and after hgrid_shrink; by both kinds, and the two kinds find
 * the same holders in the same order, built on any pool, on random and adversarial balls
 * (positions exactly on a sphere, radii over many classes, identical balls, empty). */
#include <criterion/criterion.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "../src/diag.h"
#include "../src/hit_grid.h"
#include "../src/parallel.h"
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
static void find(const HitGrid *grid, const float q[3], int n, int *found,
                 HgridScratch *scratch)
{
    for (int i = 0; i < n; i++) {
        found[i] = 0;
    }
    HgridCandidates c;
    cr_assert(hgrid_query(grid, q, scratch, &c));
    for (int k = 0; k < c.cell_count; k++) {
        if (holds(&c.cell[k], q) && (!c.cell_tag || c.cell_tag[k] == c.tag)) {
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
                               int n, const float q[3], int *found, HgridScratch *scratch,
                               const char *what)
{
    find(grid, q, n, found, scratch);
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

/* Hit-point-like balls: on two planes and in a box, radii about 0.02, some much larger (wide),
 * duplicates, and excluded balls (radius 0, negative, NaN; a non-finite centre). */
static void hit_point_like(int n, float *centres, float *radii)
{
    Rng rng = rng_seed(11, 0, 0, 0);
    for (int i = 0; i < n; i++) {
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
}

/* The grid kind, and the flann kind built here and on three threads. */
Test(hit_grid, finds_every_ball_that_holds_a_position_once)
{
    const int n = 4000;
    float *centres = malloc(sizeof(float) * 3 * (size_t)n);
    float *built = malloc(sizeof(float) * (size_t)n);
    float *radii = malloc(sizeof(float) * (size_t)n);
    int *found = malloc(sizeof(int) * (size_t)n);
    cr_assert(centres && built && radii && found);
    hit_point_like(n, centres, built);
    Diag diag;
    diag_init(&diag);
    ParPool *pool = par_create(3, &diag);
    HitGrid *grid = hgrid_create(&diag);
    HgridScratch *scratch = hgrid_scratch_create(&diag);
    cr_assert(pool && grid && scratch, "%s", diag.error);
    for (int run = 0; run < 3; run++) {
        memcpy(radii, built, sizeof(float) * (size_t)n);
        hgrid_set_kind(grid, run == 0 ? PLOOK_GRID : PLOOK_FLANN, run == 2 ? pool : NULL);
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
            expect_brute_force(grid, centres, radii, n, query, found, scratch, "built");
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
            float query[3] = {centres[3 * at], centres[3 * at + 1],
                              centres[3 * at + 2] + 0.004f};
            if (!isfinite(query[0])) {
                query[0] = 0.5f;
            }
            expect_brute_force(grid, centres, radii, n, query, found, scratch, "shrunk");
        }
    }
    hgrid_scratch_destroy(scratch);
    hgrid_destroy(grid);
    par_destroy(pool);
    free(centres);
    free(built);
    free(radii);
    free(found);
}

Test(hit_grid, empty_and_all_excluded_find_nothing)
{
    Diag diag;
    diag_init(&diag);
    HitGrid *grid = hgrid_create(&diag);
    HgridScratch *scratch = hgrid_scratch_create(&diag);
    cr_assert(grid && scratch);
    const float q[3] = {0.0f, 0.0f, 0.0f};
    const float centres[6] = {0.0f, 0.0f, 0.0f, 1.0f, 0.0f, 0.0f};
    const float radii[2] = {0.0f, -2.0f};
    HgridCandidates c;
    for (int kind = 0; kind < PLOOK_KIND_COUNT; kind++) {
        hgrid_set_kind(grid, (PlookKind)kind, NULL);
        cr_assert(hgrid_query(grid, q, scratch, &c));
        cr_assert_eq(c.cell_count + c.wide_count, 0);
        cr_assert(hgrid_build(grid, NULL, NULL, 0, &diag));
        cr_assert(hgrid_query(grid, q, scratch, &c));
        cr_assert_eq(c.cell_count + c.wide_count, 0);
        cr_assert(hgrid_build(grid, centres, radii, 2, &diag));
        cr_assert(hgrid_query(grid, q, scratch, &c));
        cr_assert_eq(c.cell_count + c.wide_count, 0);
        cr_assert_eq(hgrid_cell(grid), 0.0f);
        cr_assert_eq(hgrid_bytes(grid), 0);
    }
    hgrid_scratch_destroy(scratch);
    hgrid_destroy(grid);
    hgrid_destroy(NULL);
    hgrid_scratch_destroy(NULL);
}

/* ---- the two kinds against each other ------------------------------------------------------- */

/* The holders of q as ppm.c's deposit visits them (the cell candidates, then the wide ones,
 * each through the exact test and the tag test), into balls[] and their listings into items[];
 * returns how many. */
static int holders(const HitGrid *grid, const float q[3], HgridScratch *scratch, int *balls,
                   HgridItem *items)
{
    HgridCandidates c;
    cr_assert(hgrid_query(grid, q, scratch, &c));
    int n = 0;
    for (int k = 0; k < c.cell_count; k++) {
        if (holds(&c.cell[k], q) && (!c.cell_tag || c.cell_tag[k] == c.tag)) {
            items[n] = c.cell[k];
            balls[n++] = c.cell_ball[k];
        }
    }
    for (int k = 0; k < c.wide_count; k++) {
        if (holds(&c.wide[k], q)) {
            items[n] = c.wide[k];
            balls[n++] = c.wide_ball[k];
        }
    }
    return n;
}

/* Balls that stress the order and the boundary, with queries:
 *   0: hit-point-like (hit_point_like), queried at centres, near them and anywhere;
 *   1: radii from 0.002 to 0.128 (seven radius classes, most in one) and a few wide ones,
 *      queried on the spheres: q = centre + radius along an axis (exactly on the sphere when that sum is exact
 *      in float, else just inside or outside), and at the neighbouring floats;
 *   2: centres on a lattice of step 1/8 with radii that are lattice distances (0.125 to
 *      0.625), queried at lattice points: many balls hold none of them only by being exact;
 *   3: forty identical balls and ten others, queried at their centre and surface.
 * Returns the number of balls; fills `nq` queries. */
static int adversarial_balls(int set, float *centres, float *radii, float *queries, int nq)
{
    Rng rng = rng_seed(31, (uint64_t)set, 0, 0);
    int n = 0;
    switch (set) {
    case 0:
        n = 4000;
        hit_point_like(n, centres, radii);
        for (int q = 0; q < nq; q++) {
            int at = (int)(rng_next_u32(&rng) % (uint32_t)n);
            for (int k = 0; k < 3; k++) {
                float jitter = q % 3 == 1 ? 0.02f * (rng_uniform(&rng) - 0.5f) : 0.0f;
                queries[3 * q + k] = q % 3 == 2 ? 1.5f * rng_uniform(&rng) - 0.25f
                                                : centres[3 * at + k] + jitter;
            }
            if (!isfinite(queries[3 * q])) {
                queries[3 * q] = 0.5f;
            }
        }
        return n;
    case 1:
        n = 3000;
        for (int i = 0; i < n; i++) {
            for (int k = 0; k < 3; k++) {
                centres[3 * i + k] = rng_uniform(&rng);
            }
            /* Three in four in one class, the rest over seven: the small classes below it
             * join its group, those above form groups of their own. */
            float k = i % 4 ? 3.0f : (float)(int)(7.0f * rng_uniform(&rng));
            radii[i] = 0.002f * exp2f(k) * (1.0f + rng_uniform(&rng));
            if (i % 257 == 0) {
                radii[i] = 0.9f;   /* wide */
            }
        }
        for (int q = 0; q < nq; q++) {
            int at = (int)(rng_next_u32(&rng) % (uint32_t)n);
            memcpy(queries + 3 * q, centres + 3 * at, 3 * sizeof(float));
            float on = queries[3 * q + q % 3] + radii[at];
            queries[3 * q + q % 3] = q % 4 == 0 ? on : nextafterf(on, q % 4 == 1 ? 0.0f : 2.0f);
        }
        return n;
    case 2: {
        const float steps[5] = {0.125f, 0.25f, 0.375f, 0.5f, 0.625f};
        for (int z = 0; z < 12; z++) {
            for (int y = 0; y < 12; y++) {
                for (int x = 0; x < 12; x++) {
                    float *c = centres + 3 * n;
                    c[0] = 0.125f * (float)x;
                    c[1] = 0.125f * (float)y;
                    c[2] = 0.125f * (float)z;
                    radii[n] = steps[(x + 2 * y + 3 * z) % 5];
                    n++;
                }
            }
        }
        for (int q = 0; q < nq; q++) {
            const float *at = centres + 3 * (rng_next_u32(&rng) % (uint32_t)n);
            memcpy(queries + 3 * q, at, 3 * sizeof(float));
        }
        return n;
    }
    default:
        n = 50;
        for (int i = 0; i < n; i++) {
            for (int k = 0; k < 3; k++) {
                centres[3 * i + k] = i < 40 ? 0.5f : rng_uniform(&rng);
            }
            radii[i] = i < 40 ? 0.25f : 0.1f;
        }
        for (int q = 0; q < nq; q++) {
            queries[3 * q] = q % 2 ? 0.75f : 0.5f;   /* on the identical balls' sphere */
            queries[3 * q + 1] = 0.5f;
            queries[3 * q + 2] = q % 3 ? 0.5f : nextafterf(0.5f, 0.0f);
        }
        return n;
    }
}

/* The flann kind, built here, on 2 and on 7 threads, finds exactly the grid's holders in the
 * grid's order, with bitwise equal listings, before and after hgrid_shrink, on every set; and
 * the grid finds each holder once (brute force). */
Test(hit_grid, grid_and_flann_find_the_same_holders_in_the_same_order)
{
    enum { MAX_BALLS = 4000, NQ = 300 };
    float *centres = malloc(sizeof(float) * 3 * MAX_BALLS);
    float *radii = malloc(sizeof(float) * MAX_BALLS);
    float *queries = malloc(sizeof(float) * 3 * NQ);
    int *found = malloc(sizeof(int) * MAX_BALLS);
    int *balls_a = malloc(sizeof(int) * MAX_BALLS);
    int *balls_b = malloc(sizeof(int) * MAX_BALLS);
    HgridItem *items_a = malloc(sizeof(HgridItem) * MAX_BALLS);
    HgridItem *items_b = malloc(sizeof(HgridItem) * MAX_BALLS);
    cr_assert(centres && radii && queries && found && balls_a && balls_b && items_a && items_b);
    Diag diag;
    diag_init(&diag);
    ParPool *pools[3] = {NULL, par_create(2, &diag), par_create(7, &diag)};
    HitGrid *grid = hgrid_create(&diag);
    HitGrid *trees = hgrid_create(&diag);
    HgridScratch *sa = hgrid_scratch_create(&diag);
    HgridScratch *sb = hgrid_scratch_create(&diag);
    cr_assert(pools[1] && pools[2] && grid && trees && sa && sb, "%s", diag.error);
    for (int set = 0; set < 4; set++) {
        for (int t = 0; t < 3; t++) {
            int n = adversarial_balls(set, centres, radii, queries, NQ);
            cr_assert(hgrid_build(grid, centres, radii, n, &diag), "%s", diag.error);
            hgrid_set_kind(trees, PLOOK_FLANN, pools[t]);
            cr_assert(hgrid_build(trees, centres, radii, n, &diag), "%s", diag.error);
            cr_assert_eq(hgrid_cell(trees), hgrid_cell(grid));
            for (int shrunk = 0; shrunk < 2; shrunk++) {
                long total = 0;
                for (int q = 0; q < NQ; q++) {
                    const float *query = queries + 3 * q;
                    if (t == 0) {
                        expect_brute_force(grid, centres, radii, n, query, found, sa, "grid");
                    }
                    int na = holders(grid, query, sa, balls_a, items_a);
                    int nb = holders(trees, query, sb, balls_b, items_b);
                    cr_assert_eq(na, nb, "set %d, %d threads, shrunk %d, query %d: %d vs %d",
                                 set, t, shrunk, q, na, nb);
                    for (int k = 0; k < na; k++) {
                        cr_assert_eq(balls_a[k], balls_b[k],
                                     "set %d, query %d: holder %d is ball %d vs %d", set, q, k,
                                     balls_a[k], balls_b[k]);
                        cr_assert_eq(memcmp(&items_a[k], &items_b[k], sizeof(HgridItem)), 0);
                    }
                    total += na;
                }
                cr_assert_gt(total, 0, "set %d: no query found a holder", set);
                if (shrunk == 0) {
                    /* Every third ball shrinks to 3/4 (both grids take the same radii). */
                    for (int i = 0; i < n; i += 3) {
                        radii[i] *= 0.75f;
                    }
                    hgrid_shrink(grid, radii);
                    hgrid_shrink(trees, radii);
                }
            }
        }
    }
    hgrid_scratch_destroy(sa);
    hgrid_scratch_destroy(sb);
    hgrid_destroy(grid);
    hgrid_destroy(trees);
    par_destroy(pools[1]);
    par_destroy(pools[2]);
    free(centres);
    free(radii);
    free(queries);
    free(found);
    free(balls_a);
    free(balls_b);
    free(items_a);
    free(items_b);
}
