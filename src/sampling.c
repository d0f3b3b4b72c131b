#include "sampling.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "diag.h"

Vec3 smp_cosine_hemisphere(float u1, float u2)
{
    /* Malley's method: uniform disk point lifted to the hemisphere. */
    float r = sqrtf(u1);
    float phi = 2.0f * PI_F * u2;
    float z = sqrtf(maxf(1.0f - u1, 0.0f));
    return v3(r * cosf(phi), r * sinf(phi), z);
}

Vec3 smp_uniform_sphere(float u1, float u2)
{
    float z = 1.0f - 2.0f * u1;
    float r = sqrtf(maxf(1.0f - z * z, 0.0f));
    float phi = 2.0f * PI_F * u2;
    return v3(r * cosf(phi), r * sinf(phi), z);
}

Vec3 smp_uniform_cone(float u1, float u2, float one_minus_cos_max)
{
    /* 1 - cos(theta) is uniform in [0, one_minus_cos_max]; sin^2 = m (2 - m) keeps precision
     * for tiny cones where cos(theta) rounds to 1. */
    float m = u1 * one_minus_cos_max;
    float cos_theta = 1.0f - m;
    float sin_theta = sqrtf(maxf(m * (2.0f - m), 0.0f));
    float phi = 2.0f * PI_F * u2;
    return v3(sin_theta * cosf(phi), sin_theta * sinf(phi), cos_theta);
}

/* The largest i in [lo, lo + n) with cdf[i] <= target, given that it lies there (cdf[lo] <=
 * target, or lo = 0; cdf[lo + n] > target, or lo + n the last segment's end). Branch-free
 * bisection: each step keeps the upper part when its first entry is <= target, by a
 * conditional move, since a branch on a random target is mispredicted every other step. */
static int bisect(const double *cdf, int lo, int n, double target)
{
    while (n > 1) {
        int half = n / 2;
        lo = cdf[lo + half] <= target ? lo + half : lo;
        n -= half;
    }
    return lo;
}

/* Segment `lo` of a bisection, moved back over trailing zero-mass segments (which only the
 * very top, target >= cdf[segments], can land on). */
static int skip_empty(const double *cdf, int lo)
{
    while (lo > 0 && cdf[lo + 1] <= cdf[lo]) {
        lo--;
    }
    return lo;
}

/* The segment i in [0, segments) of a non-decreasing table cdf[0..segments] that holds
 * `target`: the largest i with cdf[i] <= target, so cdf[i + 1] > target and the segment has
 * mass; at target >= cdf[segments] (the very top) it steps back over trailing zero-mass
 * segments, so a segment where the density vanishes is never chosen. */
static int cdf_segment(const double *cdf, int segments, double target)
{
    return skip_empty(cdf, bisect(cdf, 0, segments, target));
}

/* ---- continuous piecewise-linear distribution ------------------------------------------------ */

bool lindist_init(LinearDist *dist, const float *x, const float *f, int count, Diag *diag)
{
    memset(dist, 0, sizeof(*dist));
    if (count < 2) {
        return diag_runtime(diag, NULL, "a distribution needs at least two knots");
    }
    /* The cdf and the guide in one block, so that lindist_free releases both. */
    double *cdf = malloc(sizeof(double) * (size_t)count + sizeof(int) * (LINDIST_GUIDE + 1));
    if (!cdf) {
        return diag_runtime(diag, NULL, "out of memory");
    }
    cdf[0] = 0.0;
    for (int i = 1; i < count; i++) {
        if (!(f[i] >= 0.0f) || !(f[i - 1] >= 0.0f) || !(x[i] > x[i - 1])) {
            free(cdf);
            return diag_runtime(diag, NULL, "invalid distribution knot %d", i);
        }
        cdf[i] = cdf[i - 1] +
                 0.5 * ((double)x[i] - (double)x[i - 1]) * ((double)f[i - 1] + (double)f[i]);
    }
    *dist = lindist_view(x, f, cdf, count);
    if (!(dist->total > 0.0)) {
        lindist_free(dist);
        return diag_runtime(diag, NULL, "distribution has zero total");
    }
    int *guide = (int *)(cdf + count);
    for (int k = 0; k <= LINDIST_GUIDE; k++) {
        guide[k] = bisect(cdf, 0, count - 1, dist->total * k / LINDIST_GUIDE);
    }
    dist->guide = guide;
    dist->guide_scale = LINDIST_GUIDE / dist->total;
    return true;
}

LinearDist lindist_view(const float *x, const float *f, const double *cdf, int count)
{
    LinearDist dist = {count, x, f, cdf, cdf[count - 1], NULL, 0.0};
    return dist;
}

void lindist_free(LinearDist *dist)
{
    free((void *)dist->cdf);
    memset(dist, 0, sizeof(*dist));
}

/* Segment i with x[i] <= t < x[i+1] (clamped to [0, count - 2]). */
static int find_segment(const LinearDist *dist, double t)
{
    int lo = 0;
    int hi = dist->count - 1;
    while (hi - lo > 1) {
        int mid = (lo + hi) / 2;
        if ((double)dist->x[mid] <= t) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    return lo;
}

double lindist_cdf_at(const LinearDist *dist, double t)
{
    if (t <= (double)dist->x[0]) {
        return 0.0;
    }
    if (t >= (double)dist->x[dist->count - 1]) {
        return dist->total;
    }
    int i = find_segment(dist, t);
    double h = (double)dist->x[i + 1] - (double)dist->x[i];
    double s = t - (double)dist->x[i];
    double f0 = (double)dist->f[i];
    double slope = ((double)dist->f[i + 1] - f0) / h;
    return dist->cdf[i] + s * (f0 + 0.5 * slope * s);
}

/* cdf_segment of target in [0, total], bisecting only between the guide's entries around it
 * when there is a guide (the same segment: it is the one largest i with cdf[i] <= target). */
static int guided_segment(const LinearDist *dist, double target)
{
    const double *cdf = dist->cdf;
    int segments = dist->count - 1;
    if (dist->guide) {
        int k = (int)(target * dist->guide_scale);
        k = k < 0 ? 0 : k >= LINDIST_GUIDE ? LINDIST_GUIDE - 1 : k;
        int first = dist->guide[k];
        int last = dist->guide[k + 1];
        /* The hint is checked, so rounding in k can only cost the full bisection. */
        if (cdf[first] <= target && (last == segments - 1 || cdf[last + 1] > target)) {
            return skip_empty(cdf, bisect(cdf, first, last - first + 1, target));
        }
    }
    return cdf_segment(cdf, segments, target);
}

double lindist_invert(const LinearDist *dist, double target)
{
    if (!(target > 0.0)) {
        target = 0.0;
    }
    if (target > dist->total) {
        target = dist->total;
    }
    int i = guided_segment(dist, target);
    double h = (double)dist->x[i + 1] - (double)dist->x[i];
    double f0 = (double)dist->f[i];
    double f1 = (double)dist->f[i + 1];
    double m = target - dist->cdf[i];
    double seg = dist->cdf[i + 1] - dist->cdf[i];
    if (m > seg) {
        m = seg;
    }
    /* Solve h (f0 t + (f1 - f0) t^2 / 2) = m for t in [0, 1] in the cancellation-free form
     * t = 2 m / (h (f0 + sqrt(f0^2 + 2 (f1 - f0) m / h))). */
    if (h == 1.0) {
        /* Knots 1 nm apart (the CMF tables): dividing and multiplying by h are exact, skipped. */
        double disc = f0 * f0 + 2.0 * (f1 - f0) * m;
        if (disc < 0.0) {
            disc = 0.0;
        }
        double denom = f0 + sqrt(disc);
        double t = denom > 0.0 ? 2.0 * m / denom : 0.0;
        return (double)dist->x[i] + (t > 1.0 ? 1.0 : t);
    }
    double disc = f0 * f0 + 2.0 * (f1 - f0) * m / h;
    if (disc < 0.0) {
        disc = 0.0;
    }
    double denom = h * (f0 + sqrt(disc));
    double t = denom > 0.0 ? 2.0 * m / denom : 0.0;
    if (t > 1.0) {
        t = 1.0;
    }
    return (double)dist->x[i] + t * h;
}

double lindist_pdf(const LinearDist *dist, double t)
{
    if (t < (double)dist->x[0] || t > (double)dist->x[dist->count - 1]) {
        return 0.0;
    }
    int i = find_segment(dist, t);
    double h = (double)dist->x[i + 1] - (double)dist->x[i];
    double s = (t - (double)dist->x[i]) / h;
    double f = (double)dist->f[i] + ((double)dist->f[i + 1] - (double)dist->f[i]) * s;
    return f / dist->total;
}

/* ---- discrete distribution ------------------------------------------------------------------- */

bool discrete_init(DiscreteDist *dist, const double *weights, int count, Diag *diag)
{
    memset(dist, 0, sizeof(*dist));
    double total = 0.0;
    for (int i = 0; i < count; i++) {
        if (!(weights[i] >= 0.0) || !isfinite(weights[i])) {
            return diag_runtime(diag, NULL, "invalid weight %g at index %d", weights[i], i);
        }
        total += weights[i];
    }
    if (!(total > 0.0) || count == 0) {
        return true;  /* empty distribution */
    }
    dist->cdf = malloc(sizeof(double) * ((size_t)count + 1));
    if (!dist->cdf) {
        return diag_runtime(diag, NULL, "out of memory");
    }
    dist->count = count;
    dist->total = total;
    dist->cdf[0] = 0.0;
    double running = 0.0;
    for (int i = 0; i < count; i++) {
        running += weights[i];
        dist->cdf[i + 1] = running / total;
    }
    dist->cdf[count] = 1.0;
    return true;
}

void discrete_free(DiscreteDist *dist)
{
    free(dist->cdf);
    memset(dist, 0, sizeof(*dist));
}

int discrete_sample(const DiscreteDist *dist, float u, float *pmf)
{
    ASSERT(dist->count > 0);
    int i = cdf_segment(dist->cdf, dist->count, (double)u);
    *pmf = (float)(dist->cdf[i + 1] - dist->cdf[i]);
    return i;
}

float discrete_pmf(const DiscreteDist *dist, int i)
{
    if (i < 0 || i >= dist->count) {
        return 0.0f;
    }
    return (float)(dist->cdf[i + 1] - dist->cdf[i]);
}
