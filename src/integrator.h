/* integrator: what every integrator receives (RenderJob) and the table that selects one.
 *
 * Contract: a RenderJob is assembled by render.c, fully initialised and read-only while an
 * integrator runs; everything it points to outlives the call. An integrator accumulates into
 * the Film it is given (already sized to the output), fills RenderStats and returns false only
 * with a Diag error. Each integrator is one file with one entry point.
 */
#ifndef SRC_INTEGRATOR_H
#define SRC_INTEGRATOR_H

#include "camera.h"
#include "common.h"
#include "light.h"
#include "render.h"
#include "spectrum.h"

struct Color;
struct Diag;
struct Film;
struct Geometry;
struct ParPool;
struct Scene;

typedef struct RenderJob {
    const struct Scene *scene;
    const RenderOptions *options;
    const struct Color *color;
    const struct Geometry *geom;
    struct ParPool *pool;
    WavelengthSampler sampler;
    Camera camera;
    LightSet lights;
    CurveSet curves;             /* the scene's spectra prepared for this render, per role */
} RenderJob;

typedef bool (*IntegratorFn)(const RenderJob *job, struct Film *film, RenderStats *stats,
                             struct Diag *diag);

/* The integrator for `kind`, or NULL when it is not available in this build. */
IntegratorFn integrator_find(IntegratorKind kind);

/* Path tracing with next-event estimation and MIS (Veach 1997, power heuristic). */
bool pt_render(const RenderJob *job, struct Film *film, RenderStats *stats, struct Diag *diag);

/* One rendering pass (every pixel gets one more sample, or one photon pass); `pass` counts
 * from 0 and seeds the pass's random streams. */
typedef void (*PassFn)(void *ctx, int pass);

/* Write the integrator's current estimate into `image` (already sized to the output). */
typedef void (*ResolveFn)(void *ctx, struct Image *image);

/* The pass loop shared by all integrators: runs fn for pass 0, 1, ... until `pass_limit`
 * passes are done (0 = no limit), the time limit would be exceeded (a new pass starts only
 * while elapsed + half the mean pass time is below the limit; at least one pass always runs),
 * or the stop flag is set; reports progress after every pass and calls the options' checkpoint
 * (with the estimate from `resolve`) on its schedule, excluding the checkpoint's time from the
 * render time. Fills stats->passes, seconds, cpu_seconds and stopped. False (Diag runtime
 * error) only when the checkpoint image cannot be allocated. */
bool integ_run_passes(const RenderJob *job, int pass_limit, PassFn fn, ResolveFn resolve,
                      void *ctx, uint64_t samples_per_pass, RenderStats *stats,
                      struct Diag *diag);

#endif
