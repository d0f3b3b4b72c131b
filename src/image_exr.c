#include "image.h"

#include <errno.h>
#include <fcntl.h>
#include <float.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/types.h>
#include <unistd.h>

#include <openexr.h>

#include "atomicfile.h"
#include "color.h"
#include "diag.h"
#include "options.h"

/* The only OpenEXR includer (OpenEXR 3.1 C API, OpenEXRCore). Every exr_result_t is checked
 * and failures carry the library's detailed message, gathered without global state:
 *   - read contexts: the error handler finds its ExrStatus with exr_get_user_data (which returns
 *     the initializer's user_data even with the library's own file I/O);
 *   - write contexts: the handler must not call back into the library, because while the header
 *     is being built (mode "write") the library reports errors with the context's non-recursive
 *     mutex held, and every query, exr_get_user_data included, takes that mutex: a deadlock.
 *     So the write handler only silences the default stderr printer; the file is written
 *     through our own pwrite stream, which records errno text itself, and header failures
 *     name the step and the metadata key next to the library's text for the result code. */

#define EXR_MESSAGE_LEN 512

/* Widest image whose interleaved XYZ row stride fits the coding API's int32 line stride. */
#define EXR_MAX_WIDTH ((size_t)INT32_MAX / (3 * sizeof(float)))

/* First failure seen on one context. */
typedef struct ExrStatus {
    exr_result_t code;              /* EXR_ERR_SUCCESS until a checked call fails */
    const char *step;               /* what was being done when it failed */
    bool have_message;              /* the library reported a message since the last success */
    char message[EXR_MESSAGE_LEN];  /* that message, or the generic text for `code` */
} ExrStatus;

static void status_init(ExrStatus *status)
{
    status->code = EXR_ERR_SUCCESS;
    status->step = "";
    status->have_message = false;
    status->message[0] = '\0';
}

/* Error handler of read contexts: keeps the first message since the last successful
 * check, which is the root cause when one failure triggers several reports. */
static void capture_error(exr_const_context_t ctxt, exr_result_t code, const char *msg)
{
    (void)code;
    void *user = NULL;
    /* ctxt is NULL only when the context itself could not be allocated. */
    if (!ctxt || exr_get_user_data(ctxt, &user) != EXR_ERR_SUCCESS || !user) {
        return;
    }
    ExrStatus *status = user;
    if (!status->have_message) {
        snprintf(status->message, sizeof(status->message), "%s", msg ? msg : "");
        status->have_message = true;
    }
}

/* True when rv is success. Otherwise records the first failure (with the library's message, or
 * its generic text when it reported none) and returns false. */
static bool check(ExrStatus *status, exr_result_t rv, const char *step)
{
    if (rv == EXR_ERR_SUCCESS) {
        if (status->code == EXR_ERR_SUCCESS) {
            status->have_message = false;
        }
        return true;
    }
    if (status->code == EXR_ERR_SUCCESS) {
        status->code = rv;
        status->step = step;
        if (!status->have_message || status->message[0] == '\0') {
            snprintf(status->message, sizeof(status->message), "%s",
                     exr_get_default_error_message(rv));
            status->have_message = true;
        }
    }
    return false;
}

/* Initializer for a read context whose errors land in `status`. */
static exr_context_initializer_t read_initializer(ExrStatus *status)
{
    exr_context_initializer_t init = EXR_DEFAULT_CONTEXT_INITIALIZER;
    init.error_handler_fn = &capture_error;
    init.user_data = status;
    return init;
}

/* ---- writing -------------------------------------------------------------------------------- */

/* Channel layout written; the file stores channels sorted by name, so encoding matches each
 * channel by name rather than by position. `component` indexes XYZ or RGB. */
typedef struct ChannelSpec {
    const char *name;
    exr_pixel_type_t type;
    bool is_rgb;
    int component;
} ChannelSpec;

static const ChannelSpec WRITE_CHANNELS[] = {
    {"X", EXR_PIXEL_FLOAT, false, 0}, {"Y", EXR_PIXEL_FLOAT, false, 1},
    {"Z", EXR_PIXEL_FLOAT, false, 2}, {"R", EXR_PIXEL_HALF, true, 0},
    {"G", EXR_PIXEL_HALF, true, 1},   {"B", EXR_PIXEL_HALF, true, 2},
};

static const ChannelSpec *find_write_channel(const char *name)
{
    for (size_t i = 0; i < ARRAY_LEN(WRITE_CHANNELS); i++) {
        if (strcmp(WRITE_CHANNELS[i].name, name) == 0) {
            return &WRITE_CHANNELS[i];
        }
    }
    return NULL;
}

/* double -> float that saturates to +-infinity (a plain conversion of an out-of-range value is
 * undefined behaviour in C99); NaN passes through. */
static float saturate_to_float(double v)
{
    if (v > (double)FLT_MAX) {
        return INFINITY;
    }
    if (v < -(double)FLT_MAX) {
        return -INFINITY;
    }
    return (float)v;
}

/* Linear sRGB (paper eq. 5) of rows [y0, y0 + rows) into `rgb` (3 floats per pixel). */
static void fill_rgb_rows(const Image *image, int y0, int rows, float *rgb)
{
    size_t count = (size_t)rows * (size_t)image->width;
    const float *xyz = image->xyz + (size_t)y0 * (size_t)image->width * 3;
    for (size_t i = 0; i < count; i++) {
        double in[3] = {xyz[3 * i], xyz[3 * i + 1], xyz[3 * i + 2]};
        double out[3];
        color_xyz_to_linear_srgb(in, out);
        for (int c = 0; c < 3; c++) {
            rgb[3 * i + (size_t)c] = saturate_to_float(out[c]);
        }
    }
}

/* Header of the single scanline part: windows, ZIP, channels, chromaticities, metadata. */
static bool write_header(exr_context_t ctx, const Image *image, const ImageMeta *meta,
                         ExrStatus *status)
{
    int part = 0;
    if (!check(status, exr_add_part(ctx, NULL, EXR_STORAGE_SCANLINE, &part), "adding the part")) {
        return false;
    }
    if (!check(status,
               exr_initialize_required_attr_simple(ctx, part, image->width, image->height,
                                                   EXR_COMPRESSION_ZIP),
               "setting the image size")) {
        return false;
    }
    for (size_t i = 0; i < ARRAY_LEN(WRITE_CHANNELS); i++) {
        /* Radiance is perceived roughly logarithmically (pLinear = 0, the C++ default); the flag
         * only guides lossy codecs, ZIP ignores it. */
        exr_result_t rv = exr_add_channel(ctx, part, WRITE_CHANNELS[i].name,
                                          WRITE_CHANNELS[i].type, EXR_PERCEPTUALLY_LOGARITHMIC,
                                          1, 1);
        if (!check(status, rv, "adding a channel")) {
            return false;
        }
    }
    /* sRGB primaries and D65 white: describes the R, G, B channels (eq. 5's target space). */
    exr_attr_chromaticities_t chr = {0.64f, 0.33f, 0.30f, 0.60f, 0.15f, 0.06f, 0.3127f, 0.3290f};
    if (!check(status, exr_attr_set_chromaticities(ctx, part, "chromaticities", &chr),
               "setting chromaticities")) {
        return false;
    }
    for (int i = 0; meta && i < meta->count; i++) {
        ASSERT(meta->keys[i] && meta->values[i]);
        if (!check(status, exr_attr_set_string(ctx, part, meta->keys[i], meta->values[i]),
                   "setting a metadata attribute")) {
            snprintf(status->message + strlen(status->message),
                     sizeof(status->message) - strlen(status->message), " (key '%s')",
                     meta->keys[i]);
            return false;
        }
    }
    return check(status, exr_write_header(ctx), "writing the header");
}

/* Point each channel of the encoder at its interleaved source rows for the current chunk:
 * X, Y, Z straight from the image, R, G, B from `rgb` (the chunk's rows only). */
static bool bind_encode_channels(exr_encode_pipeline_t *enc, const Image *image,
                                 const exr_chunk_info_t *ci, const float *rgb, ExrStatus *status)
{
    int32_t pixel_stride = (int32_t)(3 * sizeof(float));
    int32_t line_stride = (int32_t)((size_t)image->width * 3 * sizeof(float));
    for (int c = 0; c < enc->channel_count; c++) {
        exr_coding_channel_info_t *ch = &enc->channels[c];
        const ChannelSpec *spec = find_write_channel(ch->channel_name);
        if (!spec) {
            return check(status, EXR_ERR_INVALID_ARGUMENT, "matching a channel");
        }
        const float *src = spec->is_rgb
                               ? rgb + spec->component
                               : image->xyz + (size_t)ci->start_y * (size_t)image->width * 3 +
                                     (size_t)spec->component;
        ch->encode_from_ptr = (const uint8_t *)src;
        ch->user_pixel_stride = pixel_stride;
        ch->user_line_stride = line_stride;
        ch->user_bytes_per_element = (int16_t)sizeof(float);
        ch->user_data_type = EXR_PIXEL_FLOAT;   /* the library converts to half for R, G, B */
    }
    return true;
}

/* Chunks must go out in increasing y (INCREASING_Y line order): the library refuses any other
 * order, yet exr_finish still returns success afterwards, hence every exr_encoding_run is
 * checked. */
/* OpenEXR 3.1's ZIP encoder keeps a compressed chunk that is exactly as long as the raw one
 * (it falls back to raw only when compression makes the chunk longer), but readers, OpenEXR's
 * own included, take a chunk whose stored size equals its raw size for uncompressed: such a
 * chunk reads back as garbage. It happens (a 48x36 thinfilm render's last 4 rows;
 * tests/test_image.c). This wrapper around the library's compressor stores those chunks raw,
 * as the format means them. */
typedef struct ExrCompressor {
    exr_result_t (*library)(exr_encode_pipeline_t *pipeline);
} ExrCompressor;

static exr_result_t compress_never_same_size(exr_encode_pipeline_t *enc)
{
    const ExrCompressor *compressor = enc->encoding_user_data;
    exr_result_t rv = compressor->library(enc);
    if (rv == EXR_ERR_SUCCESS && enc->compressed_bytes == enc->packed_bytes &&
        enc->compressed_buffer != enc->packed_buffer) {
        memcpy(enc->compressed_buffer, enc->packed_buffer, enc->packed_bytes);
    }
    return rv;
}

/* The library's compressor of `enc` replaced by the wrapper (after it was chosen or the
 * pipeline updated; a NULL compressor, no compression, stays NULL). */
static void wrap_compressor(exr_encode_pipeline_t *enc, ExrCompressor *compressor)
{
    if (enc->compress_fn && enc->compress_fn != compress_never_same_size) {
        compressor->library = enc->compress_fn;
        enc->compress_fn = compress_never_same_size;
    }
    enc->encoding_user_data = compressor;
}

static bool write_chunks(exr_context_t ctx, const Image *image, ExrStatus *status)
{
    const int part = 0;
    int32_t lines = 0;
    if (!check(status, exr_get_scanlines_per_chunk(ctx, part, &lines), "querying chunk size")) {
        return false;
    }
    if (lines <= 0) {
        return check(status, EXR_ERR_INVALID_ARGUMENT, "querying chunk size");
    }
    /* lines * width <= height * width when lines <= height, already allocated once. */
    int rows_max = imin(lines, image->height);
    float *rgb = malloc((size_t)rows_max * (size_t)image->width * 3 * sizeof(float));
    if (!rgb) {
        return check(status, EXR_ERR_OUT_OF_MEMORY, "allocating the RGB rows");
    }
    exr_encode_pipeline_t enc = EXR_ENCODE_PIPELINE_INITIALIZER;
    ExrCompressor compressor = {NULL};
    bool initialized = false;
    bool ok = true;
    for (int y = 0; ok && y < image->height; y += lines) {
        exr_chunk_info_t ci;
        ok = check(status, exr_write_scanline_chunk_info(ctx, part, y, &ci), "preparing a chunk");
        if (!ok) {
            break;
        }
        ASSERT(ci.start_y >= 0 && ci.height <= rows_max && ci.start_y + ci.height <= image->height);
        fill_rgb_rows(image, ci.start_y, ci.height, rgb);
        if (!initialized) {
            ok = check(status, exr_encoding_initialize(ctx, part, &ci, &enc),
                       "initialising the encoder");
            initialized = ok;
        } else {
            ok = check(status, exr_encoding_update(ctx, part, &ci, &enc), "updating the encoder");
        }
        ok = ok && bind_encode_channels(&enc, image, &ci, rgb, status);
        if (ok && y == 0) {
            ok = check(status, exr_encoding_choose_default_routines(ctx, part, &enc),
                       "choosing encoder routines");
        }
        if (ok) {
            wrap_compressor(&enc, &compressor);
        }
        ok = ok && check(status, exr_encoding_run(ctx, part, &enc), "encoding a chunk");
    }
    if (initialized) {
        exr_result_t rv = exr_encoding_destroy(ctx, &enc);
        ok = check(status, rv, "releasing the encoder") && ok;
    }
    free(rgb);
    return ok;
}

/* Library messages on a write context are dropped (see the top of this file). */
static void discard_error(exr_const_context_t ctxt, exr_result_t code, const char *msg)
{
    (void)ctxt;
    (void)code;
    (void)msg;
}

/* The output stream: our own file descriptor, so an I/O failure keeps its errno text. */
typedef struct ExrOutput {
    int fd;                 /* -1 once closed */
    int close_errno;        /* 0, or why close failed (delayed write errors show up there) */
    ExrStatus *status;
} ExrOutput;

static int64_t output_write(exr_const_context_t ctxt, void *userdata, const void *buffer,
                            uint64_t size, uint64_t offset, exr_stream_error_func_ptr_t error_cb)
{
    (void)ctxt;
    (void)error_cb;
    ExrOutput *out = userdata;
    const unsigned char *bytes = buffer;
    uint64_t done = 0;
    while (done < size) {
        ssize_t n = pwrite(out->fd, bytes + done, (size_t)(size - done), (off_t)(offset + done));
        if (n < 0 && errno == EINTR) {
            continue;
        }
        if (n <= 0) {
            ExrStatus *status = out->status;
            if (!status->have_message) {
                snprintf(status->message, sizeof(status->message), "%s",
                         n < 0 ? strerror(errno) : "the file system accepted no data");
                status->have_message = true;
            }
            return -1;
        }
        done += (uint64_t)n;
    }
    return (int64_t)done;
}

/* Called by exr_finish (also after a failure); the caller removes a failed file. */
static void output_destroy(exr_const_context_t ctxt, void *userdata, int failed)
{
    (void)ctxt;
    (void)failed;
    ExrOutput *out = userdata;
    if (out->fd >= 0 && close(out->fd) != 0) {
        out->close_errno = errno;
    }
    out->fd = -1;
}

/* Write the whole file at `file_path` (which the caller removes on failure); the context is
 * always finished. */
static bool write_file(const char *file_path, const Image *image, const ImageMeta *meta,
                       ExrStatus *status)
{
    ExrOutput out = {-1, 0, status};
    out.fd = open(file_path, O_WRONLY | O_CREAT | O_TRUNC, 0666);
    if (out.fd < 0) {
        snprintf(status->message, sizeof(status->message), "%s", strerror(errno));
        status->have_message = true;
        return check(status, EXR_ERR_FILE_ACCESS, "creating the file");
    }
    exr_context_initializer_t init = EXR_DEFAULT_CONTEXT_INITIALIZER;
    init.error_handler_fn = &discard_error;
    init.user_data = &out;
    init.write_fn = &output_write;
    init.destroy_fn = &output_destroy;
    exr_context_t ctx = NULL;
    /* With a custom stream the mode only matters in that the library adds no temporary of
     * its own: atomicity is atomicfile's job. */
    exr_result_t rv = exr_start_write(&ctx, file_path, EXR_WRITE_FILE_DIRECTLY, &init);
    bool ok = check(status, rv, "starting the file");
    if (ok) {
        ok = write_header(ctx, image, meta, status) && write_chunks(ctx, image, status);
    }
    if (ctx) {
        rv = exr_finish(&ctx);
        ok = check(status, rv, "finishing the file") && ok;
    }
    output_destroy(NULL, &out, !ok);   /* no-op unless the library never took the stream */
    if (ok && out.close_errno != 0) {
        snprintf(status->message, sizeof(status->message), "%s", strerror(out.close_errno));
        status->have_message = true;
        ok = check(status, EXR_ERR_WRITE_IO, "closing the file");
    }
    return ok;
}

bool exr_write(const char *path, const Image *image, const ImageMeta *meta, Diag *diag)
{
    ASSERT(path && image && diag);
    SrcLoc loc = srcloc_file(path);
    if (image->width <= 0 || image->height <= 0 || !image->xyz) {
        return diag_runtime(diag, &loc, "cannot write OpenEXR file: invalid image (%d x %d)",
                            image->width, image->height);
    }
    if ((size_t)image->width > EXR_MAX_WIDTH) {
        return diag_runtime(diag, &loc, "cannot write OpenEXR file: image too wide (%d pixels)",
                            image->width);
    }
    AtomicFile file;
    if (!atomic_begin(&file, path, diag)) {
        return false;
    }
    ExrStatus status;
    status_init(&status);
    if (!write_file(file.temp_path, image, meta, &status)) {
        atomic_abort(&file);
        return diag_runtime(diag, &loc, "cannot write OpenEXR file: %s failed: %s (%s)",
                            status.step, status.message,
                            exr_get_error_code_as_string(status.code));
    }
    return atomic_commit(&file, diag);
}

/* ---- reading -------------------------------------------------------------------------------- */

/* Corrupt or unsupported content is bad input (exit status 2); only allocation failure is a
 * runtime error. */
static bool report_read_failure(const char *path, const ExrStatus *status, Diag *diag)
{
    SrcLoc loc = srcloc_file(path);
    if (status->code == EXR_ERR_OUT_OF_MEMORY) {
        return diag_runtime(diag, &loc, "out of memory reading OpenEXR file (%s)",
                            status->step);
    }
    return diag_input(diag, &loc, "cannot read OpenEXR file: %s failed: %s (%s)", status->step,
                      status->message, exr_get_error_code_as_string(status->code));
}

static const char *pixel_type_name(exr_pixel_type_t type)
{
    switch (type) {
    case EXR_PIXEL_UINT:
        return "uint";
    case EXR_PIXEL_HALF:
        return "half";
    case EXR_PIXEL_FLOAT:
        return "float";
    case EXR_PIXEL_LAST_TYPE:
        break;
    }
    return "unknown";
}

/* Channels X, Y and Z must exist as half or float at full resolution; false with an input
 * error naming what is wrong. */
static bool check_xyz_channels(const char *path, const exr_attr_chlist_t *channels, Diag *diag)
{
    static const char *const NAMES[3] = {"X", "Y", "Z"};
    SrcLoc loc = srcloc_file(path);
    for (int c = 0; c < 3; c++) {
        int index = -1;
        for (int i = 0; i < channels->num_channels; i++) {
            if (strcmp(channels->entries[i].name.str, NAMES[c]) == 0) {
                index = i;
            }
        }
        if (index < 0) {
            char found[256] = "";
            size_t used = 0;
            for (int i = 0; i < channels->num_channels && used < sizeof(found); i++) {
                int n = snprintf(found + used, sizeof(found) - used, "%s%s", i ? ", " : "",
                                 channels->entries[i].name.str);
                used += n > 0 ? (size_t)n : 0;
            }
            return diag_input(diag, &loc,
                              "missing channel '%s': expected half or float channels X, Y and Z, "
                              "found %s",
                              NAMES[c], channels->num_channels > 0 ? found : "no channels");
        }
        const exr_attr_chlist_entry_t *entry = &channels->entries[index];
        if (entry->pixel_type != EXR_PIXEL_HALF && entry->pixel_type != EXR_PIXEL_FLOAT) {
            return diag_input(diag, &loc, "channel '%s' has pixel type %s, expected half or float",
                              NAMES[c], pixel_type_name(entry->pixel_type));
        }
        if (entry->x_sampling != 1 || entry->y_sampling != 1) {
            return diag_input(diag, &loc,
                              "channel '%s' is subsampled (%d x %d), expected full resolution",
                              NAMES[c], entry->x_sampling, entry->y_sampling);
        }
    }
    return true;
}

/* Point X, Y, Z at the image rows of the current chunk (decoded to float, interleaved);
 * every other channel is skipped (NULL pointer). */
static void bind_decode_channels(exr_decode_pipeline_t *dec, Image *image, int row0)
{
    static const char *const NAMES[3] = {"X", "Y", "Z"};
    for (int c = 0; c < dec->channel_count; c++) {
        exr_coding_channel_info_t *ch = &dec->channels[c];
        ch->decode_to_ptr = NULL;
        for (int k = 0; k < 3; k++) {
            if (strcmp(ch->channel_name, NAMES[k]) == 0) {
                float *dst = image->xyz + (size_t)row0 * (size_t)image->width * 3 + (size_t)k;
                ch->decode_to_ptr = (uint8_t *)dst;
                ch->user_pixel_stride = (int32_t)(3 * sizeof(float));
                ch->user_line_stride = (int32_t)((size_t)image->width * 3 * sizeof(float));
                ch->user_bytes_per_element = (int16_t)sizeof(float);
                ch->user_data_type = EXR_PIXEL_FLOAT;   /* widens half channels */
            }
        }
    }
}

/* The most bytes a chunk of `packed` bytes can decompress to: deflate (ZIP, ZIPS, and PXR24
 * after its 24-bit packing of floats) reaches at most 1032:1, OpenEXR's RLE 64:1 (a run of 128
 * bytes in 2); UINT64_MAX where the method has no simple bound (PIZ, B44, DWA). */
static uint64_t max_unpacked_size(uint8_t compression, uint64_t packed)
{
    uint64_t ratio = 0;
    switch ((exr_compression_t)compression) {
    case EXR_COMPRESSION_NONE:
        ratio = 1;
        break;
    case EXR_COMPRESSION_RLE:
        ratio = 64;
        break;
    case EXR_COMPRESSION_ZIPS:
    case EXR_COMPRESSION_ZIP:
        ratio = 1032;
        break;
    case EXR_COMPRESSION_PXR24:
        ratio = 1376;
        break;
    case EXR_COMPRESSION_PIZ:
    case EXR_COMPRESSION_B44:
    case EXR_COMPRESSION_B44A:
    case EXR_COMPRESSION_DWAA:
    case EXR_COMPRESSION_DWAB:
    case EXR_COMPRESSION_LAST_TYPE:
        return UINT64_MAX;
    }
    return packed > (UINT64_MAX - 4096) / ratio ? UINT64_MAX : ratio * packed + 4096;
}

/* A chunk must lie inside the file and not claim more decompressed bytes than its method can
 * produce: the decoder allocates both sizes before it looks at the data, so a corrupt chunk
 * table or a few bytes claiming gigabytes would otherwise cost that much memory. */
static bool chunk_is_plausible(const exr_chunk_info_t *ci, uint64_t file_size)
{
    return ci->data_offset <= file_size && ci->packed_size <= file_size - ci->data_offset &&
           ci->unpacked_size <= max_unpacked_size(ci->compression, ci->packed_size);
}

static bool read_pixels(exr_context_t ctx, const exr_attr_box2i_t *box, uint64_t file_size,
                        Image *image, ExrStatus *status)
{
    const int part = 0;
    int32_t lines = 0;
    if (!check(status, exr_get_scanlines_per_chunk(ctx, part, &lines), "querying chunk size")) {
        return false;
    }
    if (lines <= 0) {
        return check(status, EXR_ERR_FILE_BAD_HEADER, "querying chunk size");
    }
    exr_decode_pipeline_t dec = EXR_DECODE_PIPELINE_INITIALIZER;
    bool initialized = false;
    bool ok = true;
    for (int64_t y = box->min.y; ok && y <= box->max.y; y += lines) {
        exr_chunk_info_t ci;
        ok = check(status, exr_read_scanline_chunk_info(ctx, part, (int)y, &ci),
                   "locating a chunk");
        if (!ok) {
            break;
        }
        int64_t row0 = (int64_t)ci.start_y - box->min.y;
        if (row0 < 0 || ci.height < 0 || ci.height > image->height - row0) {
            ok = check(status, EXR_ERR_CORRUPT_CHUNK, "locating a chunk");
            break;
        }
        if (!chunk_is_plausible(&ci, file_size)) {
            ok = check(status, EXR_ERR_CORRUPT_CHUNK, "checking a chunk's sizes");
            break;
        }
        if (!initialized) {
            ok = check(status, exr_decoding_initialize(ctx, part, &ci, &dec),
                       "initialising the decoder");
            initialized = ok;
        } else {
            ok = check(status, exr_decoding_update(ctx, part, &ci, &dec), "updating the decoder");
        }
        if (!ok) {
            break;
        }
        bind_decode_channels(&dec, image, (int)row0);
        if (y == box->min.y) {
            ok = check(status, exr_decoding_choose_default_routines(ctx, part, &dec),
                       "choosing decoder routines");
        }
        ok = ok && check(status, exr_decoding_run(ctx, part, &dec), "decoding a chunk");
    }
    if (initialized) {
        exr_result_t rv = exr_decoding_destroy(ctx, &dec);
        ok = check(status, rv, "releasing the decoder") && ok;
    }
    return ok;
}

/* Everything after opening: structure checks (input errors with their own messages), then
 * the pixels. On failure `image` may hold an allocation the caller frees. */
static bool read_contents(const char *path, exr_context_t ctx, Image *image, ExrStatus *status,
                          Diag *diag)
{
    SrcLoc loc = srcloc_file(path);
    int parts = 0;
    if (!check(status, exr_get_count(ctx, &parts), "counting parts")) {
        return report_read_failure(path, status, diag);
    }
    if (parts != 1) {
        return diag_input(diag, &loc,
                          "multi-part OpenEXR files are not supported (the file has %d parts)",
                          parts);
    }
    exr_storage_t storage = EXR_STORAGE_LAST_TYPE;
    if (!check(status, exr_get_storage(ctx, 0, &storage), "reading the storage type")) {
        return report_read_failure(path, status, diag);
    }
    switch (storage) {
    case EXR_STORAGE_SCANLINE:
        break;
    case EXR_STORAGE_TILED:
        return diag_input(diag, &loc, "tiled OpenEXR files are not supported (expected scanlines)");
    case EXR_STORAGE_DEEP_SCANLINE:
    case EXR_STORAGE_DEEP_TILED:
        return diag_input(diag, &loc, "deep OpenEXR files are not supported");
    case EXR_STORAGE_LAST_TYPE:
        return diag_input(diag, &loc, "unknown OpenEXR storage type");
    }
    exr_attr_box2i_t box;
    if (!check(status, exr_get_data_window(ctx, 0, &box), "reading the data window")) {
        return report_read_failure(path, status, diag);
    }
    int64_t width = (int64_t)box.max.x - box.min.x + 1;
    int64_t height = (int64_t)box.max.y - box.min.y + 1;
    if (width <= 0 || height <= 0 || width > (int64_t)EXR_MAX_WIDTH || height > INT32_MAX) {
        return diag_input(diag, &loc, "unsupported data window (%d, %d) - (%d, %d)", box.min.x,
                          box.min.y, box.max.x, box.max.y);
    }
    /* A few header bytes can declare any size; the pixels are allocated before any chunk is
     * read, so the size is bounded by the largest image tristim renders. */
    if (width * height > OPTIONS_MAX_PIXELS) {
        return diag_input(diag, &loc,
                          "data window of %lld x %lld pixels is larger than the %lld pixels "
                          "tristim reads",
                          (long long)width, (long long)height, (long long)OPTIONS_MAX_PIXELS);
    }
    const exr_attr_chlist_t *channels = NULL;
    if (!check(status, exr_get_channels(ctx, 0, &channels), "reading the channel list")) {
        return report_read_failure(path, status, diag);
    }
    if (!check_xyz_channels(path, channels, diag)) {
        return false;
    }
    if (!image_init(image, (int)width, (int)height, diag)) {
        return false;
    }
    struct stat st;
    if (stat(path, &st) != 0 || st.st_size < 0) {
        return diag_input(diag, &loc, "cannot read OpenEXR file: %s", strerror(errno));
    }
    if (!read_pixels(ctx, &box, (uint64_t)st.st_size, image, status)) {
        return report_read_failure(path, status, diag);
    }
    return true;
}

bool exr_read(const char *path, Image *image, Diag *diag)
{
    ASSERT(path && image && diag);
    image->width = 0;
    image->height = 0;
    image->xyz = NULL;
    ExrStatus status;
    status_init(&status);
    exr_context_initializer_t init = read_initializer(&status);
    exr_context_t ctx = NULL;
    exr_result_t rv = exr_start_read(&ctx, path, &init);
    if (!check(&status, rv, "opening")) {
        if (ctx) {
            exr_finish(&ctx);
        }
        SrcLoc loc = srcloc_file(path);
        if (rv == EXR_ERR_FILE_ACCESS) {
            return diag_input(diag, &loc, "cannot open: %s", status.message);
        }
        if (rv == EXR_ERR_OUT_OF_MEMORY) {
            return report_read_failure(path, &status, diag);
        }
        return diag_input(diag, &loc, "not an OpenEXR file (%s)", status.message);
    }
    bool ok = read_contents(path, ctx, image, &status, diag);
    rv = exr_finish(&ctx);
    if (ok && !check(&status, rv, "closing")) {
        ok = report_read_failure(path, &status, diag);
    }
    if (!ok) {
        image_free(image);
    }
    return ok;
}

bool exr_read_string_attribute(const char *path, const char *key, char *out, size_t out_len)
{
    ASSERT(path && key && out && out_len > 0);
    out[0] = '\0';
    /* The status only absorbs the library's messages: absence is an ordinary answer here. */
    ExrStatus status;
    status_init(&status);
    exr_context_initializer_t init = read_initializer(&status);
    exr_context_t ctx = NULL;
    if (exr_start_read(&ctx, path, &init) != EXR_ERR_SUCCESS) {
        if (ctx) {
            exr_finish(&ctx);
        }
        return false;
    }
    int32_t length = 0;
    const char *value = NULL;
    bool found = exr_attr_get_string(ctx, 0, key, &length, &value) == EXR_ERR_SUCCESS && value &&
                 length >= 0 && (size_t)length < out_len;
    if (found) {
        memcpy(out, value, (size_t)length);
        out[length] = '\0';
    }
    bool closed = exr_finish(&ctx) == EXR_ERR_SUCCESS;
    if (!closed) {
        out[0] = '\0';
    }
    return found && closed;
}
