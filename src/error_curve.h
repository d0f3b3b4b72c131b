/* error_curve: the error of a render against a reference, measured while it runs — rows
 * `seconds,samples,rmse,rmse_<region>...` (RMSE of paper eq. 12; regions from the scene's
 * `regions:`, scaled to the output size) written as a CSV file.
 *
 * Contract: an ErrorCurve owns its reference image and the text so far (error_curve_create /
 * error_curve_destroy). Install error_curve_on_estimate as RenderHooks.estimate with the curve
 * as its user pointer; after every estimate the whole file is rewritten atomically, so it is
 * always complete and grows as the render runs. A write failure does not stop the render:
 * it is kept and reported by error_curve_failure afterwards. Not thread-safe (the render calls
 * the estimate callback on its calling thread).
 */
#ifndef SRC_ERROR_CURVE_H
#define SRC_ERROR_CURVE_H

#include "common.h"
#include "render_hooks.h"

struct Diag;
struct RenderState;
struct Scene;

typedef struct ErrorCurve ErrorCurve;

/* Check that `path` can be written, load the reference (it must be width x height) and take
 * the scene's regions. NULL with a Diag error otherwise. */
ErrorCurve *error_curve_create(const char *path, const char *reference_path,
                               const struct Scene *scene, int width, int height,
                               struct Diag *diag);
void error_curve_destroy(ErrorCurve *curve);

/* Install `curve` in `hooks`: its estimate callback, called every `every_s` seconds of
 * rendering, and its state in a checkpoint file. */
void error_curve_hooks(ErrorCurve *curve, double every_s, RenderHooks *hooks);

/* A RenderEstimateFn: append the row for this estimate and rewrite the file. */
void error_curve_on_estimate(const RenderEstimate *estimate, void *curve);

/* A RenderStateSaveFn and RenderStateLoadFn (RenderHooks.estimate_save and _load): the
 * rows so far in a checkpoint file, so a resumed render's curve holds every row of the
 * render, those before the stop included. */
void error_curve_save_state(struct RenderState *state, void *curve);
bool error_curve_load_state(const struct RenderState *state, void *curve, struct Diag *diag);

/* The first write failure, or NULL when every row was written (borrowed). */
const struct Diag *error_curve_failure(const ErrorCurve *curve);

#endif
