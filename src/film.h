/* film: per-pixel XYZ accumulation in double precision.
 *
 * Contract: a Film owns its sums (film_init / film_free). Pixel (x, y), 0-based from the top
 * left, accumulates a sum of XYZ sample values; film_resolve divides by the number of samples
 * per pixel into a float Image. film_add is not synchronised: during a parallel pass each pixel
 * has exactly one writer (the worker that owns its row), which keeps accumulation order — and
 * so every bit of the result — independent of the thread count.
 */
#ifndef SRC_FILM_H
#define SRC_FILM_H

#include <math.h>

#include "common.h"

struct Diag;
struct Image;

typedef struct Film {
    int width, height;
    double *sum;                 /* 3 per pixel */
    uint64_t samples_per_pixel;  /* completed passes (every pixel has the same count) */
} Film;

bool film_init(Film *film, int width, int height, struct Diag *diag);
void film_free(Film *film);

/* Add one sample's XYZ to pixel (x, y). A sample with a non-finite component is dropped and
 * false returned, so NaN or Inf can never reach a pixel (the caller counts the drops). */
static inline bool film_add(Film *film, int x, int y, const double xyz[3])
{
    if (!isfinite(xyz[0]) || !isfinite(xyz[1]) || !isfinite(xyz[2])) {
        return false;
    }
    double *p = film->sum + 3 * ((size_t)y * (size_t)film->width + (size_t)x);
    p[0] += xyz[0];
    p[1] += xyz[1];
    p[2] += xyz[2];
    return true;
}

/* Mean XYZ per pixel into `image` (initialised here, owned by the caller). A film with no
 * samples resolves to black. */
bool film_resolve(const Film *film, struct Image *image, struct Diag *diag);

/* The same into an already initialised image of the film's size. */
void film_resolve_into(const Film *film, struct Image *image);

#endif
