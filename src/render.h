/* render: the embedding API — render a loaded Scene with options into an XYZ image.
 *
 * Typical use (see tristim.h):
 *     RenderContext *ctx = render_context_create(data_dir, threads, &diag);
 *     Scene *scene = scene_load(path, render_context_data_dir(ctx), &diag);
 *     RenderOptions opt;  render_options_init(&opt, scene, &diag);   (scene's render: block)
 *     opt.spp = 16;  ... (override anything)
 *     Image img;  RenderStats st;
 *     render_image(ctx, scene, &opt, &img, &st, &diag);
 *     exr_write("out.exr", &img, &meta, &diag);
 *
 * Contract: a RenderContext owns one Embree device, the colour tables and the worker threads;
 * create one per process and reuse it for any number of renders (not concurrently). Options
 * are plain data; render_options_init fills every field from the scene's render: block over
 * the documented defaults. render_image validates the options against the scene (input errors
 * for bad combinations) before any work, then renders; the image is owned by the caller.
 * The progress callback runs on the calling thread between passes.
 */
#ifndef SRC_RENDER_H
#define SRC_RENDER_H

#include <signal.h>

#include "common.h"
#include "spectrum.h"

struct Diag;
struct Image;
struct Scene;
struct Color;

typedef struct RenderContext RenderContext;

typedef enum IntegratorKind {
    INTEGRATOR_PT,     /* path tracing with NEE + MIS */
    INTEGRATOR_PPM,    /* progressive photon mapping (Hachisuka, Ogaki and Jensen 2008) */
    INTEGRATOR_KIND_COUNT
} IntegratorKind;

extern const char *const integrator_names[INTEGRATOR_KIND_COUNT];

/* Defaults (documented in README and scenes/FORMAT.md). */
#define RENDER_DEFAULT_SPP 64
#define RENDER_DEFAULT_MAX_DEPTH 16
#define RENDER_DEFAULT_SEED 1
#define RENDER_DEFAULT_RANGE_LO 380.0f
#define RENDER_DEFAULT_RANGE_HI 780.0f
#define RENDER_DEFAULT_WAVELENGTHS "tristimulus:1"
#define RENDER_DEFAULT_SEQUENCE WL_SEQ_QMC
#define RENDER_DEFAULT_PASSES 100
#define RENDER_DEFAULT_PHOTONS 200000
#define RENDER_DEFAULT_ALPHA 0.7f

/* How the photon-mapping gather radius shrinks. */
typedef enum RadiusSchedule {
    RADIUS_PROGRESSIVE,  /* per pixel: R <- R sqrt((N + alpha M) / (N + M)) (Hachisuka 2008) */
    RADIUS_GLOBAL,       /* one radius per pass, r_i = r_1 i^((alpha - 1) / 2), every pass an
                            independent estimate (Knaus and Zwicker 2011): mergeable passes */
    RADIUS_SCHEDULE_COUNT
} RadiusSchedule;

extern const char *const radius_schedule_names[RADIUS_SCHEDULE_COUNT];

/* Snapshot passed to the progress callback after every pass. */
typedef struct RenderProgress {
    int passes_done;            /* samples per pixel (pt) or passes (ppm) so far */
    int passes_total;           /* 0 when only a time limit bounds the render */
    double elapsed_s;
    double time_limit_s;        /* 0 when none */
    double samples_per_s;       /* camera samples (eye paths) per second so far */
    double photons_per_s;       /* photons emitted per second (ppm; 0 for pt) */
} RenderProgress;

typedef void (*RenderProgressFn)(const RenderProgress *progress, void *user);

/* The current estimate, handed to a checkpoint callback between passes (to measure the error
 * against a reference while rendering). */
typedef struct RenderCheckpoint {
    int passes;                 /* samples per pixel so far (pt) */
    double seconds;             /* rendering time so far; time spent in checkpoints excluded */
    const struct Image *image;  /* mean XYZ per pixel so far (valid during the call only) */
    bool last;                  /* the render ends after this call */
} RenderCheckpoint;

typedef void (*RenderCheckpointFn)(const RenderCheckpoint *checkpoint, void *user);

typedef struct RenderOptions {
    IntegratorKind integrator;
    WavelengthMode wavelengths;
    WavelengthSequence sequence;  /* where each bundle's uniforms come from (default qmc) */
    float range_lo, range_hi;   /* nm */
    int spp;                    /* samples per pixel; 0 = no sample limit (needs time_s) */
    double time_s;              /* seconds; 0 = no time limit */
    int max_depth;              /* surface interactions per path, >= 1 */
    uint64_t seed;
    /* ppm */
    int passes;                 /* passes; 0 = no pass limit (needs time_s) */
    int64_t photons;            /* photons emitted per pass, >= 1 */
    float alpha;                /* radius reduction, (0, 1) */
    float radius;               /* initial gather radius in scene units; 0 = derived */
    RadiusSchedule radius_schedule;
    int width, height;          /* output resolution */
    RenderProgressFn progress;  /* may be NULL */
    void *progress_user;
    RenderCheckpointFn checkpoint;  /* may be NULL: called after the first pass, then once at
                                       least checkpoint_every_s seconds of rendering have passed
                                       since the last call, and after the last pass */
    void *checkpoint_user;
    double checkpoint_every_s;
    const volatile sig_atomic_t *stop;  /* non-zero: finish the current pass and return */
} RenderOptions;

typedef struct RenderStats {
    double seconds;             /* wall time of the rendering passes */
    double cpu_seconds;         /* process CPU time over the same span */
    int passes;                 /* samples per pixel (pt) or passes (ppm) completed */
    uint64_t paths;             /* camera samples traced */
    uint64_t rays;              /* closest-hit plus shadow rays */
    uint64_t nonfinite;         /* samples dropped because a value was NaN or Inf */
    uint64_t splits;            /* lane bundles split at dispersive interfaces */
    /* ppm */
    uint64_t photons;           /* emitted */
    uint64_t photons_stored;    /* records kept at diffuse surfaces */
    double lookup_seconds;      /* building and searching the photon kd-trees */
    double initial_radius;      /* the r0 used */
    double final_min_radius;    /* smallest pixel radius at the end (the last pass's, global) */
    size_t bytes_per_hit_point;
    size_t bytes_per_photon;
    size_t peak_bytes;          /* largest pass working set: hit points, photons, kd-tree */
    int threads;
    int lanes;                  /* lanes per bundle */
    bool stopped;               /* ended by the stop flag */
} RenderStats;

/* Create the context. `data_dir` holds cmf/ tables (see datadir.h to find it); threads <= 0
 * means one per online CPU. */
RenderContext *render_context_create(const char *data_dir, int threads, struct Diag *diag);
void render_context_destroy(RenderContext *ctx);

/* The data directory and colour tables the context was created with (borrowed). */
const char *render_context_data_dir(const RenderContext *ctx);
const struct Color *render_context_color(const RenderContext *ctx);
int render_context_threads(const RenderContext *ctx);

/* Defaults, then the scene's render: block and camera resolution. Input errors (located at the
 * render: key) for values that cannot be parsed, e.g. an unknown wavelength mode. */
bool render_options_init(RenderOptions *options, const struct Scene *scene, struct Diag *diag);

/* Check options against the scene and the context (range inside the CMF table, supported
 * materials, resolution limits, a limit on samples or time, ...). Called by render_image;
 * exposed so a CLI can reject bad input before opening outputs. */
bool render_validate(const RenderContext *ctx, const struct Scene *scene,
                     const RenderOptions *options, struct Diag *diag);

/* Render. On success `image` holds the mean XYZ per pixel. */
bool render_image(RenderContext *ctx, const struct Scene *scene, const RenderOptions *options,
                  struct Image *image, RenderStats *stats, struct Diag *diag);

#endif
