#include <criterion/criterion.h>
#include <stdlib.h>

#include "diag.h"
#include "parallel.h"

typedef struct Coverage {
    int *hits;
    int threads;
    int bad_worker;
} Coverage;

static void mark(void *ctx, int begin, int end, int worker)
{
    Coverage *c = ctx;
    if (worker < 0 || worker >= c->threads) {
        c->bad_worker = 1;
    }
    for (int i = begin; i < end; i++) {
        c->hits[i]++;   /* distinct chunks never overlap, so no two workers share an index */
    }
}

Test(parallel, every_index_exactly_once)
{
    const int thread_counts[3] = {1, 2, 5};
    const int sizes[4] = {1, 7, 1000, 4097};
    const int chunks[3] = {1, 3, 64};
    for (int t = 0; t < 3; t++) {
        Diag diag;
        diag_init(&diag);
        ParPool *pool = par_create(thread_counts[t], &diag);
        cr_assert_not_null(pool);
        cr_assert_eq(par_thread_count(pool), thread_counts[t]);
        for (int s = 0; s < 4; s++) {
            for (int k = 0; k < 3; k++) {
                /* Repeat to exercise the pool's generation hand-off. */
                for (int rep = 0; rep < 20; rep++) {
                    Coverage c = {calloc((size_t)sizes[s], sizeof(int)), thread_counts[t], 0};
                    par_for(pool, sizes[s], chunks[k], mark, &c);
                    for (int i = 0; i < sizes[s]; i++) {
                        cr_assert_eq(c.hits[i], 1, "threads %d n %d chunk %d index %d",
                                     thread_counts[t], sizes[s], chunks[k], i);
                    }
                    cr_assert_eq(c.bad_worker, 0);
                    free(c.hits);
                }
            }
        }
        par_for(pool, 0, 1, mark, NULL);   /* empty range: fn never called */
        par_destroy(pool);
    }
    cr_assert_geq(par_cpu_count(), 1);
}
