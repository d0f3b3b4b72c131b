/* The wavelength modes in the path tracer: every spectrally correct mode is unbiased with both
 * wavelength sequences; rgb and xyz are exact where they should be and biased where the paper
 * finds them biased; and the better estimators are better where they claim to be. */
#include <criterion/criterion.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "render_util.h"
#include "testutil.h"

/* Modes whose expectation is the spectral integral (eqs. 2-4). */
static const char *const CORRECT_MODES[] = {"spectral:8", "tristimulus:1", "tristimulus:5",
                                            "tristimulus-mis:1", "hero:4"};

#define RUNS 24

static void check_unbiased_modes(const char *scene_path, int w, int h, uint64_t seed)
{
    RenderContext *ctx = ru_context(2);
    Scene *scene = ru_load_file(scene_path);
    static RuBlocks ref, got;
    ru_blocks(ctx, scene, "spectral:400", WL_SEQ_QMC, 4, RUNS, seed, w, h, &ref);
    for (size_t m = 0; m < ARRAY_LEN(CORRECT_MODES); m++) {
        for (int q = 0; q < WL_SEQ_COUNT; q++) {
            char what[128];
            snprintf(what, sizeof(what), "%s %s (%s) vs spectral:400", scene_path,
                     CORRECT_MODES[m], wl_sequence_names[q]);
            ru_blocks(ctx, scene, CORRECT_MODES[m], q, 8, RUNS, seed + 1000 * (m + 1) + 100 * q,
                      w, h, &got);
            ru_assert_blocks_agree(&got, &ref, 4.0, what);
        }
    }
    scene_destroy(scene);
    render_context_destroy(ctx);
}

Test(modes, every_correct_mode_is_unbiased_on_cornell, .timeout = 900)
{
    check_unbiased_modes("scenes/cornell.yaml", 32, 24, 10);
}

Test(modes, every_correct_mode_is_unbiased_under_f12, .timeout = 900)
{
    check_unbiased_modes("tests/scenes/f12_panels.yaml", 32, 16, 20);
}

/* ---- rgb and xyz ----------------------------------------------------------------------------- */

Test(modes, rgb_and_xyz_are_exact_in_the_furnace, .timeout = 120)
{
    /* Constant spectra: reflectance 0.5 stays 0.5 in every channel and the E background
     * converts back to exactly its own XYZ. */
    RenderContext *ctx = ru_context(2);
    Scene *scene = ru_load_file("scenes/furnace.yaml");
    const char *modes[2] = {"rgb", "xyz"};
    for (int m = 0; m < 2; m++) {
        Image image;
        ru_render(ctx, scene, modes[m], -1, 64, 3, 32, 24, &image);
        /* Corner pixels see the background: Y = 1 to float precision. */
        cr_assert_float_eq(ru_pixel(&image, 0, 0)[1], 1.0f, 1e-5f, "%s", modes[m]);
        cr_assert_float_eq(ru_pixel(&image, 31, 23)[1], 1.0f, 1e-5f, "%s", modes[m]);
        /* The centre 4x4 pixels see the sphere: Y = 0.5 (mean over 16 x 64 samples). */
        double sum = 0.0;
        for (int y = 10; y < 14; y++) {
            for (int x = 14; x < 18; x++) {
                sum += (double)ru_pixel(&image, x, y)[1] / 16.0;
            }
        }
        cr_assert_float_eq(sum, 0.5, 0.01, "%s sphere Y %.4f", modes[m], sum);
        image_free(&image);
    }
    scene_destroy(scene);
    render_context_destroy(ctx);
}

/* Block means of (mode - spectral:400) over runs that share each seed: with the qmc sequence
 * both follow the same light paths, so the difference isolates what the wavelength handling
 * changes, and its mean over seeds is the mode's bias. For each of the `count` modes, the
 * largest |mean| / se into z[]; each seed's spectral:400 image is rendered once for all. */
static void paired_bias_z(RenderContext *ctx, const Scene *scene, const char *const *modes,
                          int count, int w, int h, int runs, uint64_t seed, double *z)
{
    enum { MAX_MODES = 4 };
    cr_assert_leq(count, MAX_MODES);
    int bx = w / RU_BLOCK;
    int by = h / RU_BLOCK;
    static double sum[MAX_MODES][RU_MAX_BLOCKS][3], sum2[MAX_MODES][RU_MAX_BLOCKS][3];
    memset(sum, 0, sizeof(sum));
    memset(sum2, 0, sizeof(sum2));
    for (int r = 0; r < runs; r++) {
        Image ref;
        ru_render(ctx, scene, "spectral:400", WL_SEQ_QMC, 8, seed + (uint64_t)r, w, h, &ref);
        for (int m = 0; m < count; m++) {
            Image img;
            ru_render(ctx, scene, modes[m], WL_SEQ_QMC, 8, seed + (uint64_t)r, w, h, &img);
            for (int b = 0; b < bx * by; b++) {
                double d[3] = {0, 0, 0};
                for (int y = (b / bx) * RU_BLOCK; y < (b / bx + 1) * RU_BLOCK; y++) {
                    for (int x = (b % bx) * RU_BLOCK; x < (b % bx + 1) * RU_BLOCK; x++) {
                        for (int c = 0; c < 3; c++) {
                            d[c] += (double)(ru_pixel(&img, x, y)[c] - ru_pixel(&ref, x, y)[c]) /
                                    (RU_BLOCK * RU_BLOCK);
                        }
                    }
                }
                for (int c = 0; c < 3; c++) {
                    sum[m][b][c] += d[c];
                    sum2[m][b][c] += d[c] * d[c];
                }
            }
            image_free(&img);
        }
        image_free(&ref);
    }
    for (int m = 0; m < count; m++) {
        z[m] = 0.0;
        for (int b = 0; b < bx * by; b++) {
            for (int c = 0; c < 3; c++) {
                double mean = sum[m][b][c] / runs;
                double se = sqrt(fmax(sum2[m][b][c] / runs - mean * mean, 0.0) / (runs - 1));
                z[m] = fmax(z[m], fabs(mean) / fmax(se, 1e-12));
            }
        }
    }
}

/* The paper's finding: converting spectra to three numbers before rendering is wrong (measured:
 * z 14-17 on cornell, 100-410 under F12), while the paper's estimator agrees with spectral:400
 * (z < 4). */
static void check_rgb_and_xyz_biased(const char *scene_path, int height)
{
    RenderContext *ctx = ru_context(2);
    Scene *scene = ru_load_file(scene_path);
    const char *const modes[3] = {"rgb", "xyz", "tristimulus:1"};
    double z[3];
    paired_bias_z(ctx, scene, modes, 3, 32, height, 16, 40, z);
    printf("%s: bias z rgb %.1f, xyz %.1f, tristimulus:1 %.1f\n", scene_path, z[0], z[1], z[2]);
    fflush(stdout);
    cr_assert_gt(z[0], 8.0, "%s: rgb not measurably biased (z %.1f)", scene_path, z[0]);
    cr_assert_gt(z[1], 8.0, "%s: xyz not measurably biased (z %.1f)", scene_path, z[1]);
    cr_assert_lt(z[2], 5.0, "%s: tristimulus:1 biased (z %.1f)", scene_path, z[2]);
    scene_destroy(scene);
    render_context_destroy(ctx);
}

Test(modes, rgb_and_xyz_are_biased_on_cornell, .timeout = 600)
{
    check_rgb_and_xyz_biased("scenes/cornell.yaml", 24);
}

Test(modes, rgb_and_xyz_are_biased_under_f12, .timeout = 600)
{
    check_rgb_and_xyz_biased("tests/scenes/f12_panels.yaml", 16);
}

/* ---- which estimator is better where -------------------------------------------------------- */

Test(modes, mis_beats_the_papers_split_under_f12, .timeout = 300)
{
    /* Mean per-pixel variance over seeds = expected squared error of an unbiased render.
     * Measured: tristimulus-mis:1 / tristimulus:1 = 0.66 (random), 0.72 (qmc). */
    RenderContext *ctx = ru_context(2);
    Scene *scene = ru_load_file("tests/scenes/f12_panels.yaml");
    for (int q = 0; q < WL_SEQ_COUNT; q++) {
        double t1 = ru_mean_variance(ctx, scene, "tristimulus:1", q, 8, 16, 60, 32, 16);
        double mis = ru_mean_variance(ctx, scene, "tristimulus-mis:1", q, 8, 16, 60, 32, 16);
        printf("F12 (%s): variance tristimulus:1 %.4g, tristimulus-mis:1 %.4g (ratio %.2f)\n",
               wl_sequence_names[q], t1, mis, mis / t1);
        fflush(stdout);
        cr_assert_lt(mis, 0.85 * t1);
    }
    scene_destroy(scene);
    render_context_destroy(ctx);
}

Test(modes, qmc_beats_random_for_tristimulus, .timeout = 300)
{
    /* Measured ratio 0.49 under F12, where the wavelength error dominates. */
    RenderContext *ctx = ru_context(2);
    Scene *scene = ru_load_file("tests/scenes/f12_panels.yaml");
    double rnd = ru_mean_variance(ctx, scene, "tristimulus:1", WL_SEQ_RANDOM, 8, 16, 80, 32, 16);
    double qmc = ru_mean_variance(ctx, scene, "tristimulus:1", WL_SEQ_QMC, 8, 16, 80, 32, 16);
    printf("F12 tristimulus:1 variance: random %.4g, qmc %.4g (ratio %.2f)\n", rnd, qmc,
           qmc / rnd);
    fflush(stdout);
    cr_assert_lt(qmc, 0.7 * rnd);
    scene_destroy(scene);
    render_context_destroy(ctx);
}

/* RMSE against spectral:400 rendered with the same seed (qmc, so both follow the same paths):
 * the error that wavelength sampling adds, averaged over seeds, for each of two modes into
 * rmse[] (each seed's spectral:400 image rendered once for both). */
static void paired_rmse(RenderContext *ctx, const Scene *scene, const char *const modes[2],
                        int w, int h, int runs, uint64_t seed, double rmse[2])
{
    rmse[0] = rmse[1] = 0.0;
    for (int r = 0; r < runs; r++) {
        Image ref;
        ru_render(ctx, scene, "spectral:400", WL_SEQ_QMC, 8, seed + (uint64_t)r, w, h, &ref);
        for (int m = 0; m < 2; m++) {
            Image img;
            ru_render(ctx, scene, modes[m], WL_SEQ_QMC, 8, seed + (uint64_t)r, w, h, &img);
            double sq = 0.0;
            for (int i = 0; i < 3 * w * h; i++) {
                double d = (double)img.xyz[i] - (double)ref.xyz[i];
                sq += d * d;
            }
            rmse[m] += sqrt(sq / (3.0 * w * h)) / runs;
            image_free(&img);
        }
        image_free(&ref);
    }
}

Test(modes, hero15_beats_tristimulus5_on_cornell, .timeout = 600)
{
    /* Measured at 8 spp: tristimulus:5 0.0170, hero:15 0.0101 (max_depth 16). */
    RenderContext *ctx = ru_context(2);
    Scene *scene = ru_load_file("scenes/cornell.yaml");
    const char *const modes[2] = {"tristimulus:5", "hero:15"};
    double rmse[2];
    paired_rmse(ctx, scene, modes, 32, 24, 8, 90, rmse);
    double t5 = rmse[0];
    double hero = rmse[1];
    printf("cornell: wavelength RMSE tristimulus:5 %.5f, hero:15 %.5f (ratio %.2f)\n", t5, hero,
           hero / t5);
    fflush(stdout);
    cr_assert_lt(hero, 0.85 * t5);
    scene_destroy(scene);
    render_context_destroy(ctx);
}
