/* render_meta: the tristim.* attributes of an EXR — how it was rendered (scene, integrator,
 * wavelength mode, seed, samples or passes, time), written after a render by the command line
 * and by embedding programs alike, and read back to weight a merge of renders.
 *
 * Contract: a RenderMeta is plain data (its ImageMeta points into its own text storage, so
 * copy it only by building a new one); pass `&meta.meta` to exr_write. Schema:
 *     tristim.version, tristim.scene, tristim.integrator, tristim.wavelengths,
 *     tristim.sequence, tristim.range_nm, tristim.seed, tristim.max_depth, tristim.seconds,
 *     and tristim.spp (pt) or tristim.passes, tristim.photons, tristim.radius_schedule (ppm;
 *     files of older versions name it tristim.radius, which merge and compare read too),
 *     tristim.initial_radius (the first radius, given or derived, in scene units),
 *     tristim.alpha and, where it applies (no --radius, progressive), tristim.radius_adapt;
 *     tristim.first (the first sample or pass: the image holds [first, first + spp) of the
 *     sequence); with wavelengths auto tristim.wavelengths_chosen (the mode rendered) and
 *     tristim.wavelengths_auto ("mode efficiency; ..." per candidate, relative to the best),
 *     and tristim.key (render_state_key: renders with equal keys differ only in
 *     seed and range);
 *     a merge writes tristim.version, tristim.spp (the total weight; tristim.passes when every
 *     input counts passes) and tristim.merged, and
 *     when its inputs share a key the key, the descriptive attributes of the first input and,
 *     when they are one contiguous range of one seed, tristim.seed and tristim.first.
 * The same attributes tell `tristim compare` whether an image and its reference are
 * comparable (render_meta_check_comparison). Thread-safe (no state).
 */
#ifndef SRC_RENDER_META_H
#define SRC_RENDER_META_H

#include "common.h"
#include "compare.h"
#include "image.h"
#include "options.h"
#include "render_stats.h"

struct Diag;
struct Scene;

#define RENDER_META_VALUE_LEN 512

typedef struct RenderMeta {
    ImageMeta meta;
    char values[IMAGE_META_MAX][RENDER_META_VALUE_LEN];
} RenderMeta;

/* The attributes of a finished render of `scene` (its path as given, and its contents' hash in
 * the key) with `options`; `stats` gives the samples (passes) done and the time. */
void render_meta_init(RenderMeta *meta, const struct Scene *scene, const RenderOptions *options,
                      const RenderStats *stats);

/* The attributes of a merge of `count` images with `weight` samples in all (`passes`: photon
 * passes, written as tristim.passes). */
void render_meta_init_merged(RenderMeta *meta, double weight, bool passes, int count);

/* Whether the EXR at `path` weighs a merge in photon passes rather than samples per pixel: its
 * tristim.integrator is ppm (a ppm render, or a merge of ppm renders), or without one, it has
 * tristim.passes and no tristim.spp. False for unreadable files. */
bool render_meta_counts_passes(const char *path);

/* The weight of an EXR in a merge: its tristim.spp or tristim.passes. Input error (naming the
 * file) when neither is present and positive. */
bool render_meta_read_weight(const char *path, double *weight, struct Diag *diag);

/* The wavelengths auto attributes of the EXR at `path` into `out` (count 0 when it has none:
 * not an auto render, or unreadable). */
void render_meta_read_wavelengths(const char *path, CmpWavelengths *out);

/* `tristim merge`: read the EXRs at paths[0..count), weight each by render_meta_read_weight,
 * write their weighted mean to `out_path` (atomically, with render_meta_init_merged's
 * attributes and those the inputs share; the weight in passes when every input counts passes)
 * and return the total weight. Input errors for
 * unreadable or unweighted files, size mismatches, files of another render (their tristim.key
 * differs, or one has none: the message names the attribute that differs) and ranges of one
 * seed that overlap (a sample would count twice); nothing is written then. Files without
 * tristim.key at all (older renders) are merged by weight alone. */
bool render_meta_merge_files(const char *out_path, const char *const *paths, int count,
                             double *total_weight, struct Diag *diag);

/* `tristim compare`'s checks of an image against its reference, from their attributes: warnings
 * in `diag` (located at the file each is about) when they converge to different images (their
 * keys differ and so does the scene's file name, tristim.range_nm or tristim.max_depth), the
 * reference is an rgb or xyz render and the image is in another mode, the reference has fewer
 * samples (passes) than the image, or the two share samples of one sequence (equal keys and
 * seeds, overlapping but different ranges) enough to lower the expected RMSE by 1% or more; and
 * last, one warning naming every other option the two show differently (integrator, mode,
 * sequence, spp or passes, photons, radius schedule, seed, first sample), which is what a
 * reference comparison usually is, named so that the user sees it. Nothing when either file
 * lacks tristim.version (not written by tristim) or cannot be read. */
void render_meta_check_comparison(const char *image_path, const char *reference_path,
                                  struct Diag *diag);

#endif
