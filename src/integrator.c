#include "integrator.h"

#include <time.h>

const char *const integrator_names[INTEGRATOR_KIND_COUNT] = {
    [INTEGRATOR_PT] = "pt",
    [INTEGRATOR_PPM] = "ppm",
};

typedef struct IntegratorEntry {
    IntegratorKind kind;
    IntegratorFn render;
} IntegratorEntry;

/* ppm is parsed (it is part of scene format v1) but has no entry until its issue lands. */
static const IntegratorEntry INTEGRATORS[] = {
    {INTEGRATOR_PT, pt_render},
};

IntegratorFn integrator_find(IntegratorKind kind)
{
    for (size_t i = 0; i < ARRAY_LEN(INTEGRATORS); i++) {
        if (INTEGRATORS[i].kind == kind) {
            return INTEGRATORS[i].render;
        }
    }
    return NULL;
}

static double now_seconds(clockid_t clock)
{
    struct timespec ts;
    clock_gettime(clock, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

void integ_run_passes(const RenderJob *job, int pass_limit, PassFn fn, void *ctx,
                      uint64_t samples_per_pass, RenderStats *stats)
{
    const RenderOptions *opt = job->options;
    double start = now_seconds(CLOCK_MONOTONIC);
    double cpu_start = now_seconds(CLOCK_PROCESS_CPUTIME_ID);
    double elapsed = 0.0;
    int pass = 0;
    stats->stopped = false;
    for (;;) {
        if (pass_limit > 0 && pass >= pass_limit) {
            break;
        }
        if (pass > 0 && opt->time_s > 0.0 && elapsed + 0.5 * elapsed / pass >= opt->time_s) {
            break;
        }
        if (opt->stop && *opt->stop) {
            stats->stopped = true;
            break;
        }
        fn(ctx, pass);
        pass++;
        elapsed = now_seconds(CLOCK_MONOTONIC) - start;
        if (opt->progress) {
            RenderProgress p;
            p.passes_done = pass;
            p.passes_total = pass_limit;
            p.elapsed_s = elapsed;
            p.time_limit_s = opt->time_s;
            p.samples_per_s = elapsed > 0.0 ? (double)samples_per_pass * pass / elapsed : 0.0;
            opt->progress(&p, opt->progress_user);
        }
    }
    stats->passes = pass;
    stats->seconds = elapsed;
    stats->cpu_seconds = now_seconds(CLOCK_PROCESS_CPUTIME_ID) - cpu_start;
}
