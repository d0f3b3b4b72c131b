#include "render_meta.h"

#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "atomicfile.h"
#include "compare.h"
#include "diag.h"
#include "numparse.h"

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

static void add_option(RenderMeta *meta, const char *key, const RenderOptions *options,
                       OptionId id)
{
    char value[RENDER_META_VALUE_LEN];
    options_format_value(options, id, value, sizeof(value));
    add(meta, key, "%s", value);
}

void render_meta_init(RenderMeta *meta, const char *scene_path, const RenderOptions *options,
                      const RenderStats *stats)
{
    memset(meta, 0, sizeof(*meta));
    add(meta, "tristim.version", "%s", TRISTIM_VERSION);
    add(meta, "tristim.scene", "%s", scene_path ? scene_path : "");
    add_option(meta, "tristim.integrator", options, OPT_INTEGRATOR);
    add_option(meta, "tristim.wavelengths", options, OPT_WAVELENGTHS);
    add_option(meta, "tristim.sequence", options, OPT_WAVELENGTH_SEQUENCE);
    add_option(meta, "tristim.range_nm", options, OPT_RANGE);
    if (options->integrator == INTEGRATOR_PPM) {
        /* Passes weigh a merge like samples do (exactly so with the global radius schedule). */
        add(meta, "tristim.passes", "%d", stats->passes);
        add_option(meta, "tristim.photons", options, OPT_PHOTONS);
        add_option(meta, "tristim.radius", options, OPT_RADIUS_SCHEDULE);
    } else {
        add(meta, "tristim.spp", "%d", stats->passes);
    }
    add_option(meta, "tristim.seed", options, OPT_SEED);
    add_option(meta, "tristim.max_depth", options, OPT_MAX_DEPTH);
    add(meta, "tristim.seconds", "%.3f", stats->seconds);
}

void render_meta_init_merged(RenderMeta *meta, double weight, int count)
{
    memset(meta, 0, sizeof(*meta));
    add(meta, "tristim.version", "%s", TRISTIM_VERSION);
    add(meta, "tristim.spp", "%.17g", weight);
    add(meta, "tristim.merged", "%d", count);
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

bool render_meta_merge_files(const char *out_path, const char *const *paths, int count,
                             double *total_weight, Diag *diag)
{
    Image *images = calloc((size_t)count, sizeof(Image));
    double *weights = calloc((size_t)count, sizeof(double));
    Image merged = {0, 0, NULL};
    double total = 0.0;
    bool ok = images && weights;
    if (!ok) {
        diag_runtime(diag, NULL, "out of memory");
    }
    ok = ok && atomic_check_writable(out_path, diag);
    for (int k = 0; ok && k < count; k++) {
        ok = exr_read(paths[k], &images[k], diag) &&
             render_meta_read_weight(paths[k], &weights[k], diag) &&
             (k == 0 || cmp_check_sizes(&images[k], &images[0], paths[k], paths[0], diag));
        total += ok ? weights[k] : 0.0;
    }
    RenderMeta meta;
    render_meta_init_merged(&meta, total, count);
    ok = ok && cmp_merge(images, weights, count, &merged, diag) &&
         exr_write(out_path, &merged, &meta.meta, diag);
    for (int k = 0; images && k < count; k++) {
        image_free(&images[k]);
    }
    free(images);
    free(weights);
    image_free(&merged);
    *total_weight = total;
    return ok;
}
