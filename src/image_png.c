#include "image.h"

#include <errno.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <png.h>

#include "atomicfile.h"
#include "color.h"
#include "diag.h"

/* The only libpng includer. libpng reports errors by longjmp: the setjmp lives in encode_png,
 * whose locals are never modified after it, and every libpng object is created and destroyed
 * around that call, so a longjmp can neither clobber state nor leak. */

#define PNG_MESSAGE_LEN 256

/* Reinhard et al. 2002: key value a ("middle grey") and the delta guarding log(0). */
#define TONEMAP_REINHARD_KEY 0.18
#define TONEMAP_REINHARD_DELTA 1e-4

typedef struct PngStatus {
    char message[PNG_MESSAGE_LEN];   /* libpng's (or our) reason for the failure */
} PngStatus;

static void on_png_error(png_structp png, png_const_charp message)
{
    PngStatus *status = png_get_error_ptr(png);
    if (status) {
        snprintf(status->message, sizeof(status->message), "%s", message ? message : "");
    }
    png_longjmp(png, 1);
}

/* Library code never prints; libpng's warnings (none expected when writing) are dropped. */
static void on_png_warning(png_structp png, png_const_charp message)
{
    (void)png;
    (void)message;
}

/* Everything that may longjmp. Preconditions: png, info and file are valid; rgb holds
 * 3 * width * height bytes. */
static bool encode_png(png_structp png, png_infop info, FILE *file, int width, int height,
                       const unsigned char *rgb)
{
    if (setjmp(png_jmpbuf(png))) {
        return false;
    }
    png_init_io(png, file);
    png_set_IHDR(png, info, (png_uint_32)width, (png_uint_32)height, 8, PNG_COLOR_TYPE_RGB,
                 PNG_INTERLACE_NONE, PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
    /* The bytes are sRGB-encoded; say so (sRGB chunk plus the matching gAMA/cHRM). */
    png_set_sRGB_gAMA_and_cHRM(png, info, PNG_sRGB_INTENT_PERCEPTUAL);
    png_write_info(png, info);
    for (int y = 0; y < height; y++) {
        png_write_row(png, rgb + (size_t)y * (size_t)width * 3);
    }
    png_write_end(png, NULL);
    return true;
}

static bool write_png_file(const char *file_path, int width, int height,
                           const unsigned char *rgb, PngStatus *status)
{
    FILE *file = fopen(file_path, "wb");
    if (!file) {
        snprintf(status->message, sizeof(status->message), "cannot create the file: %s",
                 strerror(errno));
        return false;
    }
    png_structp png =
        png_create_write_struct(PNG_LIBPNG_VER_STRING, status, &on_png_error, &on_png_warning);
    png_infop info = png ? png_create_info_struct(png) : NULL;
    bool ok = false;
    if (!png || !info) {
        snprintf(status->message, sizeof(status->message), "out of memory");
    } else {
        ok = encode_png(png, info, file, width, height, rgb);
    }
    png_destroy_write_struct(&png, &info);
    if (fclose(file) != 0 && ok) {
        snprintf(status->message, sizeof(status->message), "%s", strerror(errno));
        ok = false;
    }
    return ok;
}

bool png_write_rgb8(const char *path, int width, int height, const unsigned char *rgb,
                    Diag *diag)
{
    ASSERT(path && rgb && diag);
    SrcLoc loc = srcloc_file(path);
    if (width <= 0 || height <= 0) {
        return diag_runtime(diag, &loc, "cannot write PNG file: invalid image size %d x %d",
                            width, height);
    }
    AtomicFile file;
    if (!atomic_begin(&file, path, diag)) {
        return false;
    }
    PngStatus status;
    status.message[0] = '\0';
    if (!write_png_file(file.temp_path, width, height, rgb, &status)) {
        atomic_abort(&file);
        return diag_runtime(diag, &loc, "cannot write PNG file: %s", status.message);
    }
    return atomic_commit(&file, diag);
}

/* ---- preview -------------------------------------------------------------------------------- */

static bool pixel_is_finite(const float *xyz)
{
    return isfinite(xyz[0]) && isfinite(xyz[1]) && isfinite(xyz[2]);
}

/* IEC 61966-2-1 sRGB transfer function of a linear value in [0, 1], quantised to 8 bits with
 * rounding. Anything not above 0 (negative, out of gamut, NaN) becomes 0; anything >= 1, 255. */
static unsigned char encode_srgb8(double linear)
{
    if (!(linear > 0.0)) {
        return 0;
    }
    if (linear >= 1.0) {
        return 255;
    }
    double v = linear <= 0.0031308 ? 12.92 * linear : 1.055 * pow(linear, 1.0 / 2.4) - 0.055;
    return (unsigned char)(v * 255.0 + 0.5);
}

/* Global photographic operator of Reinhard, Stark, Shirley and Ferwerda, "Photographic Tone
 * Reproduction for Digital Images" (SIGGRAPH 2002), on luminance Lw = Y:
 *     Lw_avg = exp(mean(log(delta + Lw)))            eq. 1, over the finite pixels
 *     L      = a / Lw_avg * Lw                       eq. 2, key a = 0.18 * 2^exposure
 *     Ld     = L (1 + L / Lwhite^2) / (1 + L)        eq. 4, Lwhite = max L over the image
 * and the colour is scaled by Ld / Lw, which keeps chromaticity (a neutral stays neutral) and
 * maps the brightest pixel to Ld = 1. Ld is increasing in L for any Lwhite > 0. Exposure acts
 * on the key (the paper's "high key / low key" choice): scaling Lw itself would cancel in
 * eq. 2. */
typedef struct Reinhard {
    double key_scale;       /* a / Lw_avg */
    double white_sq;        /* Lwhite^2; 0 when the image is black */
} Reinhard;

static Reinhard reinhard_setup(const Image *image, double key)
{
    size_t count = (size_t)image->width * (size_t)image->height;
    double log_sum = 0.0;
    double lw_max = 0.0;
    size_t finite = 0;
    for (size_t i = 0; i < count; i++) {
        const float *xyz = image->xyz + 3 * i;
        if (!pixel_is_finite(xyz)) {
            continue;
        }
        double lw = fmax((double)xyz[1], 0.0);
        log_sum += log(TONEMAP_REINHARD_DELTA + lw);
        lw_max = fmax(lw_max, lw);
        finite++;
    }
    Reinhard r = {0.0, 0.0};
    if (finite > 0) {
        double lw_avg = exp(log_sum / (double)finite);
        r.key_scale = key / lw_avg;
        double white = r.key_scale * lw_max;
        r.white_sq = white * white;
    }
    return r;
}

/* Factor Ld / Lw for world luminance lw. */
static double reinhard_factor(const Reinhard *r, double lw)
{
    if (!(lw > 0.0) || !(r->white_sq > 0.0)) {
        return 0.0;
    }
    double l = r->key_scale * lw;
    double ld = l * (1.0 + l / r->white_sq) / (1.0 + l);
    return ld / lw;
}

bool png_write_preview(const char *path, const Image *image, float exposure, ToneMap tonemap,
                       Diag *diag)
{
    ASSERT(path && image && diag);
    ASSERT((int)tonemap >= 0 && (int)tonemap < (int)TONEMAP_COUNT);
    SrcLoc loc = srcloc_file(path);
    if (image->width <= 0 || image->height <= 0 || !image->xyz) {
        return diag_runtime(diag, &loc, "cannot write PNG file: invalid image (%d x %d)",
                            image->width, image->height);
    }
    size_t count = (size_t)image->width * (size_t)image->height;
    unsigned char *rgb8 = malloc(count * 3);   /* <= the 12 * count bytes of image->xyz */
    if (!rgb8) {
        return diag_runtime(diag, &loc, "out of memory writing PNG preview");
    }
    double exposure_scale = exp2((double)exposure);
    Reinhard reinhard = {0.0, 0.0};
    if (tonemap == TONEMAP_REINHARD) {
        reinhard = reinhard_setup(image, TONEMAP_REINHARD_KEY * exposure_scale);
    }
    for (size_t i = 0; i < count; i++) {
        const float *xyz = image->xyz + 3 * i;
        unsigned char *out = rgb8 + 3 * i;
        if (!pixel_is_finite(xyz)) {
            out[0] = out[1] = out[2] = 0;
            continue;
        }
        const double world[3] = {(double)xyz[0], (double)xyz[1], (double)xyz[2]};
        double rgb[3];
        color_xyz_to_linear_srgb(world, rgb);
        double factor = exposure_scale;
        switch (tonemap) {
        case TONEMAP_CLAMP:
            break;
        case TONEMAP_REINHARD:
            factor = reinhard_factor(&reinhard, world[1]);
            break;
        case TONEMAP_COUNT:
            break;
        }
        for (int c = 0; c < 3; c++) {
            out[c] = encode_srgb8(factor * rgb[c]);
        }
    }
    bool ok = png_write_rgb8(path, image->width, image->height, rgb8, diag);
    free(rgb8);
    return ok;
}
