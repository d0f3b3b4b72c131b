/* Ranges of one sequence and their merge, end to end through the command line: pt sample
 * ranges and ppm (global radius) pass ranges that tile [0, N) merge into the N-sample (N-pass)
 * render to 1 ulp per channel; overlapping ranges and ranges of another render are refused
 * with exit 2; a progressive-radius render refuses to be split. */
#include <criterion/criterion.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "compare.h"
#include "diag.h"
#include "image.h"
#include "testutil.h"

static char output[65536];

#define SCENE "scenes/cornell.yaml"

static int run_cli(const char *fmt, ...) __attribute__((format(printf, 1, 2)));

static int run_cli(const char *fmt, ...)
{
    char args[4096];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(args, sizeof(args), fmt, ap);
    va_end(ap);
    char command[8192];
    snprintf(command, sizeof(command), "TRISTIM_DATA_DIR=cmf %s %s", tu_cli(), args);
    return tu_run(command, output, sizeof(output));
}

/* build/tests/tmp/<name>, removed. */
static const char *path_of(char *out, const char *name)
{
    tu_tmp_path(out, 512, name);
    remove(out);
    return out;
}

static uint64_t max_ulps(const char *a, const char *b)
{
    Image ia;
    Image ib;
    Diag diag;
    diag_init(&diag);
    cr_assert(exr_read(a, &ia, &diag) && exr_read(b, &ib, &diag), "%s", diag.error);
    cr_assert(ia.width == ib.width && ia.height == ib.height);
    uint64_t ulps = cmp_max_ulps(&ia, &ib);
    image_free(&ia);
    image_free(&ib);
    return ulps;
}

static void attribute(const char *path, const char *key, char *out, size_t cap)
{
    cr_assert(exr_read_string_attribute(path, key, out, cap), "%s has no %s", path, key);
}

Test(render_meta, pt_ranges_merge_into_the_single_render, .timeout = 120)
{
    char full[512], a[512], b[512], c[512], merged[512], value[64];
    const char *base = SCENE " --resolution 32x24 --quiet";
    cr_assert_eq(run_cli("render %s --spp 13 -o %s", base, path_of(full, "range_full.exr")), 0,
                 "%s", output);
    cr_assert_eq(run_cli("render %s --spp 5 -o %s", base, path_of(a, "range_a.exr")), 0);
    cr_assert_eq(run_cli("render %s --first-sample 5 --spp 1 -o %s", base,
                         path_of(b, "range_b.exr")), 0);
    cr_assert_eq(run_cli("render %s --first-sample 6 --spp 7 -o %s", base,
                         path_of(c, "range_c.exr")), 0);
    attribute(c, "tristim.first", value, sizeof(value));
    cr_assert_str_eq(value, "6");
    /* Any order. */
    cr_assert_eq(run_cli("merge %s %s %s %s", path_of(merged, "range_merged.exr"), c, a, b), 0,
                 "%s", output);
    cr_assert(strstr(output, "merged 3 images (13 spp in all)") != NULL, "%s", output);
    uint64_t ulps = max_ulps(merged, full);
    cr_assert_leq(ulps, 1, "merged ranges differ from the single render by %llu ulp",
                  (unsigned long long)ulps);
    attribute(merged, "tristim.first", value, sizeof(value));
    cr_assert_str_eq(value, "0");
    attribute(merged, "tristim.spp", value, sizeof(value));
    cr_assert_str_eq(value, "13");
    char key_full[64], key_merged[64];
    attribute(full, "tristim.key", key_full, sizeof(key_full));
    attribute(merged, "tristim.key", key_merged, sizeof(key_merged));
    cr_assert_str_eq(key_full, key_merged);

    /* Overlapping ranges of one seed: exit 2, nothing written. */
    char over[512], out[512];
    cr_assert_eq(run_cli("render %s --first-sample 4 --spp 2 -o %s", base,
                         path_of(over, "range_over.exr")), 0);
    cr_assert_eq(run_cli("merge %s %s %s", path_of(out, "range_bad.exr"), a, over), 2, "%s",
                 output);
    cr_assert(strstr(output, "overlapping ranges") != NULL, "%s", output);
    cr_assert(!tu_file_exists(out));
    /* A merged file knows its range: merging it with a part of it again overlaps too. */
    cr_assert_eq(run_cli("merge %s %s %s", out, merged, b), 2, "%s", output);
    cr_assert(strstr(output, "overlapping ranges") != NULL, "%s", output);
    /* Another seed is another sequence: its [0, 5) merges with this one's. */
    char seed2[512];
    cr_assert_eq(run_cli("render %s --seed 2 --spp 5 -o %s", base,
                         path_of(seed2, "range_seed2.exr")), 0);
    cr_assert_eq(run_cli("merge %s %s %s", out, a, seed2), 0, "%s", output);
}

Test(render_meta, foreign_ranges_are_refused, .timeout = 120)
{
    char a[512], mode[512], scene[512], res[512], out[512];
    const char *base = "--resolution 32x24 --spp 2 --quiet";
    cr_assert_eq(run_cli("render %s %s -o %s", SCENE, base, path_of(a, "foreign_a.exr")), 0);
    cr_assert_eq(run_cli("render %s %s --first-sample 2 --wavelengths hero:3 -o %s", SCENE,
                         base, path_of(mode, "foreign_mode.exr")), 0);
    cr_assert_eq(run_cli("render scenes/furnace.yaml %s --first-sample 2 -o %s", base,
                         path_of(scene, "foreign_scene.exr")), 0);
    cr_assert_eq(run_cli("render %s %s --first-sample 2 --max-depth 3 -o %s", SCENE, base,
                         path_of(res, "foreign_depth.exr")), 0);
    path_of(out, "foreign_out.exr");
    cr_assert_eq(run_cli("merge %s %s %s", out, a, mode), 2, "%s", output);
    cr_assert(strstr(output, "tristim.wavelengths is 'tristimulus:1' there and 'hero:3'") != NULL,
              "%s", output);
    cr_assert_eq(run_cli("merge %s %s %s", out, a, scene), 2, "%s", output);
    cr_assert(strstr(output, "tristim.scene") != NULL, "%s", output);
    cr_assert_eq(run_cli("merge %s %s %s", out, a, res), 2, "%s", output);
    cr_assert(strstr(output, "tristim.max_depth") != NULL, "%s", output);
    cr_assert(!tu_file_exists(out));
}

Test(render_meta, ppm_global_pass_ranges_merge_into_the_single_render, .timeout = 120)
{
    char full[512], a[512], b[512], merged[512], out[512];
    const char *base = SCENE " --resolution 24x18 --quiet --integrator ppm --photons 2000 "
                             "--radius-schedule global";
    cr_assert_eq(run_cli("render %s --passes 9 -o %s", base, path_of(full, "pass_full.exr")), 0,
                 "%s", output);
    cr_assert_eq(run_cli("render %s --passes 4 -o %s", base, path_of(a, "pass_a.exr")), 0);
    cr_assert_eq(run_cli("render %s --first-pass 4 --passes 5 -o %s", base,
                         path_of(b, "pass_b.exr")), 0);
    cr_assert_eq(run_cli("merge %s %s %s", path_of(merged, "pass_merged.exr"), a, b), 0, "%s",
                 output);
    /* Passes, not samples: in the message and in the merged file's weight. */
    cr_assert(strstr(output, "merged 2 images (9 passes in all)") != NULL, "%s", output);
    char value[64];
    attribute(merged, "tristim.passes", value, sizeof(value));
    cr_assert_str_eq(value, "9");
    cr_assert(!exr_read_string_attribute(merged, "tristim.spp", value, sizeof(value)));
    /* A merge of merged ppm files still counts passes. */
    char again[512];
    cr_assert_eq(run_cli("merge %s %s", path_of(again, "pass_again.exr"), merged), 0, "%s",
                 output);
    cr_assert(strstr(output, "(9 passes in all)") != NULL, "%s", output);
    uint64_t ulps = max_ulps(merged, full);
    cr_assert_leq(ulps, 1, "merged passes differ from the single render by %llu ulp",
                  (unsigned long long)ulps);
    cr_assert_eq(run_cli("merge %s %s %s", path_of(out, "pass_bad.exr"), a, full), 2, "%s",
                 output);
    cr_assert(strstr(output, "overlapping ranges") != NULL, "%s", output);
}

/* `path` rewritten as an older tristim wrote it: every attribute the same, but the radius
 * schedule's named tristim.radius. */
static void write_with_old_names(const char *path, const char *old_path)
{
    static const char *const KEYS[] = {
        "tristim.version", "tristim.scene",   "tristim.integrator", "tristim.wavelengths",
        "tristim.sequence", "tristim.range_nm", "tristim.passes",   "tristim.photons",
        "tristim.seed",    "tristim.max_depth", "tristim.seconds",  "tristim.first",
        "tristim.key",
    };
    char values[ARRAY_LEN(KEYS) + 1][128];
    ImageMeta meta = {0};
    for (size_t i = 0; i < ARRAY_LEN(KEYS); i++) {
        attribute(path, KEYS[i], values[i], sizeof(values[i]));
        image_meta_add(&meta, KEYS[i], values[i]);
    }
    attribute(path, "tristim.radius_schedule", values[ARRAY_LEN(KEYS)], sizeof(values[0]));
    image_meta_add(&meta, "tristim.radius", values[ARRAY_LEN(KEYS)]);
    Image image;
    Diag diag;
    diag_init(&diag);
    cr_assert(exr_read(path, &image, &diag) && exr_write(old_path, &image, &meta, &diag), "%s",
              diag.error);
    image_free(&image);
}

/* Files of older versions name the radius schedule tristim.radius: they still merge with new
 * ones (the merged file naming it tristim.radius_schedule) and compare without a difference
 * being reported. */
Test(render_meta, the_old_radius_attribute_still_merges_and_compares, .timeout = 120)
{
    char a[512], b[512], old[512], merged[512], value[64];
    const char *base = SCENE " --resolution 24x18 --quiet --integrator ppm --photons 2000 "
                             "--radius-schedule global";
    cr_assert_eq(run_cli("render %s --passes 2 -o %s", base, path_of(a, "old_a.exr")), 0, "%s",
                 output);
    cr_assert_eq(run_cli("render %s --first-pass 2 --passes 2 -o %s", base,
                         path_of(b, "old_b.exr")), 0, "%s", output);
    write_with_old_names(b, path_of(old, "old_b_renamed.exr"));
    cr_assert(!exr_read_string_attribute(old, "tristim.radius_schedule", value, sizeof(value)));
    cr_assert_eq(run_cli("merge %s %s %s", path_of(merged, "old_merged.exr"), old, a), 0, "%s",
                 output);
    attribute(merged, "tristim.radius_schedule", value, sizeof(value));
    cr_assert_str_eq(value, "global");
    cr_assert_eq(run_cli("compare %s %s", a, old), 0, "%s", output);
    cr_assert(strstr(output, "radius") == NULL, "a renamed attribute reported as a difference: %s",
              output);
}

/* A ppm EXR records the radius it started from (given, or derived as the summary line prints
 * it), alpha, and the adaptation where it applies; a merge and a compare name a different first
 * radius. */
Test(render_meta, ppm_records_its_initial_radius_and_alpha, .timeout = 120)
{
    char derived[512], given[512], other[512], merged[512], value[64];
    const char *base = SCENE " --resolution 24x18 --integrator ppm --photons 2000 "
                             "--radius-schedule global --passes 2";
    cr_assert_eq(run_cli("render %s -o %s", base, path_of(derived, "radius_derived.exr")), 0,
                 "%s", output);
    const char *printed = strstr(output, "r0 ");
    cr_assert(printed != NULL, "%s", output);
    attribute(derived, "tristim.initial_radius", value, sizeof(value));
    double r0 = strtod(value, NULL);
    cr_assert(r0 > 0.0 && fabs(r0 - strtod(printed + 3, NULL)) <= 1e-3 * r0,
              "attribute %s, summary %s", value, printed);
    attribute(derived, "tristim.alpha", value, sizeof(value));
    cr_assert_str_eq(value, "0.7");
    /* The global schedule does not adapt the first radius. */
    cr_assert(!exr_read_string_attribute(derived, "tristim.radius_adapt", value, sizeof(value)));

    cr_assert_eq(run_cli("render %s --radius 0.25 --alpha 0.5 --first-pass 2 -o %s", base,
                         path_of(given, "radius_given.exr")), 0, "%s", output);
    attribute(given, "tristim.initial_radius", value, sizeof(value));
    cr_assert_str_eq(value, "0.25");
    attribute(given, "tristim.alpha", value, sizeof(value));
    cr_assert_str_eq(value, "0.5");
    cr_assert_eq(run_cli("merge %s %s %s", path_of(merged, "radius_merged.exr"), derived,
                         given), 2, "%s", output);
    cr_assert(strstr(output, "tristim.initial_radius is") != NULL, "%s", output);
    cr_assert_eq(run_cli("compare %s %s", given, derived), 0, "%s", output);
    cr_assert(strstr(output, "tristim.initial_radius 0.25 against") != NULL, "%s", output);
    cr_assert(strstr(output, "tristim.alpha 0.5 against 0.7") != NULL, "%s", output);

    /* Progressive without --radius: the adaptation is in effect and recorded. */
    cr_assert_eq(run_cli("render %s --radius-schedule progressive -o %s", base,
                         path_of(other, "radius_progressive.exr")), 0, "%s", output);
    attribute(other, "tristim.radius_adapt", value, sizeof(value));
    cr_assert_str_eq(value, "2");
}

/* The progressive radius of a pass depends on every pass before it: no ranges. */
Test(render_meta, progressive_radius_refuses_to_be_split)
{
    char out[512];
    cr_assert_eq(run_cli("render %s --integrator ppm --first-pass 4 --passes 4 -o %s --quiet",
                         SCENE, path_of(out, "split_progressive.exr")), 2, "%s", output);
    cr_assert(strstr(output, "a progressive-radius render cannot be split") != NULL, "%s",
              output);
    cr_assert(strstr(output, "--radius-schedule global") != NULL, "%s", output);
    cr_assert(!tu_file_exists(out));
    cr_assert_eq(run_cli("render %s --integrator ppm --first-sample 4 -o %s --quiet", SCENE,
                         out), 2, "%s", output);
    cr_assert(strstr(output, "--first-pass") != NULL, "%s", output);
}
