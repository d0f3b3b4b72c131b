/* compare: error of an XYZ image against a reference — the paper's RMSE (eq. 12) over the whole
 * image or a pixel rectangle, mean tristimulus values and their relative error — plus the
 * per-pixel error used for pseudo-colour maps and the merge of independent renders.
 *
 * Contract: pure functions over caller-owned Images (image.h); nothing is allocated except by
 * cmp_merge, whose result the caller owns; the report writers write only to the stream given.
 * Rectangles are [x0, x1) x [y0, y1) in pixels, pixel (0, 0) top left. Thread-safe.
 */
#ifndef SRC_COMPARE_H
#define SRC_COMPARE_H

#include <stdio.h>

#include "common.h"

struct Diag;
struct Image;
struct Scene;

#define CMP_NAME_LEN 64

typedef struct CmpRect {
    char name[CMP_NAME_LEN];
    int x0, y0, x1, y1;
} CmpRect;

typedef struct CmpStats {
    long pixels;
    double rmse;              /* eq. 12: sqrt(1/(3 Np) sum_i sum_xi (L - L_ref)^2) */
    double mean[3];           /* mean X, Y, Z of the image over the rectangle */
    double mean_ref[3];       /* ... of the reference */
    double rel_error[3];      /* |mean - mean_ref| / |mean_ref| (0 when both are 0, inf when
                                 only the reference mean is 0) */
} CmpStats;

/* Input error unless both images have the same size. */
bool cmp_check_sizes(const struct Image *image, const struct Image *reference,
                     const char *image_name, const char *reference_name, struct Diag *diag);

/* Input error unless the rectangle is non-empty and inside a width x height image. */
bool cmp_check_rect(const CmpRect *rect, int width, int height, struct Diag *diag);

/* Statistics over `rect` (already checked) of two images of equal size. */
void cmp_stats(const struct Image *image, const struct Image *reference, const CmpRect *rect,
               CmpStats *stats);

/* The whole-image rectangle, named "all". */
CmpRect cmp_full_rect(int width, int height);

/* Per-pixel error sqrt((1/3) sum_xi (L - L_ref)^2) of pixel i. */
double cmp_pixel_error(const struct Image *image, const struct Image *reference, size_t i);

/* Parse "NAME=x0,y0,x1,y1" (a --region option). False with a reason in `why`. */
bool cmp_parse_rect(const char *text, CmpRect *rect, char *why, size_t why_len);

/* Scale a rectangle given for a `from_w` x `from_h` image to a `to_w` x `to_h` one (regions of
 * a scene rendered at another resolution), rounding to whole pixels and keeping it non-empty. */
CmpRect cmp_scale_rect(const CmpRect *rect, int from_w, int from_h, int to_w, int to_h);

/* Sample-weighted mean of `count` images of equal size: out = sum w_i img_i / sum w_i, the
 * combined estimate of independent renders with w_i samples each. `out` is initialised here. */
bool cmp_merge(const struct Image *images, const double *weights, int count, struct Image *out,
               struct Diag *diag);

/* ---- pseudo-colour error maps (errormap.c, the only cairo user) -------------------------- */

/* Write a PNG of the per-pixel error of `image` against `reference` in pseudo-colour, linear
 * from 0 to `max_error` (<= 0: the largest pixel error), with a colour bar labelled with its
 * numeric range (the paper's fig. 9). Small images are enlarged by a whole factor. Atomic like
 * every output. */
bool emap_write(const char *path, const struct Image *image, const struct Image *reference,
                double max_error, struct Diag *diag);

/* The largest distance between two same-sized images' values, over every pixel and channel, in
 * units in the last place of a float (adjacent floats are 1 apart; 0: bit-identical values,
 * +0 and -0 equal). What a merge of ranges is checked by against the single render. */
uint64_t cmp_max_ulps(const struct Image *image, const struct Image *reference);

/* What an image says about `--wavelengths auto` (render_meta_read_wavelengths): the chosen
 * mode and each candidate's predicted efficiency relative to the best. count 0: not auto. */
#define CMP_MAX_MODES 8
typedef struct CmpWavelengths {
    char chosen[32];
    int count;
    char modes[CMP_MAX_MODES][32];
    double efficiency[CMP_MAX_MODES];
} CmpWavelengths;

/* The report of `tristim compare` for each rectangle (RMSE, mean XYZ of image and reference,
 * relative errors) and the whole image's cmp_max_ulps, written to `out`: an aligned text table,
 * or one JSON object with the names, the size, "max_ulps", a "regions" array (non-finite
 * numbers as null) and, when `wavelengths` is not NULL and holds auto's choice, the object
 * "wavelengths": {"chosen": mode, "candidates": [{"mode": m, "efficiency": e}, ...]}. */
void cmp_write_table(FILE *out, const char *image_name, const char *reference_name,
                     const struct Image *image, const struct Image *reference,
                     const CmpRect *rects, int count);
void cmp_write_json(FILE *out, const char *image_name, const char *reference_name,
                    const struct Image *image, const struct Image *reference,
                    const CmpRect *rects, int count, const CmpWavelengths *wavelengths);

/* The scene's regions as rectangles scaled from the camera's resolution to width x height, at
 * most `cap` of them (in scene order); returns how many. */
int cmp_scene_regions(const struct Scene *scene, int width, int height, CmpRect *out, int cap);

#endif
