/* Path tracing (Kajiya's rendering equation, paper eq. 1) with next-event estimation and
 * multiple importance sampling between BSDF sampling and light sampling (Veach 1997, power
 * heuristic), Russian roulette after three bounces. One camera sample draws one wavelength
 * bundle; all of its lanes follow the same geometric path until a dispersive interface splits
 * it (spectrum.h). The walk through specular chains is integ_follow, shared with ppm. */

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
#include "render_state.h"
#include "rng.h"
#include "scene.h"

typedef struct PtPass {
    const RenderJob *job;
    Film *film;
    PathCounters *counters;     /* one per worker */
    int pass;
    int first_vertex_dim;       /* after the pixel and (if the sampler's) wavelength dimensions */
    int inverted_lanes;         /* wl_mode_inverted_lanes of the mode, per camera sample */
    bool seeded;                /* something draws from a sample's own stream (sampler.h): the
                                   random sampler, or the random wavelength sequence; else it
                                   is left unseeded */
    uint32_t points[SOBOL_DIMS];  /* the pass's unscrambled Sobol' points (sampler_points) */
} PtPass;

static void trace_path(const RenderJob *job, const Wavelengths *wl, PathState st, Spec *beta,
                       const Hit *known, Sampler *smp, PathCounters *counters, double xyz[3]);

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
                         const PathState *st, const Spec *beta, Sampler *smp,
                         PathCounters *counters, double xyz[3])
{
    counters->splits++;
    WlSplit plan;
    if (!wl_split_plan(wl, beta, smp, st->depth, &plan)) {
        return;
    }
    Wavelengths one;
    Spec beta_one;
    for (int lane = plan.first; lane <= plan.last; lane++) {
        if (beta->v[lane] == 0.0f) {
            continue;
        }
        wl_single_lane(wl, lane, plan.scale, &one);
        spec_single_lane(&beta_one, beta, lane, 1.0f);
        trace_path(job, &one, *st, &beta_one, hit, smp, counters, xyz);
    }
}

/* Radiance arriving along st.dir for the lanes of `wl` (throughput `beta`, consumed), as XYZ
 * added to `xyz`. `known`, when not NULL, is the hit of the first ray (a split bundle resumes
 * at the vertex where it split). */
static void trace_path(const RenderJob *job, const Wavelengths *wl, PathState st, Spec *beta,
                       const Hit *known, Sampler *smp, PathCounters *counters, double xyz[3])
{
    Spec L;
    Spec weight;
    EmissionMemo memo;
    integ_memo_clear(&memo);
    spec_fill(&L, wl->count, 0.0f);
    for (;;) {
        Hit hit;
        Bsdf bsdf;
        PathEvent event = integ_follow(job, wl, &st, beta, known, TRANSPORT_RADIANCE, smp, &hit,
                                       &bsdf, &L, &memo, counters);
        known = NULL;
        if (event == PATH_SPLIT) {
            flush(wl, &L, xyz);
            split_bundle(job, wl, &hit, &st, beta, smp, counters, xyz);
            return;
        }
        if (event == PATH_END) {
            break;
        }
        Vec3 wo = v3_neg(st.dir);
        integ_sample_light(job, wl, &hit, &bsdf, wo, beta, smp, st.depth, true, counters, &memo,
                           &L);
        float u1;
        float u2;
        sampler_vertex2(smp, st.depth, SLOT_BSDF_U, &u1, &u2);
        BsdfSample bs;
        if (!mat_sample(&bsdf, wo, u1, u2, TRANSPORT_RADIANCE, &bs, &weight) ||
            !integ_continue(&st, beta, &hit, &bs, &weight, smp)) {
            break;
        }
    }
    flush(wl, &L, xyz);
}

/* Adds a worker's counters, kept on its stack while it works (neighbouring workers' records
 * share a cache line: written there per ray, they would make two threads slower than one). */
static void pt_rows(void *ctx, int begin, int end, int worker)
{
    const PtPass *pass = ctx;
    const RenderJob *job = pass->job;
    PathCounters local = {0};
    PathCounters *counters = &local;
    const PixelLattice *lattice = &job->lattice;
    int width = pass->film->width;
    float u_wl[SPEC_MAX_LANES];
    Wavelengths wl;
    Spec beta;
    for (int y = begin; y < end; y++) {
        int frame_y = lattice->y0 + lattice->step * y;
        for (int x = 0; x < width; x++) {
            /* Seeds and rays are the frame pixel's: a lattice render's pixel is the full
             * render's pixel, sample for sample. */
            int frame_x = lattice->x0 + lattice->step * x;
            uint64_t pixel = (uint64_t)frame_y * (uint64_t)job->camera.width + (uint64_t)frame_x;
            uint64_t sample = (uint64_t)pass->pass;
            Rng stream = pass->seeded ? rng_seed(job->options->seed, pixel, sample, 0)
                                      : RNG_UNSEEDED;
            Sampler smp = sampler_init(job->options->sampler,
                                       integ_sequence_seed(job, pixel, INTEG_STREAM_CAMERA),
                                       sample, stream, pass->first_vertex_dim, pass->points);
            wl_uniforms(&job->sampler, job->options->seed, pixel, (uint64_t)pass->pass, &smp,
                        SAMPLE_DIM_CAMERA_END, u_wl);
            wl_sample(&job->sampler, u_wl, &wl);
            counters->lanes_drawn += (uint64_t)pass->inverted_lanes;
            float jx;
            float jy;
            sampler_get2(&smp, SAMPLE_DIM_PIXEL, &jx, &jy);
            float px = (float)frame_x + jx;
            float py = (float)frame_y + jy;
            PathState st =
                integ_path_start(job->camera.origin, cam_direction(&job->camera, px, py));
            spec_fill(&beta, wl.count, 1.0f);
            double xyz[3] = {0.0, 0.0, 0.0};
            trace_path(job, &wl, st, &beta, NULL, &smp, counters, xyz);
            if (!film_add(pass->film, x, y, xyz)) {
                counters->nonfinite++;
            }
            counters->paths++;
        }
    }
    integ_counters_add(&pass->counters[worker], &local);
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
    sampler_points((uint32_t)pass_index, pass->points);
    par_for(pass->job->pool, pass->film->height, 1, pt_rows, pass);
    pass->film->samples_per_pixel++;
}

/* The checkpoint of a path-traced render: the film's sums and sample count, the counters. */
static void pt_save(void *ctx, RenderState *state)
{
    const PtPass *pass = ctx;
    const Film *film = pass->film;
    render_state_put(state, "pt.film", film->sum,
                     3 * sizeof(double) * (size_t)film->width * (size_t)film->height);
    render_state_put(state, "pt.samples", &film->samples_per_pixel,
                     sizeof(film->samples_per_pixel));
    integ_save_counters(pass->counters, par_thread_count(pass->job->pool), "pt.counters", state);
}

static bool pt_load(void *ctx, const RenderState *state, Diag *diag)
{
    PtPass *pass = ctx;
    Film *film = pass->film;
    return render_state_get(state, "pt.film", film->sum,
                            3 * sizeof(double) * (size_t)film->width * (size_t)film->height,
                            diag) &&
           render_state_get(state, "pt.samples", &film->samples_per_pixel,
                            sizeof(film->samples_per_pixel), diag) &&
           integ_load_counters(pass->counters, par_thread_count(pass->job->pool), "pt.counters",
                               state, diag);
}

bool pt_render(const RenderJob *job, Image *image, RenderStats *stats, Diag *diag)
{
    int workers = par_thread_count(job->pool);
    PathCounters *counters = calloc((size_t)workers, sizeof(PathCounters));
    if (!counters) {
        return diag_runtime(diag, NULL, "out of memory");
    }
    Film film;
    if (!film_init(&film, job->lattice.columns, job->lattice.rows, diag)) {
        free(counters);
        return false;
    }
    bool seeded = integ_draws_own_stream(job, true);
    PtPass pass = {job, &film, counters, 0, integ_first_vertex_dim(job),
                   wl_mode_inverted_lanes(&job->sampler.mode), seeded, {0}};
    uint64_t per_pass = (uint64_t)film.width * (uint64_t)film.height;
    PassLoop loop = {pt_pass, pt_resolve, pt_save, pt_load, &pass, job->options->first_sample,
                     job->options->spp, per_pass, 0};
    bool ok = integ_run_passes(job, &loop, stats, diag);
    integ_counters_into_stats(counters, workers, stats);
    if (ok && stats->passes > 0) {
        film_resolve_into(&film, image);
    }
    film_free(&film);
    free(counters);
    return ok;
}
