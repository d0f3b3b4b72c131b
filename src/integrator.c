#include "integrator.h"

#include <math.h>
#include <stdio.h>
#include <time.h>

#include "diag.h"
#include "image.h"
#include "parallel.h"
#include "render_state.h"
#include "rng.h"
#include "scene.h"
#include "wl_auto.h"

typedef struct IntegratorEntry {
    IntegratorKind kind;
    IntegratorFn render;
} IntegratorEntry;

static const IntegratorEntry INTEGRATORS[] = {
    {INTEGRATOR_PT, pt_render},
    {INTEGRATOR_PPM, ppm_render},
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

/* Interactions before Russian roulette may end a path. */
#define INTEG_RR_START_DEPTH 3

bool integ_continue(PathState *st, Spec *beta, const Hit *hit, const BsdfSample *bs,
                    const Spec *weight, Sampler *smp)
{
    int vertex = st->depth;
    spec_mul(beta, weight);
    st->eta_scale *= bs->eta_scale;
    st->prev_delta = bs->is_delta;
    st->prev_pdf = bs->pdf;
    st->prev_p = hit->p;
    st->origin = geom_spawn(hit, bs->wi);
    st->dir = bs->wi;
    st->depth++;
    if (st->depth >= INTEG_RR_START_DEPTH) {
        float q = minf(spec_max(beta) * st->eta_scale, 1.0f);
        if (!(sampler_vertex(smp, vertex, SLOT_ROULETTE) < q)) {
            return false;
        }
        spec_scale(beta, 1.0f / q);
    }
    return !spec_is_black(beta);
}

/* The radiance of `emitter` (-1: the background) at the lanes of `wl`, through the memo. */
static const Spec *emission(const RenderJob *job, const Wavelengths *wl, int emitter,
                            EmissionMemo *memo)
{
    if (memo->emitter != emitter) {
        if (emitter >= 0) {
            light_emission(&job->lights, emitter, &job->curves, wl, &memo->value);
        } else {
            light_background(&job->lights, &job->curves, wl, &memo->value);
        }
        memo->emitter = emitter;
    }
    return &memo->value;
}

/* The MIS weight of emission a BSDF-sampled ray met (at `hit`'s light, or the background for
 * NULL) from the vertex at `prev_p` whose sample had solid-angle pdf `prev_pdf`, against light
 * sampling there: 1 after a delta vertex, which light sampling cannot reach. */
static float emission_weight(const LightSet *lights, bool prev_delta, float prev_pdf, Vec3 prev_p,
                             const Hit *hit)
{
    if (prev_delta) {
        return 1.0f;
    }
    float light = hit ? light_pdf(lights, hit->light, prev_p, hit->p)
                      : light_background_pdf(lights, prev_p);
    return smp_power_heuristic(prev_pdf, light);
}

PathEvent integ_follow(const RenderJob *job, const Wavelengths *wl, PathState *st, Spec *beta,
                       const Hit *known, TransportMode mode, Sampler *smp, Hit *hit, Bsdf *bsdf,
                       Spec *L, EmissionMemo *memo, PathCounters *counters)
{
    const Scene *scene = job->scene;
    const LightSet *lights = &job->lights;
    Spec scratch;
    for (;;) {
        bool found;
        if (known) {
            *hit = *known;
            found = true;
            known = NULL;
        } else {
            counters->rays++;
            found = geom_intersect(job->geom, st->origin, st->dir, INFINITY, hit);
        }
        counters->lanes += (uint64_t)wl->count;
        if (!found) {
            if (L && lights->has_background) {
                float w = emission_weight(lights, st->prev_delta, st->prev_pdf, st->prev_p, NULL);
                spec_add_product(L, beta, emission(job, wl, -1, memo), w);
            }
            return PATH_END;
        }
        if (hit->light >= 0) {
            /* Lights emit and absorb; they do not reflect. */
            if (L && light_is_front(st->dir, hit->ng)) {
                float w = emission_weight(lights, st->prev_delta, st->prev_pdf, st->prev_p, hit);
                spec_add_product(L, beta, emission(job, wl, hit->light, memo), w);
            }
            return PATH_END;
        }
        if (st->depth >= job->options->max_depth) {
            return PATH_END;
        }
        const Material *material = &scene->materials[scene->objects[hit->object].material];
        Vec3 wo = v3_neg(st->dir);
        mat_bsdf_init(bsdf, material, &job->curves, wl, hit->ng, hit->ns, wo);
        if (material->kind == MAT_THIN_FILM) {
            counters->thin_film_lanes += (uint64_t)wl->count;
        } else if (material->kind == MAT_CONDUCTOR) {
            counters->conductor_lanes += (uint64_t)wl->count;
        }
        if (bsdf->dispersive) {
            return PATH_SPLIT;
        }
        if (!mat_is_delta(bsdf)) {
            return PATH_SURFACE;
        }
        float u1;
        float u2;
        sampler_vertex2(smp, st->depth, SLOT_BSDF_U, &u1, &u2);
        BsdfSample bs;
        if (!mat_sample(bsdf, wo, u1, u2, mode, &bs, &scratch) ||
            !integ_continue(st, beta, hit, &bs, &scratch, smp)) {
            return PATH_END;
        }
    }
}

void integ_sample_light(const RenderJob *job, const Wavelengths *wl, const Hit *hit,
                        const Bsdf *bsdf, Vec3 wo, const Spec *beta, Sampler *smp, int depth,
                        bool mis, PathCounters *counters, EmissionMemo *memo, Spec *L)
{
    const LightSet *lights = &job->lights;
    float u_light = sampler_vertex_if(smp, depth, SLOT_LIGHT_CHOICE,
                                      light_set_choice_matters(lights));
    float u1;
    float u2;
    sampler_vertex2(smp, depth, SLOT_LIGHT_U, &u1, &u2);
    LightSample ls;
    if (!light_sample(lights, hit->p, u_light, u1, u2, &ls)) {
        return;
    }
    Spec f;
    float bsdf_pdf = mat_eval(bsdf, wo, ls.wi, &f);
    if (!(bsdf_pdf > 0.0f) || spec_is_black(&f)) {
        return;
    }
    Vec3 origin = geom_spawn(hit, ls.wi);
    counters->rays++;
    counters->lanes += (uint64_t)wl->count;
    bool blocked = ls.infinite ? geom_occluded(job->geom, origin, ls.wi, INFINITY)
                               : geom_occluded(job->geom, origin, v3_sub(ls.target, origin), 1.0f);
    if (blocked) {
        return;
    }
    spec_mul(&f, emission(job, wl, ls.emitter, memo));
    float weight = mis ? smp_power_heuristic(ls.pdf, bsdf_pdf) : 1.0f;
    spec_add_product(L, beta, &f, weight / ls.pdf);
}

void integ_emission_by_bsdf(const RenderJob *job, const Wavelengths *wl, const Hit *hit,
                            const Bsdf *bsdf, Vec3 wo, const Spec *beta, Sampler *smp, int depth,
                            PathCounters *counters, EmissionMemo *memo, Spec *L)
{
    const LightSet *lights = &job->lights;
    float u1;
    float u2;
    sampler_vertex2(smp, depth, SLOT_BSDF_U, &u1, &u2);
    BsdfSample bs;
    Spec weight;
    if (!mat_sample(bsdf, wo, u1, u2, TRANSPORT_RADIANCE, &bs, &weight) || bs.is_delta) {
        return;
    }
    Vec3 origin = geom_spawn(hit, bs.wi);
    Hit next;
    counters->rays++;
    counters->lanes += (uint64_t)wl->count;
    bool found = geom_intersect(job->geom, origin, bs.wi, INFINITY, &next);
    if (found ? next.light >= 0 && light_is_front(bs.wi, next.ng) : lights->has_background) {
        float w = emission_weight(lights, false, bs.pdf, hit->p, found ? &next : NULL);
        spec_mul(&weight, beta);
        spec_add_product(L, &weight, emission(job, wl, found ? next.light : -1, memo), w);
    }
}

static double now_seconds(clockid_t clock)
{
    struct timespec ts;
    clock_gettime(clock, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* The loop's own part of a checkpoint. */
typedef struct LoopState {
    int64_t done;                /* passes of the range completed */
    double elapsed;              /* rendering seconds so far (estimates excluded) */
    double cpu;                  /* CPU seconds so far (estimates excluded) */
    double last_estimate;        /* `elapsed` at the last estimate callback */
    double last_save;            /* `elapsed` at the last checkpoint save */
} LoopState;

#define LOOP_TAG "loop"

/* Everything a resume needs, into `state` (cleared first). */
static void save_state(const RenderJob *job, const PassLoop *loop, const LoopState *ls,
                       RenderState *state)
{
    const RenderHooks *hooks = job->hooks;
    render_state_clear(state);
    render_state_put_identity(state, job->requested, job->scene->source_hash, hooks->build_hash);
    render_state_put(state, LOOP_TAG, ls, sizeof(*ls));
    if (job->wavelengths_auto) {
        /* auto's choice: a resume renders on with it (render.c reads it back). */
        render_state_put(state, "wl_auto", job->wavelengths_auto, sizeof(WlAutoReport));
    }
    loop->save(loop->ctx, state);
    if (hooks->estimate_save) {
        hooks->estimate_save(state, hooks->estimate_user);
    }
}

/* Restore the integrator's sections from `state` (and, unless `rollback`, the estimate
 * callback's: a rollback undoes only a pass, during which that state does not change). */
static bool load_state(const RenderJob *job, const PassLoop *loop, const RenderState *state,
                       bool rollback, LoopState *ls, Diag *diag)
{
    const RenderHooks *hooks = job->hooks;
    if (!render_state_get(state, LOOP_TAG, ls, sizeof(*ls), diag) ||
        !loop->load(loop->ctx, state, diag)) {
        return false;
    }
    if (!rollback && hooks->estimate_load &&
        !hooks->estimate_load(state, hooks->estimate_user, diag)) {
        return false;
    }
    return true;
}

/* A checkpoint save that failed: a warning with its cause, counted; the render goes on. */
static void warn_failed_save(const RenderJob *job, int passes, const Diag *why, RenderStats *stats,
                             Diag *diag)
{
    const RenderHooks *hooks = job->hooks;
    stats->checkpoint_failures++;
    char text[DIAG_MSG_LEN];
    snprintf(text, sizeof(text), "checkpoint not saved after %d %s: %s; rendering goes on, the "
             "checkpoint file keeps the last good save, and the next save is tried as scheduled",
             passes,
             job->options->integrator != INTEGRATOR_PPM ? "spp" : passes == 1 ? "pass" : "passes",
             diag_error_text(why));
    if (hooks->warning) {
        hooks->warning(text, hooks->warning_user);
    } else {
        diag_warn(diag, NULL, "%s", text);
    }
}

/* Write `state` to the checkpoint file; false (and a warning) when that failed. */
static bool save_checkpoint(const RenderJob *job, const RenderState *state, int passes,
                            RenderStats *stats, Diag *diag)
{
    Diag why;
    diag_init(&why);
    if (render_state_write(state, job->hooks->checkpoint_path, &why)) {
        return true;
    }
    warn_failed_save(job, passes, &why, stats, diag);
    return false;
}

bool integ_run_passes(const RenderJob *job, const PassLoop *loop, RenderStats *stats, Diag *diag)
{
    const RenderOptions *opt = job->options;
    const RenderHooks *hooks = job->hooks;
    Image estimate = {0, 0, NULL};
    if (hooks->estimate &&
        !image_init(&estimate, job->lattice.columns, job->lattice.rows, diag)) {
        return false;
    }
    LoopState ls = {0, 0.0, 0.0, -INFINITY, 0.0};
    if (hooks->resume && !load_state(job, loop, hooks->resume, false, &ls, diag)) {
        image_free(&estimate);
        return false;
    }
    /* With a stop flag the pool is cancelled when it is set, so a stop is answered within a
     * chunk of work whatever the pass size, and the loop goes back to `whole`, the state after
     * the last whole pass: the resume's (NULL: none) until this run's first pass ends, then
     * `snapshot`, taken after every pass that may be followed by another (one copy of the
     * integrator's state, as large as a checkpoint file). */
    bool cancellable = hooks->stop != NULL;
    const RenderState *whole = hooks->resume;
    RenderState snapshot;
    render_state_init(&snapshot);
    if (cancellable) {
        par_set_cancel(job->pool, hooks->stop);
    }
    double start = now_seconds(CLOCK_MONOTONIC) - ls.elapsed;
    double cpu_start = now_seconds(CLOCK_PROCESS_CPUTIME_ID) - ls.cpu;
    /* An estimate's time is what the render has cost so far: auto's pilot ran before it. */
    double before = job->wavelengths_auto ? job->wavelengths_auto->pilot_seconds : 0.0;
    double excluded = 0.0;       /* wall and CPU time spent in estimates and saves */
    double excluded_cpu = 0.0;
    int limit = loop->limit;
    bool ok = true;
    bool unsaved = false;        /* passes done since the checkpoint file's last good save */
    stats->stopped = false;
    stats->checkpoint_failures = 0;
    for (;;) {
        int done = (int)ls.done;
        bool more = true;
        if (limit > 0 && done >= limit) {
            more = false;
        } else if (done > 0 && opt->time_s > 0.0 &&
                   ls.elapsed + 0.5 * ls.elapsed / done >= opt->time_s) {
            more = false;
        } else if (hooks->stop && *hooks->stop) {
            stats->stopped = true;
            more = false;
        }
        if (!more) {
            break;
        }
        loop->pass(loop->ctx, loop->first + done);
        if (cancellable && *hooks->stop) {
            /* The pass may be incomplete: back to the last whole one (with none, ls.done stays
             * 0 and the integrator's half-updated state is no estimate). */
            stats->stopped = true;
            if (whole && whole->failed) {
                ok = diag_runtime(diag, NULL, "out of memory keeping the state of the last "
                                  "whole pass: the stopped render has no image");
            } else if (whole) {
                ok = load_state(job, loop, whole, true, &ls, diag);
            }
            break;
        }
        ls.done = ++done;
        unsaved = true;
        ls.elapsed = now_seconds(CLOCK_MONOTONIC) - start - excluded;
        if (hooks->progress) {
            RenderProgress p;
            p.passes_done = done;
            p.passes_total = limit;
            p.elapsed_s = ls.elapsed;
            p.time_limit_s = opt->time_s;
            p.samples_per_s = ls.elapsed > 0.0
                                  ? (double)loop->samples_per_pass * done / ls.elapsed : 0.0;
            p.photons_per_s = ls.elapsed > 0.0
                                  ? (double)loop->photons_per_pass * done / ls.elapsed : 0.0;
            hooks->progress(&p, hooks->progress_user);
        }
        bool last = (limit > 0 && done >= limit) ||
                    (opt->time_s > 0.0 && ls.elapsed + 0.5 * ls.elapsed / done >= opt->time_s) ||
                    (hooks->stop && *hooks->stop);
        double t0 = now_seconds(CLOCK_MONOTONIC);
        double c0 = now_seconds(CLOCK_PROCESS_CPUTIME_ID);
        if (hooks->estimate &&
            (last || done == 1 || ls.elapsed - ls.last_estimate >= hooks->estimate_every_s)) {
            loop->resolve(loop->ctx, &estimate);
            RenderEstimate current = {done, before + ls.elapsed, &estimate, last};
            hooks->estimate(&current, hooks->estimate_user);
            ls.last_estimate = ls.elapsed;
        }
        /* A failed save is retried at the next one due: the schedule goes on. */
        bool save = hooks->checkpoint_path &&
                    (last || done == 1 || ls.elapsed - ls.last_save >= hooks->checkpoint_every_s);
        if (save) {
            ls.last_save = ls.elapsed;
        }
        if (save || (cancellable && !last)) {
            ls.cpu = now_seconds(CLOCK_PROCESS_CPUTIME_ID) - cpu_start - excluded_cpu;
            save_state(job, loop, &ls, &snapshot);
            whole = &snapshot;
        }
        if (save && save_checkpoint(job, &snapshot, done, stats, diag)) {
            unsaved = false;
        }
        excluded += now_seconds(CLOCK_MONOTONIC) - t0;
        excluded_cpu += now_seconds(CLOCK_PROCESS_CPUTIME_ID) - c0;
    }
    if (ok && hooks->checkpoint_path && stats->stopped && unsaved && whole) {
        /* The state of the last whole pass (restored above when a pass was cancelled). */
        save_checkpoint(job, whole, (int)ls.done, stats, diag);
    }
    if (cancellable) {
        par_set_cancel(job->pool, NULL);
    }
    stats->passes = (int)ls.done;
    stats->seconds = now_seconds(CLOCK_MONOTONIC) - start - excluded;
    stats->cpu_seconds = now_seconds(CLOCK_PROCESS_CPUTIME_ID) - cpu_start - excluded_cpu;
    render_state_free(&snapshot);
    image_free(&estimate);
    return ok;
}

void integ_counters_add(PathCounters *into, const PathCounters *from)
{
#define ADD_COUNTER(name, price_ns, level_price_ns) into->name += from->name;
    PATH_COUNTERS(ADD_COUNTER)
#undef ADD_COUNTER
}

static PathCounters counters_sum(const PathCounters *counters, int workers)
{
    PathCounters sum = {0};
    for (int w = 0; w < workers; w++) {
        integ_counters_add(&sum, &counters[w]);
    }
    return sum;
}

void integ_counters_into_stats(const PathCounters *counters, int workers, RenderStats *stats)
{
    PathCounters sum = counters_sum(counters, workers);
    integ_counters_add(&stats->counters, &sum);
}

void integ_save_counters(const PathCounters *counters, int workers, const char *tag,
                         RenderState *state)
{
    PathCounters sum = counters_sum(counters, workers);
    render_state_put(state, tag, &sum, sizeof(sum));
}

bool integ_load_counters(PathCounters *counters, int workers, const char *tag,
                         const RenderState *state, Diag *diag)
{
    PathCounters sum;
    if (!render_state_get(state, tag, &sum, sizeof(sum), diag)) {
        return false;
    }
    for (int w = 0; w < workers; w++) {
        counters[w] = (PathCounters){0};
    }
    counters[0] = sum;
    return true;
}
