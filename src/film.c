#include "film.h"

#include <stdlib.h>
#include <string.h>

#include "arena.h"
#include "diag.h"
#include "image.h"

bool film_init(Film *film, int width, int height, Diag *diag)
{
    memset(film, 0, sizeof(*film));
    size_t pixels;
    if (width < 1 || height < 1 ||
        !arena_mul_ok((size_t)width, (size_t)height, &pixels) ||
        !arena_mul_ok(pixels, 3 * sizeof(double), &pixels)) {
        return diag_runtime(diag, NULL, "film of %d x %d pixels is too large", width, height);
    }
    film->sum = calloc((size_t)width * (size_t)height * 3, sizeof(double));
    if (!film->sum) {
        return diag_runtime(diag, NULL, "out of memory for a %d x %d film", width, height);
    }
    film->width = width;
    film->height = height;
    return true;
}

void film_free(Film *film)
{
    free(film->sum);
    memset(film, 0, sizeof(*film));
}

bool film_resolve(const Film *film, Image *image, Diag *diag)
{
    if (!image_init(image, film->width, film->height, diag)) {
        return false;
    }
    film_resolve_into(film, image);
    return true;
}

void film_resolve_into(const Film *film, Image *image)
{
    ASSERT(image->width == film->width && image->height == film->height);
    double inv = film->samples_per_pixel > 0 ? 1.0 / (double)film->samples_per_pixel : 0.0;
    size_t n = 3 * (size_t)film->width * (size_t)film->height;
    for (size_t i = 0; i < n; i++) {
        image->xyz[i] = (float)(film->sum[i] * inv);
    }
}
