/* order_stat: the k-th smallest of an array of doubles, found in place.
 *
 * Contract: order_stat_kth(values, n, k) with 1 <= k <= n returns the k-th smallest of
 * values[0 .. n) (k = 1 the smallest), the value a full ascending sort would put at index
 * k - 1, so ties and the order of the input change nothing. The array is permuted. No value
 * may be NaN. Expected time linear in n (quickselect, median-of-three pivots: no randomness,
 * so the result and the work are functions of the input alone). No allocation, no state.
 */
#ifndef SRC_ORDER_STAT_H
#define SRC_ORDER_STAT_H

#include <stddef.h>

double order_stat_kth(double *values, size_t n, size_t k);

#endif
