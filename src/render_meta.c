#include "render_meta.h"

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "atomicfile.h"
#include "compare.h"
#include "diag.h"
#include "numparse.h"
#include "render_state.h"
#include "scene.h"

static void add(RenderMeta *meta, const char *key, const char *fmt, ...)
    __attribute__((format(printf, 3, 4)));

static void add(RenderMeta *meta, const char *key, const char *fmt, ...)
{
    int slot = meta->meta.count;
    if (slot >= IMAGE_META_MAX) {
        return;
    }
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(meta->values[slot], RENDER_META_VALUE_LEN, fmt, ap);
    va_end(ap);
    image_meta_add(&meta->meta, key, meta->values[slot]);
}

/* Attributes renamed since files were written: {the name, the name older files have}. */
static const char *const RENAMED[][2] = {
    {"tristim.radius_schedule", "tristim.radius"},
};

/* Attribute `key` of the EXR at `path`, under its older name (RENAMED) in older files. */
static bool read_attribute(const char *path, const char *key, char *out, size_t cap)
{
    if (exr_read_string_attribute(path, key, out, cap)) {
        return true;
    }
    for (size_t i = 0; i < ARRAY_LEN(RENAMED); i++) {
        if (strcmp(key, RENAMED[i][0]) == 0) {
            return exr_read_string_attribute(path, RENAMED[i][1], out, cap);
        }
    }
    return false;
}

static void add_option(RenderMeta *meta, const char *key, const RenderOptions *options,
                       OptionId id)
{
    char value[RENDER_META_VALUE_LEN];
    options_format_value(options, id, value, sizeof(value));
    add(meta, key, "%s", value);
}

void render_meta_init(RenderMeta *meta, const Scene *scene, const RenderOptions *options,
                      const RenderStats *stats)
{
    memset(meta, 0, sizeof(*meta));
    add(meta, "tristim.version", "%s", TRISTIM_VERSION);
    add(meta, "tristim.scene", "%s", scene->path ? scene->path : "");
    add_option(meta, "tristim.integrator", options, OPT_INTEGRATOR);
    add_option(meta, "tristim.wavelengths", options, OPT_WAVELENGTHS);
    add_option(meta, "tristim.sequence", options, OPT_WAVELENGTH_SEQUENCE);
    add_option(meta, "tristim.range_nm", options, OPT_RANGE);
    if (options->integrator == INTEGRATOR_PPM) {
        /* Passes weigh a merge like samples do (exactly so with the global radius schedule). */
        add(meta, "tristim.passes", "%d", stats->passes);
        add_option(meta, "tristim.photons", options, OPT_PHOTONS);
        add_option(meta, "tristim.radius_schedule", options, OPT_RADIUS_SCHEDULE);
        /* The radius the render started from, given or derived (3 pixel footprints), as
         * tristim.initial_radius: older files used tristim.radius for the schedule. */
        add(meta, "tristim.initial_radius", "%.9g", stats->initial_radius);
        add_option(meta, "tristim.alpha", options, OPT_ALPHA);
        if (options->radius <= 0.0f && options->radius_schedule == RADIUS_PROGRESSIVE) {
            add_option(meta, "tristim.radius_adapt", options, OPT_RADIUS_ADAPT);
        }
    } else {
        add(meta, "tristim.spp", "%d", stats->passes);
    }
    add_option(meta, "tristim.seed", options, OPT_SEED);
    add_option(meta, "tristim.max_depth", options, OPT_MAX_DEPTH);
    add(meta, "tristim.seconds", "%.3f", stats->seconds);
    add(meta, "tristim.first", "%d", options->integrator == INTEGRATOR_PPM
                                         ? options->first_pass : options->first_sample);
    const WlAutoReport *report = &stats->wavelengths_auto;
    if (report->count > 0) {
        char mode[32];
        wl_mode_format(wl_auto_chosen(report), mode, sizeof(mode));
        add(meta, "tristim.wavelengths_chosen", "%s", mode);
        char table[RENDER_META_VALUE_LEN];
        size_t used = 0;
        table[0] = '\0';
        for (int i = 0; i < report->count && used < sizeof(table); i++) {
            wl_mode_format(&report->candidates[i].mode, mode, sizeof(mode));
            int n = snprintf(table + used, sizeof(table) - used, "%s%s %.4g", i ? "; " : "",
                             mode, report->candidates[i].efficiency);
            used += n > 0 ? (size_t)n : 0;
        }
        add(meta, "tristim.wavelengths_auto", "%s", table);
    }
    char key[17];
    render_state_key(options, scene->source_hash, key);
    add(meta, "tristim.key", "%s", key);
}

void render_meta_read_wavelengths(const char *path, CmpWavelengths *out)
{
    memset(out, 0, sizeof(*out));
    char table[RENDER_META_VALUE_LEN];
    if (!exr_read_string_attribute(path, "tristim.wavelengths_chosen", out->chosen,
                                   sizeof(out->chosen)) ||
        !exr_read_string_attribute(path, "tristim.wavelengths_auto", table, sizeof(table))) {
        out->chosen[0] = '\0';
        return;
    }
    /* "mode efficiency; mode efficiency; ..." as render_meta_init writes it. */
    char *save = NULL;
    for (char *item = strtok_r(table, ";", &save); item && out->count < CMP_MAX_MODES;
         item = strtok_r(NULL, ";", &save)) {
        char mode[32];
        double efficiency;
        if (sscanf(item, " %31s %lf", mode, &efficiency) == 2) {
            snprintf(out->modes[out->count], sizeof(out->modes[0]), "%s", mode);
            out->efficiency[out->count] = efficiency;
            out->count++;
        }
    }
}

void render_meta_init_merged(RenderMeta *meta, double weight, bool passes, int count)
{
    memset(meta, 0, sizeof(*meta));
    add(meta, "tristim.version", "%s", TRISTIM_VERSION);
    add(meta, passes ? "tristim.passes" : "tristim.spp", "%.17g", weight);
    add(meta, "tristim.merged", "%d", count);
}

bool render_meta_counts_passes(const char *path)
{
    char text[64];
    if (exr_read_string_attribute(path, "tristim.integrator", text, sizeof(text))) {
        return strcmp(text, "ppm") == 0;
    }
    return !exr_read_string_attribute(path, "tristim.spp", text, sizeof(text)) &&
           exr_read_string_attribute(path, "tristim.passes", text, sizeof(text));
}

bool render_meta_read_weight(const char *path, double *weight, Diag *diag)
{
    char text[64];
    double w = 0.0;
    bool counted = exr_read_string_attribute(path, "tristim.spp", text, sizeof(text)) ||
                   exr_read_string_attribute(path, "tristim.passes", text, sizeof(text));
    if (!counted || num_scan(text, &w) != NUM_OK || !(w > 0.0)) {
        SrcLoc at = srcloc_file(path);
        return diag_input(diag, &at, "no valid 'tristim.spp' or 'tristim.passes' attribute: "
                          "only renders of tristim carry the sample count that weights a merge");
    }
    *weight = w;
    return true;
}

/* What a merge checks of one input: its key and its range of the sequence. */
typedef struct MergeInput {
    bool keyed;
    char key[RENDER_META_VALUE_LEN];
    char seed[RENDER_META_VALUE_LEN];
    double first, end;           /* [first, end): samples or passes */
} MergeInput;

/* Attributes that files of older versions lack: there a missing one says nothing of the
 * option, so it counts as different only when both files carry it. */
static const char *const NEWER[] = {
    "tristim.initial_radius", "tristim.alpha", "tristim.radius_adapt",
};

/* Whether attribute `key` tells two files apart: `ha` and `hb` say whether each has it. */
static bool attribute_differs(const char *key, bool ha, const char *va, bool hb, const char *vb)
{
    if (ha && hb) {
        return strcmp(va, vb) != 0;
    }
    if (ha == hb) {
        return false;
    }
    for (size_t i = 0; i < ARRAY_LEN(NEWER); i++) {
        if (strcmp(key, NEWER[i]) == 0) {
            return false;
        }
    }
    return true;
}

/* Attributes that tell a reader why two keys differ, in the order they are named. */
static const char *const DESCRIPTIVE[] = {
    "tristim.scene", "tristim.integrator", "tristim.wavelengths", "tristim.sequence",
    "tristim.range_nm", "tristim.max_depth", "tristim.photons", "tristim.radius_schedule",
    "tristim.initial_radius", "tristim.alpha", "tristim.radius_adapt",
};

static void read_input(const char *path, double weight, MergeInput *in)
{
    memset(in, 0, sizeof(*in));
    in->keyed = exr_read_string_attribute(path, "tristim.key", in->key, sizeof(in->key));
    if (!exr_read_string_attribute(path, "tristim.seed", in->seed, sizeof(in->seed))) {
        in->seed[0] = '\0';
    }
    char text[64];
    double first = 0.0;
    if (exr_read_string_attribute(path, "tristim.first", text, sizeof(text)) &&
        num_scan(text, &first) == NUM_OK) {
        in->first = first;
    }
    in->end = in->first + weight;
}

/* Input error: `b` is not a part of the render `a` is a part of. */
static bool foreign(const char *a, const char *b, const MergeInput *ia, const MergeInput *ib,
                    Diag *diag)
{
    SrcLoc at = srcloc_file(b);
    if (!ib->keyed || !ia->keyed) {
        return diag_input(diag, &at, "cannot be merged with '%s': %s has no tristim.key (an "
                          "older tristim or another program), so their scenes, options and "
                          "ranges cannot be checked", ia->keyed ? a : b, ia->keyed ? b : a);
    }
    for (size_t i = 0; i < ARRAY_LEN(DESCRIPTIVE); i++) {
        char va[RENDER_META_VALUE_LEN];
        char vb[RENDER_META_VALUE_LEN];
        bool ha = read_attribute(a, DESCRIPTIVE[i], va, sizeof(va));
        bool hb = read_attribute(b, DESCRIPTIVE[i], vb, sizeof(vb));
        if (attribute_differs(DESCRIPTIVE[i], ha, va, hb, vb)) {
            return diag_input(diag, &at, "not a part of the render '%s' belongs to: %s is '%s' "
                              "there and '%s' here", a, DESCRIPTIVE[i], ha ? va : "",
                              hb ? vb : "");
        }
    }
    return diag_input(diag, &at, "not a part of the render '%s' belongs to: the scene file's "
                      "contents or another option differ (tristim.key %s against %s)", a,
                      ia->key, ib->key);
}

/* Same key for all or none; ranges of one seed disjoint. */
static bool check_inputs(const char *const *paths, const MergeInput *in, int count, Diag *diag)
{
    for (int k = 1; k < count; k++) {
        bool same = in[k].keyed == in[0].keyed &&
                    (!in[k].keyed || strcmp(in[k].key, in[0].key) == 0);
        if (!same) {
            return foreign(paths[0], paths[k], &in[0], &in[k], diag);
        }
    }
    for (int k = 0; in[0].keyed && k < count; k++) {
        for (int j = 0; j < k; j++) {
            bool one_sequence = in[j].seed[0] && strcmp(in[j].seed, in[k].seed) == 0;
            if (one_sequence && in[j].first < in[k].end && in[k].first < in[j].end) {
                SrcLoc at = srcloc_file(paths[k]);
                return diag_input(diag, &at, "overlapping ranges: it holds [%.17g, %.17g) and "
                                  "'%s' [%.17g, %.17g) of the same sequence (seed %s), so "
                                  "those samples would count twice", in[k].first, in[k].end,
                                  paths[j], in[j].first, in[j].end, in[k].seed);
            }
        }
    }
    return true;
}

/* What the merged file says of its inputs beyond the weight: the shared key and description,
 * and the range when they make one contiguous range of one seed. */
static void add_shared(RenderMeta *meta, const char *const *paths, const MergeInput *in,
                       int count)
{
    if (!in[0].keyed) {
        return;
    }
    add(meta, "tristim.key", "%s", in[0].key);
    for (size_t i = 0; i < ARRAY_LEN(DESCRIPTIVE); i++) {
        char value[RENDER_META_VALUE_LEN];
        if (read_attribute(paths[0], DESCRIPTIVE[i], value, sizeof(value))) {
            add(meta, DESCRIPTIVE[i], "%s", value);
        }
    }
    double lo = in[0].first;
    double hi = in[0].end;
    double covered = 0.0;
    for (int k = 0; k < count; k++) {
        if (!in[k].seed[0] || strcmp(in[k].seed, in[0].seed) != 0) {
            return;
        }
        lo = in[k].first < lo ? in[k].first : lo;
        hi = in[k].end > hi ? in[k].end : hi;
        covered += in[k].end - in[k].first;
    }
    if (covered == hi - lo) {   /* disjoint (checked) and gap-free */
        add(meta, "tristim.seed", "%s", in[0].seed);
        add(meta, "tristim.first", "%.17g", lo);
    }
}

bool render_meta_merge_files(const char *out_path, const char *const *paths, int count,
                             double *total_weight, Diag *diag)
{
    Image *images = calloc((size_t)count, sizeof(Image));
    double *weights = calloc((size_t)count, sizeof(double));
    MergeInput *inputs = calloc((size_t)count, sizeof(MergeInput));
    Image merged = {0, 0, NULL};
    double total = 0.0;
    bool ok = images && weights && inputs;
    if (!ok) {
        diag_runtime(diag, NULL, "out of memory");
    }
    ok = ok && atomic_check_writable(out_path, diag);
    for (int k = 0; ok && k < count; k++) {
        ok = exr_read(paths[k], &images[k], diag) &&
             render_meta_read_weight(paths[k], &weights[k], diag) &&
             (k == 0 || cmp_check_sizes(&images[k], &images[0], paths[k], paths[0], diag));
        total += ok ? weights[k] : 0.0;
        if (ok) {
            read_input(paths[k], weights[k], &inputs[k]);
        }
    }
    ok = ok && check_inputs(paths, inputs, count, diag);
    bool passes = true;
    for (int k = 0; ok && k < count; k++) {
        passes = passes && render_meta_counts_passes(paths[k]);
    }
    RenderMeta meta;
    render_meta_init_merged(&meta, total, ok && passes, count);
    if (ok) {
        add_shared(&meta, paths, inputs, count);
    }
    ok = ok && cmp_merge(images, weights, count, &merged, diag) &&
         exr_write(out_path, &merged, &meta.meta, diag);
    for (int k = 0; images && k < count; k++) {
        image_free(&images[k]);
    }
    free(images);
    free(weights);
    free(inputs);
    image_free(&merged);
    *total_weight = total;
    return ok;
}

/* ---- compare's checks ------------------------------------------------------------------------ */

/* What compare's checks read of one image. */
typedef struct CompareSide {
    const char *path;
    bool counted;                /* has a valid weight */
    bool passes;                 /* the weight counts passes (render_meta_counts_passes) */
    double count;
    char mode[RENDER_META_VALUE_LEN];   /* the mode rendered: wavelengths_chosen for auto */
    MergeInput range;            /* key, seed and [first, end) */
} CompareSide;

/* Attributes that change the image a render converges to, beyond what compare checks itself
 * (the size): two renders that differ in one estimate different images. The scene is compared
 * by file name, as the same file is often named by different paths. */
static const char *const CONVERGES_TO[] = {
    "tristim.scene", "tristim.range_nm", "tristim.max_depth",
};

static void read_side(const char *path, CompareSide *side)
{
    memset(side, 0, sizeof(*side));
    side->path = path;
    Diag ignored;
    diag_init(&ignored);
    side->counted = render_meta_read_weight(path, &side->count, &ignored);
    side->passes = render_meta_counts_passes(path);
    if (!exr_read_string_attribute(path, "tristim.wavelengths_chosen", side->mode,
                                   sizeof(side->mode)) &&
        !exr_read_string_attribute(path, "tristim.wavelengths", side->mode, sizeof(side->mode))) {
        side->mode[0] = '\0';
    }
    read_input(path, side->counted ? side->count : 0.0, &side->range);
}

static const char *base_name(const char *path)
{
    const char *slash = strrchr(path, '/');
    return slash ? slash + 1 : path;
}

/* Renders whose keys differ in a setting that changes the converged image. */
static void check_converges_to(const CompareSide *image, const CompareSide *reference,
                               Diag *diag)
{
    if (image->range.keyed && reference->range.keyed &&
        strcmp(image->range.key, reference->range.key) == 0) {
        return;   /* one scene file's contents and one set of options */
    }
    char list[DIAG_MSG_LEN / 2] = "";
    size_t used = 0;
    for (size_t i = 0; i < ARRAY_LEN(CONVERGES_TO); i++) {
        char va[RENDER_META_VALUE_LEN];
        char vb[RENDER_META_VALUE_LEN];
        if (!exr_read_string_attribute(image->path, CONVERGES_TO[i], va, sizeof(va)) ||
            !exr_read_string_attribute(reference->path, CONVERGES_TO[i], vb, sizeof(vb))) {
            continue;
        }
        bool scene = i == 0;
        const char *a = scene ? base_name(va) : va;
        const char *b = scene ? base_name(vb) : vb;
        if (strcmp(a, b) != 0) {
            str_appendf(list, sizeof(list), &used, "%s%s %s against %s", used ? ", " : "",
                        CONVERGES_TO[i], a, b);
        }
    }
    if (used > 0) {
        SrcLoc at = srcloc_file(image->path);
        diag_warn(diag, &at, "rendered with other settings than the reference '%s', which "
                  "change the image a render converges to, so the RMSE measures that "
                  "difference besides the noise: %s", reference->path, list);
    }
}

/* A reference in rgb or xyz converges to another image than a render in another mode. */
static void check_reference_mode(const CompareSide *image, const CompareSide *reference,
                                 Diag *diag)
{
    bool three = strcmp(reference->mode, "rgb") == 0 || strcmp(reference->mode, "xyz") == 0;
    if (three && image->mode[0] && strcmp(image->mode, reference->mode) != 0) {
        SrcLoc at = srcloc_file(reference->path);
        diag_warn(diag, &at, "the reference is rendered in %s, which converts spectra to "
                  "three channels before rendering and converges to another image than %s "
                  "does ('%s'): the RMSE includes %s's bias", reference->mode, image->mode,
                  image->path, reference->mode);
    }
}

/* A reference with fewer samples than the image: mostly its own noise is measured. */
static void check_reference_count(const CompareSide *image, const CompareSide *reference,
                                  Diag *diag)
{
    if (image->counted && reference->counted && image->passes == reference->passes &&
        reference->count < image->count) {
        const char *unit = image->passes ? "passes" : "spp";
        SrcLoc at = srcloc_file(reference->path);
        diag_warn(diag, &at, "the reference has fewer %s (%.17g) than the image '%s' "
                  "(%.17g), so the RMSE is mostly the reference's own noise: are the two "
                  "the right way round (compare IMAGE REFERENCE)?", unit, reference->count,
                  image->path, image->count);
    }
}

/* Samples of one sequence in both, in ranges that differ: with k of the image's n samples
 * among the reference's N,
 * the covariance of the two means is k / (n N) of one sample's variance, so the expected
 * squared difference is 1 - 2k / (n + N) times that of independent renders. Named when the
 * RMSE is 1% or more low. */
static void check_shared_samples(const CompareSide *image, const CompareSide *reference,
                                 Diag *diag)
{
    const MergeInput *a = &image->range;
    const MergeInput *b = &reference->range;
    if (!image->counted || !reference->counted || !a->keyed || !b->keyed ||
        strcmp(a->key, b->key) != 0 || !a->seed[0] || strcmp(a->seed, b->seed) != 0) {
        return;
    }
    if (a->first == b->first && a->end == b->end) {
        return;   /* one render twice (another build, a rerun): a check of reproducibility */
    }
    double lo = a->first > b->first ? a->first : b->first;
    double hi = a->end < b->end ? a->end : b->end;
    double shared = hi - lo;
    if (!(shared > 0.0)) {
        return;
    }
    double scale = 1.0 - 2.0 * shared / (image->count + reference->count);
    double low = 1.0 - sqrt(scale > 0.0 ? scale : 0.0);
    if (low < 0.01) {
        return;
    }
    const char *unit = image->passes ? "passes" : "samples";
    SrcLoc at = srcloc_file(image->path);
    diag_warn(diag, &at, "shares %.17g %s with the reference '%s' (the same options and seed "
              "%s; its %s [%.17g, %.17g), the reference's [%.17g, %.17g)), so the RMSE is about "
              "%.0f%% lower than against an independent reference; render the reference with "
              "another --seed or a disjoint %s range", shared, unit, reference->path, a->seed,
              unit, a->first, a->end, b->first, b->end, 100.0 * low,
              image->passes ? "--first-pass" : "--first-sample");
}

/* The options the two renders' attributes show differently, beyond those that change the
 * converged image (check_converges_to names those): expected of a reference, but named so that
 * a user sees what was compared with what. An attribute only one file has counts as
 * different ("none" for the other), unless older files lack it (NEWER). */
static const char *const OPTIONS_SHOWN[] = {
    "tristim.integrator", "tristim.wavelengths", "tristim.wavelengths_chosen",
    "tristim.sequence", "tristim.spp", "tristim.passes", "tristim.photons",
    "tristim.radius_schedule", "tristim.initial_radius", "tristim.alpha",
    "tristim.radius_adapt", "tristim.seed", "tristim.first",
};

static void check_other_options(const CompareSide *image, const CompareSide *reference,
                                Diag *diag)
{
    char list[DIAG_MSG_LEN / 2] = "";
    size_t used = 0;
    for (size_t i = 0; i < ARRAY_LEN(OPTIONS_SHOWN); i++) {
        char va[RENDER_META_VALUE_LEN];
        char vb[RENDER_META_VALUE_LEN];
        bool has_a = read_attribute(image->path, OPTIONS_SHOWN[i], va, sizeof(va));
        bool has_b = read_attribute(reference->path, OPTIONS_SHOWN[i], vb, sizeof(vb));
        if (!attribute_differs(OPTIONS_SHOWN[i], has_a, va, has_b, vb)) {
            continue;
        }
        str_appendf(list, sizeof(list), &used, "%s%s %s against %s", used ? ", " : "",
                    OPTIONS_SHOWN[i], has_a ? va : "none", has_b ? vb : "none");
    }
    if (used > 0) {
        SrcLoc at = srcloc_file(image->path);
        diag_warn(diag, &at, "rendered with other options than the reference '%s': %s",
                  reference->path, list);
    }
}

void render_meta_check_comparison(const char *image_path, const char *reference_path,
                                  Diag *diag)
{
    char version[RENDER_META_VALUE_LEN];
    if (!exr_read_string_attribute(image_path, "tristim.version", version, sizeof(version)) ||
        !exr_read_string_attribute(reference_path, "tristim.version", version,
                                   sizeof(version))) {
        return;
    }
    CompareSide image;
    CompareSide reference;
    read_side(image_path, &image);
    read_side(reference_path, &reference);
    check_converges_to(&image, &reference, diag);
    check_reference_mode(&image, &reference, diag);
    check_reference_count(&image, &reference, diag);
    check_shared_samples(&image, &reference, diag);
    check_other_options(&image, &reference, diag);
}
