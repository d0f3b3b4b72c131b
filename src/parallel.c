#include "parallel.h"

#include <pthread.h>
#include <stdlib.h>
#include <unistd.h>

#include "diag.h"

struct ParPool {
    int thread_count;
    pthread_t *threads;          /* thread_count - 1 spawned workers */
    pthread_mutex_t mutex;
    pthread_cond_t work_ready;   /* a new job (generation changed) or shutdown */
    pthread_cond_t work_done;    /* a worker finished its part of the job */

    /* The current job, guarded by mutex. */
    uint64_t generation;
    bool shutdown;
    ParFn fn;
    void *ctx;
    int n, chunk, next;
    int busy;                    /* workers still inside the current job */
    const volatile sig_atomic_t *cancel;  /* NULL, or: hand out no chunk while non-zero */
};

typedef struct WorkerArg {
    ParPool *pool;
    int worker;
} WorkerArg;

/* Claim and run chunks until none are left. Called with the mutex unlocked. */
static void run_chunks(ParPool *pool, ParFn fn, void *ctx, int worker)
{
    for (;;) {
        pthread_mutex_lock(&pool->mutex);
        if (par_cancelled(pool)) {
            pool->next = pool->n;
        }
        int begin = pool->next;
        if (begin < pool->n) {
            pool->next = begin + pool->chunk < pool->n ? begin + pool->chunk : pool->n;
        }
        int end = pool->next;
        pthread_mutex_unlock(&pool->mutex);
        if (begin >= end) {
            return;
        }
        fn(ctx, begin, end, worker);
    }
}

static void *worker_main(void *arg)
{
    WorkerArg *wa = arg;
    ParPool *pool = wa->pool;
    int worker = wa->worker;
    free(wa);
    uint64_t seen = 0;
    pthread_mutex_lock(&pool->mutex);
    for (;;) {
        while (!pool->shutdown && pool->generation == seen) {
            pthread_cond_wait(&pool->work_ready, &pool->mutex);
        }
        if (pool->shutdown) {
            break;
        }
        seen = pool->generation;
        ParFn fn = pool->fn;
        void *ctx = pool->ctx;
        pthread_mutex_unlock(&pool->mutex);
        run_chunks(pool, fn, ctx, worker);
        pthread_mutex_lock(&pool->mutex);
        pool->busy--;
        pthread_cond_signal(&pool->work_done);
    }
    pthread_mutex_unlock(&pool->mutex);
    return NULL;
}

ParPool *par_create(int threads, Diag *diag)
{
    if (threads < 1) {
        threads = 1;
    }
    ParPool *pool = calloc(1, sizeof(*pool));
    if (!pool) {
        diag_runtime(diag, NULL, "out of memory");
        return NULL;
    }
    pool->thread_count = 1;
    pthread_mutex_init(&pool->mutex, NULL);
    pthread_cond_init(&pool->work_ready, NULL);
    pthread_cond_init(&pool->work_done, NULL);
    pool->threads = calloc((size_t)threads, sizeof(pthread_t));
    if (!pool->threads) {
        par_destroy(pool);
        diag_runtime(diag, NULL, "out of memory");
        return NULL;
    }
    for (int i = 1; i < threads; i++) {
        WorkerArg *arg = malloc(sizeof(*arg));
        if (!arg) {
            par_destroy(pool);
            diag_runtime(diag, NULL, "out of memory");
            return NULL;
        }
        arg->pool = pool;
        arg->worker = i;
        if (pthread_create(&pool->threads[i - 1], NULL, worker_main, arg) != 0) {
            free(arg);
            par_destroy(pool);
            diag_runtime(diag, NULL, "cannot start worker thread %d", i);
            return NULL;
        }
        pool->thread_count = i + 1;
    }
    return pool;
}

void par_destroy(ParPool *pool)
{
    if (!pool) {
        return;
    }
    pthread_mutex_lock(&pool->mutex);
    pool->shutdown = true;
    pthread_cond_broadcast(&pool->work_ready);
    pthread_mutex_unlock(&pool->mutex);
    for (int i = 0; i + 1 < pool->thread_count; i++) {
        pthread_join(pool->threads[i], NULL);
    }
    pthread_cond_destroy(&pool->work_done);
    pthread_cond_destroy(&pool->work_ready);
    pthread_mutex_destroy(&pool->mutex);
    free(pool->threads);
    free(pool);
}

int par_thread_count(const ParPool *pool)
{
    return pool->thread_count;
}

void par_for(ParPool *pool, int n, int chunk, ParFn fn, void *ctx)
{
    if (n <= 0) {
        return;
    }
    if (chunk < 1) {
        chunk = 1;
    }
    pthread_mutex_lock(&pool->mutex);
    pool->fn = fn;
    pool->ctx = ctx;
    pool->n = n;
    pool->chunk = chunk;
    pool->next = 0;
    pool->busy = pool->thread_count - 1;
    pool->generation++;
    pthread_cond_broadcast(&pool->work_ready);
    pthread_mutex_unlock(&pool->mutex);

    run_chunks(pool, fn, ctx, 0);

    pthread_mutex_lock(&pool->mutex);
    while (pool->busy > 0) {
        pthread_cond_wait(&pool->work_done, &pool->mutex);
    }
    pthread_mutex_unlock(&pool->mutex);
}

void par_set_cancel(ParPool *pool, const volatile sig_atomic_t *flag)
{
    pool->cancel = flag;
}

bool par_cancelled(const ParPool *pool)
{
    return pool->cancel && *pool->cancel;
}

int par_cpu_count(void)
{
    long n = sysconf(_SC_NPROCESSORS_ONLN);
    return n >= 1 ? (int)n : 1;
}
