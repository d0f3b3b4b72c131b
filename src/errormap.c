/* errormap: the pseudo-colour per-pixel error map with a labelled colour bar (paper fig. 9).
 * The only file that includes cairo, which draws the map, the bar and the text; the pixels are
 * then written through image_png.c so the file is atomic like every other output. */
#include "compare.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <cairo.h>

#include "diag.h"
#include "image.h"

/* Target size of the map's shorter side, and the largest canvas side, in pixels. */
#define EMAP_MIN_SIDE 240
#define EMAP_MAX_SIDE 4096
#define EMAP_PANEL 120

/* The classic "jet" ramp: dark blue, blue, cyan, yellow, red, dark red. */
static void jet(double t, double rgb[3])
{
    static const double stops[6][4] = {
        {0.0, 0.0, 0.0, 0.56},  {0.125, 0.0, 0.0, 1.0}, {0.375, 0.0, 1.0, 1.0},
        {0.625, 1.0, 1.0, 0.0}, {0.875, 1.0, 0.0, 0.0}, {1.0, 0.5, 0.0, 0.0},
    };
    t = fmin(fmax(t, 0.0), 1.0);
    int i = 0;
    while (i < 4 && t > stops[i + 1][0]) {
        i++;
    }
    double f = (t - stops[i][0]) / (stops[i + 1][0] - stops[i][0]);
    for (int c = 0; c < 3; c++) {
        rgb[c] = stops[i][c + 1] + (stops[i + 1][c + 1] - stops[i][c + 1]) * f;
    }
}

static uint32_t pack(const double rgb[3])
{
    uint32_t r = (uint32_t)(rgb[0] * 255.0 + 0.5);
    uint32_t g = (uint32_t)(rgb[1] * 255.0 + 0.5);
    uint32_t b = (uint32_t)(rgb[2] * 255.0 + 0.5);
    return 0xFF000000u | (r << 16) | (g << 8) | b;
}

static void label(cairo_t *cr, double x, double y, const char *text)
{
    cairo_move_to(cr, x, y);
    cairo_show_text(cr, text);
}

bool emap_write(const char *path, const Image *image, const Image *reference, double max_error,
                Diag *diag)
{
    size_t count = (size_t)image->width * (size_t)image->height;
    if (!(max_error > 0.0)) {
        max_error = 0.0;
        for (size_t i = 0; i < count; i++) {
            double e = cmp_pixel_error(image, reference, i);
            if (isfinite(e)) {
                max_error = fmax(max_error, e);
            }
        }
        if (!(max_error > 0.0)) {
            max_error = 1.0;   /* identical images: any range shows zero */
        }
    }
    int shorter = imin(image->width, image->height);
    int longer = imax(image->width, image->height);
    int zoom = imax(1, (EMAP_MIN_SIDE + shorter - 1) / shorter);
    while (zoom > 1 && longer * zoom > EMAP_MAX_SIDE) {
        zoom--;
    }
    int map_w = image->width * zoom;
    int map_h = image->height * zoom;
    int canvas_w = map_w + EMAP_PANEL;
    int canvas_h = imax(map_h, 200);
    cairo_surface_t *surface = cairo_image_surface_create(CAIRO_FORMAT_RGB24, canvas_w, canvas_h);
    if (cairo_surface_status(surface) != CAIRO_STATUS_SUCCESS) {
        diag_runtime(diag, NULL, "cannot draw the error map: %s",
                     cairo_status_to_string(cairo_surface_status(surface)));
        cairo_surface_destroy(surface);
        return false;
    }
    cairo_t *cr = cairo_create(surface);
    cairo_set_source_rgb(cr, 1.0, 1.0, 1.0);
    cairo_paint(cr);
    cairo_surface_flush(surface);

    /* The map, pixel by pixel, enlarged `zoom` times. */
    unsigned char *data = cairo_image_surface_get_data(surface);
    int stride = cairo_image_surface_get_stride(surface);
    for (int y = 0; y < map_h; y++) {
        uint32_t *row = (uint32_t *)(void *)(data + (size_t)y * (size_t)stride);
        for (int x = 0; x < map_w; x++) {
            size_t i = (size_t)(y / zoom) * (size_t)image->width + (size_t)(x / zoom);
            double e = cmp_pixel_error(image, reference, i);
            double rgb[3] = {1.0, 0.0, 1.0};   /* magenta marks a non-finite pixel */
            if (isfinite(e)) {
                jet(e / max_error, rgb);
            }
            row[x] = pack(rgb);
        }
    }
    /* The colour bar, 0 at the bottom, max_error at the top. */
    int bar_x = map_w + 16;
    int bar_top = 24;
    int bar_h = canvas_h - 48;
    for (int y = 0; y < bar_h; y++) {
        double rgb[3];
        jet(1.0 - (double)y / (bar_h - 1), rgb);
        uint32_t *row = (uint32_t *)(void *)(data + (size_t)(bar_top + y) * (size_t)stride);
        for (int x = bar_x; x < bar_x + 20; x++) {
            row[x] = pack(rgb);
        }
    }
    cairo_surface_mark_dirty(surface);

    cairo_set_source_rgb(cr, 0.0, 0.0, 0.0);
    cairo_set_line_width(cr, 1.0);
    cairo_rectangle(cr, bar_x - 0.5, bar_top - 0.5, 21.0, bar_h + 1.0);
    cairo_stroke(cr);
    cairo_select_font_face(cr, "DejaVu Sans", CAIRO_FONT_SLANT_NORMAL, CAIRO_FONT_WEIGHT_NORMAL);
    cairo_set_font_size(cr, 11.0);
    for (int k = 0; k <= 4; k++) {
        double v = max_error * k / 4.0;
        double y = bar_top + bar_h - (double)bar_h * k / 4.0;
        char text[32];
        snprintf(text, sizeof(text), "%.3g", v);
        cairo_move_to(cr, bar_x + 20, y);
        cairo_line_to(cr, bar_x + 25, y);
        cairo_stroke(cr);
        label(cr, bar_x + 28, y + 4.0, text);
    }
    label(cr, map_w + 8, 14.0, "pixel RMSE (eq. 12)");
    cairo_destroy(cr);
    cairo_surface_flush(surface);

    bool ok = cairo_surface_status(surface) == CAIRO_STATUS_SUCCESS;
    unsigned char *rgb8 = ok ? malloc((size_t)canvas_w * (size_t)canvas_h * 3) : NULL;
    if (!rgb8) {
        cairo_surface_destroy(surface);
        return diag_runtime(diag, NULL, "cannot draw the error map (out of memory)");
    }
    for (int y = 0; y < canvas_h; y++) {
        const uint32_t *row = (const uint32_t *)(const void *)(data + (size_t)y * (size_t)stride);
        for (int x = 0; x < canvas_w; x++) {
            unsigned char *o = rgb8 + 3 * ((size_t)y * (size_t)canvas_w + (size_t)x);
            o[0] = (unsigned char)(row[x] >> 16);
            o[1] = (unsigned char)(row[x] >> 8);
            o[2] = (unsigned char)row[x];
        }
    }
    cairo_surface_destroy(surface);
    ok = png_write_rgb8(path, canvas_w, canvas_h, rgb8, diag);
    free(rgb8);
    return ok;
}
