/* render_util: helpers for the statistical render tests (tests only).
 *
 * All functions assert with Criterion on failure. Renders are deterministic for a given seed,
 * so every statistical test here gives the same verdict on every run.
 */
#ifndef TESTS_RENDER_UTIL_H
#define TESTS_RENDER_UTIL_H

#include "image.h"
#include "render.h"
#include "scene.h"

RenderContext *ru_context(int threads);

/* Load a scene from text (written to build/tests/tmp/<name>) or from a file; zero warnings. */
Scene *ru_load_text(const char *name, const char *yaml);
Scene *ru_load_file(const char *path);

/* The scene's options, with the sampler of the environment's TRISTIM_TEST_SAMPLER (unset: the
 * default, sobol). `random` selects independent path numbers (SAMPLER_RANDOM) with the
 * golden-ratio (qmc) wavelength sequence. `make test` runs the render tests both ways. */
void ru_options(const Scene *scene, RenderOptions *opt);

/* Render with the scene's options overridden: mode (NULL keeps), sequence (-1 keeps), spp
 * (0 keeps), seed, resolution (0 keeps). Asserts success and no dropped samples. */
void ru_render(RenderContext *ctx, const Scene *scene, const char *mode, int sequence, int spp,
               uint64_t seed, int width, int height, Image *image);

/* Hooks that hand every pass's estimate to `estimate` (with `user`), and nothing else. */
RenderHooks ru_estimate_hooks(RenderEstimateFn estimate, void *user);

/* A reference image: the scene file `scene_path` rendered by the release CLI (bin/tristim,
 * built by `make`) with the command-line options `args`, into `image`. A reference is what a
 * test measures against, not what it tests, so the faster release build renders it (~2.5 times
 * the sanitized build's speed), and only once: it is kept in build/tests/refs/ under a hash of
 * the scene file's text, the options and the binary's size and modification time, so every
 * later test and run (the second sampler's included) reads it back until bin/tristim is
 * rebuilt. Tests that want the same missing reference at once both render it; the CLI writes
 * its output atomically, so either file is whole. `args` should fix the seed and the
 * resolution; the thread count is chosen here (images do not depend on it). */
void ru_reference(const char *name, const char *scene_path, const char *args, Image *image);

static inline const float *ru_pixel(const Image *image, int x, int y)
{
    return image->xyz + 3 * ((size_t)y * (size_t)image->width + (size_t)x);
}

#define RU_BLOCK 8
#define RU_MAX_BLOCKS 64

/* Per 8x8 block and component: the mean over `runs` independent renders (seeds base,
 * base + 1, ...) and the standard error of that mean. */
typedef struct RuBlocks {
    int bx, by, runs;
    double mean[RU_MAX_BLOCKS][3];
    double se[RU_MAX_BLOCKS][3];
} RuBlocks;

void ru_blocks(RenderContext *ctx, const Scene *scene, const char *mode, int sequence, int spp,
               int runs, uint64_t seed_base, int width, int height, RuBlocks *out);

/* Largest |a - b| / sqrt(se_a^2 + se_b^2) over blocks and components. */
double ru_blocks_max_z(const RuBlocks *a, const RuBlocks *b, int *worst_block, int *worst_c);

/* Assert every block and component agree within `z_limit` standard errors; prints the worst. */
void ru_assert_blocks_agree(const RuBlocks *a, const RuBlocks *b, double z_limit,
                            const char *what);

/* Mean per-pixel variance (over the three components) across `runs` renders: the expected
 * squared error of one render for an unbiased estimator. */
double ru_mean_variance(RenderContext *ctx, const Scene *scene, const char *mode, int sequence,
                        int spp, int runs, uint64_t seed_base, int width, int height);

#endif
