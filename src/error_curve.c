#include "error_curve.h"

#include <errno.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "atomicfile.h"
#include "compare.h"
#include "diag.h"
#include "image.h"
#include "render_state.h"
#include "scene.h"

#define ERROR_CURVE_MAX_REGIONS 64

struct ErrorCurve {
    char path[4096];
    Image reference;
    CmpRect regions[ERROR_CURVE_MAX_REGIONS];
    int region_count;
    char *text;                /* header and rows so far */
    size_t length, capacity;
    Diag diag;                 /* the first write failure */
};

static bool append(ErrorCurve *curve, const char *fmt, ...) __attribute__((format(printf, 2, 3)));

static bool append(ErrorCurve *curve, const char *fmt, ...)
{
    char line[4096];
    va_list ap;
    va_start(ap, fmt);
    int len = vsnprintf(line, sizeof(line), fmt, ap);
    va_end(ap);
    if (len < 0 || (size_t)len >= sizeof(line)) {
        return diag_runtime(&curve->diag, NULL, "%s: curve row too long", curve->path);
    }
    if (curve->length + (size_t)len + 1 > curve->capacity) {
        size_t capacity = curve->capacity ? 2 * curve->capacity : 4096;
        while (capacity < curve->length + (size_t)len + 1) {
            capacity *= 2;
        }
        char *grown = realloc(curve->text, capacity);
        if (!grown) {
            return diag_runtime(&curve->diag, NULL, "out of memory (curve)");
        }
        curve->text = grown;
        curve->capacity = capacity;
    }
    memcpy(curve->text + curve->length, line, (size_t)len + 1);
    curve->length += (size_t)len;
    return true;
}

static bool flush(ErrorCurve *curve)
{
    AtomicFile file;
    if (!atomic_begin(&file, curve->path, &curve->diag)) {
        return false;
    }
    FILE *f = fopen(file.temp_path, "w");
    bool ok = f && fwrite(curve->text, 1, curve->length, f) == curve->length;
    ok = (f && fclose(f) == 0) && ok;
    if (!ok) {
        atomic_abort(&file);
        return diag_runtime(&curve->diag, NULL, "cannot write '%s': %s", curve->path,
                            strerror(errno));
    }
    return atomic_commit(&file, &curve->diag);
}

ErrorCurve *error_curve_create(const char *path, const char *reference_path, const Scene *scene,
                               int width, int height, Diag *diag)
{
    ErrorCurve *curve = calloc(1, sizeof(*curve));
    if (!curve) {
        diag_runtime(diag, NULL, "out of memory");
        return NULL;
    }
    diag_init(&curve->diag);
    snprintf(curve->path, sizeof(curve->path), "%s", path);
    if (!atomic_check_writable(path, diag) || !exr_read(reference_path, &curve->reference, diag)) {
        error_curve_destroy(curve);
        return NULL;
    }
    if (curve->reference.width != width || curve->reference.height != height) {
        diag_input(diag, NULL, "the reference '%s' is %dx%d but the render is %dx%d",
                   reference_path, curve->reference.width, curve->reference.height, width,
                   height);
        error_curve_destroy(curve);
        return NULL;
    }
    curve->region_count = cmp_scene_regions(scene, width, height, curve->regions,
                                            ERROR_CURVE_MAX_REGIONS);
    bool ok = append(curve, "seconds,samples,rmse");
    for (int r = 0; ok && r < curve->region_count; r++) {
        ok = append(curve, ",rmse_%s", curve->regions[r].name);
    }
    if (!ok || !append(curve, "\n")) {
        *diag = curve->diag;
        error_curve_destroy(curve);
        return NULL;
    }
    return curve;
}

void error_curve_destroy(ErrorCurve *curve)
{
    if (!curve) {
        return;
    }
    image_free(&curve->reference);
    free(curve->text);
    free(curve);
}

void error_curve_hooks(ErrorCurve *curve, double every_s, RenderHooks *hooks)
{
    hooks->estimate = error_curve_on_estimate;
    hooks->estimate_save = error_curve_save_state;
    hooks->estimate_load = error_curve_load_state;
    hooks->estimate_user = curve;
    hooks->estimate_every_s = every_s;
}

void error_curve_on_estimate(const RenderEstimate *estimate, void *user)
{
    ErrorCurve *curve = user;
    if (diag_has_error(&curve->diag)) {
        return;
    }
    CmpRect all = cmp_full_rect(curve->reference.width, curve->reference.height);
    CmpStats st;
    cmp_stats(estimate->image, &curve->reference, &all, &st);
    bool ok = append(curve, "%.6f,%d,%.9g", estimate->seconds, estimate->passes, st.rmse);
    for (int r = 0; ok && r < curve->region_count; r++) {
        cmp_stats(estimate->image, &curve->reference, &curve->regions[r], &st);
        ok = append(curve, ",%.9g", st.rmse);
    }
    if (ok && append(curve, "\n")) {
        flush(curve);
    }
}

#define CURVE_TAG "curve.rows"

void error_curve_save_state(RenderState *state, void *user)
{
    const ErrorCurve *curve = user;
    render_state_put(state, CURVE_TAG, curve->text, curve->length);
}

bool error_curve_load_state(const RenderState *state, void *user, Diag *diag)
{
    ErrorCurve *curve = user;
    size_t bytes = 0;
    const char *rows = render_state_find(state, CURVE_TAG, &bytes);
    if (!rows) {
        return diag_input(diag, NULL, "the checkpoint has no error curve: it was made without "
                          "--curve, so its render cannot go on with one");
    }
    char *text = malloc(bytes + 1);
    if (!text) {
        return diag_runtime(diag, NULL, "out of memory (curve)");
    }
    memcpy(text, rows, bytes);
    text[bytes] = '\0';
    free(curve->text);
    curve->text = text;
    curve->length = bytes;
    curve->capacity = bytes + 1;
    return true;
}

const Diag *error_curve_failure(const ErrorCurve *curve)
{
    return diag_has_error(&curve->diag) ? &curve->diag : NULL;
}
