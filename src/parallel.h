/* parallel: a fixed pool of worker threads and par_for.
 *
 * Contract: the only module that touches pthreads. A ParPool owns its threads (par_create /
 * par_destroy). par_for(pool, n, chunk, fn, ctx) runs fn(ctx, begin, end, worker) over [0, n)
 * in chunks of `chunk` indices handed out from one mutex-protected counter, on all workers
 * including the calling thread (worker 0), and returns when every chunk is done. `worker` is in
 * [0, par_thread_count) and identifies per-worker scratch memory only: results must never
 * depend on which worker ran a chunk. par_for calls must not overlap or nest. A pool may be
 * given a cancel flag (par_set_cancel): once it is non-zero, par_for hands out no further
 * chunks, so a long job ends within one chunk per worker and its result is incomplete.
 */
#ifndef SRC_PARALLEL_H
#define SRC_PARALLEL_H

#include <signal.h>

#include "common.h"

struct Diag;

typedef struct ParPool ParPool;

typedef void (*ParFn)(void *ctx, int begin, int end, int worker);

/* `threads` >= 1 workers in total (threads - 1 are spawned). */
ParPool *par_create(int threads, struct Diag *diag);
void par_destroy(ParPool *pool);

int par_thread_count(const ParPool *pool);

void par_for(ParPool *pool, int n, int chunk, ParFn fn, void *ctx);

/* Stop handing out chunks once *flag is non-zero (NULL: never). The flag is written by a
 * signal handler only, read by the workers between chunks; call between par_for calls. */
void par_set_cancel(ParPool *pool, const volatile sig_atomic_t *flag);

/* Whether the cancel flag is set: a par_for that ran since may have skipped chunks. */
bool par_cancelled(const ParPool *pool);

/* Number of online CPUs (at least 1). */
int par_cpu_count(void);

#endif
