/* sampling: warps from the unit square to directions, and 1D distributions.
 *
 * Contract: warps are pure functions of their uniform inputs u in [0, 1). LinearDist is a
 * continuous pdf proportional to a piecewise-linear non-negative function over borrowed knots,
 * sampled by exact inversion of its piecewise-quadratic CDF; DiscreteDist picks an index with
 * probability proportional to non-negative weights. Both own their cumulative arrays (built with
 * _init, released with _free) and are read-only (thread-safe) afterwards.
 */
#ifndef SRC_SAMPLING_H
#define SRC_SAMPLING_H

#include "common.h"
#include "vecmath.h"

struct Diag;

/* Cosine-weighted direction about +z; pdf = cos(theta) / pi. */
Vec3 smp_cosine_hemisphere(float u1, float u2);
static inline float smp_cosine_hemisphere_pdf(float cos_theta)
{
    return cos_theta > 0.0f ? cos_theta * INV_PI_F : 0.0f;
}

/* Uniform direction on the unit sphere; pdf = 1 / (4 pi). */
Vec3 smp_uniform_sphere(float u1, float u2);
#define SMP_UNIFORM_SPHERE_PDF (1.0f / (4.0f * PI_F))

/* Uniform direction in the cone about +z with half-angle theta_max, given as
 * one_minus_cos_max = 1 - cos(theta_max) in (0, 2] (passed this way to keep precision for tiny
 * cones); pdf = 1 / (2 pi one_minus_cos_max). */
Vec3 smp_uniform_cone(float u1, float u2, float one_minus_cos_max);

/* Power heuristic (beta = 2) weight of a strategy with pdf a against one with pdf b. */
static inline float smp_power_heuristic(float a, float b)
{
    if (a <= 0.0f) {
        return 0.0f;
    }
    if (!(b > 0.0f)) {
        return 1.0f;
    }
    /* Written as 1 / (1 + (b/a)^2) so huge or tiny pdfs cannot overflow. */
    float r = b / a;
    return 1.0f / (1.0f + r * r);
}

/* ---- continuous piecewise-linear distribution ------------------------------------------------ */

typedef struct LinearDist {
    int count;                  /* knots */
    const float *x;             /* borrowed, strictly increasing */
    const float *f;             /* borrowed, >= 0 */
    const double *cdf;          /* cdf[i] = int_{x0}^{x_i} f, cdf[0] = 0; owned when built by
                                   lindist_init, borrowed in a view (lindist_view) */
    double total;               /* cdf[count - 1] */
    const int *guide;           /* NULL in a view; lindist_init's, owned with the cdf: guide[k] =
                                   the segment of target k total / LINDIST_GUIDE, so an inversion
                                   bisects only between two neighbouring entries */
    double guide_scale;         /* LINDIST_GUIDE / total */
} LinearDist;

/* Entries of a LinearDist's guide, less one. */
#define LINDIST_GUIDE 128

/* Build the cumulative table. False (Diag error) on OOM, negative values or zero total. */
bool lindist_init(LinearDist *dist, const float *x, const float *f, int count,
                  struct Diag *diag);
void lindist_free(LinearDist *dist);

/* A distribution over caller-owned arrays, `cdf` precomputed by the caller (cumulative
 * trapezoid sums of f over x, as lindist_init computes them). Never pass a view to
 * lindist_free. */
LinearDist lindist_view(const float *x, const float *f, const double *cdf, int count);

/* Integral of the function from x[0] to t (t clamped to the knot range). */
double lindist_cdf_at(const LinearDist *dist, double t);

/* The t with lindist_cdf_at(t) = target, target in [0, total]; exact inversion of the
 * quadratic within a segment, never returning a point where the pdf is zero inside a zero-mass
 * run. Result lies in [x[0], x[count-1]]. */
double lindist_invert(const LinearDist *dist, double target);

/* Pdf (normalised over the whole knot range) at t. */
double lindist_pdf(const LinearDist *dist, double t);

/* ---- discrete distribution ------------------------------------------------------------------- */

typedef struct DiscreteDist {
    int count;
    double *cdf;                /* owned, count + 1 entries, cdf[0] = 0, cdf[count] = 1 */
    double total;               /* sum of the weights */
} DiscreteDist;

/* Build from weights (>= 0, finite). A zero total gives an empty distribution (count 0). */
bool discrete_init(DiscreteDist *dist, const double *weights, int count, struct Diag *diag);
void discrete_free(DiscreteDist *dist);

/* Index with probability weight_i / total; *pmf receives that probability. count must be > 0. */
int discrete_sample(const DiscreteDist *dist, float u, float *pmf);

/* Probability of index i. */
float discrete_pmf(const DiscreteDist *dist, int i);

#endif
