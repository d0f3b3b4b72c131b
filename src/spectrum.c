#include "spectrum.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "color.h"
#include "rng.h"
#include "sampling.h"

const char *const wl_mode_kind_names[WL_MODE_KIND_COUNT] = {
    [WL_RGB] = "rgb",
    [WL_XYZ] = "xyz",
    [WL_SPECTRAL] = "spectral",
    [WL_TRISTIMULUS] = "tristimulus",
    [WL_TRISTIMULUS_MIS] = "tristimulus-mis",
    [WL_HERO] = "hero",
    [WL_AUTO] = "auto",
};

const char *const wl_sequence_names[WL_SEQ_COUNT] = {
    [WL_SEQ_RANDOM] = "random",
    [WL_SEQ_QMC] = "qmc",
    [WL_SEQ_SAMPLER] = "sampler",
};

/* ---- wavelength modes -------------------------------------------------------------------- */

static bool mode_has_count(WavelengthModeKind kind)
{
    return kind != WL_RGB && kind != WL_XYZ && kind != WL_AUTO;
}

/* Largest count a mode accepts: its lanes must fit SPEC_MAX_LANES. */
static int mode_max_count(WavelengthModeKind kind)
{
    return kind == WL_TRISTIMULUS || kind == WL_TRISTIMULUS_MIS ? SPEC_MAX_LANES / 3
                                                                : SPEC_MAX_LANES;
}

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
                 "unknown wavelength mode '%s' (expected rgb, xyz, spectral:N, tristimulus:K, "
                 "tristimulus-mis:K, hero:N or auto)", text);
        return false;
    }
    WavelengthModeKind k = (WavelengthModeKind)kind;
    if (!mode_has_count(k)) {
        if (colon) {
            snprintf(why, why_len, "wavelength mode '%s' takes no count", wl_mode_kind_names[k]);
            return false;
        }
        mode->kind = k;
        mode->n = 0;
        return true;
    }
    if (!colon) {
        snprintf(why, why_len, "wavelength mode '%s' needs a count, e.g. '%s:%d'", text,
                 wl_mode_kind_names[k], k == WL_SPECTRAL ? 16 : (k == WL_HERO ? 4 : 1));
        return false;
    }
    char *end = NULL;
    errno = 0;
    long n = strtol(colon + 1, &end, 10);
    int max_n = mode_max_count(k);
    if (end == colon + 1 || *end != '\0' || errno == ERANGE || n < 1 || n > max_n) {
        snprintf(why, why_len, "wavelength mode '%s': expected a count in [1, %d] after '%s:'",
                 text, max_n, wl_mode_kind_names[k]);
        return false;
    }
    mode->kind = k;
    mode->n = (int)n;
    return true;
}

void wl_mode_format(const WavelengthMode *mode, char *out, size_t out_len)
{
    if (mode_has_count(mode->kind)) {
        snprintf(out, out_len, "%s:%d", wl_mode_kind_names[mode->kind], mode->n);
    } else {
        snprintf(out, out_len, "%s", wl_mode_kind_names[mode->kind]);
    }
}

int wl_mode_lane_count(const WavelengthMode *mode)
{
    switch (mode->kind) {
    case WL_RGB:
    case WL_XYZ:
        return 3;
    case WL_SPECTRAL:
    case WL_HERO:
        return mode->n;
    case WL_TRISTIMULUS:
    case WL_TRISTIMULUS_MIS:
        return 3 * mode->n;
    case WL_AUTO:
    case WL_MODE_KIND_COUNT:
        break;
    }
    ASSERT(!"bad mode");
    return 0;
}

int wl_mode_inverted_lanes(const WavelengthMode *mode)
{
    switch (mode->kind) {
    case WL_RGB:
    case WL_XYZ:
    case WL_SPECTRAL:
        return 0;
    case WL_HERO:
    case WL_TRISTIMULUS:
    case WL_TRISTIMULUS_MIS:
        return wl_mode_lane_count(mode);
    case WL_AUTO:
    case WL_MODE_KIND_COUNT:
        break;
    }
    ASSERT(!"bad mode");
    return 0;
}

int wl_mode_random_count(const WavelengthMode *mode)
{
    switch (mode->kind) {
    case WL_RGB:
    case WL_XYZ:
        return 0;
    case WL_SPECTRAL:
    case WL_HERO:
        return 1;       /* one offset; the lanes are stratified around it */
    case WL_TRISTIMULUS:
    case WL_TRISTIMULUS_MIS:
        return 3 * mode->n;   /* the paper's independent samples */
    case WL_AUTO:
    case WL_MODE_KIND_COUNT:
        break;
    }
    ASSERT(!"bad mode");
    return 0;
}

bool wl_mode_is_channels(const WavelengthMode *mode)
{
    return mode->kind == WL_RGB || mode->kind == WL_XYZ;
}

float wl_channel_wavelength(WavelengthModeKind kind, int channel)
{
    static const float rgb[3] = {611.3f, 549.1f, 464.3f};
    static const float xyz[3] = {599.0f, 555.0f, 446.0f};
    return kind == WL_RGB ? rgb[channel] : xyz[channel];
}

bool wl_sampler_init(WavelengthSampler *sampler, const WavelengthMode *mode,
                     WavelengthSequence sequence, float lo, float hi, const Color *color,
                     char *why, size_t why_len)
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
    if (mode->kind == WL_AUTO) {
        snprintf(why, why_len, "wavelength mode 'auto' is resolved to a sampled mode before "
                 "rendering");
        return false;
    }
    double integral[3];
    for (int c = 0; c < 3; c++) {
        integral[c] = color_cmf_integral(color, c, lo, hi);
        if (!(integral[c] > 0.0)) {
            snprintf(why, why_len, "colour-matching function %c is zero over %g:%g nm",
                     "xyz"[c], (double)lo, (double)hi);
            return false;
        }
    }
    memset(sampler, 0, sizeof(*sampler));
    sampler->mode = *mode;
    sampler->sequence = sequence;
    sampler->lo = lo;
    sampler->hi = hi;
    sampler->color = color;
    sampler->lane_count = wl_mode_lane_count(mode);
    sampler->k = integral[COLOR_Y];
    for (int c = 0; c < 3; c++) {
        sampler->cdf_lo[c] = lindist_cdf_at(&color->cmf_dist[c], lo);
        sampler->cdf_hi[c] = lindist_cdf_at(&color->cmf_dist[c], hi);
        sampler->integral_over_k[c] = integral[c] / sampler->k;
    }
    /* The mixture pdf and its cumulative integral on the lane grid. */
    sampler->mix_cdf[0] = 0.0;
    for (int j = 0; j < SPEC_GRID_COUNT; j++) {
        double f = 0.0;
        for (int c = 0; c < 3; c++) {
            f += (double)color->cmf_grid[c][j] / (3.0 * integral[c]);
        }
        sampler->mix_f[j] = (float)f;
        if (j > 0) {
            sampler->mix_cdf[j] = sampler->mix_cdf[j - 1] +
                                  0.5 * ((double)sampler->mix_f[j - 1] + (double)sampler->mix_f[j]);
        }
    }
    LinearDist mix = lindist_view(color->grid_lambda, sampler->mix_f, sampler->mix_cdf,
                                  SPEC_GRID_COUNT);
    sampler->mix_cdf_lo = lindist_cdf_at(&mix, lo);
    sampler->mix_cdf_hi = lindist_cdf_at(&mix, hi);
    /* Channel lanes: rgb lane c carries linear sRGB channel c, which contributes column c of
     * the inverse of eq. 5 to XYZ; xyz lane c is XYZ component c itself. */
    for (int c = 0; c < 3; c++) {
        double unit[3] = {0.0, 0.0, 0.0};
        double xyz[3];
        unit[c] = 1.0;
        color_linear_srgb_to_xyz(unit, xyz);
        for (int r = 0; r < 3; r++) {
            sampler->channel_weight[c][r] =
                mode->kind == WL_RGB ? (float)xyz[r] : (float)unit[r];
        }
    }
    return true;
}

/* Largest float below 1: uniform inputs are clamped to [0, ONE_MINUS_EPS]. */
#define ONE_MINUS_EPS 0x1.fffffep-1f

/* 2^64 / golden ratio: adding it modulo 2^64 is the golden-ratio (Weyl) recurrence
 * u_i = frac(shift + i / phi) in exact integer arithmetic. */
#define GOLDEN_STEP_64 0x9E3779B97F4A7C15ull

void wl_uniforms(const WavelengthSampler *sampler, uint64_t seed, uint64_t stream,
                 uint64_t index, Sampler *path, int first_dim, float *u)
{
    int n = wl_mode_random_count(&sampler->mode);
    switch (sampler->sequence) {
    case WL_SEQ_RANDOM:
        for (int d = 0; d < n; d++) {
            u[d] = sampler_random(path);
        }
        return;
    case WL_SEQ_SAMPLER:
        for (int d = 0; d < n; d++) {
            u[d] = sampler_get(path, first_dim + d);
        }
        return;
    case WL_SEQ_QMC:
        for (int d = 0; d < n; d++) {
            /* A random shift per (seed, stream, dimension) randomises the sequence, so the
             * estimate stays unbiased; consecutive indices then cover [0, 1) evenly. */
            uint64_t shift = rng_mix64(rng_mix64(seed ^ 0x51ED270B5F4D3C1Full) ^
                                       rng_mix64(stream) ^ ((uint64_t)d << 32));
            uint64_t x = shift + index * GOLDEN_STEP_64;
            u[d] = (float)(x >> 40) * 0x1p-24f;
        }
        return;
    case WL_SEQ_COUNT:
        break;
    }
    ASSERT(!"bad sequence");
}

/* Lane grid position of a wavelength. */
static void place_on_grid(Wavelengths *out, int i)
{
    float x = out->lambda[i] - (float)SPEC_GRID_LO;
    int j = imin(imax((int)x, 0), SPEC_GRID_COUNT - 2);
    out->grid_index[i] = j;
    out->grid_t[i] = clampf(x - (float)j, 0.0f, 1.0f);
}

static float grid_lerp(const float *grid, const Wavelengths *wl, int i)
{
    int j = wl->grid_index[i];
    return grid[j] + (grid[j + 1] - grid[j]) * wl->grid_t[i];
}

/* x clamped to [lo, hi] (lo <= hi, both positive): fmin(fmax(x, lo), hi), NaN giving lo as
 * there, without the two library calls. */
static double clamp_wavelength(double x, double lo, double hi)
{
    double above = x >= lo ? x : lo;
    return above <= hi ? above : hi;
}

/* Invert the CDF of component c restricted to [lo, hi] at uniform u. */
static float invert_cmf(const WavelengthSampler *s, int c, float u)
{
    double uu = (double)clampf(u, 0.0f, ONE_MINUS_EPS);
    double target = s->cdf_lo[c] + uu * (s->cdf_hi[c] - s->cdf_lo[c]);
    double lambda = lindist_invert(&s->color->cmf_dist[c], target);
    return (float)clamp_wavelength(lambda, (double)s->lo, (double)s->hi);
}

void wl_sample(const WavelengthSampler *sampler, const float *u, Wavelengths *out)
{
    const Color *color = sampler->color;
    int n = sampler->lane_count;
    out->count = n;
    out->channels = false;
    switch (sampler->mode.kind) {
    case WL_RGB:
    case WL_XYZ:
        out->channels = true;
        for (int c = 0; c < 3; c++) {
            out->channel[c] = c;
            out->lambda[c] = wl_channel_wavelength(sampler->mode.kind, c);
            for (int r = 0; r < 3; r++) {
                out->weight[c][r] = sampler->channel_weight[c][r];
            }
            place_on_grid(out, c);
        }
        return;
    case WL_SPECTRAL: {
        /* Stratified: lane i covers [lo + i w, lo + (i + 1) w), one shared random offset. */
        double width = ((double)sampler->hi - (double)sampler->lo) / n;
        double offset = (double)clampf(u[0], 0.0f, ONE_MINUS_EPS);
        double scale = width / sampler->k;
        for (int i = 0; i < n; i++) {
            float lambda = (float)((double)sampler->lo + width * (i + offset));
            out->lambda[i] = lambda < sampler->hi ? lambda : sampler->hi;
            place_on_grid(out, i);
            for (int c = 0; c < 3; c++) {
                out->weight[i][c] = (float)((double)grid_lerp(color->cmf_grid[c], out, i) * scale);
            }
        }
        return;
    }
    case WL_TRISTIMULUS:
    case WL_TRISTIMULUS_MIS: {
        /* Eq. 6-8: lambda = C_xi^-1(u) restricted to [lo, hi]. */
        int per = sampler->mode.n;
        bool mis = sampler->mode.kind == WL_TRISTIMULUS_MIS;
        for (int c = 0; c < 3; c++) {
            float w = (float)(sampler->integral_over_k[c] / per);
            for (int j = 0; j < per; j++) {
                int i = c * per + j;
                out->lambda[i] = invert_cmf(sampler, c, u[i]);
                place_on_grid(out, i);
                if (mis) {
                    /* Balance heuristic over the three strategies, K samples each:
                     * w_xi = f_xi / (k 3K p_mix); p_mix >= f_xi / (3 int f_xi) bounds it. */
                    float p = grid_lerp(sampler->mix_f, out, i);
                    double scale = p > 0.0f ? 1.0 / (sampler->k * 3.0 * per * (double)p) : 0.0;
                    for (int r = 0; r < 3; r++) {
                        out->weight[i][r] =
                            (float)((double)grid_lerp(color->cmf_grid[r], out, i) * scale);
                    }
                } else {
                    /* Eq. 9-11: (int f_xi / k) / K toward xi alone. */
                    out->weight[i][0] = c == 0 ? w : 0.0f;
                    out->weight[i][1] = c == 1 ? w : 0.0f;
                    out->weight[i][2] = c == 2 ? w : 0.0f;
                }
            }
        }
        return;
    }
    case WL_HERO: {
        /* u_i = frac(u + i/N) through the mixture's CDF (restricted to [lo, hi]); the restricted
         * pdf is mix_f / (C(hi) - C(lo)). */
        LinearDist mix = lindist_view(color->grid_lambda, sampler->mix_f, sampler->mix_cdf,
                                      SPEC_GRID_COUNT);
        double mass = sampler->mix_cdf_hi - sampler->mix_cdf_lo;
        double u0 = (double)clampf(u[0], 0.0f, ONE_MINUS_EPS);
        for (int i = 0; i < n; i++) {
            double ui = u0 + (double)i / n;
            ui -= floor(ui);
            double lambda = lindist_invert(&mix, sampler->mix_cdf_lo + ui * mass);
            out->lambda[i] =
                (float)clamp_wavelength(lambda, (double)sampler->lo, (double)sampler->hi);
            place_on_grid(out, i);
            float p = grid_lerp(sampler->mix_f, out, i);
            double scale = p > 0.0f ? mass / (n * sampler->k * (double)p) : 0.0;
            for (int r = 0; r < 3; r++) {
                out->weight[i][r] = (float)((double)grid_lerp(color->cmf_grid[r], out, i) * scale);
            }
        }
        return;
    }
    case WL_AUTO:
    case WL_MODE_KIND_COUNT:
        break;
    }
    ASSERT(!"bad mode");
}

double wl_measure_error(const WavelengthSampler *sampler, const Curve *curve, int samples,
                        int pixels, uint64_t seed, double mean[3], double standard_error[3])
{
    double exact[3];
    color_spectrum_to_xyz(sampler->color, curve, sampler->lo, sampler->hi, exact);
    float u[SPEC_MAX_LANES];
    Wavelengths wl;
    Spec radiance;
    double squared = 0.0;
    double sum[3] = {0.0, 0.0, 0.0};
    double sum2[3] = {0.0, 0.0, 0.0};
    for (int p = 0; p < pixels; p++) {
        Rng rng = rng_seed(seed, (uint64_t)p, 0, 0);
        uint64_t sequence = rng_mix64(rng_mix64(seed) ^ (uint64_t)p);
        double estimate[3] = {0.0, 0.0, 0.0};
        for (int i = 0; i < samples; i++) {
            Sampler path = sampler_init(SAMPLER_SOBOL, sequence, (uint64_t)i, rng, 0, NULL);
            wl_uniforms(sampler, seed, (uint64_t)p, (uint64_t)i, &path, 0, u);
            rng = path.rng;
            wl_sample(sampler, u, &wl);
            spec_from_curve(&radiance, &wl, curve, 1.0f);
            double xyz[3];
            spec_to_xyz(&wl, &radiance, xyz);
            for (int c = 0; c < 3; c++) {
                estimate[c] += xyz[c] / samples;
            }
        }
        for (int c = 0; c < 3; c++) {
            squared += (estimate[c] - exact[c]) * (estimate[c] - exact[c]);
            sum[c] += estimate[c];
            sum2[c] += estimate[c] * estimate[c];
        }
    }
    for (int c = 0; c < 3; c++) {
        mean[c] = sum[c] / pixels;
        double var = fmax(sum2[c] / pixels - mean[c] * mean[c], 0.0);
        standard_error[c] = pixels > 1 ? sqrt(var / (pixels - 1)) : 0.0;
    }
    return sqrt(squared / (3.0 * pixels));
}

void wl_single_lane(const Wavelengths *wl, int lane, float scale, Wavelengths *out)
{
    out->count = 1;
    out->channels = wl->channels;
    out->channel[0] = wl->channels ? wl->channel[lane] : 0;
    out->lambda[0] = wl->lambda[lane];
    for (int c = 0; c < 3; c++) {
        out->weight[0][c] = wl->weight[lane][c] * scale;
    }
    out->grid_index[0] = wl->grid_index[lane];
    out->grid_t[0] = wl->grid_t[lane];
}

/* A lane's share in the split choice: |throughput (w_X + w_Y + w_Z)|. */
static double lane_contribution(const Wavelengths *wl, const Spec *throughput, int i)
{
    return fabs((double)throughput->v[i] *
                ((double)wl->weight[i][0] + (double)wl->weight[i][1] + (double)wl->weight[i][2]));
}

int wl_pick_lane(const Wavelengths *wl, const Spec *throughput, float u, float *pick_pdf)
{
    double total = 0.0;
    for (int i = 0; i < wl->count; i++) {
        total += lane_contribution(wl, throughput, i);
    }
    *pick_pdf = 0.0f;
    if (!(total > 0.0)) {
        return -1;
    }
    double target = (double)u * total;
    double running = 0.0;
    int pick = -1;
    for (int i = 0; i < wl->count && running <= target; i++) {
        double c = lane_contribution(wl, throughput, i);
        if (c > 0.0) {
            pick = i;     /* the last lane with a share absorbs rounding at u -> 1 */
            running += c;
        }
    }
    *pick_pdf = (float)(lane_contribution(wl, throughput, pick) / total);
    return pick;
}

bool wl_split_plan(const Wavelengths *wl, const Spec *throughput, Sampler *path, int depth,
                   WlSplit *plan)
{
    plan->first = 0;
    plan->last = wl->count - 1;
    plan->scale = 1.0f;
    if (wl->count <= SPEC_SPLIT_ALL_LIMIT) {
        return true;
    }
    float pdf;
    int lane = wl_pick_lane(wl, throughput, sampler_vertex(path, depth, SLOT_SPLIT), &pdf);
    if (lane < 0) {
        return false;
    }
    plan->first = plan->last = lane;
    plan->scale = 1.0f / pdf;
    return true;
}

/* ---- lane values ------------------------------------------------------------------------- */

bool spec_curve_channels(const Color *color, const Curve *curve, SpectrumRole role,
                         WavelengthModeKind kind, float lo, float hi, float channels[3])
{
    ColorSpace space = kind == WL_RGB ? COLOR_SPACE_LINEAR_SRGB : COLOR_SPACE_XYZ;
    switch (role) {
    case ROLE_EMISSION:
        color_curve_channels(color, curve, COLOR_EMISSION, space, lo, hi, channels);
        return true;
    case ROLE_REFLECTANCE:
        color_curve_channels(color, curve, COLOR_REFLECTANCE, space, lo, hi, channels);
        return true;
    case ROLE_VALUE:
    case ROLE_COUNT:
        break;
    }
    return false;
}

void spec_from_curve(Spec *out, const Wavelengths *wl, const Curve *curve, float scale)
{
    out->count = wl->count;
    if (wl->channels && curve->has_channels) {
        for (int i = 0; i < wl->count; i++) {
            out->v[i] = curve->channel[wl->channel[i]] * scale;
        }
        return;
    }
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
