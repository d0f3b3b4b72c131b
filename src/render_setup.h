/* render_setup: what renders of one scene and wavelength range share — the scene's curves
 * prepared for the range, the Embree geometry, the lights — and one render on them, which
 * assembles the integrator's RenderJob. render_image renders once on a setup; the pilot of
 * --wavelengths auto (wl_pilot.h) renders many small images on one.
 *
 * Contract: internal to the library (not part of tristim.h). A RenderSetup owns its curves,
 * geometry and lights (render_setup_init, render_setup_free) and borrows the colour tables and
 * the worker pool it was made with, which must outlive it. The options given to these functions
 * have passed render_validate. Not thread-safe: a render on a setup uses its pool.
 */
#ifndef SRC_RENDER_SETUP_H
#define SRC_RENDER_SETUP_H

#include "common.h"
#include "light.h"
#include "options.h"
#include "render_hooks.h"
#include "render_stats.h"
#include "spectrum.h"

struct Color;
struct Diag;
struct GeomDevice;
struct Geometry;
struct Image;
struct ParPool;
struct Scene;

/* The scene's curves prepared for one range, one array per role (see SpectrumRole). In the
 * spectral modes the roles share one array; rgb and xyz get channel values per role. Built-in
 * illuminants are scaled to luminance Y = 1 over the range (paper eq. 3), so a light's `scale`
 * is its luminance; a curve the lane grid represents exactly gets its table there. One
 * allocation holds everything (`block`). */
typedef struct PreparedCurves {
    void *block;
    Curve *plain;           /* ROLE_VALUE: evaluated per wavelength */
    CurveSet set;
} PreparedCurves;

typedef struct RenderSetup {
    const struct Color *color;  /* borrowed */
    struct ParPool *pool;       /* borrowed */
    PreparedCurves curves;
    struct Geometry *geom;
    LightSet lights;
    bool lights_ready;
} RenderSetup;

/* Prepare `scene` for renders with `options`' range in modes of `mode`'s kind of curves
 * (channels or not). On failure everything is released (render_setup_free is still safe). */
bool render_setup_init(RenderSetup *setup, const struct Color *color, struct GeomDevice *device,
                       struct ParPool *pool, const struct Scene *scene,
                       const RenderOptions *options, const WavelengthMode *mode,
                       struct Diag *diag);
void render_setup_free(RenderSetup *setup);

/* The wavelength sampler of `mode` (a sampled mode) for renders with `options` (it cannot fail
 * for valid options). Its set-up integrates the colour-matching functions over the range,
 * which costs as much as a few hundred samples: the pilot builds one per candidate, not one per
 * image. */
void render_setup_sampler(const RenderSetup *setup, const WavelengthMode *mode,
                          const RenderOptions *options, WavelengthSampler *sampler);

/* What one render on a setup draws with and reports to, beyond its options. */
typedef struct RenderRun {
    const WavelengthSampler *sampler;  /* the mode sampled (render_setup_sampler): the options' */
    const RenderOptions *requested;  /* the options asked for, which a checkpoint's identity
                                        records (wavelengths auto where the options say the
                                        mode chosen); NULL: the options themselves */
    int pixel_step;             /* pt, > 1: only the pixels (s/2 + s i, s/2 + s j) of the frame,
                                   s = pixel_step, into an image of as many (the pilot's real
                                   pixels at a render's sample count, at a fraction of its cost);
                                   0 or 1: every pixel */
    const WlAutoReport *wavelengths_auto;  /* auto's pilot and choice, kept in a checkpoint;
                                              NULL for a fixed mode */
    const RenderHooks *hooks;   /* NULL: none */
} RenderRun;

/* One render on `setup` (made for a mode of the sampler's kind of curves) with `options` (their
 * wavelengths the mode sampled). On success `image` (the caller's to free) holds the mean XYZ
 * per pixel; `stats` is filled either way. When the pool is cancelled already (a stop during
 * --wavelengths auto's pilot) nothing is rendered: stats->stopped, no pass, a zero image. */
bool render_setup_run(const RenderSetup *setup, const struct Scene *scene,
                      const RenderOptions *options, const RenderRun *run, struct Image *image,
                      RenderStats *stats, struct Diag *diag);

#endif
