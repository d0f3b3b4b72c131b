#include "compare.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "diag.h"
#include "image.h"
#include "scene.h"

bool cmp_check_sizes(const Image *image, const Image *reference, const char *image_name,
                     const char *reference_name, Diag *diag)
{
    if (image->width != reference->width || image->height != reference->height) {
        return diag_input(diag, NULL, "'%s' is %dx%d but the reference '%s' is %dx%d",
                          image_name, image->width, image->height, reference_name,
                          reference->width, reference->height);
    }
    return true;
}

bool cmp_check_rect(const CmpRect *rect, int width, int height, Diag *diag)
{
    if (rect->x0 < 0 || rect->y0 < 0 || rect->x1 > width || rect->y1 > height ||
        rect->x0 >= rect->x1 || rect->y0 >= rect->y1) {
        return diag_input(diag, NULL,
                          "region '%s' [%d, %d, %d, %d] is empty or outside the %dx%d image",
                          rect->name, rect->x0, rect->y0, rect->x1, rect->y1, width, height);
    }
    return true;
}

CmpRect cmp_full_rect(int width, int height)
{
    CmpRect r;
    memset(&r, 0, sizeof(r));
    snprintf(r.name, sizeof(r.name), "all");
    r.x1 = width;
    r.y1 = height;
    return r;
}

double cmp_pixel_error(const Image *image, const Image *reference, size_t i)
{
    double sum = 0.0;
    for (int c = 0; c < 3; c++) {
        double d = (double)image->xyz[3 * i + (size_t)c] - (double)reference->xyz[3 * i + (size_t)c];
        sum += d * d;
    }
    return sqrt(sum / 3.0);
}

void cmp_stats(const Image *image, const Image *reference, const CmpRect *rect, CmpStats *stats)
{
    memset(stats, 0, sizeof(*stats));
    double squared = 0.0;
    for (int y = rect->y0; y < rect->y1; y++) {
        for (int x = rect->x0; x < rect->x1; x++) {
            size_t i = (size_t)y * (size_t)image->width + (size_t)x;
            for (int c = 0; c < 3; c++) {
                double v = (double)image->xyz[3 * i + (size_t)c];
                double r = (double)reference->xyz[3 * i + (size_t)c];
                squared += (v - r) * (v - r);
                stats->mean[c] += v;
                stats->mean_ref[c] += r;
            }
        }
    }
    long n = (long)(rect->x1 - rect->x0) * (long)(rect->y1 - rect->y0);
    stats->pixels = n;
    stats->rmse = sqrt(squared / (3.0 * (double)n));
    for (int c = 0; c < 3; c++) {
        stats->mean[c] /= (double)n;
        stats->mean_ref[c] /= (double)n;
        double diff = fabs(stats->mean[c] - stats->mean_ref[c]);
        double ref = fabs(stats->mean_ref[c]);
        stats->rel_error[c] = ref > 0.0 ? diff / ref : (diff > 0.0 ? (double)INFINITY : 0.0);
    }
}

bool cmp_parse_rect(const char *text, CmpRect *rect, char *why, size_t why_len)
{
    memset(rect, 0, sizeof(*rect));
    const char *eq = strchr(text, '=');
    if (!eq || eq == text || (size_t)(eq - text) >= sizeof(rect->name)) {
        snprintf(why, why_len, "expected NAME=x0,y0,x1,y1 (a name of 1 to %d characters), got '%s'",
                 CMP_NAME_LEN - 1, text);
        return false;
    }
    snprintf(rect->name, sizeof(rect->name), "%.*s", (int)(eq - text), text);
    for (const char *p = rect->name; *p; p++) {
        if (*p == ',' || *p == ' ' || *p == '"') {
            snprintf(why, why_len, "region name '%s' must not contain ',', ' ' or '\"'",
                     rect->name);
            return false;
        }
    }
    long v[4];
    const char *p = eq + 1;
    for (int i = 0; i < 4; i++) {
        char *end = NULL;
        errno = 0;
        v[i] = strtol(p, &end, 10);
        bool sep_ok = i < 3 ? *end == ',' : *end == '\0';
        if (end == p || !sep_ok || errno == ERANGE || v[i] < 0 || v[i] > 1000000) {
            snprintf(why, why_len, "expected NAME=x0,y0,x1,y1 with whole pixel coordinates, got "
                     "'%s'", text);
            return false;
        }
        p = end + 1;
    }
    rect->x0 = (int)v[0];
    rect->y0 = (int)v[1];
    rect->x1 = (int)v[2];
    rect->y1 = (int)v[3];
    return true;
}

CmpRect cmp_scale_rect(const CmpRect *rect, int from_w, int from_h, int to_w, int to_h)
{
    CmpRect r = *rect;
    if (from_w == to_w && from_h == to_h) {
        return r;
    }
    double sx = (double)to_w / from_w;
    double sy = (double)to_h / from_h;
    r.x0 = (int)floor(rect->x0 * sx + 0.5);
    r.y0 = (int)floor(rect->y0 * sy + 0.5);
    r.x1 = imax((int)floor(rect->x1 * sx + 0.5), r.x0 + 1);
    r.y1 = imax((int)floor(rect->y1 * sy + 0.5), r.y0 + 1);
    return r;
}

bool cmp_merge(const Image *images, const double *weights, int count, Image *out, Diag *diag)
{
    ASSERT(count >= 1);
    double total = 0.0;
    for (int k = 0; k < count; k++) {
        if (!(weights[k] >= 0.0) || !isfinite(weights[k])) {
            return diag_input(diag, NULL, "image %d has an invalid sample count %g", k + 1,
                              weights[k]);
        }
        total += weights[k];
    }
    if (!(total > 0.0)) {
        return diag_input(diag, NULL, "the images to merge hold no samples");
    }
    if (!image_init(out, images[0].width, images[0].height, diag)) {
        return false;
    }
    size_t n = 3 * (size_t)images[0].width * (size_t)images[0].height;
    for (size_t i = 0; i < n; i++) {
        double sum = 0.0;
        for (int k = 0; k < count; k++) {
            sum += weights[k] * (double)images[k].xyz[i];
        }
        out->xyz[i] = (float)(sum / total);
    }
    return true;
}

int cmp_scene_regions(const Scene *scene, int width, int height, CmpRect *out, int cap)
{
    int count = 0;
    for (int r = 0; r < scene->region_count && count < cap; r++) {
        const Region *region = &scene->regions[r];
        CmpRect rect;
        memset(&rect, 0, sizeof(rect));
        snprintf(rect.name, sizeof(rect.name), "%s", region->name);
        rect.x0 = region->x0;
        rect.y0 = region->y0;
        rect.x1 = region->x1;
        rect.y1 = region->y1;
        out[count++] = cmp_scale_rect(&rect, scene->render.values.width,
                                      scene->render.values.height, width, height);
    }
    return count;
}

/* A JSON string literal of `text` (names and paths; control characters escaped). */
static void write_json_string(FILE *out, const char *text)
{
    fputc('"', out);
    for (const unsigned char *p = (const unsigned char *)text; *p; p++) {
        if (*p == '"' || *p == '\\') {
            fprintf(out, "\\%c", *p);
        } else if (*p < 0x20) {
            fprintf(out, "\\u%04x", *p);
        } else {
            fputc(*p, out);
        }
    }
    fputc('"', out);
}

/* JSON has no infinity: print null for a relative error against a zero mean. */
static void write_json_number(FILE *out, double v)
{
    if (isfinite(v)) {
        fprintf(out, "%.9g", v);
    } else {
        fprintf(out, "null");
    }
}

/* A float's bits as an integer that orders like the floats (negative ones mirrored below 0). */
static int64_t ordered_bits(float v)
{
    uint32_t bits;
    memcpy(&bits, &v, sizeof(bits));
    return (bits & 0x80000000u) ? -(int64_t)(bits & 0x7FFFFFFFu) : (int64_t)bits;
}

uint64_t cmp_max_ulps(const Image *image, const Image *reference)
{
    ASSERT(image->width == reference->width && image->height == reference->height);
    uint64_t worst = 0;
    size_t n = 3 * (size_t)image->width * (size_t)image->height;
    for (size_t i = 0; i < n; i++) {
        int64_t d = ordered_bits(image->xyz[i]) - ordered_bits(reference->xyz[i]);
        uint64_t ulps = (uint64_t)(d < 0 ? -d : d);
        worst = ulps > worst ? ulps : worst;
    }
    return worst;
}

void cmp_write_json(FILE *out, const char *image_name, const char *reference_name,
                    const Image *image, const Image *reference, const CmpRect *rects, int count,
                    const CmpWavelengths *wavelengths)
{
    fprintf(out, "{\"image\": ");
    write_json_string(out, image_name);
    fprintf(out, ", \"reference\": ");
    write_json_string(out, reference_name);
    fprintf(out, ", \"width\": %d, \"height\": %d, \"max_ulps\": %llu, \"regions\": [",
            image->width, image->height, (unsigned long long)cmp_max_ulps(image, reference));
    for (int r = 0; r < count; r++) {
        CmpStats st;
        cmp_stats(image, reference, &rects[r], &st);
        fprintf(out, "%s{\"name\": ", r ? ", " : "");
        write_json_string(out, rects[r].name);
        fprintf(out, ", \"rect\": [%d, %d, %d, %d], \"pixels\": %ld, \"rmse\": ", rects[r].x0,
               rects[r].y0, rects[r].x1, rects[r].y1, st.pixels);
        write_json_number(out, st.rmse);
        const char *keys[3] = {"mean", "reference_mean", "relative_error"};
        const double *values[3] = {st.mean, st.mean_ref, st.rel_error};
        for (int k = 0; k < 3; k++) {
            fprintf(out, ", \"%s\": [", keys[k]);
            for (int c = 0; c < 3; c++) {
                fprintf(out, "%s", c ? ", " : "");
                write_json_number(out, values[k][c]);
            }
            fprintf(out, "]");
        }
        fprintf(out, "}");
    }
    fprintf(out, "]");
    if (wavelengths && wavelengths->count > 0) {
        fprintf(out, ", \"wavelengths\": {\"chosen\": ");
        write_json_string(out, wavelengths->chosen);
        fprintf(out, ", \"candidates\": [");
        for (int i = 0; i < wavelengths->count; i++) {
            fprintf(out, "%s{\"mode\": ", i ? ", " : "");
            write_json_string(out, wavelengths->modes[i]);
            fprintf(out, ", \"efficiency\": ");
            write_json_number(out, wavelengths->efficiency[i]);
            fprintf(out, "}");
        }
        fprintf(out, "]}");
    }
    fprintf(out, "}\n");
}

void cmp_write_table(FILE *out, const char *image_name, const char *reference_name,
                     const Image *image, const Image *reference, const CmpRect *rects, int count)
{
    fprintf(out, "image      %s (%dx%d)\nreference  %s\n", image_name, image->width, image->height,
           reference_name);
    fprintf(out, "%-14s %9s %12s %11s %11s %11s %11s %11s %11s %9s %9s %9s\n", "region", "pixels",
           "rmse", "X", "Y", "Z", "ref X", "ref Y", "ref Z", "rel.err X", "rel.err Y",
           "rel.err Z");
    for (int r = 0; r < count; r++) {
        CmpStats st;
        cmp_stats(image, reference, &rects[r], &st);
        fprintf(out, "%-14s %9ld %12.6g %11.5g %11.5g %11.5g %11.5g %11.5g %11.5g %9.3g %9.3g "
               "%9.3g\n", rects[r].name, st.pixels, st.rmse, st.mean[0], st.mean[1],
               st.mean[2], st.mean_ref[0], st.mean_ref[1], st.mean_ref[2], st.rel_error[0],
               st.rel_error[1], st.rel_error[2]);
    }
    fprintf(out, "largest difference %llu ulp (over every pixel and channel)\n",
            (unsigned long long)cmp_max_ulps(image, reference));
}
