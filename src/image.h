/* image: float XYZ images and their files — OpenEXR (read and write) and a PNG preview.
 *
 * image_exr.c is the only file that includes OpenEXR, image_png.c the only one that includes
 * libpng. An Image owns its pixel array (image_init / image_free). Pixels are row-major with
 * pixel (0, 0) at the top left; each holds X, Y, Z (CIE 1931, Y = luminance as in paper eq. 3).
 *
 * Writing is atomic: the data goes to a temporary file in the destination directory, which is
 * renamed over the destination only when complete; on any failure the temporary file is removed
 * and nothing appears at `path`.
 *
 * EXR layout written: float channels X, Y, Z (the data), half channels R, G, B holding linear
 * sRGB (paper eq. 5) with the sRGB/D65 `chromaticities` attribute so ordinary viewers show the
 * right colours, ZIP compression, and string attributes from ImageMeta.
 */
#ifndef SRC_IMAGE_H
#define SRC_IMAGE_H

#include "common.h"
#include "options.h"

struct Diag;

typedef struct Image {
    int width, height;
    float *xyz;                  /* 3 * width * height floats, owned */
} Image;

/* Allocate a zeroed width x height image. False (Diag error) on overflow or OOM. */
bool image_init(Image *image, int width, int height, struct Diag *diag);
void image_free(Image *image);

/* Enough for every attribute render_meta writes (a ppm render with auto writes 19). */
#define IMAGE_META_MAX 32

/* String attributes stored in the EXR header (key -> value); pointers are borrowed. Keys are at
 * most 31 bytes (OpenEXR's limit) and must not be a standard attribute name of another type
 * (e.g. "compression"); exr_write fails otherwise. */
typedef struct ImageMeta {
    int count;
    const char *keys[IMAGE_META_MAX];
    const char *values[IMAGE_META_MAX];
} ImageMeta;

/* Append a key/value pair (ignored beyond IMAGE_META_MAX). */
void image_meta_add(ImageMeta *meta, const char *key, const char *value);

/* Write `image` to `path` as OpenEXR (layout above); `meta` may be NULL. Runtime error on I/O
 * failure or an invalid image or key. */
bool exr_write(const char *path, const Image *image, const ImageMeta *meta, struct Diag *diag);

/* Read an EXR holding float or half channels named X, Y and Z (any other channels are ignored).
 * Input errors: not an EXR file, missing X/Y/Z channels, multi-part or tiled/deep files.
 * On success `image` is initialised and owned by the caller. */
bool exr_read(const char *path, Image *image, struct Diag *diag);

/* Read one string attribute of an EXR file into `out` (false, with `out` empty, when absent,
 * not a string, or longer than out_len - 1). */
bool exr_read_string_attribute(const char *path, const char *key, char *out, size_t out_len);

/* Write an 8-bit sRGB PNG preview: XYZ -> linear sRGB (eq. 5) -> x 2^exposure -> tone map ->
 * sRGB transfer curve. Non-finite pixels are written black. Runtime error on I/O failure. */
bool png_write_preview(const char *path, const Image *image, float exposure, ToneMap tonemap,
                       struct Diag *diag);

/* Write an 8-bit RGB PNG from packed rgb bytes (3 * width * height), atomically. Used by plots
 * and error maps. */
bool png_write_rgb8(const char *path, int width, int height, const unsigned char *rgb,
                    struct Diag *diag);

#endif
