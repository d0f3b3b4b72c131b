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
    uint64_t splits;
    char pad[32];
} PtCounters;

typedef struct PtPass {
    const RenderJob *job;
    Film *film;
    PtCounters *counters;       /* one per worker */
    int pass;
} PtPass;

/* Where a path stands between two vertices. */
typedef struct PathState {
    Vec3 origin, dir;           /* the next ray */
    int depth;                  /* surface interactions so far */
    bool prev_delta;            /* the last vertex was a delta event (or the camera) */
    float prev_pdf;             /* solid-angle pdf of the BSDF sample that made `dir` */
    Vec3 prev_p;                /* that vertex, for the light pdf of MIS */
    float eta_scale;            /* product of eta^2 over the refractions so far: Russian
                                   roulette looks at throughput * eta_scale, the physical
                                   attenuation, not at the 1/eta^2 radiance scaling inside a
                                   medium (which leaving it undoes) */
} PathState;

static void trace_path(const RenderJob *job, const Wavelengths *wl, PathState st, Spec *beta,
                       const Hit *known, Rng *rng, PtCounters *counters, double xyz[3]);

/* Add a radiance bundle's XYZ to `xyz`. */
static void flush(const Wavelengths *wl, const Spec *L, double xyz[3])
{
    double add[3];
    spec_to_xyz(wl, L, add);
    for (int c = 0; c < 3; c++) {
        xyz[c] += add[c];
    }
}

/* The bundle has reached a dispersive interface (`hit`), where its lanes would leave in
 * different directions: it goes on as one single-lane path per lane, or as one lane chosen by
 * its contribution for big bundles (spectrum.h's split policy), each resuming at `hit` with its
 * own Fresnel choice. */
static void split_bundle(const RenderJob *job, const Wavelengths *wl, const Hit *hit,
                         const PathState *st, const Spec *beta, Rng *rng, PtCounters *counters,
                         double xyz[3])
{
    counters->splits++;
    int first = 0;
    int last = wl->count - 1;
    float scale = 1.0f;
    if (wl->count > SPEC_SPLIT_ALL_LIMIT) {
        float pdf;
        first = last = wl_pick_lane(wl, beta, rng_uniform(rng), &pdf);
        if (first < 0) {
            return;
        }
        scale = 1.0f / pdf;
    }
    Wavelengths one;
    Spec beta_one;
    for (int lane = first; lane <= last; lane++) {
        if (beta->v[lane] == 0.0f) {
            continue;
        }
        wl_single_lane(wl, lane, scale, &one);
        spec_single_lane(&beta_one, beta, lane, 1.0f);
        trace_path(job, &one, *st, &beta_one, hit, rng, counters, xyz);
    }
}

/* Radiance arriving along st.dir for the lanes of `wl` (throughput `beta`, consumed), as XYZ
 * added to `xyz`. `known`, when not NULL, is the hit of the first ray (a split bundle resumes
 * at the vertex where it split). */
static void trace_path(const RenderJob *job, const Wavelengths *wl, PathState st, Spec *beta,
                       const Hit *known, Rng *rng, PtCounters *counters, double xyz[3])
{
    const Scene *scene = job->scene;
    const LightSet *lights = &job->lights;
    int max_depth = job->options->max_depth;
    Spec L;
    Spec scratch;
    Spec f;
    spec_fill(&L, wl->count, 0.0f);

    for (;; st.depth++) {
        Hit hit;
        bool found;
        if (known) {
            hit = *known;
            found = true;
            known = NULL;
        } else {
            counters->rays++;
            found = geom_intersect(job->geom, st.origin, st.dir, INFINITY, &hit);
        }
        if (!found) {
            if (lights->has_background) {
                float w = st.prev_delta
                              ? 1.0f
                              : smp_power_heuristic(st.prev_pdf, light_background_pdf(lights));
                light_background(lights, &job->curves, wl, &scratch);
                spec_add_product(&L, beta, &scratch, w);
            }
            break;
        }
        if (hit.light >= 0) {
            /* Lights emit and absorb; they do not reflect. */
            if (light_is_front(st.dir, hit.ng)) {
                float w = st.prev_delta
                              ? 1.0f
                              : smp_power_heuristic(st.prev_pdf,
                                                    light_pdf(lights, hit.light, st.prev_p, hit.p));
                light_emission(lights, hit.light, &job->curves, wl, &scratch);
                spec_add_product(&L, beta, &scratch, w);
            }
            break;
        }
        if (st.depth >= max_depth) {
            break;
        }
        const Material *material = &scene->materials[scene->objects[hit.object].material];
        Vec3 wo = v3_neg(st.dir);
        Bsdf bsdf;
        mat_bsdf_init(&bsdf, material, &job->curves, wl, hit.ng, wo);
        if (bsdf.dispersive) {
            flush(wl, &L, xyz);
            split_bundle(job, wl, &hit, &st, beta, rng, counters, xyz);
            return;
        }

        /* Next-event estimation: one light sample, MIS-weighted against BSDF sampling. The
         * three numbers are drawn for every vertex so the streams stay aligned. */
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
                    spec_add_product(&L, beta, &scratch, w / ls.pdf);
                }
            }
        }

        /* Continue the path by sampling the BSDF. */
        float u1 = rng_uniform(rng);
        float u2 = rng_uniform(rng);
        BsdfSample bs;
        if (!mat_sample(&bsdf, wo, u1, u2, TRANSPORT_RADIANCE, &bs, &scratch)) {
            break;
        }
        spec_mul(beta, &scratch);
        st.eta_scale *= bs.eta_scale;
        st.prev_delta = bs.is_delta;
        st.prev_pdf = bs.pdf;
        st.prev_p = hit.p;
        st.origin = geom_spawn(&hit, bs.wi);
        st.dir = bs.wi;

        if (st.depth + 1 >= PT_RR_START_DEPTH) {
            float q = minf(spec_max(beta) * st.eta_scale, 1.0f);
            if (!(rng_uniform(rng) < q)) {
                break;
            }
            spec_scale(beta, 1.0f / q);
        }
        if (spec_is_black(beta)) {
            break;
        }
    }
    flush(wl, &L, xyz);
}

static void pt_rows(void *ctx, int begin, int end, int worker)
{
    const PtPass *pass = ctx;
    const RenderJob *job = pass->job;
    PtCounters *counters = &pass->counters[worker];
    int width = job->camera.width;
    float u_wl[SPEC_MAX_LANES];
    Wavelengths wl;
    Spec beta;
    for (int y = begin; y < end; y++) {
        for (int x = 0; x < width; x++) {
            uint64_t pixel = (uint64_t)y * (uint64_t)width + (uint64_t)x;
            Rng rng = rng_seed(job->options->seed, pixel, (uint64_t)pass->pass, 0);
            wl_uniforms(&job->sampler, job->options->seed, pixel, (uint64_t)pass->pass, &rng,
                        u_wl);
            wl_sample(&job->sampler, u_wl, &wl);
            float px = (float)x + rng_uniform(&rng);
            float py = (float)y + rng_uniform(&rng);
            PathState st = {job->camera.origin, cam_direction(&job->camera, px, py), 0, true,
                            0.0f, job->camera.origin, 1.0f};
            spec_fill(&beta, wl.count, 1.0f);
            double xyz[3] = {0.0, 0.0, 0.0};
            trace_path(job, &wl, st, &beta, NULL, &rng, counters, xyz);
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
        stats->splits += counters[i].splits;
    }
    free(counters);
    return ok;
}
