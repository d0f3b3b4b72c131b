/* render_hooks: a render's wiring, passed beside its settings (RenderOptions) — the progress
 * callback, the estimate callback that measures the error while rendering, the stop flag, the
 * checkpoint file to save and the state to resume, and the build's identity.
 *
 * Contract: plain data owned by the caller; everything it points to outlives the render.
 * render_image takes it as its own argument (NULL: no hooks), so a render that only needs
 * settings (the pilot of --wavelengths auto, a test) passes none. Callbacks run on the thread
 * that called render_image, between passes. Header-only.
 */
#ifndef SRC_RENDER_HOOKS_H
#define SRC_RENDER_HOOKS_H

#include <signal.h>

#include "common.h"

struct Diag;
struct Image;
struct RenderState;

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

/* The current estimate, handed to the estimate callback between passes to measure the error
 * against a reference while rendering (error_curve.h). */
typedef struct RenderEstimate {
    int passes;                 /* samples per pixel (pt) or passes (ppm) so far */
    double seconds;             /* rendering time so far, auto's pilot included; time spent in
                                   estimates excluded */
    const struct Image *image;  /* mean XYZ per pixel so far (valid during the call only) */
    bool last;                  /* the render ends after this call */
} RenderEstimate;

typedef void (*RenderEstimateFn)(const RenderEstimate *estimate, void *user);

/* What the estimate callback's owner keeps in a checkpoint file (the error curve's rows so
 * far), so a resumed render goes on writing the same output: save appends sections to `state`
 * (render_state.h), load reads them back (false with a Diag input error when they are missing
 * or do not fit). */
typedef void (*RenderStateSaveFn)(struct RenderState *state, void *user);
typedef bool (*RenderStateLoadFn)(const struct RenderState *state, void *user,
                                  struct Diag *diag);

/* A warning of a render that goes on, as it happens (the text without "warning: "). */
typedef void (*RenderWarningFn)(const char *text, void *user);

typedef struct RenderHooks {
    RenderProgressFn progress;  /* may be NULL */
    void *progress_user;
    RenderEstimateFn estimate;  /* may be NULL: called after the first pass, then once at least
                                   estimate_every_s seconds of rendering have passed since the
                                   last call, and after the last pass */
    void *estimate_user;
    double estimate_every_s;
    RenderStateSaveFn estimate_save;  /* may be NULL: the estimate callback's own state in */
    RenderStateLoadFn estimate_load;  /* a checkpoint file (both get estimate_user) */
    const volatile sig_atomic_t *stop;  /* non-zero: stop. The pass in flight is abandoned
                                           (within a chunk of work, whatever the pass size)
                                           and the render ends with the state of the last
                                           whole pass, which the loop keeps a copy of after
                                           every pass (as large as a checkpoint file: 24 B a
                                           pixel for pt, 64 for ppm); with no whole pass
                                           (or during --wavelengths auto's pilot),
                                           stats.passes is 0 and the image all zero */
    RenderWarningFn warning;    /* may be NULL: called with a warning's text (no "warning: ")
                                   when it happens, e.g. a checkpoint save that failed; NULL:
                                   the warning goes into the render's Diag */
    void *warning_user;

    /* ---- the checkpoint file: the render's whole state, to resume it (render_state.h) ---- */
    const char *checkpoint_path;  /* NULL, or where to save the state (atomically): after the
                                     first pass, every checkpoint_every_s seconds of rendering,
                                     and at the end (the last pass, a time limit or a stop). A
                                     save that fails is a warning (`warning`), counted in
                                     stats.checkpoint_failures: the file keeps its last good
                                     save, the render goes on and the next save is tried on
                                     schedule */
    double checkpoint_every_s;
    const struct RenderState *resume;  /* NULL, or a state loaded by render_state_load: the
                                          render continues from it (borrowed) */
    uint64_t build_hash;        /* identifies the program (main: a hash of its executable; 0 =
                                   unknown): a checkpoint resumes only in the build that wrote
                                   it, since another build may round differently */
} RenderHooks;

#endif
