/* integrator: what every integrator receives (RenderJob) and the table that selects one.
 *
 * Contract: a RenderJob is assembled by render_setup.c, fully initialised and read-only while an
 * integrator runs; everything it points to outlives the call. An integrator writes its estimate
 * into the Image it is given (already initialised to the output's size, all zero), fills
 * RenderStats and returns false only with a Diag error; stopped before a whole pass
 * (stats->passes 0) it leaves the image zero. Each integrator has one entry point: pt is pt.c,
 * ppm is ppm.c with the files of ppm_internal.h.
 */
#ifndef SRC_INTEGRATOR_H
#define SRC_INTEGRATOR_H

#include "camera.h"
#include "common.h"
#include "geometry.h"
#include "light.h"
#include "material.h"
#include "options.h"
#include "path_counters.h"
#include "render_hooks.h"
#include "render_stats.h"
#include "rng.h"
#include "sampler.h"
#include "spectrum.h"

struct Color;
struct Diag;
struct Image;
struct ParPool;
struct Scene;
struct WlAutoReport;

/* Which of the camera frame's pixels a render computes: film pixel (i, j) is frame pixel
 * (x0 + step i, y0 + step j). Every pixel: step 1, x0 = y0 = 0. pt only: the lattice of the
 * --wavelengths auto pilot's real pixels (render_setup_run's pixel_step). */
typedef struct PixelLattice {
    int step, x0, y0;
    int columns, rows;           /* the film's and the image's size */
} PixelLattice;

/* The lattice of `step` (> 1; 1 or less: every pixel) over a width x height frame, starting at
 * the middle of the first step (clamped into the frame). */
static inline PixelLattice pixel_lattice(int width, int height, int step)
{
    if (step <= 1) {
        return (PixelLattice){1, 0, 0, width, height};
    }
    PixelLattice l = {step, step / 2 < width ? step / 2 : width - 1,
                      step / 2 < height ? step / 2 : height - 1, 0, 0};
    l.columns = (width - l.x0 + step - 1) / step;
    l.rows = (height - l.y0 + step - 1) / step;
    return l;
}

typedef struct RenderJob {
    const struct Scene *scene;
    const RenderOptions *options;   /* what is rendered: with wavelengths auto, the mode chosen
                                       and the time left after the pilot */
    const RenderOptions *requested;  /* the options asked for (wavelengths auto): what a
                                        checkpoint's identity records and a resume checks */
    const struct Color *color;
    const struct Geometry *geom;
    struct ParPool *pool;
    WavelengthSampler sampler;
    Camera camera;               /* the whole frame, options->width x height */
    PixelLattice lattice;        /* the frame's pixels rendered: the film's size */
    LightSet lights;
    CurveSet curves;             /* the scene's spectra prepared for this render, per role */
    const struct WlAutoReport *wavelengths_auto;  /* auto's pilot and choice, kept in the
                                                     checkpoint (NULL: a fixed mode) */
    const RenderHooks *hooks;    /* never NULL (no hooks: every member NULL or 0) */
} RenderJob;

/* Which sequence a path's sampler belongs to (sampler.h): seeds differ per stream. */
typedef enum IntegStream {
    INTEG_STREAM_CAMERA,       /* pt camera samples, per pixel over the samples */
    INTEG_STREAM_EYE,          /* ppm eye paths, per pixel over the passes */
    INTEG_STREAM_PHOTON,       /* ppm photons, per pass over the photons */
    INTEG_STREAM_WAVELENGTHS,  /* ppm's pass-wide wavelengths, over the passes */
    INTEG_STREAM_COUNT
} IntegStream;

/* The scramble seed of sequence `which` (a pixel or a pass) of `stream`: a hash of the render's
 * seed, so different seeds give independent Owen scramblings. */
static inline uint64_t integ_sequence_seed(const RenderJob *job, uint64_t which,
                                           IntegStream stream)
{
    uint64_t h = rng_mix64(job->options->seed ^ 0x2545F4914F6CDD1Dull);
    h = rng_mix64(h ^ which);
    return rng_mix64(h ^ ((uint64_t)stream << 56));
}

/* The first vertex dimension of a camera or eye path's sampler: after the pixel position and,
 * when the wavelength numbers come from the sampler (WL_SEQ_SAMPLER), after those, so that no
 * vertex draws from the dimensions that place the pixel sample or pick its wavelengths. */
static inline int integ_first_vertex_dim(const RenderJob *job)
{
    int wavelength_dims = job->sampler.sequence == WL_SEQ_SAMPLER
                              ? wl_mode_random_count(&job->sampler.mode)
                              : 0;
    return SAMPLE_DIM_CAMERA_END + wavelength_dims;
}

/* Whether a path draws from its sample's own random stream (sampler.h's `rng`): with the random
 * sampler always, and with the random wavelength sequence where the path draws its own
 * wavelengths (pt's camera paths, not ppm's photons, which take the pass's). Where it does not,
 * the stream is left unseeded (RNG_UNSEEDED). */
static inline bool integ_draws_own_stream(const RenderJob *job, bool own_wavelengths)
{
    return job->options->sampler == SAMPLER_RANDOM ||
           (own_wavelengths && job->sampler.sequence == WL_SEQ_RANDOM);
}

typedef bool (*IntegratorFn)(const RenderJob *job, struct Image *image, RenderStats *stats,
                             struct Diag *diag);

/* ---- the path machinery shared by the integrators ------------------------------------------ */

/* Where a path stands between two vertices. */
typedef struct PathState {
    Vec3 origin, dir;           /* the next ray */
    int depth;                  /* surface interactions so far */
    bool prev_delta;            /* the last vertex was a delta event (or the camera) */
    float prev_pdf;             /* solid-angle pdf of the BSDF sample that made `dir` */
    Vec3 prev_p;                /* that vertex, for the light pdf of MIS */
    float eta_scale;            /* product of eta^2 over radiance refractions so far: Russian
                                   roulette looks at throughput * eta_scale, the physical
                                   attenuation, not at the 1/eta^2 radiance scaling inside a
                                   medium (which leaving it undoes) */
} PathState;

/* A path starting at `origin` along unit `dir` (a camera ray or an emitted photon). Inline:
 * every camera sample and photon starts one. */
static inline PathState integ_path_start(Vec3 origin, Vec3 dir)
{
    PathState st = {origin, dir, 0, true, 0.0f, origin, 1.0f};
    return st;
}

typedef enum PathEvent {
    PATH_END,        /* escaped, absorbed by a light, max_depth, Russian roulette */
    PATH_SURFACE,    /* at a non-delta surface: `hit` and `bsdf` are set up for `st` */
    PATH_SPLIT,      /* at a dispersive interface: `hit` is set; split the bundle there */
    PATH_EVENT_COUNT
} PathEvent;

/* The radiance of the last emitter a path asked for, at the path's lanes: the lanes keep their
 * wavelengths along a path, so every vertex that sees the same emitter (light sampling, a
 * light hit, the background) reads it from here instead of evaluating the emitter's curve
 * again. One per path, on its stack; a split part (other lanes) needs its own. */
typedef struct EmissionMemo {
    int emitter;                 /* whose radiance `value` holds: an emitter, -1 for the
                                    background, INTEG_MEMO_EMPTY for none */
    Spec value;
} EmissionMemo;

#define INTEG_MEMO_EMPTY (-2)

/* A memo holding nothing (only the tag is written: `value` is a large array). */
static inline void integ_memo_clear(EmissionMemo *memo)
{
    memo->emitter = INTEG_MEMO_EMPTY;
}

/* Follow the path from st's next ray through delta interactions (specular reflection and
 * refraction, Russian roulette included) until one of the events above. `known`, when not
 * NULL, is the first ray's hit (a split bundle resumes where it split). When `L` is not NULL,
 * emission found on the way (the background, the front of a light) is added to it with its MIS
 * weight against light sampling at the last non-delta vertex (1 after a delta one), the
 * emitters' radiance looked up through `memo` (the path's; unused, and may be NULL, without
 * `L`). This is
 * the camera path up to the first non-specular hit shared by pt and ppm, and the photon path
 * between two stored photons. */
PathEvent integ_follow(const RenderJob *job, const Wavelengths *wl, PathState *st, Spec *beta,
                       const Hit *known, TransportMode mode, Sampler *smp, Hit *hit, Bsdf *bsdf,
                       Spec *L, EmissionMemo *memo, PathCounters *counters);

/* Continue from the vertex at `hit` along a BSDF sample with throughput weight `weight`:
 * updates beta and st, applies Russian roulette (after INTEG_RR_START_DEPTH interactions, with
 * the vertex's SLOT_ROULETTE number). False when the path ends. */
bool integ_continue(PathState *st, Spec *beta, const Hit *hit, const BsdfSample *bs,
                    const Spec *weight, Sampler *smp);

/* Next-event estimation at the non-delta vertex `depth` (at `hit`, BSDF set up for `wo`): one
 * light sample from the vertex's three light slots, added to L times beta. With `mis` it is
 * weighted against BSDF sampling (power heuristic; the path goes on and may find the light
 * itself), without it the sample is the whole direct-light estimate (ppm's hit points). The
 * light's radiance comes through the path's `memo`. */
void integ_sample_light(const RenderJob *job, const Wavelengths *wl, const Hit *hit,
                        const Bsdf *bsdf, Vec3 wo, const Spec *beta, Sampler *smp, int depth,
                        bool mis, PathCounters *counters, EmissionMemo *memo, Spec *L);

/* The other half of integ_sample_light's MIS at the non-delta vertex `depth` (at `hit`, BSDF set
 * up for `wo`): one BSDF sample from the vertex's two BSDF slots and one ray along it; where the
 * ray meets emission at once (the front of a light, or the background where it escapes), that
 * emission times beta, the BSDF weight and its power-heuristic weight against light sampling is
 * added to L. Emission beyond the first surface it meets is not looked for. With
 * integ_sample_light(mis = true) it estimates a vertex's direct light as pt's paths do
 * (ppm's hit points: large lights and the sky, which light sampling alone finds poorly). */
void integ_emission_by_bsdf(const RenderJob *job, const Wavelengths *wl, const Hit *hit,
                            const Bsdf *bsdf, Vec3 wo, const Spec *beta, Sampler *smp, int depth,
                            PathCounters *counters, EmissionMemo *memo, Spec *L);

/* The integrator for `kind`, or NULL when it is not available in this build. */
IntegratorFn integrator_find(IntegratorKind kind);

/* Path tracing with next-event estimation and MIS (Veach 1997, power heuristic). */
bool pt_render(const RenderJob *job, struct Image *image, RenderStats *stats, struct Diag *diag);

/* Progressive photon mapping (Hachisuka, Ogaki and Jensen 2008), ppm.c. */
bool ppm_render(const RenderJob *job, struct Image *image, RenderStats *stats,
                struct Diag *diag);

/* One rendering pass (every pixel gets one more sample, or one photon pass); `pass` is the
 * pass's index in the render's one sequence (first_sample or first_pass, then on) and seeds
 * its random streams. When the pool's cancel flag is set (par_cancelled) a pass may return
 * early, leaving its state half-updated: the loop then restores the last whole pass's. */
typedef void (*PassFn)(void *ctx, int pass);

/* Write the integrator's current estimate into `image` (already sized to the output). */
typedef void (*ResolveFn)(void *ctx, struct Image *image);

struct RenderState;

/* An integrator's part of a checkpoint: save appends its sections (everything the next pass and
 * the resolve read: sums, counts, the pass index, counters), load restores them exactly (false
 * with a Diag input error when a section is missing or has another size). */
typedef void (*StateSaveFn)(void *ctx, struct RenderState *state);
typedef bool (*StateLoadFn)(void *ctx, const struct RenderState *state, struct Diag *diag);

/* What the pass loop drives. */
typedef struct PassLoop {
    PassFn pass;
    ResolveFn resolve;
    StateSaveFn save;
    StateLoadFn load;
    void *ctx;
    int first;                   /* index of the first pass of the range */
    int limit;                   /* passes to render, 0 = no limit */
    uint64_t samples_per_pass;   /* for the progress rates */
    uint64_t photons_per_pass;
} PassLoop;

/* The pass loop shared by all integrators: runs loop->pass for passes first, first + 1, ...
 * until `limit` passes are done (0 = no limit), the time limit would be exceeded (a new pass
 * starts only while elapsed + half the mean pass time is below the limit; at least one pass
 * always runs), or the stop flag is set; reports progress after every pass and calls the
 * hooks' estimate callback (with the estimate from `resolve`) on its schedule, excluding its
 * time from the render time.
 *
 * The checkpoint file: with hooks->resume the loop first restores the state (its own counters
 * and clock, the integrator's sections, the estimate callback's), so the render goes on as if
 * never stopped. With hooks->checkpoint_path it saves the state after the first pass, every
 * checkpoint_every_s seconds of rendering and at the end; a save that fails is a warning
 * (hooks->warning, else the Diag's), counted in stats->checkpoint_failures, and the render goes
 * on. With a stop flag it keeps the state of the last whole pass in memory and cancels the pool
 * when the flag is set, so a stop returns within one chunk of work, with the state (and the
 * image) of that last whole pass, saved to the checkpoint file if it is not there yet; stopped
 * before a whole pass (and not resumed), stats->passes is 0. Fills stats->passes, seconds,
 * cpu_seconds, stopped and checkpoint_failures. False with a Diag error when a checkpoint
 * cannot be read (input), or memory runs out. */
bool integ_run_passes(const RenderJob *job, const PassLoop *loop, RenderStats *stats,
                      struct Diag *diag);

/* `from`'s counts added to `into`'s, counter by counter. */
void integ_counters_add(PathCounters *into, const PathCounters *from);

/* The per-worker counters, summed, added to the statistics' counts. */
void integ_counters_into_stats(const PathCounters *counters, int workers, RenderStats *stats);

/* Add (save) or restore (load) the per-worker path counters, summed, as the checkpoint section
 * `tag` (the PathCounters record): restored into worker 0, so totals continue. */
void integ_save_counters(const PathCounters *counters, int workers, const char *tag,
                         struct RenderState *state);
bool integ_load_counters(PathCounters *counters, int workers, const char *tag,
                         const struct RenderState *state, struct Diag *diag);

#endif
