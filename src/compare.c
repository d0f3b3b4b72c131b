#include "compare.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "diag.h"
#include "image.h"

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
