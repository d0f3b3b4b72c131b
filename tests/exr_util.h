/* exr_util: write EXR files with the raw OpenEXR C API, independently of src/image_exr.c, so
 * tests can build files the renderer would never write (tests only). */
#ifndef TESTS_EXR_UTIL_H
#define TESTS_EXR_UTIL_H

#include <openexr.h>

/* An error handler that prints nothing (for files expected to fail). */
void eu_quiet(exr_const_context_t ctxt, exr_result_t code, const char *msg);

/* Write a scanline EXR: `nch` channels named `names` (any order), `types` their file types,
 * data interleaved (nch floats per pixel). Asserts success. */
void eu_write_raw(const char *path, int w, int h, int nch, const char *const *names,
                  const exr_pixel_type_t *types, const float *data);

#endif
