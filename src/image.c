#include "image.h"

#include <stdint.h>
#include <stdlib.h>

#include "diag.h"

bool image_init(Image *image, int width, int height, Diag *diag)
{
    image->width = 0;
    image->height = 0;
    image->xyz = NULL;
    if (width <= 0 || height <= 0) {
        return diag_runtime(diag, NULL, "invalid image size %d x %d", width, height);
    }
    size_t pixels = (size_t)width * (size_t)height;
    if ((size_t)height > SIZE_MAX / (size_t)width || pixels > SIZE_MAX / (3 * sizeof(float))) {
        return diag_runtime(diag, NULL, "image size %d x %d overflows memory", width, height);
    }
    float *xyz = calloc(3 * pixels, sizeof(float));
    if (!xyz) {
        return diag_runtime(diag, NULL, "out of memory allocating a %d x %d image", width,
                            height);
    }
    image->width = width;
    image->height = height;
    image->xyz = xyz;
    return true;
}

void image_free(Image *image)
{
    free(image->xyz);
    image->xyz = NULL;
    image->width = 0;
    image->height = 0;
}

void image_meta_add(ImageMeta *meta, const char *key, const char *value)
{
    ASSERT(key && value);
    if (meta->count < IMAGE_META_MAX) {
        meta->keys[meta->count] = key;
        meta->values[meta->count] = value;
        meta->count++;
    }
}
