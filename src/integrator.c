#include "integrator.h"

#include <math.h>
#include <time.h>

#include "diag.h"
#include "image.h"
#include "rng.h"
#include "scene.h"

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

PathState integ_path_start(Vec3 origin, Vec3 dir)
{
    PathState st = {origin, dir, 0, true, 0.0f, origin, 1.0f};
    return st;
}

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

PathEvent integ_follow(const RenderJob *job, const Wavelengths *wl, PathState *st, Spec *beta,
                       const Hit *known, TransportMode mode, Sampler *smp, Hit *hit, Bsdf *bsdf,
                       Spec *L, PathCounters *counters)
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
        if (!found) {
            if (L && lights->has_background) {
                float w = st->prev_delta
                              ? 1.0f
                              : smp_power_heuristic(st->prev_pdf, light_background_pdf(lights));
                light_background(lights, &job->curves, wl, &scratch);
                spec_add_product(L, beta, &scratch, w);
            }
            return PATH_END;
        }
        if (hit->light >= 0) {
            /* Lights emit and absorb; they do not reflect. */
            if (L && light_is_front(st->dir, hit->ng)) {
                float w = st->prev_delta ? 1.0f
                                         : smp_power_heuristic(st->prev_pdf,
                                                               light_pdf(lights, hit->light,
                                                                         st->prev_p, hit->p));
                light_emission(lights, hit->light, &job->curves, wl, &scratch);
                spec_add_product(L, beta, &scratch, w);
            }
            return PATH_END;
        }
        if (st->depth >= job->options->max_depth) {
            return PATH_END;
        }
        const Material *material = &scene->materials[scene->objects[hit->object].material];
        Vec3 wo = v3_neg(st->dir);
        mat_bsdf_init(bsdf, material, &job->curves, wl, hit->ng, wo);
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
                        bool mis, PathCounters *counters, Spec *L)
{
    const LightSet *lights = &job->lights;
    float u_light = sampler_vertex(smp, depth, SLOT_LIGHT_CHOICE);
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
    bool blocked = ls.infinite ? geom_occluded(job->geom, origin, ls.wi, INFINITY)
                               : geom_occluded(job->geom, origin, v3_sub(ls.target, origin), 1.0f);
    if (blocked) {
        return;
    }
    Spec le;
    if (ls.emitter >= 0) {
        light_emission(lights, ls.emitter, &job->curves, wl, &le);
    } else {
        light_background(lights, &job->curves, wl, &le);
    }
    spec_mul(&le, &f);
    float weight = mis ? smp_power_heuristic(ls.pdf, bsdf_pdf) : 1.0f;
    spec_add_product(L, beta, &le, weight / ls.pdf);
}

static double now_seconds(clockid_t clock)
{
    struct timespec ts;
    clock_gettime(clock, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

bool integ_run_passes(const RenderJob *job, int pass_limit, PassFn fn, ResolveFn resolve,
                      void *ctx, uint64_t samples_per_pass, uint64_t photons_per_pass,
                      RenderStats *stats, Diag *diag)
{
    const RenderOptions *opt = job->options;
    Image estimate = {0, 0, NULL};
    if (opt->checkpoint &&
        !image_init(&estimate, job->camera.width, job->camera.height, diag)) {
        return false;
    }
    double start = now_seconds(CLOCK_MONOTONIC);
    double cpu_start = now_seconds(CLOCK_PROCESS_CPUTIME_ID);
    double excluded = 0.0;       /* wall and CPU time spent in checkpoints */
    double excluded_cpu = 0.0;
    double elapsed = 0.0;
    double last_checkpoint = -INFINITY;
    int pass = 0;
    stats->stopped = false;
    for (;;) {
        bool more = true;
        if (pass_limit > 0 && pass >= pass_limit) {
            more = false;
        } else if (pass > 0 && opt->time_s > 0.0 && elapsed + 0.5 * elapsed / pass >= opt->time_s) {
            more = false;
        } else if (opt->stop && *opt->stop) {
            stats->stopped = true;
            more = false;
        }
        if (!more) {
            break;
        }
        fn(ctx, pass);
        pass++;
        elapsed = now_seconds(CLOCK_MONOTONIC) - start - excluded;
        if (opt->progress) {
            RenderProgress p;
            p.passes_done = pass;
            p.passes_total = pass_limit;
            p.elapsed_s = elapsed;
            p.time_limit_s = opt->time_s;
            p.samples_per_s = elapsed > 0.0 ? (double)samples_per_pass * pass / elapsed : 0.0;
            p.photons_per_s = elapsed > 0.0 ? (double)photons_per_pass * pass / elapsed : 0.0;
            opt->progress(&p, opt->progress_user);
        }
        bool last = (pass_limit > 0 && pass >= pass_limit) ||
                    (opt->time_s > 0.0 && elapsed + 0.5 * elapsed / pass >= opt->time_s) ||
                    (opt->stop && *opt->stop);
        if (opt->checkpoint &&
            (last || pass == 1 || elapsed - last_checkpoint >= opt->checkpoint_every_s)) {
            double t0 = now_seconds(CLOCK_MONOTONIC);
            double c0 = now_seconds(CLOCK_PROCESS_CPUTIME_ID);
            resolve(ctx, &estimate);
            RenderCheckpoint cp = {pass, elapsed, &estimate, last};
            opt->checkpoint(&cp, opt->checkpoint_user);
            last_checkpoint = elapsed;
            excluded += now_seconds(CLOCK_MONOTONIC) - t0;
            excluded_cpu += now_seconds(CLOCK_PROCESS_CPUTIME_ID) - c0;
        }
    }
    stats->passes = pass;
    stats->seconds = elapsed;
    stats->cpu_seconds = now_seconds(CLOCK_PROCESS_CPUTIME_ID) - cpu_start - excluded_cpu;
    image_free(&estimate);
    return true;
}
