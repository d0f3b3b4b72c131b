#include "order_stat.h"

#include "common.h"

static void swap_doubles(double *a, double *b)
{
    double t = *a;
    *a = *b;
    *b = t;
}

double order_stat_kth(double *values, size_t n, size_t k)
{
    ASSERT(k >= 1 && k <= n);
    size_t lo = 0;
    size_t hi = n - 1;
    size_t want = k - 1;
    while (hi > lo) {
        /* Median of three as the pivot, left at values[lo]: sorted inputs stay linear. */
        size_t mid = lo + (hi - lo) / 2;
        if (values[mid] < values[lo]) {
            swap_doubles(&values[mid], &values[lo]);
        }
        if (values[hi] < values[lo]) {
            swap_doubles(&values[hi], &values[lo]);
        }
        if (values[hi] < values[mid]) {
            swap_doubles(&values[hi], &values[mid]);
        }
        swap_doubles(&values[lo], &values[mid]);
        double pivot = values[lo];
        /* Three-way partition: [lo, lt) < pivot, [lt, gt] == pivot, (gt, hi] > pivot; runs of
         * equal values end the search at once. */
        size_t lt = lo;
        size_t gt = hi;
        size_t i = lo + 1;
        while (i <= gt) {
            if (values[i] < pivot) {
                swap_doubles(&values[i++], &values[lt++]);
            } else if (values[i] > pivot) {
                swap_doubles(&values[i], &values[gt--]);   /* gt >= i >= 1 */
            } else {
                i++;
            }
        }
        if (want < lt) {
            hi = lt - 1;
        } else if (want > gt) {
            lo = gt + 1;
        } else {
            return pivot;
        }
    }
    return values[want];
}
