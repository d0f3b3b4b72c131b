/* The photon lookup is exact and ordered: both kinds, the hash grid and FLANN's kd-trees (one
 * per pool thread), return the points brute force finds, and the same slots in the same order
 * (ascending) as each other, for any pool, on random and adversarial sets (points exactly on
 * the radius, duplicates, one spot, empty); radius 0 and tiny radii behave as documented; the
 * k-th nearest distance is brute force's for both; many threads may query at once. */
#include <criterion/criterion.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "diag.h"
#include "parallel.h"
#include "photon_lookup.h"
#include "rng.h"

/* Clustered points on two planes and in a box, with exact duplicates, like photons. */
static float *photon_like_points(int n, Rng *rng)
{
    float *points = malloc(sizeof(float) * 3 * (size_t)n);
    cr_assert_not_null(points);
    for (int i = 0; i < n; i++) {
        float a = rng_uniform(rng), b = rng_uniform(rng), c = rng_uniform(rng);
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
    return points;
}

/* Copies `n` points into the lookup, each with its index as its payload, and indexes them by
 * `kind` over the slot order of cells of `max_radius`, on `pool` (NULL: here; the trees then
 * have one part). */
static void build_index(PhotonLookup *lookup, const float *points, int n, ParPool *pool,
                        float max_radius, PlookKind kind)
{
    Diag diag;
    diag_init(&diag);
    void *payload = NULL;
    float *dst = plook_fill(lookup, n, sizeof(int), &payload, &diag);
    cr_assert_not_null(dst, "%s", diag.error);
    if (n > 0) {
        memcpy(dst, points, sizeof(float) * 3 * (size_t)n);
    }
    for (int i = 0; i < n; i++) {
        memcpy((char *)payload + sizeof(int) * (size_t)i, &i, sizeof(int));
    }
    plook_set_kind(lookup, kind);
    cr_assert(plook_build(lookup, pool, max_radius, &diag), "%s", diag.error);
    cr_assert_eq(plook_count(lookup), n);
    cr_assert_eq(plook_bytes(lookup), (size_t)n * plook_bytes_per_point(kind, sizeof(int)));
}

/* The kd-trees (slot order of one cell). */
static void build(PhotonLookup *lookup, const float *points, int n, ParPool *pool)
{
    build_index(lookup, points, n, pool, 0.0f, PLOOK_FLANN);
}

/* The global indices (build_index's payloads) of slots[0 .. n) into ids, in the same order. */
static void slot_ids(const PhotonLookup *lookup, const int *slots, int n, int *ids)
{
    for (int k = 0; k < n; k++) {
        memcpy(&ids[k], plook_payload(lookup, slots[k]), sizeof(int));
    }
}

/* Brute force: the indices i with |points[i] - query| < radius (in double), ascending, into
 * `out`; returns how many. */
static int brute_force(const float *points, int n, const float query[3], float radius, int *out)
{
    double r2 = (double)radius * (double)radius;
    int count = 0;
    for (int i = 0; i < n; i++) {
        double d2 = 0.0;
        for (int k = 0; k < 3; k++) {
            double d = (double)points[3 * i + k] - (double)query[k];
            d2 += d * d;
        }
        if (d2 < r2) {
            out[count++] = i;
        }
    }
    return count;
}

static int compare_ints(const void *a, const void *b)
{
    int x = *(const int *)a;
    int y = *(const int *)b;
    return (x > y) - (x < y);
}

/* The result, as global indices (read from the payloads build_index wrote) and sorted, equals
 * brute force element by element: so it has no repeats, and every slot carries its point's
 * payload. */
static void expect_brute_force(const PhotonLookup *lookup, const float *points, int n,
                               const float query[3], float radius, PlookScratch *scratch,
                               int *expected, const char *what)
{
    int want = brute_force(points, n, query, radius, expected);
    const int *found_slot = NULL;
    int found = plook_within(lookup, query, radius, scratch, &found_slot);
    cr_assert_eq(found, want, "%s: %d found, %d inside (r = %.9g)", what, found, want,
                 (double)radius);
    for (int k = 1; k < found; k++) {
        cr_assert_lt(found_slot[k - 1], found_slot[k], "%s: slots not ascending", what);
    }
    int *global = malloc(sizeof(int) * ((size_t)found + 1));
    cr_assert_not_null(global);
    slot_ids(lookup, found_slot, found, global);
    qsort(global, (size_t)found, sizeof(int), compare_ints);
    for (int k = 0; k < found; k++) {
        cr_assert_eq(global[k], expected[k], "%s: result %d is %d, expected %d", what, k,
                     global[k], expected[k]);
    }
    free(global);
}

/* The i-th test query over `points`: at points (the radius boundary through neighbours), at
 * random spots, with large radii (more results than a first buffer holds) and with a radius
 * exactly the double distance to another point, rounded to float. */
static void test_query(const float *points, int n, int q, Rng *rng, float query[3],
                       float *radius)
{
    int at = (int)(rng_next_u32(rng) % (uint32_t)n);
    for (int k = 0; k < 3; k++) {
        query[k] = q % 2 ? points[3 * at + k] : rng_uniform(rng);
    }
    *radius = q % 10 == 0 ? 0.3f : 0.002f + 0.05f * rng_uniform(rng);
    if (q % 7 == 0) {
        int other = (at + 1) % n;
        double d2 = 0.0;
        for (int k = 0; k < 3; k++) {
            double d = (double)points[3 * other + k] - (double)query[k];
            d2 += d * d;
        }
        *radius = (float)sqrt(d2);
    }
}

/* 200 queries (test_query) against brute force; returns how many points they found in all. */
static long check_queries(const PhotonLookup *lookup, const float *points, int n,
                          PlookScratch *scratch, int *expected, const char *label)
{
    Rng qrng = rng_seed(5, 0, 0, 0);   /* the same queries for every index */
    long total = 0;
    for (int q = 0; q < 200; q++) {
        float query[3];
        float radius;
        test_query(points, n, q, &qrng, query, &radius);
        char what[96];
        snprintf(what, sizeof(what), "%s, query %d", label, q);
        expect_brute_force(lookup, points, n, query, radius, scratch, expected, what);
        const int *ignored;
        total += plook_within(lookup, query, radius, scratch, &ignored);
    }
    return total;
}

/* Both indexes answer exactly as brute force: the kd-trees for one part (no pool), 2, 3 and 7
 * parts; the hash grid with cells of the typical radius, far smaller ones (queries spanning
 * many cells, and the scan-everything fallback) and one cell holding everything. The same
 * lookup and scratch are reused throughout. */
Test(photon_lookup, matches_brute_force_for_any_part_count_and_cell_size)
{
    const int n = 20000;
    Rng rng = rng_seed(4, 0, 0, 0);
    float *points = photon_like_points(n, &rng);
    int *expected = malloc(sizeof(int) * (size_t)n);
    Diag diag;
    diag_init(&diag);
    PhotonLookup *lookup = plook_create(&diag);
    PlookScratch *scratch = plook_scratch_create(&diag);
    cr_assert(lookup && scratch, "%s", diag.error);
    const int threads[4] = {0, 2, 3, 7};
    for (int t = 0; t < 4; t++) {
        ParPool *pool = threads[t] ? par_create(threads[t], &diag) : NULL;
        cr_assert(threads[t] == 0 || pool, "%s", diag.error);
        build(lookup, points, n, pool);
        char label[32];
        snprintf(label, sizeof(label), "%d parts", threads[t] ? threads[t] : 1);
        long total = check_queries(lookup, points, n, scratch, expected, label);
        cr_assert_gt(total, 40000);   /* the big queries did overflow the first buffer */
        par_destroy(pool);
    }
    /* The grid, built here and on three threads (its bounds and buckets in parallel). */
    ParPool *three = par_create(3, &diag);
    cr_assert_not_null(three, "%s", diag.error);
    const float cells[4] = {0.052f, 0.3f, 0.004f, 10.0f};
    for (int c = 0; c < 4; c++) {
        build_index(lookup, points, n, c % 2 ? three : NULL, cells[c], PLOOK_GRID);
        char label[32];
        snprintf(label, sizeof(label), "grid cell %g", (double)cells[c]);
        check_queries(lookup, points, n, scratch, expected, label);
    }
    par_destroy(three);
    /* Queries far outside the points, and points all in one spot. */
    float far[3] = {1e30f, -1e30f, 5.0f};
    const int *ignored;
    cr_assert_eq(plook_within(lookup, far, 0.5f, scratch, &ignored), 0);
    float same[3 * 50];
    for (int i = 0; i < 150; i++) {
        same[i] = 0.25f;
    }
    for (int kind = 0; kind < PLOOK_KIND_COUNT; kind++) {
        build_index(lookup, same, 50, NULL, 0.1f, (PlookKind)kind);
        expect_brute_force(lookup, same, 50, same, 1e-6f, scratch, expected, "one spot");
    }
    plook_scratch_destroy(scratch);
    plook_destroy(lookup);
    free(expected);
    free(points);
}

Test(photon_lookup, empty_sets_and_fewer_points_than_parts)
{
    Diag diag;
    diag_init(&diag);
    ParPool *pool = par_create(4, &diag);
    PhotonLookup *lookup = plook_create(&diag);
    PlookScratch *scratch = plook_scratch_create(&diag);
    cr_assert(pool && lookup && scratch, "%s", diag.error);
    const float origin[3] = {0.0f, 0.0f, 0.0f};
    const int *found_index = NULL;
    /* Never built, then built empty with one and with four parts: nothing anywhere. */
    cr_assert_eq(plook_count(lookup), 0);
    cr_assert_eq(plook_within(lookup, origin, 1e30f, scratch, &found_index), 0);
    build(lookup, NULL, 0, NULL);
    cr_assert_eq(plook_within(lookup, origin, 1e30f, scratch, &found_index), 0);
    build(lookup, NULL, 0, pool);
    cr_assert_eq(plook_within(lookup, origin, 1e30f, scratch, &found_index), 0);
    cr_assert_eq(plook_bytes(lookup), 0);
    /* Two points over four parts (two parts empty): both found, in slot order. */
    const float two[6] = {0.1f, 0.0f, 0.0f, -0.1f, 0.0f, 0.0f};
    build(lookup, two, 2, pool);
    cr_assert_eq(plook_within(lookup, origin, 1.0f, scratch, &found_index), 2);
    int ids[2];
    slot_ids(lookup, found_index, 2, ids);
    cr_assert_lt(found_index[0], found_index[1]);
    cr_assert(ids[0] + ids[1] == 1 && ids[0] != ids[1]);
    /* Far from both points, with a scratch that never held a result: nothing. */
    PlookScratch *fresh = plook_scratch_create(&diag);
    cr_assert_not_null(fresh);
    const float far[3] = {5.0f, 5.0f, 5.0f};
    cr_assert_eq(plook_within(lookup, far, 1.0f, fresh, &found_index), 0);
    plook_scratch_destroy(fresh);
    /* Filled but not yet built: the previous set is gone and queries find nothing. */
    cr_assert_not_null(plook_fill(lookup, 2, 0, NULL, &diag));
    cr_assert_eq(plook_count(lookup), 0);
    cr_assert_eq(plook_within(lookup, origin, 1.0f, scratch, &found_index), 0);
    plook_scratch_destroy(scratch);
    plook_destroy(lookup);
    par_destroy(pool);
    plook_destroy(NULL);
    plook_scratch_destroy(NULL);
}

Test(photon_lookup, radius_zero_and_points_on_the_radius)
{
    /* Around q = (1, 2, 3), at offsets whose lengths are exact in float and double: 0.625 is
     * the 3-4-5 triangle (0.375, 0.5, 0) scaled by 1/8. */
    const float q[3] = {1.0f, 2.0f, 3.0f};
    const float points[] = {
        1.0f, 2.0f, 3.0f,                              /* 0: at the query */
        1.375f, 2.5f, 3.0f,                            /* 1: exactly 0.625 away */
        1.0f, 2.0f, 3.625f,                            /* 2: exactly 0.625 away */
        1.0f, 2.0f - 0.625f, 3.0f,                     /* 3: exactly 0.625 away */
        1.0f, 2.0f, 3.5f,                              /* 4: 0.5 away */
        1.0f, 2.0f, 3.0f,                              /* 5: a duplicate of 0 */
        nextafterf(1.625f, 0.0f), 2.0f, 3.0f,          /* 6: just inside 0.625 */
        1.0f, 2.0f, 4.0f,                              /* 7: 1 away */
    };
    const int n = (int)(sizeof(points) / sizeof(points[0]) / 3);
    Diag diag;
    diag_init(&diag);
    ParPool *pool = par_create(3, &diag);
    PhotonLookup *lookup = plook_create(&diag);
    PlookScratch *scratch = plook_scratch_create(&diag);
    cr_assert(pool && lookup && scratch, "%s", diag.error);
    int expected[8];
    int ids[8];
    /* The trees with one part and three, and the grid (cells of 1 and of 0.1: the points span
     * several cells). */
    for (int run = 0; run < 4; run++) {
        ParPool *use = run == 1 ? pool : NULL;
        build_index(lookup, points, n, use, run == 3 ? 0.1f : run == 2 ? 1.0f : 0.0f,
                    run < 2 ? PLOOK_FLANN : PLOOK_GRID);
        const int *found_index = NULL;
        /* Strictly within: the points at exactly 0.625 are out, the one just inside is in. */
        int found = plook_within(lookup, q, 0.625f, scratch, &found_index);
        cr_assert_eq(found, 4);
        slot_ids(lookup, found_index, found, ids);
        qsort(ids, 4, sizeof(int), compare_ints);
        const int inside[4] = {0, 4, 5, 6};
        for (int k = 0; k < 4; k++) {
            cr_assert_eq(ids[k], inside[k]);
        }
        expect_brute_force(lookup, points, n, q, 0.625f, scratch, expected, "on the radius");
        /* Just past 0.625 the three boundary points come in; at 0.5 only the points at the
         * query are left (point 4 is on that radius). */
        expect_brute_force(lookup, points, n, q, nextafterf(0.625f, 1.0f), scratch, expected,
                           "just past the radius");
        cr_assert_eq(plook_within(lookup, q, nextafterf(0.625f, 1.0f), scratch, &found_index),
                     7);
        expect_brute_force(lookup, points, n, q, 0.5f, scratch, expected, "at point 4");
        cr_assert_eq(plook_within(lookup, q, 0.5f, scratch, &found_index), 2);
        /* Radius 0 finds nothing, not even points at the query; so do negative and NaN radii.
         * A tiny radius (its square underflows in float) finds just the points at the query. */
        cr_assert_eq(plook_within(lookup, q, 0.0f, scratch, &found_index), 0);
        cr_assert_eq(plook_within(lookup, q, -1.0f, scratch, &found_index), 0);
        cr_assert_eq(plook_within(lookup, q, nanf(""), scratch, &found_index), 0);
        cr_assert_eq(plook_within(lookup, q, 1e-30f, scratch, &found_index), 2);
        slot_ids(lookup, found_index, 2, ids);
        cr_assert(ids[0] + ids[1] == 5 && ids[0] * ids[1] == 0);
    }
    plook_scratch_destroy(scratch);
    plook_destroy(lookup);
    par_destroy(pool);
}

/* The grid decides most candidates by a float distance and sends those near the radius to the
 * exact double test; the trees ask FLANN with a widened radius and test exactly: points placed
 * at relative distances from 1 - 1e-4 to 1 + 1e-4 of the radius (inside and outside the float
 * test's margin, both sides), at scales from 1e-12 to 1e12 (where the grid's pre-test is off
 * and on), must be answered as brute force answers, by both kinds. */
Test(photon_lookup, both_kinds_answer_points_near_the_radius_as_the_exact_test)
{
    enum { PER_SCALE = 2000 };
    const double scales[] = {1e-12, 1e-3, 1.0, 7.5e4, 1e12};
    float *points = malloc(sizeof(float) * 3 * PER_SCALE);
    int *expected = malloc(sizeof(int) * PER_SCALE);
    cr_assert(points && expected);
    Diag diag;
    diag_init(&diag);
    PhotonLookup *lookup = plook_create(&diag);
    PlookScratch *scratch = plook_scratch_create(&diag);
    cr_assert(lookup && scratch, "%s", diag.error);
    Rng rng = rng_init(12345, 1);
    for (size_t s = 0; s < sizeof(scales) / sizeof(scales[0]); s++) {
        const float q[3] = {(float)(0.3 * scales[s]), (float)(-1.7 * scales[s]),
                            (float)(2.2 * scales[s])};
        float radius = (float)(0.25 * scales[s]);
        for (int i = 0; i < PER_SCALE; i++) {
            double u = 2.0 * (double)rng_uniform(&rng) - 1.0;
            double phi = 6.283185307179586 * (double)rng_uniform(&rng);
            double rel = 1.0 + 1e-4 * pow(10.0, -4.0 * (double)(i % 97) / 96.0) *
                                   (i % 2 ? 1.0 : -1.0);
            double d = rel * (double)radius;
            double t = sqrt(fmax(0.0, 1.0 - u * u));
            points[3 * i + 0] = (float)((double)q[0] + d * t * cos(phi));
            points[3 * i + 1] = (float)((double)q[1] + d * t * sin(phi));
            points[3 * i + 2] = (float)((double)q[2] + d * u);
        }
        for (int c = 0; c < 3; c++) {
            /* The grid with cells below and above the radius, and the trees (whose FLANN
             * radius is widened, then tested exactly). */
            build_index(lookup, points, PER_SCALE, NULL, radius * (c ? 3.0f : 0.7f),
                        c == 2 ? PLOOK_FLANN : PLOOK_GRID);
            expect_brute_force(lookup, points, PER_SCALE, q, radius, scratch, expected,
                               "near the radius");
        }
    }
    plook_scratch_destroy(scratch);
    plook_destroy(lookup);
    free(points);
    free(expected);
}

/* ---- concurrent queries --------------------------------------------------------------------- */

typedef struct QueryJob {
    const PhotonLookup *lookup;
    const float *queries;     /* 3 floats each */
    const float *radii;
    PlookScratch **scratch;   /* one per worker */
    int *counts;              /* per query */
    int64_t *sums;            /* per query: sum of (k + 1) * slot over the result */
} QueryJob;

static void run_queries(void *ctx, int begin, int end, int worker)
{
    QueryJob *job = ctx;
    for (int i = begin; i < end; i++) {
        const int *found_index;
        int found = plook_within(job->lookup, job->queries + 3 * (size_t)i, job->radii[i],
                                 job->scratch[worker], &found_index);
        int64_t sum = 0;
        for (int k = 0; k < found; k++) {
            sum += (int64_t)(k + 1) * found_index[k];   /* depends on the order */
        }
        job->counts[i] = found;
        job->sums[i] = sum;
    }
}

Test(photon_lookup, concurrent_queries_with_per_thread_scratch)
{
    const int n = 20000;
    const int nq = 800;
    const int threads = 4;
    Rng rng = rng_seed(6, 0, 0, 0);
    float *points = photon_like_points(n, &rng);
    float *queries = malloc(sizeof(float) * 3 * (size_t)nq);
    float *radii = malloc(sizeof(float) * (size_t)nq);
    int *counts = calloc((size_t)nq, sizeof(int));
    int64_t *sums = calloc((size_t)nq, sizeof(int64_t));
    int *expected = malloc(sizeof(int) * (size_t)n);
    for (int i = 0; i < nq; i++) {
        test_query(points, n, i, &rng, queries + 3 * i, &radii[i]);
    }
    Diag diag;
    diag_init(&diag);
    ParPool *pool = par_create(threads, &diag);
    PhotonLookup *lookup = plook_create(&diag);
    PhotonLookup *serial = plook_create(&diag);
    PlookScratch *one = plook_scratch_create(&diag);
    cr_assert(pool && lookup && serial && one, "%s", diag.error);
    PlookScratch *scratch[4];
    for (int w = 0; w < threads; w++) {
        scratch[w] = plook_scratch_create(&diag);
        cr_assert_not_null(scratch[w]);
    }
    /* The reference: the grid's answers, queried on this thread (cells of 0.05). */
    build_index(serial, points, n, NULL, 0.05f, PLOOK_GRID);
    for (int kind = 0; kind < PLOOK_KIND_COUNT; kind++) {
        build_index(lookup, points, n, pool, 0.05f, (PlookKind)kind);
        QueryJob job = {lookup, queries, radii, scratch, counts, sums};
        par_for(pool, nq, 7, run_queries, &job);
        for (int i = 0; i < nq; i++) {
            int want = brute_force(points, n, queries + 3 * i, radii[i], expected);
            const int *slots;
            int found = plook_within(serial, queries + 3 * i, radii[i], one, &slots);
            int64_t sum = 0;
            for (int k = 0; k < found; k++) {
                sum += (int64_t)(k + 1) * slots[k];
            }
            cr_assert_eq(found, want, "query %d", i);
            cr_assert_eq(counts[i], want, "%s, query %d", plook_kind_names[kind], i);
            cr_assert_eq(sums[i], sum, "%s, query %d: different slots or order",
                         plook_kind_names[kind], i);
        }
    }
    for (int w = 0; w < threads; w++) {
        plook_scratch_destroy(scratch[w]);
    }
    plook_scratch_destroy(one);
    plook_destroy(serial);
    plook_destroy(lookup);
    par_destroy(pool);
    free(expected);
    free(sums);
    free(counts);
    free(radii);
    free(queries);
    free(points);
}

static int compare_doubles(const void *a, const void *b)
{
    double x = *(const double *)a;
    double y = *(const double *)b;
    return (x > y) - (x < y);
}

/* The k-th nearest distance equals brute force's (sorted exact distances) when it is below the
 * cap and is infinity otherwise, for the trees with any part count and for the grid, k from 1
 * to more than a part holds, duplicates included, caps from below the nearest point to beyond
 * the farthest; fewer than k points give infinity. */
Test(photon_lookup, kth_distance_matches_brute_force_for_trees_and_grid)
{
    const int n = 3000;
    Rng rng = rng_seed(6, 0, 0, 0);
    float *points = photon_like_points(n, &rng);
    double *distances = malloc(sizeof(double) * (size_t)n);
    cr_assert_not_null(distances);
    Diag diag;
    diag_init(&diag);
    PhotonLookup *lookup = plook_create(&diag);
    PlookScratch *scratch = plook_scratch_create(&diag);
    cr_assert(lookup && scratch, "%s", diag.error);
    const int threads[4] = {0, 2, 5, -1};   /* -1: the grid */
    const int ks[5] = {1, 2, 16, 700, 2999};
    for (int t = 0; t < 4; t++) {
        ParPool *pool = threads[t] > 0 ? par_create(threads[t], &diag) : NULL;
        if (threads[t] < 0) {
            build_index(lookup, points, n, NULL, 0.05f, PLOOK_GRID);
        } else {
            build(lookup, points, n, pool);
        }
        Rng qrng = rng_seed(7, 0, 0, 0);
        for (int q = 0; q < 40; q++) {
            float query[3];
            float radius;
            test_query(points, n, q, &qrng, query, &radius);
            for (int i = 0; i < n; i++) {
                double d2 = 0.0;
                for (int c = 0; c < 3; c++) {
                    double d = (double)points[3 * i + c] - (double)query[c];
                    d2 += d * d;
                }
                distances[i] = sqrt(d2);
            }
            qsort(distances, (size_t)n, sizeof(double), compare_doubles);
            const float caps[3] = {radius, 4.0f * radius, 10.0f};
            for (int j = 0; j < 5; j++) {
                for (int c = 0; c < 3; c++) {
                    double got = -1.0;
                    double want = distances[ks[j] - 1] < (double)caps[c] ? distances[ks[j] - 1]
                                                                         : (double)INFINITY;
                    cr_assert(plook_kth_distance(lookup, query, ks[j], caps[c], scratch, &got));
                    cr_assert_eq(got, want, "index %d, query %d, k %d, cap %g: %.9g vs %.9g",
                                 threads[t], q, ks[j], (double)caps[c], got, want);
                }
            }
            double none = 0.0;
            cr_assert(plook_kth_distance(lookup, query, n + 1, 10.0f, scratch, &none));
            cr_assert(isinf(none));
        }
        par_destroy(pool);
    }
    plook_scratch_destroy(scratch);
    plook_destroy(lookup);
    free(distances);
    free(points);
}

/* An empty grid answers nothing, and a grid can be rebuilt over more points. */
Test(photon_lookup, an_empty_grid_and_a_rebuilt_one)
{
    Diag diag;
    diag_init(&diag);
    PhotonLookup *lookup = plook_create(&diag);
    PlookScratch *scratch = plook_scratch_create(&diag);
    cr_assert(lookup && scratch, "%s", diag.error);
    build_index(lookup, NULL, 0, NULL, 0.1f, PLOOK_GRID);
    float q[3] = {0.0f, 0.0f, 0.0f};
    const int *found;
    cr_assert_eq(plook_within(lookup, q, 1.0f, scratch, &found), 0);
    float two[6] = {0.0f, 0.0f, 0.0f, 0.05f, 0.0f, 0.0f};
    build_index(lookup, two, 2, NULL, 0.1f, PLOOK_GRID);
    cr_assert_eq(plook_within(lookup, q, 0.06f, scratch, &found), 2);
    int first;
    int second;
    memcpy(&first, plook_payload(lookup, found[0]), sizeof(int));
    memcpy(&second, plook_payload(lookup, found[1]), sizeof(int));
    cr_assert(first == 0 && second == 1, "payloads %d, %d", first, second);
    plook_scratch_destroy(scratch);
    plook_destroy(lookup);
}

/* An index built from spans (uneven, one empty) answers every query exactly as the grid built
 * from the same points filled in the same order: the same slots in the same order, with the
 * same payloads; the grid and the trees, on no pool and on three threads. */
Test(photon_lookup, spans_build_the_index_the_fill_builds)
{
    const int n = 20000;
    Rng rng = rng_seed(9, 0, 0, 0);
    float *points = photon_like_points(n, &rng);
    int *ids = malloc(sizeof(int) * (size_t)n);
    cr_assert_not_null(ids);
    for (int i = 0; i < n; i++) {
        ids[i] = i;
    }
    Diag diag;
    diag_init(&diag);
    ParPool *pool = par_create(3, &diag);
    PhotonLookup *filled = plook_create(&diag);
    PhotonLookup *spanned = plook_create(&diag);
    PlookScratch *a = plook_scratch_create(&diag);
    PlookScratch *b = plook_scratch_create(&diag);
    cr_assert(pool && filled && spanned && a && b, "%s", diag.error);
    const int cuts[5] = {0, 7, 7, 12000, n};   /* spans [0,7) [7,7) [7,12000) [12000,n) */
    PlookSpan spans[4];
    for (int s = 0; s < 4; s++) {
        spans[s] = (PlookSpan){points + 3 * (size_t)cuts[s], ids + cuts[s], cuts[s + 1] - cuts[s]};
    }
    build_index(filled, points, n, NULL, 0.05f, PLOOK_GRID);
    for (int t = 0; t < 4; t++) {
        ParPool *use = t % 2 ? pool : NULL;
        plook_set_kind(spanned, t < 2 ? PLOOK_GRID : PLOOK_FLANN);
        cr_assert(plook_build_spans(spanned, use, spans, 4, sizeof(int), 0.05f, &diag), "%s",
                  diag.error);
        cr_assert_eq(plook_count(spanned), n);
        Rng qrng = rng_seed(10, 0, 0, 0);
        for (int q = 0; q < 100; q++) {
            float query[3];
            float radius;
            test_query(points, n, q, &qrng, query, &radius);
            const int *sa;
            const int *sb;
            int na = plook_within(filled, query, radius, a, &sa);
            int nb = plook_within(spanned, query, radius, b, &sb);
            cr_assert_eq(na, nb, "query %d: %d vs %d", q, na, nb);
            for (int k = 0; k < na; k++) {
                cr_assert_eq(sa[k], sb[k]);
                cr_assert_eq(memcmp(plook_payload(filled, sa[k]), plook_payload(spanned, sb[k]),
                                    sizeof(int)), 0);
            }
        }
    }
    plook_scratch_destroy(a);
    plook_scratch_destroy(b);
    plook_destroy(filled);
    plook_destroy(spanned);
    par_destroy(pool);
    free(ids);
    free(points);
}

/* ---- the two kinds against each other ------------------------------------------------------- */

/* Every query answered by `b` exactly as by `a`: the same slots in the same order, the same
 * payloads; and (every fourth query) the same k-th nearest distances, to the bit. */
static void expect_same_answers(const PhotonLookup *a, const PhotonLookup *b,
                                const float *queries, const float *radii, int nq,
                                PlookScratch *sa, PlookScratch *sb, const char *what)
{
    const int ks[3] = {1, 5, 64};
    for (int q = 0; q < nq; q++) {
        const float *query = queries + 3 * (size_t)q;
        const int *slots_a;
        const int *slots_b;
        int na = plook_within(a, query, radii[q], sa, &slots_a);
        int nb = plook_within(b, query, radii[q], sb, &slots_b);
        cr_assert(na >= 0 && nb >= 0);
        cr_assert_eq(na, nb, "%s, query %d (r %.9g): %d vs %d", what, q, (double)radii[q], na,
                     nb);
        for (int k = 0; k < na; k++) {
            cr_assert_eq(slots_a[k], slots_b[k], "%s, query %d: result %d is slot %d vs %d",
                         what, q, k, slots_a[k], slots_b[k]);
            cr_assert_eq(memcmp(plook_payload(a, slots_a[k]), plook_payload(b, slots_b[k]),
                                sizeof(int)), 0);
        }
        for (int j = 0; j < 3 && q % 4 == 0; j++) {
            float caps[2] = {radii[q], 10.0f};
            for (int c = 0; c < 2; c++) {
                double da = -1.0;
                double db = -2.0;
                cr_assert(plook_kth_distance(a, query, ks[j], caps[c], sa, &da));
                cr_assert(plook_kth_distance(b, query, ks[j], caps[c], sb, &db));
                cr_assert(da == db || (isinf(da) && isinf(db)),
                          "%s, query %d, k %d, cap %g: %.17g vs %.17g", what, q, ks[j],
                          (double)caps[c], da, db);
            }
        }
    }
}

/* Point sets that stress the order and the boundary:
 *   0: 8000 photon-like points (clustered on planes, some duplicates), random queries
 *      (test_query);
 *   1: a lattice of step 1/8 (exact in float and double), queried at lattice points and
 *      half steps with radii that are lattice distances, so many points lie exactly on the
 *      radius (out) and their float neighbours just inside and outside;
 *   2: ten positions repeated 300 times each;
 *   3: one spot;
 *   4: three points (fewer than the pool's parts);
 *   5: none.
 * Returns the number of points; fills `nq` queries and radii. */
static int adversarial_set(int set, float *points, float *queries, float *radii, int nq)
{
    Rng rng = rng_seed(21, (uint64_t)set, 0, 0);
    int n = 0;
    switch (set) {
    case 0: {
        n = 8000;
        float *p = photon_like_points(n, &rng);
        memcpy(points, p, sizeof(float) * 3 * (size_t)n);
        free(p);
        for (int q = 0; q < nq; q++) {
            test_query(points, n, q, &rng, queries + 3 * q, &radii[q]);
        }
        return n;
    }
    case 1:
        for (int z = 0; z < 16; z++) {
            for (int y = 0; y < 16; y++) {
                for (int x = 0; x < 16; x++) {
                    float *p = points + 3 * n++;
                    p[0] = 0.125f * (float)x;
                    p[1] = 0.125f * (float)y;
                    p[2] = 0.125f * (float)z;
                }
            }
        }
        for (int q = 0; q < nq; q++) {
            const float steps[6] = {0.125f, 0.25f, 0.375f, 0.5f, 0.625f, 1.125f};
            const float *at = points + 3 * (rng_next_u32(&rng) % (uint32_t)n);
            for (int k = 0; k < 3; k++) {
                queries[3 * q + k] = at[k] + (q % 3 == 1 ? 0.0625f : 0.0f);
            }
            radii[q] = steps[q % 6];
            if (q % 5 == 4) {
                radii[q] = nextafterf(radii[q], q % 2 ? 1.0f : 0.0f);
            }
        }
        return n;
    case 2:
    case 3: {
        int distinct = set == 2 ? 10 : 1;
        float spots[10][3];
        for (int d = 0; d < distinct; d++) {
            for (int k = 0; k < 3; k++) {
                spots[d][k] = rng_uniform(&rng);
            }
        }
        n = set == 2 ? 3000 : 500;
        for (int i = 0; i < n; i++) {
            memcpy(points + 3 * i, spots[i % distinct], sizeof(spots[0]));
        }
        for (int q = 0; q < nq; q++) {
            memcpy(queries + 3 * q, spots[q % distinct], sizeof(spots[0]));
            queries[3 * q] += q % 4 == 0 ? 0.01f : 0.0f;
            radii[q] = q % 4 == 0 ? 0.01f : 0.001f + 0.5f * rng_uniform(&rng);
        }
        return n;
    }
    case 4:
        n = 3;
        for (int i = 0; i < 9; i++) {
            points[i] = 0.1f * (float)(i % 4);
        }
        for (int q = 0; q < nq; q++) {
            memcpy(queries + 3 * q, points + 3 * (q % 3), 3 * sizeof(float));
            radii[q] = 0.05f + 0.1f * (float)(q % 4);
        }
        return n;
    default:
        for (int q = 0; q < nq; q++) {
            queries[3 * q] = queries[3 * q + 1] = queries[3 * q + 2] = 0.0f;
            radii[q] = 1.0f;
        }
        return 0;
    }
}

/* The trees, built on no pool, 2 and 7 threads, answer exactly as the grid built here and on 3
 * threads (the grid against brute force too), with cells of the typical radius, far smaller
 * ones and one cell, on every adversarial set. */
Test(photon_lookup, grid_and_flann_return_the_same_slots_in_the_same_order)
{
    enum { NQ = 120 };
    float *points = malloc(sizeof(float) * 3 * 8000);
    float *queries = malloc(sizeof(float) * 3 * NQ);
    float *radii = malloc(sizeof(float) * NQ);
    int *expected = malloc(sizeof(int) * 8000);
    cr_assert(points && queries && radii && expected);
    Diag diag;
    diag_init(&diag);
    ParPool *pools[4] = {NULL, par_create(2, &diag), par_create(3, &diag),
                         par_create(7, &diag)};
    PhotonLookup *grid = plook_create(&diag);
    PhotonLookup *trees = plook_create(&diag);
    PlookScratch *sa = plook_scratch_create(&diag);
    PlookScratch *sb = plook_scratch_create(&diag);
    cr_assert(pools[1] && pools[2] && pools[3] && grid && trees && sa && sb, "%s", diag.error);
    for (int set = 0; set < 6; set++) {
        int n = adversarial_set(set, points, queries, radii, NQ);
        const float cells[3] = {0.25f, 0.02f, 0.0f};
        for (int c = 0; c < 3; c++) {
            build_index(grid, points, n, c == 1 ? pools[2] : NULL, cells[c], PLOOK_GRID);
            for (int q = 0; set > 0 && q < NQ; q += 7) {
                expect_brute_force(grid, points, n, queries + 3 * q, radii[q], sa, expected,
                                   "grid");
            }
            for (int t = 0; t < 4; t++) {
                if (t == 2) {
                    continue;   /* 3 threads: the grid's */
                }
                build_index(trees, points, n, pools[t], cells[c], PLOOK_FLANN);
                char what[64];
                snprintf(what, sizeof(what), "set %d, cell %g, %d threads", set,
                         (double)cells[c], pools[t] ? par_thread_count(pools[t]) : 1);
                expect_same_answers(grid, trees, queries, radii, NQ, sa, sb, what);
            }
        }
    }
    plook_scratch_destroy(sa);
    plook_scratch_destroy(sb);
    plook_destroy(grid);
    plook_destroy(trees);
    for (int t = 1; t < 4; t++) {
        par_destroy(pools[t]);
    }
    free(points);
    free(queries);
    free(radii);
    free(expected);
}
