/* order_stat: the k-th smallest against a full sort, on inputs that trouble quickselects
 * (sorted, reversed, all equal, many ties, organ pipes) and on random ones, every k. */
#include <criterion/criterion.h>
#include <stdlib.h>
#include <string.h>

#include "order_stat.h"
#include "rng.h"

static int compare_doubles(const void *a, const void *b)
{
    double x = *(const double *)a;
    double y = *(const double *)b;
    return (x > y) - (x < y);
}

/* Every k of values[0 .. n) against the sorted copy; the input is restored before each k. */
static void check_every_k(const double *values, size_t n, const char *what)
{
    double *sorted = malloc(sizeof(double) * n);
    double *work = malloc(sizeof(double) * n);
    cr_assert(sorted && work);
    memcpy(sorted, values, sizeof(double) * n);
    qsort(sorted, n, sizeof(double), compare_doubles);
    for (size_t k = 1; k <= n; k++) {
        memcpy(work, values, sizeof(double) * n);
        double got = order_stat_kth(work, n, k);
        cr_assert_eq(got, sorted[k - 1], "%s, n = %zu, k = %zu: %.17g, expected %.17g", what, n,
                     k, got, sorted[k - 1]);
    }
    free(sorted);
    free(work);
}

Test(order_stat, kth_smallest_matches_a_sort)
{
    enum { MAX_N = 97 };
    double v[MAX_N];
    Rng rng = rng_init(7, 3);
    for (size_t n = 1; n <= MAX_N; n += (n < 12 ? 1 : 17)) {
        for (size_t i = 0; i < n; i++) {
            v[i] = (double)i;
        }
        check_every_k(v, n, "ascending");
        for (size_t i = 0; i < n; i++) {
            v[i] = (double)(n - i);
        }
        check_every_k(v, n, "descending");
        for (size_t i = 0; i < n; i++) {
            v[i] = 2.5;
        }
        check_every_k(v, n, "all equal");
        for (size_t i = 0; i < n; i++) {
            v[i] = (double)(rng_next_u32(&rng) % 3u) - 1.0;
        }
        check_every_k(v, n, "three values");
        for (size_t i = 0; i < n; i++) {
            v[i] = (double)(i < n / 2 ? i : n - i);
        }
        check_every_k(v, n, "organ pipe");
        for (size_t i = 0; i < n; i++) {
            v[i] = (double)rng_uniform(&rng) * 1e300 - (i % 5 == 0 ? 0.0 : 1e-300);
        }
        check_every_k(v, n, "random");
    }
}
