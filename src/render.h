/* render: the embedding API — render a loaded Scene with options into an XYZ image.
 *
 * Typical use (see tristim.h):
 *     RenderContext *ctx = render_context_create(data_dir, threads, &diag);
 *     Scene *scene = scene_load(path, render_context_data_dir(ctx), &diag);
 *     RenderOptions opt;  render_options_init(&opt, scene, &diag);   (scene's render: block)
 *     opt.spp = 16;  ... (override anything)
 *     RenderHooks hooks = {0};  hooks.progress = on_progress;   (or pass NULL: no hooks)
 *     Image img;  RenderStats st;
 *     render_image(ctx, scene, &opt, &hooks, &img, &st, &diag);
 *     exr_write("out.exr", &img, &meta, &diag);
 *
 * Contract: a RenderContext owns one Embree device, the colour tables and the worker threads;
 * create one per process and reuse it for any number of renders (not concurrently). Options
 * are plain data; render_options_init fills every field from the scene's render: block over
 * the documented defaults. The wiring of a render (callbacks, stop flag, checkpoint file)
 * travels beside them in RenderHooks (render_hooks.h). render_image validates the options
 * against the scene (input errors for bad combinations) before any work, then renders; the
 * image is owned by the caller. The callbacks run on the calling thread between passes.
 */
#ifndef SRC_RENDER_H
#define SRC_RENDER_H

#include "common.h"
#include "options.h"
#include "render_hooks.h"
#include "render_stats.h"

struct Diag;
struct Image;
struct Scene;
struct Color;

typedef struct RenderContext RenderContext;

/* Create the context. `data_dir` holds cmf/ tables (see datadir.h to find it); threads <= 0
 * means one per online CPU. */
RenderContext *render_context_create(const char *data_dir, int threads, struct Diag *diag);
void render_context_destroy(RenderContext *ctx);

/* The data directory and colour tables the context was created with (borrowed). */
const char *render_context_data_dir(const RenderContext *ctx);
const struct Color *render_context_color(const RenderContext *ctx);
int render_context_threads(const RenderContext *ctx);

/* Defaults (options.h), then the scene's render: block, and the camera's resolution. The scene
 * loader has already checked every value, so this cannot fail; the Diag is kept for the API's
 * shape. */
bool render_options_init(RenderOptions *options, const struct Scene *scene, struct Diag *diag);

/* The same, with `overrides` (e.g. the command line's options) over the scene's values; a
 * time limit from either source without a sample count removes the default count. */
void render_options_resolve(RenderOptions *options, const struct Scene *scene,
                            const OptionSet *overrides);

/* Check options (options_check: every field within its limits, a limit on samples or time)
 * and against the scene and the context (range inside the CMF table, the scene's range checks
 * repeated for the render's range). Errors are located at the value's origin. Called by
 * render_image; exposed so a CLI can reject bad input before opening outputs. */
bool render_validate(const RenderContext *ctx, const struct Scene *scene,
                     const RenderOptions *options, struct Diag *diag);

struct WlAutoReport;

/* `--wavelengths auto`'s pilot alone (render_image runs it when options->wavelengths is auto;
 * here the options' own mode is ignored): fills `report` with each candidate's variance,
 * counted cost and efficiency and the choice (wl_pilot.h). */
bool render_choose_wavelengths(RenderContext *ctx, const struct Scene *scene,
                               const RenderOptions *options, struct WlAutoReport *report,
                               struct Diag *diag);

/* Render with `hooks` (NULL: none). On success `image` holds the mean XYZ per pixel (of the
 * last whole pass when stopped; all zero, with stats->passes 0, when stopped before one, or
 * during the pilot, whose renders hooks->stop cancels too). With
 * wavelengths auto it runs the pilot first (or, resuming, takes the choice the checkpoint
 * recorded), renders with the chosen mode and puts the pilot's report into
 * stats->wavelengths_auto; a time limit then covers the pilot too. */
bool render_image(RenderContext *ctx, const struct Scene *scene, const RenderOptions *options,
                  const RenderHooks *hooks, struct Image *image, RenderStats *stats,
                  struct Diag *diag);

#endif
