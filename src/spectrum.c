#include "spectrum.h"

#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "color.h"

const char *const curve_kind_names[CURVE_KIND_COUNT] = {
    [CURVE_CONSTANT] = "constant",
    [CURVE_PIECEWISE] = "samples",
    [CURVE_SELLMEIER] = "sellmeier",
    [CURVE_CAUCHY] = "cauchy",
};

const char *const wl_mode_kind_names[WL_MODE_KIND_COUNT] = {
    [WL_SPECTRAL] = "spectral",
    [WL_TRISTIMULUS] = "tristimulus",
};

/* ---- curves ---------------------------------------------------------------------------- */

Curve curve_constant(float value)
{
    Curve c;
    memset(&c, 0, sizeof(c));
    c.kind = CURVE_CONSTANT;
    c.value = value;
    c.scale = 1.0f;
    return c;
}

Curve curve_piecewise(const float *lambda, const float *values, int count)
{
    ASSERT(count >= 1);
    Curve c;
    memset(&c, 0, sizeof(c));
    c.kind = CURVE_PIECEWISE;
    c.lambda = lambda;
    c.values = values;
    c.count = count;
    c.scale = 1.0f;
    if (count >= 2) {
        /* Uniform when every knot sits within 1e-4 of a step (tables at 1, 5, 10 nm). */
        double step = ((double)lambda[count - 1] - (double)lambda[0]) / (count - 1);
        bool uniform = step > 0.0;
        for (int i = 0; i < count && uniform; i++) {
            double expected = (double)lambda[0] + step * i;
            uniform = fabs((double)lambda[i] - expected) <= 1e-4 * step;
        }
        c.uniform = uniform;
        c.inv_step = uniform ? (float)(1.0 / step) : 0.0f;
    }
    return c;
}

static float eval_piecewise(const Curve *c, float lambda)
{
    int n = c->count;
    if (n == 1 || !(lambda > c->lambda[0])) {
        return c->values[0];
    }
    if (lambda >= c->lambda[n - 1]) {
        return c->values[n - 1];
    }
    int i;
    if (c->uniform) {
        i = (int)((lambda - c->lambda[0]) * c->inv_step);
        i = imin(imax(i, 0), n - 2);
        /* Rounding of the float step can put lambda just outside segment i. */
        if (lambda < c->lambda[i] && i > 0) {
            i--;
        } else if (lambda > c->lambda[i + 1] && i < n - 2) {
            i++;
        }
    } else {
        int lo = 0;
        int hi = n - 1;
        while (hi - lo > 1) {
            int mid = (lo + hi) / 2;
            if (c->lambda[mid] <= lambda) {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        i = lo;
    }
    float x0 = c->lambda[i];
    float x1 = c->lambda[i + 1];
    float t = (lambda - x0) / (x1 - x0);
    return c->values[i] + (c->values[i + 1] - c->values[i]) * t;
}

static double eval_sellmeier(const Curve *c, double lambda_nm)
{
    double l2 = (lambda_nm * 1e-3) * (lambda_nm * 1e-3);
    double n2 = 1.0;
    for (int i = 0; i < CURVE_SELLMEIER_TERMS; i++) {
        n2 += c->sellmeier_b[i] * l2 / (l2 - c->sellmeier_c[i]);
    }
    return n2 > 0.0 ? sqrt(n2) : 0.0;
}

static double eval_cauchy(const Curve *c, double lambda_nm)
{
    double l = lambda_nm * 1e-3;
    return c->cauchy_a + c->cauchy_b / (l * l);
}

float curve_eval(const Curve *curve, float lambda_nm)
{
    switch (curve->kind) {
    case CURVE_CONSTANT:
        return curve->value * curve->scale;
    case CURVE_PIECEWISE:
        return eval_piecewise(curve, lambda_nm) * curve->scale;
    case CURVE_SELLMEIER:
        return (float)eval_sellmeier(curve, lambda_nm) * curve->scale;
    case CURVE_CAUCHY:
        return (float)eval_cauchy(curve, lambda_nm) * curve->scale;
    case CURVE_KIND_COUNT:
        break;
    }
    ASSERT(!"bad curve kind");
    return 0.0f;
}

bool curve_tabulate(const Curve *curve, float *grid)
{
    if (curve->kind == CURVE_PIECEWISE) {
        for (int i = 0; i < curve->count; i++) {
            if (curve->lambda[i] != roundf(curve->lambda[i])) {
                return false;
            }
        }
    } else if (curve->kind != CURVE_CONSTANT) {
        return false;
    }
    for (int i = 0; i < SPEC_GRID_COUNT; i++) {
        grid[i] = curve_eval(curve, (float)(SPEC_GRID_LO + i));
    }
    return true;
}

void curve_range(const Curve *curve, float lo, float hi, float *min_value, float *max_value)
{
    float a = curve_eval(curve, lo);
    float b = curve_eval(curve, hi);
    float mn = fminf(a, b);
    float mx = fmaxf(a, b);
    if (curve->kind == CURVE_PIECEWISE) {
        /* Extremes of a piecewise-linear function sit at knots or at the interval ends. */
        for (int i = 0; i < curve->count; i++) {
            if (curve->lambda[i] > lo && curve->lambda[i] < hi) {
                float v = curve->values[i] * curve->scale;
                mn = fminf(mn, v);
                mx = fmaxf(mx, v);
            }
        }
    } else if (curve->kind != CURVE_CONSTANT) {
        for (float l = ceilf(lo); l < hi; l += 1.0f) {
            float v = curve_eval(curve, l);
            mn = fminf(mn, v);
            mx = fmaxf(mx, v);
        }
    }
    *min_value = mn;
    *max_value = mx;
}

/* Append the knots of a piecewise curve that lie strictly inside (lo, hi). */
static int append_knots(const Curve *c, float lo, float hi, double *out, int n)
{
    if (c->kind == CURVE_PIECEWISE) {
        for (int i = 0; i < c->count; i++) {
            if (c->lambda[i] > lo && c->lambda[i] < hi) {
                out[n++] = c->lambda[i];
            }
        }
    }
    return n;
}

static int compare_doubles(const void *a, const void *b)
{
    double x = *(const double *)a;
    double y = *(const double *)b;
    return (x > y) - (x < y);
}

static bool is_linear_between_knots(const Curve *c)
{
    return c->kind == CURVE_CONSTANT || c->kind == CURVE_PIECEWISE;
}

double curve_integrate_product(const Curve *curve, const Curve *weight, float lo, float hi)
{
    if (!(hi > lo)) {
        return 0.0;
    }
    if (is_linear_between_knots(curve) && is_linear_between_knots(weight)) {
        /* Both linear between consecutive merged knots: integrate each segment's product of two
         * linear functions exactly, h/6 (2 a0 b0 + a0 b1 + a1 b0 + 2 a1 b1). */
        int cap = 2 + (curve->kind == CURVE_PIECEWISE ? curve->count : 0) +
                  (weight->kind == CURVE_PIECEWISE ? weight->count : 0);
        double *a = malloc(sizeof(double) * (size_t)cap);
        if (a) {
            int n = 0;
            a[n++] = lo;
            a[n++] = hi;
            n = append_knots(curve, lo, hi, a, n);
            n = append_knots(weight, lo, hi, a, n);
            qsort(a, (size_t)n, sizeof(double), compare_doubles);
            double sum = 0.0;
            for (int i = 0; i + 1 < n; i++) {
                double x0 = a[i];
                double x1 = a[i + 1];
                if (!(x1 > x0)) {
                    continue;  /* a knot shared by both curves */
                }
                double f0 = curve_eval(curve, (float)x0);
                double f1 = curve_eval(curve, (float)x1);
                double g0 = curve_eval(weight, (float)x0);
                double g1 = curve_eval(weight, (float)x1);
                sum += (x1 - x0) / 6.0 * (2 * f0 * g0 + f0 * g1 + f1 * g0 + 2 * f1 * g1);
            }
            free(a);
            return sum;
        }
    }
    /* Composite Simpson with 0.1 nm steps (analytic dispersion formulas are smooth). */
    int steps = (int)ceil(((double)hi - (double)lo) / 0.1);
    steps += steps % 2;
    double h = ((double)hi - (double)lo) / steps;
    double sum = 0.0;
    for (int i = 0; i <= steps; i++) {
        double x = (double)lo + h * i;
        double w = (i == 0 || i == steps) ? 1.0 : (i % 2 ? 4.0 : 2.0);
        sum += w * (double)curve_eval(curve, (float)x) * (double)curve_eval(weight, (float)x);
    }
    return sum * h / 3.0;
}

/* ---- wavelength modes -------------------------------------------------------------------- */

bool wl_mode_parse(const char *text, WavelengthMode *mode, char *why, size_t why_len)
{
    const char *colon = strchr(text, ':');
    size_t name_len = colon ? (size_t)(colon - text) : strlen(text);
    int kind = -1;
    for (int k = 0; k < WL_MODE_KIND_COUNT; k++) {
        if (strlen(wl_mode_kind_names[k]) == name_len &&
            strncmp(text, wl_mode_kind_names[k], name_len) == 0) {
            kind = k;
        }
    }
    if (kind < 0) {
        snprintf(why, why_len,
                 "unknown wavelength mode '%s' (expected spectral:N or tristimulus:K)", text);
        return false;
    }
    if (!colon) {
        snprintf(why, why_len, "wavelength mode '%s' needs a count, e.g. '%s:%d'", text,
                 wl_mode_kind_names[kind], kind == WL_SPECTRAL ? 16 : 1);
        return false;
    }
    char *end = NULL;
    errno = 0;
    long n = strtol(colon + 1, &end, 10);
    int max_n = kind == WL_SPECTRAL ? SPEC_MAX_LANES : SPEC_MAX_LANES / 3;
    if (end == colon + 1 || *end != '\0' || errno == ERANGE || n < 1 || n > max_n) {
        snprintf(why, why_len, "wavelength mode '%s': expected a count in [1, %d] after '%s:'",
                 text, max_n, wl_mode_kind_names[kind]);
        return false;
    }
    mode->kind = (WavelengthModeKind)kind;
    mode->n = (int)n;
    return true;
}

void wl_mode_format(const WavelengthMode *mode, char *out, size_t out_len)
{
    snprintf(out, out_len, "%s:%d", wl_mode_kind_names[mode->kind], mode->n);
}

int wl_mode_lane_count(const WavelengthMode *mode)
{
    switch (mode->kind) {
    case WL_SPECTRAL:
        return mode->n;
    case WL_TRISTIMULUS:
        return 3 * mode->n;
    case WL_MODE_KIND_COUNT:
        break;
    }
    ASSERT(!"bad mode");
    return 0;
}

int wl_mode_random_count(const WavelengthMode *mode)
{
    switch (mode->kind) {
    case WL_SPECTRAL:
        return 1;
    case WL_TRISTIMULUS:
        return 3 * mode->n;
    case WL_MODE_KIND_COUNT:
        break;
    }
    ASSERT(!"bad mode");
    return 0;
}

bool wl_sampler_init(WavelengthSampler *sampler, const WavelengthMode *mode, float lo, float hi,
                     const Color *color, char *why, size_t why_len)
{
    if (!(lo < hi) || !isfinite(lo) || !isfinite(hi)) {
        snprintf(why, why_len, "wavelength range %g:%g is empty", (double)lo, (double)hi);
        return false;
    }
    if (lo < color->table_lo || hi > color->table_hi) {
        snprintf(why, why_len,
                 "wavelength range %g:%g nm lies outside the colour-matching functions' %g:%g nm",
                 (double)lo, (double)hi, (double)color->table_lo, (double)color->table_hi);
        return false;
    }
    for (int c = 0; c < 3; c++) {
        if (!(color_cmf_integral(color, c, lo, hi) > 0.0)) {
            snprintf(why, why_len, "colour-matching function %c is zero over %g:%g nm",
                     "xyz"[c], (double)lo, (double)hi);
            return false;
        }
    }
    memset(sampler, 0, sizeof(*sampler));
    sampler->mode = *mode;
    sampler->lo = lo;
    sampler->hi = hi;
    sampler->color = color;
    sampler->lane_count = wl_mode_lane_count(mode);
    sampler->k = color_cmf_integral(color, COLOR_Y, lo, hi);
    for (int c = 0; c < 3; c++) {
        sampler->cdf_lo[c] = lindist_cdf_at(&color->cmf_dist[c], lo);
        sampler->cdf_hi[c] = lindist_cdf_at(&color->cmf_dist[c], hi);
        sampler->integral_over_k[c] = color_cmf_integral(color, c, lo, hi) / sampler->k;
    }
    return true;
}

/* Largest float below 1: uniform inputs are clamped to [0, ONE_MINUS_EPS]. */
#define ONE_MINUS_EPS 0x1.fffffep-1f

void wl_sample(const WavelengthSampler *sampler, const float *u, Wavelengths *out)
{
    const Color *color = sampler->color;
    int n = sampler->lane_count;
    out->count = n;
    switch (sampler->mode.kind) {
    case WL_SPECTRAL: {
        /* Stratified: lane i covers [lo + i w, lo + (i + 1) w), one shared random offset. */
        double width = ((double)sampler->hi - (double)sampler->lo) / n;
        double offset = (double)fminf(fmaxf(u[0], 0.0f), ONE_MINUS_EPS);
        for (int i = 0; i < n; i++) {
            float lambda = (float)((double)sampler->lo + width * (i + offset));
            out->lambda[i] = lambda < sampler->hi ? lambda : sampler->hi;
        }
        break;
    }
    case WL_TRISTIMULUS: {
        /* Eq. 6-8: lambda = C_xi^-1(u) restricted to [lo, hi]; eq. 9-11: each lane of component
         * xi contributes (int f_xi / k) / K of its radiance to xi alone. */
        int per = sampler->mode.n;
        for (int c = 0; c < 3; c++) {
            float w = (float)(sampler->integral_over_k[c] / per);
            for (int j = 0; j < per; j++) {
                int i = c * per + j;
                double uu = (double)fminf(fmaxf(u[i], 0.0f), ONE_MINUS_EPS);
                double target = sampler->cdf_lo[c] + uu * (sampler->cdf_hi[c] - sampler->cdf_lo[c]);
                double lambda = lindist_invert(&color->cmf_dist[c], target);
                lambda = fmin(fmax(lambda, (double)sampler->lo), (double)sampler->hi);
                out->lambda[i] = (float)lambda;
                out->weight[i][0] = c == 0 ? w : 0.0f;
                out->weight[i][1] = c == 1 ? w : 0.0f;
                out->weight[i][2] = c == 2 ? w : 0.0f;
            }
        }
        break;
    }
    case WL_MODE_KIND_COUNT:
        ASSERT(!"bad mode");
        break;
    }
    for (int i = 0; i < n; i++) {
        float x = out->lambda[i] - (float)SPEC_GRID_LO;
        int j = imin(imax((int)x, 0), SPEC_GRID_COUNT - 2);
        out->grid_index[i] = j;
        out->grid_t[i] = clampf(x - (float)j, 0.0f, 1.0f);
    }
    if (sampler->mode.kind == WL_SPECTRAL) {
        /* weight_i = cmf(lambda_i) (hi - lo) / (N k): the stratified estimate of eq. 2-4. */
        double scale = ((double)sampler->hi - (double)sampler->lo) / n / sampler->k;
        for (int c = 0; c < 3; c++) {
            const float *g = color->cmf_grid[c];
            for (int i = 0; i < n; i++) {
                int j = out->grid_index[i];
                float f = g[j] + (g[j + 1] - g[j]) * out->grid_t[i];
                out->weight[i][c] = (float)((double)f * scale);
            }
        }
    }
}

/* ---- lane values ------------------------------------------------------------------------- */

void spec_from_curve(Spec *out, const Wavelengths *wl, const Curve *curve, float scale)
{
    out->count = wl->count;
    if (curve->kind == CURVE_CONSTANT) {
        float v = curve->value * curve->scale * scale;
        for (int i = 0; i < wl->count; i++) {
            out->v[i] = v;
        }
        return;
    }
    if (curve->grid) {
        const float *g = curve->grid;
        for (int i = 0; i < wl->count; i++) {
            int j = wl->grid_index[i];
            out->v[i] = (g[j] + (g[j + 1] - g[j]) * wl->grid_t[i]) * scale;
        }
        return;
    }
    for (int i = 0; i < wl->count; i++) {
        out->v[i] = curve_eval(curve, wl->lambda[i]) * scale;
    }
}

void spec_to_xyz(const Wavelengths *wl, const Spec *radiance, double xyz[3])
{
    double x = 0.0;
    double y = 0.0;
    double z = 0.0;
    for (int i = 0; i < wl->count; i++) {
        double l = (double)radiance->v[i];
        x += l * (double)wl->weight[i][0];
        y += l * (double)wl->weight[i][1];
        z += l * (double)wl->weight[i][2];
    }
    xyz[0] = x;
    xyz[1] = y;
    xyz[2] = z;
}
