#include "exr_util.h"

#include <criterion/criterion.h>
#include <string.h>

void eu_quiet(exr_const_context_t ctxt, exr_result_t code, const char *msg)
{
    (void)ctxt;
    (void)code;
    (void)msg;
}

/* Write a scanline EXR with the raw API: `nch` float channels named `names` (any order),
 * `types` their file types, data interleaved (nch floats per pixel). */
void eu_write_raw(const char *path, int w, int h, int nch, const char *const *names,
                  const exr_pixel_type_t *types, const float *data)
{
    exr_context_t ctx;
    exr_context_initializer_t init = EXR_DEFAULT_CONTEXT_INITIALIZER;
    init.error_handler_fn = &eu_quiet;
    int part = 0;
    cr_assert_eq(exr_start_write(&ctx, path, EXR_WRITE_FILE_DIRECTLY, &init), EXR_ERR_SUCCESS);
    cr_assert_eq(exr_add_part(ctx, NULL, EXR_STORAGE_SCANLINE, &part), EXR_ERR_SUCCESS);
    cr_assert_eq(exr_initialize_required_attr_simple(ctx, part, w, h, EXR_COMPRESSION_ZIP),
                 EXR_ERR_SUCCESS);
    for (int c = 0; c < nch; c++) {
        cr_assert_eq(exr_add_channel(ctx, part, names[c], types[c], EXR_PERCEPTUALLY_LOGARITHMIC,
                                     1, 1),
                     EXR_ERR_SUCCESS);
    }
    cr_assert_eq(exr_write_header(ctx), EXR_ERR_SUCCESS);
    int32_t lines = 0;
    cr_assert_eq(exr_get_scanlines_per_chunk(ctx, part, &lines), EXR_ERR_SUCCESS);
    exr_encode_pipeline_t enc = EXR_ENCODE_PIPELINE_INITIALIZER;
    for (int y = 0; y < h; y += lines) {
        exr_chunk_info_t ci;
        cr_assert_eq(exr_write_scanline_chunk_info(ctx, part, y, &ci), EXR_ERR_SUCCESS);
        if (y == 0) {
            cr_assert_eq(exr_encoding_initialize(ctx, part, &ci, &enc), EXR_ERR_SUCCESS);
        } else {
            cr_assert_eq(exr_encoding_update(ctx, part, &ci, &enc), EXR_ERR_SUCCESS);
        }
        for (int c = 0; c < enc.channel_count; c++) {
            exr_coding_channel_info_t *ch = &enc.channels[c];
            int k = -1;
            for (int i = 0; i < nch; i++) {
                if (strcmp(names[i], ch->channel_name) == 0) {
                    k = i;
                }
            }
            cr_assert(k >= 0);
            ch->encode_from_ptr = (const uint8_t *)(data + ((size_t)ci.start_y * (size_t)w) *
                                                               (size_t)nch + (size_t)k);
            ch->user_pixel_stride = (int32_t)(sizeof(float) * (size_t)nch);
            ch->user_line_stride = (int32_t)(sizeof(float) * (size_t)nch * (size_t)w);
            ch->user_bytes_per_element = sizeof(float);
            ch->user_data_type = EXR_PIXEL_FLOAT;
        }
        if (y == 0) {
            cr_assert_eq(exr_encoding_choose_default_routines(ctx, part, &enc), EXR_ERR_SUCCESS);
        }
        cr_assert_eq(exr_encoding_run(ctx, part, &enc), EXR_ERR_SUCCESS);
    }
    cr_assert_eq(exr_encoding_destroy(ctx, &enc), EXR_ERR_SUCCESS);
    cr_assert_eq(exr_finish(&ctx), EXR_ERR_SUCCESS);
}

