/* Tests for image: EXR round trip and layout (checked with the raw OpenEXR C API), atomic
 * writes, exr_read errors, and the PNG preview (read back with libpng). Expected numbers come
 * from the published definitions (paper eq. 5, the IEC 61966-2-1 sRGB curve, Reinhard 2002),
 * computed here independently of the code under test. */
#include <criterion/criterion.h>

#include <dirent.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include <openexr.h>
#include <png.h>

#include "diag.h"
#include "image.h"
#include "exr_util.h"
#include "testutil.h"

/* Paper eq. 5, typed in again so the test does not depend on color.c's table. */
static const double M_SRGB[3][3] = {
    {3.2404542, -1.5371385, -0.4985314},
    {-0.9692660, 1.8760108, 0.0415560},
    {0.0556434, -0.2040259, 1.0572252},
};

/* CIE D65 white point, Y = 1. */
static const double D65[3] = {0.95047, 1.0, 1.08883};

#define HALF_MAX 65504.0

/* ---- helpers -------------------------------------------------------------------------------- */

/* A fresh, empty directory build/tests/tmp/<name>; returns its path in `out`. */
static void fresh_dir(char *out, size_t len, const char *name)
{
    tu_tmp_path(out, len, name);
    mkdir(out, 0755);
    DIR *dir = opendir(out);
    cr_assert_not_null(dir, "cannot open %s", out);
    struct dirent *entry;
    while ((entry = readdir(dir)) != NULL) {
        if (strcmp(entry->d_name, ".") != 0 && strcmp(entry->d_name, "..") != 0) {
            char child[4096];
            snprintf(child, sizeof(child), "%s/%s", out, entry->d_name);
            remove(child);
        }
    }
    closedir(dir);
}

/* Number of entries in `dir` other than . and ..; the single entry's name goes to `only`. */
static int count_entries(const char *dir_path, char *only, size_t only_len)
{
    DIR *dir = opendir(dir_path);
    cr_assert_not_null(dir, "cannot open %s", dir_path);
    int count = 0;
    struct dirent *entry;
    while ((entry = readdir(dir)) != NULL) {
        if (strcmp(entry->d_name, ".") == 0 || strcmp(entry->d_name, "..") == 0) {
            continue;
        }
        if (count == 0 && only) {
            snprintf(only, only_len, "%s", entry->d_name);
        }
        count++;
    }
    closedir(dir);
    return count;
}

/* Whole file into a malloc'd buffer. */
static unsigned char *slurp(const char *path, size_t *size)
{
    FILE *f = fopen(path, "rb");
    cr_assert_not_null(f, "cannot open %s", path);
    fseek(f, 0, SEEK_END);
    long len = ftell(f);
    fseek(f, 0, SEEK_SET);
    cr_assert(len >= 0);
    unsigned char *data = malloc((size_t)len + 1);
    cr_assert_not_null(data);
    cr_assert_eq(fread(data, 1, (size_t)len, f), (size_t)len);
    fclose(f);
    *size = (size_t)len;
    return data;
}

static void set_neutral(float *xyz, double y)
{
    for (int c = 0; c < 3; c++) {
        xyz[c] = (float)(D65[c] * y);
    }
}

/* IEC 61966-2-1 encoding, then 8-bit rounding: the independent expectation for the preview. */
static int srgb8(double linear)
{
    if (linear <= 0.0) {
        return 0;
    }
    if (linear >= 1.0) {
        return 255;
    }
    double v = linear <= 0.0031308 ? 12.92 * linear : 1.055 * pow(linear, 1.0 / 2.4) - 0.055;
    return (int)floor(v * 255.0 + 0.5);
}

/* Write a 2 x 2 file with float X, Y, Z in each of `nparts` parts, scanline (ZIP, so one
 * 16-line chunk per part) or tiled (one 16 x 16 tile), to check that exr_read rejects the
 * structures it does not support. */
static void raw_write_structure(const char *path, int nparts, bool tiled)
{
    static const char *const names[3] = {"X", "Y", "Z"};
    static const char *const part_names[2] = {"left", "right"};
    float data[3 * 2 * 2] = {0};
    exr_context_t ctx;
    exr_context_initializer_t init = EXR_DEFAULT_CONTEXT_INITIALIZER;
    init.error_handler_fn = &eu_quiet;
    cr_assert_eq(exr_start_write(&ctx, path, EXR_WRITE_FILE_DIRECTLY, &init), EXR_ERR_SUCCESS);
    exr_storage_t storage = tiled ? EXR_STORAGE_TILED : EXR_STORAGE_SCANLINE;
    for (int p = 0; p < nparts; p++) {
        int part = 0;
        cr_assert_eq(exr_add_part(ctx, nparts > 1 ? part_names[p] : NULL, storage, &part),
                     EXR_ERR_SUCCESS);
        cr_assert_eq(exr_initialize_required_attr_simple(ctx, part, 2, 2, EXR_COMPRESSION_ZIP),
                     EXR_ERR_SUCCESS);
        for (int c = 0; c < 3; c++) {
            cr_assert_eq(exr_add_channel(ctx, part, names[c], EXR_PIXEL_FLOAT,
                                         EXR_PERCEPTUALLY_LOGARITHMIC, 1, 1),
                         EXR_ERR_SUCCESS);
        }
        if (tiled) {
            cr_assert_eq(exr_set_tile_descriptor(ctx, part, 16, 16, EXR_TILE_ONE_LEVEL,
                                                 EXR_TILE_ROUND_DOWN),
                         EXR_ERR_SUCCESS);
        }
    }
    cr_assert_eq(exr_write_header(ctx), EXR_ERR_SUCCESS);
    for (int part = 0; part < nparts; part++) {
        exr_chunk_info_t ci;
        if (tiled) {
            cr_assert_eq(exr_write_tile_chunk_info(ctx, part, 0, 0, 0, 0, &ci), EXR_ERR_SUCCESS);
        } else {
            cr_assert_eq(exr_write_scanline_chunk_info(ctx, part, 0, &ci), EXR_ERR_SUCCESS);
        }
        exr_encode_pipeline_t enc = EXR_ENCODE_PIPELINE_INITIALIZER;
        cr_assert_eq(exr_encoding_initialize(ctx, part, &ci, &enc), EXR_ERR_SUCCESS);
        for (int c = 0; c < enc.channel_count; c++) {
            exr_coding_channel_info_t *ch = &enc.channels[c];
            ch->encode_from_ptr = (const uint8_t *)data;
            ch->user_pixel_stride = sizeof(float);
            ch->user_line_stride = 2 * sizeof(float);
            ch->user_bytes_per_element = sizeof(float);
            ch->user_data_type = EXR_PIXEL_FLOAT;
        }
        cr_assert_eq(exr_encoding_choose_default_routines(ctx, part, &enc), EXR_ERR_SUCCESS);
        cr_assert_eq(exr_encoding_run(ctx, part, &enc), EXR_ERR_SUCCESS);
        cr_assert_eq(exr_encoding_destroy(ctx, &enc), EXR_ERR_SUCCESS);
    }
    cr_assert_eq(exr_finish(&ctx), EXR_ERR_SUCCESS);
    cr_assert(tu_file_exists(path), "the raw writer produced no file");
}

/* Decode channel `name` of an open single-part scanline file into `out` (w * h floats). */
static void raw_read_channel(exr_context_t ctx, const char *name, int w, int h, float *out)
{
    int32_t lines = 0;
    cr_assert_eq(exr_get_scanlines_per_chunk(ctx, 0, &lines), EXR_ERR_SUCCESS);
    exr_decode_pipeline_t dec = EXR_DECODE_PIPELINE_INITIALIZER;
    bool found = false;
    for (int y = 0; y < h; y += lines) {
        exr_chunk_info_t ci;
        cr_assert_eq(exr_read_scanline_chunk_info(ctx, 0, y, &ci), EXR_ERR_SUCCESS);
        if (y == 0) {
            cr_assert_eq(exr_decoding_initialize(ctx, 0, &ci, &dec), EXR_ERR_SUCCESS);
        } else {
            cr_assert_eq(exr_decoding_update(ctx, 0, &ci, &dec), EXR_ERR_SUCCESS);
        }
        for (int c = 0; c < dec.channel_count; c++) {
            exr_coding_channel_info_t *ch = &dec.channels[c];
            if (strcmp(ch->channel_name, name) != 0) {
                ch->decode_to_ptr = NULL;
                continue;
            }
            found = true;
            ch->decode_to_ptr = (uint8_t *)(out + (size_t)ci.start_y * (size_t)w);
            ch->user_pixel_stride = sizeof(float);
            ch->user_line_stride = (int32_t)(sizeof(float) * (size_t)w);
            ch->user_bytes_per_element = sizeof(float);
            ch->user_data_type = EXR_PIXEL_FLOAT;
        }
        if (y == 0) {
            cr_assert_eq(exr_decoding_choose_default_routines(ctx, 0, &dec), EXR_ERR_SUCCESS);
        }
        cr_assert_eq(exr_decoding_run(ctx, 0, &dec), EXR_ERR_SUCCESS);
    }
    cr_assert_eq(exr_decoding_destroy(ctx, &dec), EXR_ERR_SUCCESS);
    cr_assert(found, "channel %s not found", name);
}

/* Read a PNG with libpng's simplified API as 8-bit RGB; returns malloc'd bytes. Also checks
 * that the file itself is 8-bit RGB (no alpha, no palette). */
static unsigned char *read_png(const char *path, int *w, int *h)
{
    png_image img;
    memset(&img, 0, sizeof(img));
    img.version = PNG_IMAGE_VERSION;
    cr_assert(png_image_begin_read_from_file(&img, path), "libpng: %s", img.message);
    cr_assert_eq(img.format, PNG_FORMAT_RGB, "file is not 8-bit RGB (format %u)", img.format);
    img.format = PNG_FORMAT_RGB;
    unsigned char *pixels = malloc(PNG_IMAGE_SIZE(img));
    cr_assert_not_null(pixels);
    cr_assert(png_image_finish_read(&img, NULL, pixels, 0, NULL), "libpng: %s", img.message);
    *w = (int)img.width;
    *h = (int)img.height;
    png_image_free(&img);
    return pixels;
}

/* Write `image` as a preview and read it back. */
static unsigned char *preview(const char *name, const Image *image, float exposure, ToneMap tm)
{
    char path[512];
    tu_tmp_path(path, sizeof(path), name);
    Diag diag;
    diag_init(&diag);
    cr_assert(png_write_preview(path, image, exposure, tm, &diag), "%s", diag.error);
    int w = 0;
    int h = 0;
    unsigned char *pixels = read_png(path, &w, &h);
    cr_assert_eq(w, image->width);
    cr_assert_eq(h, image->height);
    return pixels;
}

/* The 7 x 5 test image: ordinary values plus 0, -0, tiny, denormal, huge, negative, inf, NaN. */
static void fill_test_image(Image *image)
{
    size_t n = 3 * (size_t)image->width * (size_t)image->height;
    for (size_t i = 0; i < n; i++) {
        image->xyz[i] = (float)(((int)(i % 7) - 3) * 0.37 * (1.0 + (double)i / 10.0));
    }
    const float special[] = {0.0f,  -0.0f, 1e-30f, -1e-30f, 1e-40f, 1e30f,
                             -1e30f, 3e38f, -7.25f, INFINITY, NAN,   123456.0f};
    for (size_t k = 0; k < ARRAY_LEN(special) && 5 + 7 * k < n; k++) {
        image->xyz[5 + 7 * k] = special[k];
    }
}

static void fill_meta(ImageMeta *meta)
{
    memset(meta, 0, sizeof(*meta));
    image_meta_add(meta, "tristimVersion", "0.1.0");
    image_meta_add(meta, "scene", "scenes/cornell.yaml");
    image_meta_add(meta, "comments", "spp=64 seed=7, \"quoted\"");
}

/* ---- EXR ------------------------------------------------------------------------------------ */

Test(image, init_and_meta_add)
{
    Diag diag;
    diag_init(&diag);
    Image image;
    cr_assert(image_init(&image, 3, 2, &diag));
    cr_assert_eq(image.width, 3);
    cr_assert_eq(image.height, 2);
    for (int i = 0; i < 18; i++) {
        cr_assert_eq(image.xyz[i], 0.0f);
    }
    image_free(&image);
    cr_assert_null(image.xyz);
    cr_assert(!image_init(&image, INT32_MAX, INT32_MAX, &diag), "2^62 pixels must not fit");
    cr_assert_eq(diag.kind, DIAG_RUNTIME);
    cr_assert_null(image.xyz);

    ImageMeta meta;
    memset(&meta, 0, sizeof(meta));
    for (int i = 0; i < IMAGE_META_MAX + 3; i++) {
        image_meta_add(&meta, "k", "v");
    }
    cr_assert_eq(meta.count, IMAGE_META_MAX);
    cr_assert_str_eq(tonemap_names[TONEMAP_CLAMP], "clamp");
    cr_assert_str_eq(tonemap_names[TONEMAP_REINHARD], "reinhard");
}

Test(image, exr_round_trip_bit_exact)
{
    char path[512];
    tu_tmp_path(path, sizeof(path), "image_round_trip.exr");
    Diag diag;
    diag_init(&diag);
    Image image;
    cr_assert(image_init(&image, 7, 5, &diag));
    fill_test_image(&image);
    ImageMeta meta;
    fill_meta(&meta);
    cr_assert(exr_write(path, &image, &meta, &diag), "%s", diag.error);

    Image back;
    cr_assert(exr_read(path, &back, &diag), "%s", diag.error);
    cr_assert_eq(back.width, 7);
    cr_assert_eq(back.height, 5);
    for (int i = 0; i < 3 * 7 * 5; i++) {
        uint32_t a;
        uint32_t b;
        memcpy(&a, &image.xyz[i], 4);
        memcpy(&b, &back.xyz[i], 4);
        cr_assert_eq(a, b, "float %d: wrote %08x (%g), read %08x (%g)", i, a,
                     (double)image.xyz[i], b, (double)back.xyz[i]);
    }
    image_free(&back);
    image_free(&image);
}

/* A 48x36 render (thinfilm, hero:3, 16 spp) whose last chunk of 4 rows ZIP-compresses to
 * exactly its raw 3456 bytes: OpenEXR 3.1's encoder kept the compressed bytes, and every reader
 * (OpenEXR's too) takes a chunk as long as its raw size for uncompressed, so the rows read
 * back as garbage (|X| ~ 1e38). The data, X Y Z floats little-endian, is in tests/data. */
Test(image, exr_round_trip_of_a_chunk_that_compresses_to_its_own_size)
{
    enum { W = 48, H = 36 };
    FILE *f = fopen("tests/data/exr_zip_same_size_48x36.xyz", "rb");
    cr_assert_not_null(f);
    Diag diag;
    diag_init(&diag);
    Image image;
    cr_assert(image_init(&image, W, H, &diag));
    unsigned char raw[4];
    for (int i = 0; i < 3 * W * H; i++) {
        cr_assert_eq(fread(raw, 1, 4, f), 4u);
        uint32_t bits = (uint32_t)raw[0] | (uint32_t)raw[1] << 8 | (uint32_t)raw[2] << 16 |
                        (uint32_t)raw[3] << 24;
        memcpy(&image.xyz[i], &bits, 4);
    }
    fclose(f);
    char path[512];
    tu_tmp_path(path, sizeof(path), "image_same_size_chunk.exr");
    ImageMeta meta;
    fill_meta(&meta);
    cr_assert(exr_write(path, &image, &meta, &diag), "%s", diag.error);
    Image back;
    cr_assert(exr_read(path, &back, &diag), "%s", diag.error);
    for (int i = 0; i < 3 * W * H; i++) {
        cr_assert(memcmp(&image.xyz[i], &back.xyz[i], 4) == 0,
                  "float %d (row %d): wrote %g, read %g", i, i / (3 * W), (double)image.xyz[i],
                  (double)back.xyz[i]);
    }
    image_free(&back);
    image_free(&image);
}

Test(image, exr_layout_checked_with_raw_api)
{
    char path[512];
    tu_tmp_path(path, sizeof(path), "image_layout.exr");
    Diag diag;
    diag_init(&diag);
    Image image;
    cr_assert(image_init(&image, 7, 5, &diag));
    fill_test_image(&image);
    ImageMeta meta;
    fill_meta(&meta);
    cr_assert(exr_write(path, &image, &meta, &diag), "%s", diag.error);

    exr_context_t ctx;
    exr_context_initializer_t init = EXR_DEFAULT_CONTEXT_INITIALIZER;
    init.error_handler_fn = &eu_quiet;
    cr_assert_eq(exr_start_read(&ctx, path, &init), EXR_ERR_SUCCESS);
    int parts = 0;
    cr_assert_eq(exr_get_count(ctx, &parts), EXR_ERR_SUCCESS);
    cr_assert_eq(parts, 1);
    exr_storage_t storage;
    cr_assert_eq(exr_get_storage(ctx, 0, &storage), EXR_ERR_SUCCESS);
    cr_assert_eq(storage, EXR_STORAGE_SCANLINE);
    exr_compression_t compression;
    cr_assert_eq(exr_get_compression(ctx, 0, &compression), EXR_ERR_SUCCESS);
    cr_assert_eq(compression, EXR_COMPRESSION_ZIP);
    exr_attr_box2i_t box;
    cr_assert_eq(exr_get_data_window(ctx, 0, &box), EXR_ERR_SUCCESS);
    cr_assert_eq(box.max.x - box.min.x + 1, 7);
    cr_assert_eq(box.max.y - box.min.y + 1, 5);

    /* Exactly B, G, R, X, Y, Z (stored sorted by name). */
    const exr_attr_chlist_t *channels = NULL;
    cr_assert_eq(exr_get_channels(ctx, 0, &channels), EXR_ERR_SUCCESS);
    static const char *const names[6] = {"B", "G", "R", "X", "Y", "Z"};
    cr_assert_eq(channels->num_channels, 6);
    for (int i = 0; i < 6; i++) {
        cr_assert_str_eq(channels->entries[i].name.str, names[i]);
        exr_pixel_type_t want = i < 3 ? EXR_PIXEL_HALF : EXR_PIXEL_FLOAT;
        cr_assert_eq(channels->entries[i].pixel_type, want, "channel %s", names[i]);
    }

    exr_attr_chromaticities_t chr;
    cr_assert_eq(exr_attr_get_chromaticities(ctx, 0, "chromaticities", &chr), EXR_ERR_SUCCESS);
    cr_assert_eq(chr.red_x, 0.64f);
    cr_assert_eq(chr.red_y, 0.33f);
    cr_assert_eq(chr.green_x, 0.30f);
    cr_assert_eq(chr.green_y, 0.60f);
    cr_assert_eq(chr.blue_x, 0.15f);
    cr_assert_eq(chr.blue_y, 0.06f);
    cr_assert_eq(chr.white_x, 0.3127f);
    cr_assert_eq(chr.white_y, 0.3290f);

    for (int i = 0; i < meta.count; i++) {
        int32_t len = 0;
        const char *value = NULL;
        cr_assert_eq(exr_attr_get_string(ctx, 0, meta.keys[i], &len, &value), EXR_ERR_SUCCESS,
                     "attribute %s", meta.keys[i]);
        cr_assert_str_eq(value, meta.values[i]);
        cr_assert_eq((size_t)len, strlen(meta.values[i]));
    }

    /* R, G, B = M XYZ within half precision; overflow to +-inf, NaN stays NaN. */
    float *plane[3];
    static const char *const rgb_names[3] = {"R", "G", "B"};
    for (int c = 0; c < 3; c++) {
        plane[c] = malloc(sizeof(float) * 35);
        cr_assert_not_null(plane[c]);
        raw_read_channel(ctx, rgb_names[c], 7, 5, plane[c]);
    }
    cr_assert_eq(exr_finish(&ctx), EXR_ERR_SUCCESS);
    int checked = 0;
    for (int p = 0; p < 35; p++) {
        const float *xyz = image.xyz + 3 * p;
        for (int c = 0; c < 3; c++) {
            double want = M_SRGB[c][0] * (double)xyz[0] + M_SRGB[c][1] * (double)xyz[1] +
                          M_SRGB[c][2] * (double)xyz[2];
            double got = (double)plane[c][p];
            if (isnan(want)) {
                cr_assert(isnan(got), "pixel %d %s: want NaN, got %g", p, rgb_names[c], got);
            } else if (fabs(want) > HALF_MAX + 16.0) {
                cr_assert(isinf(got) && (got > 0) == (want > 0), "pixel %d %s: want %g, got %g",
                          p, rgb_names[c], want, got);
            } else {
                cr_assert(fabs(got - want) <= 1e-3 * fabs(want) + 6e-8,
                          "pixel %d %s: want %.9g, got %.9g", p, rgb_names[c], want, got);
                checked++;
            }
        }
    }
    cr_assert(checked > 60, "too few finite samples checked (%d)", checked);
    for (int c = 0; c < 3; c++) {
        free(plane[c]);
    }

    /* The module's own attribute reader agrees; absent keys and non-string ones are false. */
    char value[64];
    cr_assert(exr_read_string_attribute(path, "scene", value, sizeof(value)));
    cr_assert_str_eq(value, "scenes/cornell.yaml");
    cr_assert(!exr_read_string_attribute(path, "noSuchKey", value, sizeof(value)));
    cr_assert(!exr_read_string_attribute(path, "chromaticities", value, sizeof(value)));
    cr_assert(!exr_read_string_attribute(path, "scene", value, 5), "must not truncate");
    image_free(&image);
}

Test(image, exr_write_into_missing_directory)
{
    char dir[512];
    tu_tmp_path(dir, sizeof(dir), "image_no_such_dir");
    rmdir(dir);
    char path[1024];
    snprintf(path, sizeof(path), "%s/out.exr", dir);
    Diag diag;
    diag_init(&diag);
    Image image;
    cr_assert(image_init(&image, 2, 2, &diag));
    cr_assert(!exr_write(path, &image, NULL, &diag));
    cr_assert_eq(diag.kind, DIAG_INPUT, "%s", diag.error);
    cr_assert(!tu_file_exists(dir), "nothing may be created");
    diag_init(&diag);
    cr_assert(!png_write_preview(path, &image, 0.0f, TONEMAP_CLAMP, &diag));
    cr_assert_eq(diag.kind, DIAG_INPUT, "%s", diag.error);
    cr_assert(!tu_file_exists(dir), "nothing may be created");
    image_free(&image);
}

Test(image, exr_write_leaves_no_temporaries)
{
    char dir[512];
    fresh_dir(dir, sizeof(dir), "image_atomic_clean");
    char path[1024];
    snprintf(path, sizeof(path), "%s/out.exr", dir);
    char png_path[1024];
    snprintf(png_path, sizeof(png_path), "%s/out.png", dir);
    Diag diag;
    diag_init(&diag);
    Image image;
    cr_assert(image_init(&image, 4, 3, &diag));
    fill_test_image(&image);
    cr_assert(exr_write(path, &image, NULL, &diag), "%s", diag.error);
    cr_assert(exr_write(path, &image, NULL, &diag), "overwrite: %s", diag.error);
    char only[256] = "";
    cr_assert_eq(count_entries(dir, only, sizeof(only)), 1);
    cr_assert_str_eq(only, "out.exr");
    cr_assert(png_write_preview(png_path, &image, 0.0f, TONEMAP_REINHARD, &diag), "%s",
              diag.error);
    cr_assert_eq(count_entries(dir, NULL, 0), 2);
    remove(png_path);
    cr_assert_eq(count_entries(dir, only, sizeof(only)), 1);
    cr_assert_str_eq(only, "out.exr");
    image_free(&image);
}

/* Failures forced independently of the user (root ignores permissions): a metadata key that
 * names a non-string standard attribute, a key longer than OpenEXR's 31-byte names, and an
 * invalid image. Each happens after (or before) the temporary file exists; the previous file
 * must stay byte-identical and no temporary may remain. */
Test(image, exr_failed_write_keeps_existing_file)
{
    char dir[512];
    fresh_dir(dir, sizeof(dir), "image_atomic_fail");
    char path[1024];
    snprintf(path, sizeof(path), "%s/keep.exr", dir);
    Diag diag;
    diag_init(&diag);
    Image image;
    cr_assert(image_init(&image, 7, 5, &diag));
    fill_test_image(&image);
    cr_assert(exr_write(path, &image, NULL, &diag), "%s", diag.error);
    size_t size_before = 0;
    unsigned char *before = slurp(path, &size_before);

    Image other;
    cr_assert(image_init(&other, 3, 3, &diag));
    const char *bad_keys[2] = {"compression", "aKeyMuchLongerThanThirtyOneCharacters"};
    for (int k = 0; k < 2; k++) {
        ImageMeta meta;
        memset(&meta, 0, sizeof(meta));
        image_meta_add(&meta, "fine", "yes");
        image_meta_add(&meta, bad_keys[k], "oops");
        diag_init(&diag);
        cr_assert(!exr_write(path, &other, &meta, &diag), "key %s must fail", bad_keys[k]);
        cr_assert_eq(diag.kind, DIAG_RUNTIME);
        cr_assert(strncmp(diag.error, path, strlen(path)) == 0, "message names the path: %s",
                  diag.error);
        cr_assert(strstr(diag.error, bad_keys[k]) != NULL, "message names the key: %s",
                  diag.error);
    }
    Image invalid = {0, 3, NULL};
    diag_init(&diag);
    cr_assert(!exr_write(path, &invalid, NULL, &diag));
    cr_assert_eq(diag.kind, DIAG_RUNTIME);

    size_t size_after = 0;
    unsigned char *after = slurp(path, &size_after);
    cr_assert_eq(size_after, size_before);
    cr_assert(memcmp(before, after, size_before) == 0, "existing file was modified");
    char only[256] = "";
    cr_assert_eq(count_entries(dir, only, sizeof(only)), 1, "a temporary file remained");
    cr_assert_str_eq(only, "keep.exr");
    Image back;
    cr_assert(exr_read(path, &back, &diag), "%s", diag.error);
    cr_assert_eq(back.width, 7);
    image_free(&back);
    free(before);
    free(after);
    image_free(&other);
    image_free(&image);
}

Test(image, exr_read_rejects_text_file)
{
    char path[512];
    tu_tmp_path(path, sizeof(path), "image_not_exr.exr");
    cr_assert(tu_write_file(path, "this is a plain text file, not an OpenEXR image\n"));
    Diag diag;
    diag_init(&diag);
    Image image;
    cr_assert(!exr_read(path, &image, &diag));
    cr_assert_eq(diag.kind, DIAG_INPUT);
    char prefix[600];
    snprintf(prefix, sizeof(prefix), "%s: error: ", path);
    cr_assert(strncmp(diag.error, prefix, strlen(prefix)) == 0, "got: %s", diag.error);
    cr_assert(strstr(diag.error, "not an OpenEXR file") != NULL, "got: %s", diag.error);
    cr_assert_null(image.xyz);

    char missing[512];
    tu_tmp_path(missing, sizeof(missing), "image_does_not_exist.exr");
    remove(missing);
    diag_init(&diag);
    cr_assert(!exr_read(missing, &image, &diag));
    cr_assert_eq(diag.kind, DIAG_INPUT);
    cr_assert(strncmp(diag.error, missing, strlen(missing)) == 0, "got: %s", diag.error);
}

Test(image, exr_read_rejects_missing_xyz)
{
    char path[512];
    tu_tmp_path(path, sizeof(path), "image_rgb_only.exr");
    static const char *const names[3] = {"R", "G", "B"};
    static const exr_pixel_type_t types[3] = {EXR_PIXEL_HALF, EXR_PIXEL_HALF, EXR_PIXEL_HALF};
    float data[3 * 4 * 2];
    for (size_t i = 0; i < ARRAY_LEN(data); i++) {
        data[i] = 0.25f * (float)i;
    }
    eu_write_raw(path, 4, 2, 3, names, types, data);
    Diag diag;
    diag_init(&diag);
    Image image;
    cr_assert(!exr_read(path, &image, &diag));
    cr_assert_eq(diag.kind, DIAG_INPUT);
    cr_assert(strncmp(diag.error, path, strlen(path)) == 0, "got: %s", diag.error);
    cr_assert(strstr(diag.error, "missing channel 'X'") != NULL, "got: %s", diag.error);
    cr_assert_null(image.xyz);
}

Test(image, exr_read_rejects_multipart_and_tiled)
{
    char path[512];
    Diag diag;
    Image image;
    tu_tmp_path(path, sizeof(path), "image_two_parts.exr");
    raw_write_structure(path, 2, false);
    diag_init(&diag);
    cr_assert(!exr_read(path, &image, &diag));
    cr_assert_eq(diag.kind, DIAG_INPUT);
    cr_assert(strncmp(diag.error, path, strlen(path)) == 0, "got: %s", diag.error);
    cr_assert(strstr(diag.error, "multi-part") != NULL, "got: %s", diag.error);
    cr_assert_null(image.xyz);

    tu_tmp_path(path, sizeof(path), "image_tiled.exr");
    raw_write_structure(path, 1, true);
    diag_init(&diag);
    cr_assert(!exr_read(path, &image, &diag));
    cr_assert_eq(diag.kind, DIAG_INPUT);
    cr_assert(strstr(diag.error, "tiled") != NULL, "got: %s", diag.error);
    cr_assert_null(image.xyz);

    /* The same writer's single scanline part is accepted, so the rejections above are about
     * the structure alone. */
    tu_tmp_path(path, sizeof(path), "image_one_part.exr");
    raw_write_structure(path, 1, false);
    diag_init(&diag);
    cr_assert(exr_read(path, &image, &diag), "%s", diag.error);
    cr_assert_eq(image.width, 2);
    image_free(&image);
}

/* A file cut short, and one with damaged compressed data: input errors, image released. */
Test(image, exr_read_rejects_damaged_file)
{
    char path[512];
    tu_tmp_path(path, sizeof(path), "image_damaged_src.exr");
    Diag diag;
    diag_init(&diag);
    Image image;
    cr_assert(image_init(&image, 7, 5, &diag));
    for (int p = 0; p < 35; p++) {
        set_neutral(image.xyz + 3 * p, 0.25);   /* compressible, so the chunk is stored zipped */
    }
    cr_assert(exr_write(path, &image, NULL, &diag), "%s", diag.error);
    image_free(&image);
    size_t size = 0;
    unsigned char *bytes = slurp(path, &size);
    cr_assert(size > 100);

    char cut[512];
    tu_tmp_path(cut, sizeof(cut), "image_damaged_cut.exr");
    FILE *f = fopen(cut, "wb");
    cr_assert_not_null(f);
    cr_assert_eq(fwrite(bytes, 1, size / 2, f), size / 2);
    fclose(f);
    diag_init(&diag);
    cr_assert(!exr_read(cut, &image, &diag));
    cr_assert_eq(diag.kind, DIAG_INPUT);
    cr_assert(strncmp(diag.error, cut, strlen(cut)) == 0, "got: %s", diag.error);
    cr_assert_null(image.xyz);

    char bad[512];
    tu_tmp_path(bad, sizeof(bad), "image_damaged_data.exr");
    memset(bytes + size - 20, 0x55, 16);   /* inside the chunk's zlib stream */
    f = fopen(bad, "wb");
    cr_assert_not_null(f);
    cr_assert_eq(fwrite(bytes, 1, size, f), size);
    fclose(f);
    diag_init(&diag);
    cr_assert(!exr_read(bad, &image, &diag));
    cr_assert_eq(diag.kind, DIAG_INPUT);
    cr_assert(strncmp(diag.error, bad, strlen(bad)) == 0, "got: %s", diag.error);
    cr_assert_null(image.xyz);
    free(bytes);
}

/* Half X, Y, Z (written by another tool) are accepted and widened to float. */
Test(image, exr_read_accepts_half_channels)
{
    char path[512];
    tu_tmp_path(path, sizeof(path), "image_half_xyz.exr");
    static const char *const names[4] = {"Z", "A", "X", "Y"};
    static const exr_pixel_type_t types[4] = {EXR_PIXEL_HALF, EXR_PIXEL_FLOAT, EXR_PIXEL_HALF,
                                              EXR_PIXEL_HALF};
    enum { W = 3, H = 20 };   /* more than one 16-line ZIP chunk */
    float data[4 * W * H];
    for (int i = 0; i < 4 * W * H; i++) {
        data[i] = 0.5f + 0.125f * (float)(i % 37);   /* exactly representable in half */
    }
    eu_write_raw(path, W, H, 4, names, types, data);
    Diag diag;
    diag_init(&diag);
    Image image;
    cr_assert(exr_read(path, &image, &diag), "%s", diag.error);
    cr_assert_eq(image.width, W);
    cr_assert_eq(image.height, H);
    for (int p = 0; p < W * H; p++) {
        cr_assert_eq(image.xyz[3 * p + 0], data[4 * p + 2]);
        cr_assert_eq(image.xyz[3 * p + 1], data[4 * p + 3]);
        cr_assert_eq(image.xyz[3 * p + 2], data[4 * p + 0]);
    }
    image_free(&image);
}

/* ---- PNG ------------------------------------------------------------------------------------ */

Test(image, png_white_black_and_grey)
{
    Diag diag;
    diag_init(&diag);
    Image image;
    cr_assert(image_init(&image, 3, 1, &diag));
    set_neutral(image.xyz + 0, 1.0);    /* D65 white */
    set_neutral(image.xyz + 3, 0.0);    /* black */
    set_neutral(image.xyz + 6, 0.18);   /* middle grey */
    unsigned char *px = preview("image_wbg.png", &image, 0.0f, TONEMAP_CLAMP);
    int grey = srgb8(0.18);
    cr_assert_eq(grey, 118, "the published sRGB curve gives 118 for 0.18");
    for (int c = 0; c < 3; c++) {
        cr_assert(px[c] >= 254, "white channel %d = %d", c, px[c]);
        cr_assert_eq(px[3 + c], 0, "black channel %d = %d", c, px[3 + c]);
        cr_assert(abs(px[6 + c] - grey) <= 1, "grey channel %d = %d, want %d", c, px[6 + c],
                  grey);
    }
    free(px);
    image_free(&image);
}

Test(image, png_exposure_doubles)
{
    Diag diag;
    diag_init(&diag);
    Image a;
    Image b;
    cr_assert(image_init(&a, 2, 1, &diag));
    cr_assert(image_init(&b, 2, 1, &diag));
    set_neutral(a.xyz, 0.09);
    set_neutral(b.xyz, 0.18);
    /* A coloured pixel too, so all three channels differ. */
    float colour[3] = {0.2f, 0.15f, 0.05f};
    for (int c = 0; c < 3; c++) {
        a.xyz[3 + c] = 0.5f * colour[c];
        b.xyz[3 + c] = colour[c];
    }
    unsigned char *pa = preview("image_exposure_a.png", &a, 1.0f, TONEMAP_CLAMP);
    unsigned char *pb = preview("image_exposure_b.png", &b, 0.0f, TONEMAP_CLAMP);
    for (int i = 0; i < 6; i++) {
        cr_assert_eq(pa[i], pb[i], "byte %d: %d vs %d", i, pa[i], pb[i]);
    }
    cr_assert(abs(pb[0] - srgb8(0.18)) <= 1);
    free(pa);
    free(pb);
    image_free(&a);
    image_free(&b);
}

Test(image, png_nonfinite_pixels_are_black)
{
    Diag diag;
    diag_init(&diag);
    Image image;
    cr_assert(image_init(&image, 4, 1, &diag));
    set_neutral(image.xyz + 0, 0.5);
    image.xyz[3 + 1] = NAN;
    image.xyz[6 + 0] = INFINITY;
    image.xyz[6 + 1] = 1.0f;
    image.xyz[9 + 2] = -INFINITY;
    for (int tm = 0; tm < TONEMAP_COUNT; tm++) {
        unsigned char *px = preview("image_nonfinite.png", &image, 0.0f, (ToneMap)tm);
        for (int i = 3; i < 12; i++) {
            cr_assert_eq(px[i], 0, "%s: byte %d = %d", tonemap_names[tm], i, px[i]);
        }
        cr_assert(px[0] > 100, "%s: the finite pixel is not black", tonemap_names[tm]);
        free(px);
    }
    image_free(&image);
}

Test(image, png_out_of_gamut_clips_to_zero)
{
    Diag diag;
    diag_init(&diag);
    Image image;
    cr_assert(image_init(&image, 1, 1, &diag));
    /* Spectral-locus green (x, y) = (0.1, 0.8): linear sRGB red and blue are negative. */
    image.xyz[0] = 0.125f;
    image.xyz[1] = 1.0f;
    image.xyz[2] = 0.125f;
    double r = M_SRGB[0][0] * 0.125 + M_SRGB[0][1] + M_SRGB[0][2] * 0.125;
    cr_assert(r < 0.0);
    unsigned char *px = preview("image_gamut.png", &image, -1.0f, TONEMAP_CLAMP);
    cr_assert_eq(px[0], 0);
    cr_assert(px[1] > 200);
    free(px);
    image_free(&image);
}

Test(image, png_reinhard_ramp)
{
    enum { N = 25 };
    Diag diag;
    diag_init(&diag);
    Image image;
    cr_assert(image_init(&image, N, 1, &diag));
    for (int i = 0; i < N; i++) {
        set_neutral(image.xyz + 3 * i, pow(10.0, -3.0 + 9.0 * i / (N - 1)));   /* 1e-3 .. 1e6 */
    }
    cr_assert_float_eq(image.xyz[3 * (N - 1) + 1], 1e6f, 1.0f);
    unsigned char *px = preview("image_reinhard_ramp.png", &image, 0.0f, TONEMAP_REINHARD);
    for (int i = 0; i < N; i++) {
        cr_assert(px[3 * i] == px[3 * i + 1] && px[3 * i + 1] == px[3 * i + 2],
                  "pixel %d not neutral: %d %d %d", i, px[3 * i], px[3 * i + 1], px[3 * i + 2]);
        if (i > 0) {
            cr_assert(px[3 * i] >= px[3 * (i - 1)], "not monotone at %d: %d < %d", i, px[3 * i],
                      px[3 * (i - 1)]);
        }
    }
    cr_assert_eq(px[3 * (N - 1)], 255, "luminance 1e6 maps to white, no wrap");
    /* Pixel 8 has Y = 1 (where clamping already saturates), pixel 16 has Y = 1e3: the
     * operator keeps them apart and below white. */
    cr_assert_float_eq(image.xyz[3 * 8 + 1], 1.0f, 1e-5f);
    cr_assert_float_eq(image.xyz[3 * 16 + 1], 1e3f, 1e-2f);
    cr_assert(px[3 * 8] < px[3 * 16] && px[3 * 16] < 255, "highlights compressed: %d, %d",
              px[3 * 8], px[3 * 16]);
    cr_assert(px[0] < px[3 * 8], "the ramp is not flat");
    free(px);
    image_free(&image);
}

/* Two neutral pixels, Y = 0.5 and 2: log average 1, so L = 0.09 and 0.36 = Lwhite (delta only
 * perturbs this at the 1e-4 level). */
Test(image, png_reinhard_matches_formula)
{
    Diag diag;
    diag_init(&diag);
    Image image;
    cr_assert(image_init(&image, 2, 1, &diag));
    set_neutral(image.xyz + 0, 0.5);
    set_neutral(image.xyz + 3, 2.0);
    unsigned char *px = preview("image_reinhard_formula.png", &image, 0.0f, TONEMAP_REINHARD);
    double lw_avg = exp(0.5 * (log(0.5) + log(2.0)));
    double l_white = 0.18 / lw_avg * 2.0;
    double l = 0.18 / lw_avg * 0.5;
    double ld = l * (1.0 + l / (l_white * l_white)) / (1.0 + l);
    int want = srgb8(ld);
    for (int c = 0; c < 3; c++) {
        cr_assert(abs(px[c] - want) <= 1, "channel %d = %d, want %d", c, px[c], want);
        cr_assert(px[3 + c] >= 254, "brightest pixel maps to 1: %d", px[3 + c]);
    }
    free(px);
    image_free(&image);
}

Test(image, png_rgb8_round_trip)
{
    enum { W = 5, H = 3 };
    unsigned char rgb[3 * W * H];
    for (int i = 0; i < 3 * W * H; i++) {
        rgb[i] = (unsigned char)(i * 17 + 1);
    }
    char path[512];
    tu_tmp_path(path, sizeof(path), "image_rgb8.png");
    Diag diag;
    diag_init(&diag);
    cr_assert(png_write_rgb8(path, W, H, rgb, &diag), "%s", diag.error);
    int w = 0;
    int h = 0;
    unsigned char *px = read_png(path, &w, &h);
    cr_assert_eq(w, W);
    cr_assert_eq(h, H);
    cr_assert(memcmp(px, rgb, sizeof(rgb)) == 0, "bytes changed");
    free(px);
    /* A size libpng rejects (wider than its 1,000,000 user limit) fails cleanly, via longjmp,
     * without a leak and without leaving a file. */
    remove(path);
    diag_init(&diag);
    cr_assert(!png_write_rgb8(path, 2000000, 1, rgb, &diag));
    cr_assert_eq(diag.kind, DIAG_RUNTIME);
    cr_assert(strncmp(diag.error, path, strlen(path)) == 0, "got: %s", diag.error);
    cr_assert(!tu_file_exists(path));
}

Test(image, png_reinhard_exposure_raises_the_key)
{
    /* Two neutral pixels; +2 stops multiplies the key a by 4: the dark pixel gets brighter,
     * the brightest pixel still maps to white. */
    Image image;
    Diag diag;
    diag_init(&diag);
    cr_assert(image_init(&image, 2, 1, &diag));
    const float white[3] = {0.95047f, 1.0f, 1.08883f};
    for (int c = 0; c < 3; c++) {
        image.xyz[c] = 0.1f * white[c];
        image.xyz[3 + c] = 10.0f * white[c];
    }
    unsigned char *a = preview("image_reinhard_ev0.png", &image, 0.0f, TONEMAP_REINHARD);
    unsigned char *b = preview("image_reinhard_ev2.png", &image, 2.0f, TONEMAP_REINHARD);
    cr_assert_gt(b[0], a[0] + 20, "dark pixel %d -> %d", a[0], b[0]);
    cr_assert_geq(a[3], 254);
    cr_assert_geq(b[3], 254);
    free(a);
    free(b);
    image_free(&image);
}
