/* Path tracing (Kajiya's rendering equation, paper eq. 1) with next-event estimation and
 * multiple importance sampling between BSDF sampling and light sampling (Veach 1997, power
 * heuristic), Russian roulette after three bounces. One camera sample draws one wavelength
 * bundle; all of its lanes follow the same geometric path. */

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "color.h"
#include "diag.h"
#include "film.h"
#include "geometry.h"
#include "image.h"
#include "integrator.h"
#include "material.h"
#include "parallel.h"
#include "rng.h"
#include "scene.h"

/* Bounces before Russian roulette may end a path. */
#define PT_RR_START_DEPTH 3

/* Per-worker counters, padded so workers never share a cache line. */
typedef struct PtCounters {
    uint64_t rays;
    uint64_t paths;
    uint64_t nonfinite;
    char pad[40];
} PtCounters;

typedef struct PtPass {
    const RenderJob *job;
    Film *film;
    PtCounters *counters;       /* one per worker */
    int pass;
} PtPass;

/* Radiance arriving along the camera ray (origin, dir) for the lanes of `wl`, into L. */
static void trace_path(const RenderJob *job, const Wavelengths *wl, Vec3 origin, Vec3 dir,
                       Rng *rng, Spec *L, PtCounters *counters)
{
    const Scene *scene = job->scene;
    const LightSet *lights = &job->lights;
    int n = wl->count;
    int max_depth = job->options->max_depth;
    Spec beta;
    Spec scratch;
    Spec f;
    spec_fill(&beta, n, 1.0f);
    spec_fill(L, n, 0.0f);
    /* The previous vertex, for MIS weights of emission found by BSDF sampling. */
    bool prev_delta = true;     /* the camera ray counts as a delta strategy */
    float prev_pdf = 0.0f;
    Vec3 prev_p = origin;

    for (int depth = 0;; depth++) {
        Hit hit;
        counters->rays++;
        if (!geom_intersect(job->geom, origin, dir, INFINITY, &hit)) {
            if (lights->has_background) {
                float w = prev_delta ? 1.0f
                                     : smp_power_heuristic(prev_pdf, light_background_pdf(lights));
                light_background(lights, &job->curves, wl, &scratch);
                spec_add_product(L, &beta, &scratch, w);
            }
            return;
        }
        if (hit.light >= 0) {
            /* Lights emit and absorb; they do not reflect. */
            if (light_is_front(dir, hit.ng)) {
                float w = prev_delta
                              ? 1.0f
                              : smp_power_heuristic(prev_pdf,
                                                    light_pdf(lights, hit.light, prev_p, hit.p));
                light_emission(lights, hit.light, &job->curves, wl, &scratch);
                spec_add_product(L, &beta, &scratch, w);
            }
            return;
        }
        if (depth >= max_depth) {
            return;
        }
        const Material *material = &scene->materials[scene->objects[hit.object].material];
        Vec3 wo = v3_neg(dir);
        Bsdf bsdf;
        mat_bsdf_init(&bsdf, material, &job->curves, wl, hit.ng, wo);

        /* Next-event estimation: one light sample, MIS-weighted against BSDF sampling. */
        float u_light = rng_uniform(rng);
        float u_l1 = rng_uniform(rng);
        float u_l2 = rng_uniform(rng);
        LightSample ls;
        if (!mat_is_delta(&bsdf) && light_sample(lights, hit.p, u_light, u_l1, u_l2, &ls)) {
            float bsdf_pdf = mat_eval(&bsdf, wo, ls.wi, &f);
            if (bsdf_pdf > 0.0f && !spec_is_black(&f)) {
                Vec3 shadow_origin = geom_spawn(&hit, ls.wi);
                bool blocked;
                counters->rays++;
                if (ls.infinite) {
                    blocked = geom_occluded(job->geom, shadow_origin, ls.wi, INFINITY);
                } else {
                    blocked = geom_occluded(job->geom, shadow_origin,
                                            v3_sub(ls.target, shadow_origin), 1.0f);
                }
                if (!blocked) {
                    if (ls.emitter >= 0) {
                        light_emission(lights, ls.emitter, &job->curves, wl, &scratch);
                    } else {
                        light_background(lights, &job->curves, wl, &scratch);
                    }
                    float w = smp_power_heuristic(ls.pdf, bsdf_pdf);
                    spec_mul(&scratch, &f);
                    spec_add_product(L, &beta, &scratch, w / ls.pdf);
                }
            }
        }

        /* Continue the path by sampling the BSDF. */
        float u1 = rng_uniform(rng);
        float u2 = rng_uniform(rng);
        BsdfSample bs;
        if (!mat_sample(&bsdf, wo, u1, u2, &bs, &scratch)) {
            return;
        }
        spec_mul(&beta, &scratch);
        prev_delta = bs.is_delta;
        prev_pdf = bs.pdf;
        prev_p = hit.p;
        origin = geom_spawn(&hit, bs.wi);
        dir = bs.wi;

        if (depth + 1 >= PT_RR_START_DEPTH) {
            float q = fminf(1.0f, spec_max(&beta));
            if (!(rng_uniform(rng) < q)) {
                return;
            }
            spec_scale(&beta, 1.0f / q);
        }
        if (spec_is_black(&beta)) {
            return;
        }
    }
}

static void pt_rows(void *ctx, int begin, int end, int worker)
{
    const PtPass *pass = ctx;
    const RenderJob *job = pass->job;
    PtCounters *counters = &pass->counters[worker];
    int width = job->camera.width;
    float u_wl[SPEC_MAX_LANES];
    Wavelengths wl;
    Spec L;
    for (int y = begin; y < end; y++) {
        for (int x = 0; x < width; x++) {
            uint64_t pixel = (uint64_t)y * (uint64_t)width + (uint64_t)x;
            Rng rng = rng_seed(job->options->seed, pixel, (uint64_t)pass->pass, 0);
            wl_uniforms(&job->sampler, job->options->seed, pixel, (uint64_t)pass->pass, &rng,
                        u_wl);
            wl_sample(&job->sampler, u_wl, &wl);
            float px = (float)x + rng_uniform(&rng);
            float py = (float)y + rng_uniform(&rng);
            Vec3 dir = cam_direction(&job->camera, px, py);
            trace_path(job, &wl, job->camera.origin, dir, &rng, &L, counters);
            double xyz[3];
            spec_to_xyz(&wl, &L, xyz);
            if (!film_add(pass->film, x, y, xyz)) {
                counters->nonfinite++;
            }
            counters->paths++;
        }
    }
}

static void pt_resolve(void *ctx, Image *image)
{
    const PtPass *pass = ctx;
    film_resolve_into(pass->film, image);
}

static void pt_pass(void *ctx, int pass_index)
{
    PtPass *pass = ctx;
    pass->pass = pass_index;
    par_for(pass->job->pool, pass->job->camera.height, 1, pt_rows, pass);
    pass->film->samples_per_pixel++;
}

bool pt_render(const RenderJob *job, Film *film, RenderStats *stats, Diag *diag)
{
    int workers = par_thread_count(job->pool);
    PtCounters *counters = calloc((size_t)workers, sizeof(PtCounters));
    if (!counters) {
        return diag_runtime(diag, NULL, "out of memory");
    }
    PtPass pass = {job, film, counters, 0};
    uint64_t per_pass = (uint64_t)job->camera.width * (uint64_t)job->camera.height;
    bool ok = integ_run_passes(job, job->options->spp, pt_pass, pt_resolve, &pass, per_pass,
                               stats, diag);
    for (int i = 0; i < workers; i++) {
        stats->rays += counters[i].rays;
        stats->paths += counters[i].paths;
        stats->nonfinite += counters[i].nonfinite;
    }
    free(counters);
    return ok;
}
