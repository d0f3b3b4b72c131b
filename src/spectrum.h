/* spectrum: the lane abstraction (wavelength bundles and per-lane values).
 *
 * This is the only module that loops over lanes. A camera sample (PT) or a pass (PPM) draws one
 * `Wavelengths` bundle: per lane a wavelength in nm (or, in the three-channel modes, a channel
 * index) and the lane's weight toward X, Y and Z. Light transport carries `Spec` values (one float
 * per lane: radiance, throughput, reflectance) and never looks at how the lanes were made; the
 * film turns a radiance `Spec` into XYZ as  XYZ = sum_i L_i * weight_i  (spec_to_xyz).
 *
 * Wavelength modes differ only in how lanes are created and weighted (wl_sample):
 *   rgb, xyz       three channel lanes; every spectrum was converted to channel values before
 *                  rendering (SpectrumRole); lane c weighs column c of M^-1 (rgb, the inverse of
 *                  paper eq. 5) or the unit vector e_c (xyz).
 *   spectral:N     N wavelengths stratified over [lo, hi) with one random offset per bundle,
 *                  weight_i = f(lambda_i) (hi - lo) / (N k).
 *   tristimulus:K  the paper's method (eqs. 6-11): K lanes per component xi in {x, y, z}, each
 *                  drawn independently from P_xi = f_xi / int f_xi by exact CDF inversion;
 *                  a lane of component xi weighs (int f_xi / k) / K toward xi only.
 *   tristimulus-mis:K  the same 3K lanes, each weighing f_xi(l) / (k 3K p_mix(l)) toward every
 *                  xi: the balance heuristic over the three CMF pdfs, p_mix = (P_x+P_y+P_z)/3.
 *   hero:N         N lanes stratified in the CDF of p_mix, u_i = frac(u + i/N), each weighing
 *                  f_xi(l_i) / (N k p_mix(l_i)) toward every xi.
 * with k = int ybar over the range. CMFs are piecewise linear between their 1 nm table entries,
 * so every integral above is exact for that model.
 *
 * Spectral curves (`Curve`) are the curve module's; here they are only evaluated at lanes
 * (spec_from_curve).
 *
 * Everything here is reentrant; nothing allocates. Wavelengths and Spec are large fixed arrays
 * (SPEC_MAX_LANES); only the first `count` entries are meaningful, so a 3-lane path never pays
 * for 400 lanes. Pass them by pointer.
 */
#ifndef SRC_SPECTRUM_H
#define SRC_SPECTRUM_H

#include <math.h>

#include "common.h"
#include "curve.h"
#include "sampler.h"

struct Color;

/* Upper bound on lanes per bundle (spectral:400 is the paper's densest mode). */
#define SPEC_MAX_LANES 512

/* ---- wavelength modes and lane bundles ---------------------------------------------------- */

typedef enum WavelengthModeKind {
    WL_RGB,              /* three channel lanes: linear sRGB (the paper's "RGB") */
    WL_XYZ,              /* three channel lanes: CIE XYZ (the paper's "XYZ") */
    WL_SPECTRAL,         /* spectral:N */
    WL_TRISTIMULUS,      /* tristimulus:K, the paper's method */
    WL_TRISTIMULUS_MIS,  /* tristimulus-mis:K: the same lanes, balance-heuristic weights */
    WL_HERO,             /* hero:N: N lanes stratified in the CDF of the CMF mixture */
    WL_AUTO,             /* auto: the render picks one of the modes above by a pilot
                            (wl_auto.h); never sampled itself */
    WL_MODE_KIND_COUNT
} WavelengthModeKind;

extern const char *const wl_mode_kind_names[WL_MODE_KIND_COUNT];

typedef struct WavelengthMode {
    WavelengthModeKind kind;
    int n;          /* spectral, hero: lanes; tristimulus(-mis): lanes per component; else 0 */
} WavelengthMode;

/* Parse "rgb", "xyz", "spectral:N", "tristimulus:K", "tristimulus-mis:K", "hero:N" or "auto". On
 * failure writes a human-readable reason (what was expected) into `why` and returns false. */
bool wl_mode_parse(const char *text, WavelengthMode *mode, char *why, size_t why_len);

/* Canonical text of a mode, e.g. "tristimulus:1", "rgb". */
void wl_mode_format(const WavelengthMode *mode, char *out, size_t out_len);

/* Lanes a bundle of this mode carries (not for auto, which is resolved before sampling). */
int wl_mode_lane_count(const WavelengthMode *mode);

/* Lanes wl_sample draws by inverting a CDF (a search per lane): 3K for tristimulus(-mis):K, N
 * for hero:N, 0 for spectral:N (stratified, no search) and the channel modes. Counted work for
 * wavelengths auto's cost model. */
int wl_mode_inverted_lanes(const WavelengthMode *mode);

/* How many uniform numbers wl_sample consumes for this mode (0 for rgb and xyz). */
int wl_mode_random_count(const WavelengthMode *mode);

/* True for the three-channel modes, whose lanes carry channels rather than wavelengths and
 * which are not spectrally correct. */
bool wl_mode_is_channels(const WavelengthMode *mode);

/* Where each bundle's uniforms come from (wl_uniforms). */
typedef enum WavelengthSequence {
    WL_SEQ_RANDOM,   /* independent uniforms from the sample's PCG stream (the paper) */
    WL_SEQ_QMC,      /* per dimension a golden-ratio (Weyl) sequence over the sample index,
                        with a random shift per pixel (or pass) and dimension */
    WL_SEQ_SAMPLER,  /* dimensions of the path sampler's sequence (sampler.h): with the Sobol'
                        sampler, low-discrepancy jointly with the pixel and path dimensions */
    WL_SEQ_COUNT
} WavelengthSequence;

extern const char *const wl_sequence_names[WL_SEQ_COUNT];

/* Everything needed to draw bundles of one mode over one range; built once per render and then
 * shared read-only by all threads. Borrows `color`, which must outlive it. Plain data: it may be
 * copied. */
typedef struct WavelengthSampler {
    WavelengthMode mode;
    WavelengthSequence sequence;
    float lo, hi;                 /* nm */
    const struct Color *color;
    int lane_count;
    double k;                     /* int ybar over [lo, hi] */
    double integral_over_k[3];    /* int f_xi / k over [lo, hi] (the paper's exact constant) */
    double cdf_lo[3], cdf_hi[3];  /* unnormalised CMF CDFs at lo and hi (range restriction) */
    /* p_mix = (P_x + P_y + P_z) / 3 with P_xi = f_xi / int_lo^hi f_xi, on the lane grid (exact:
     * the CMFs are linear between whole nanometres), and its cumulative integral. */
    float mix_f[SPEC_GRID_COUNT];
    double mix_cdf[SPEC_GRID_COUNT];
    double mix_cdf_lo, mix_cdf_hi;
    float channel_weight[3][3];   /* rgb/xyz: weight of channel lane c toward X, Y, Z */
} WavelengthSampler;

/* Validate mode against range and color tables. Returns false with a reason in `why` (also for
 * auto: the render resolves it to a sampled mode first). */
bool wl_sampler_init(WavelengthSampler *sampler, const WavelengthMode *mode,
                     WavelengthSequence sequence, float lo, float hi, const struct Color *color,
                     char *why, size_t why_len);

/* Representative wavelength (nm) of channel lane c in rgb and xyz modes, where a curve that is
 * not converted to channels (e.g. an index of refraction) is evaluated: rgb uses the dominant
 * wavelengths of the sRGB primaries (611, 549, 464 nm), xyz the peaks of x, y, z bar (599, 555,
 * 446 nm). */
float wl_channel_wavelength(WavelengthModeKind kind, int channel);

/* A lane bundle: lane i has wavelength lambda[i] (nm) and weight[i][0..2] toward X, Y, Z;
 * grid_index[i] and grid_t[i] place lambda[i] on the lane grid (lambda = SPEC_GRID_LO +
 * grid_index + grid_t, t in [0, 1]) so tabulated curves evaluate without a search. In channel
 * modes (`channels`), lane i is channel channel[i] (i itself, until a split) and lambda[i] its
 * representative wavelength. */
typedef struct Wavelengths {
    int count;
    bool channels;
    int channel[3];               /* channel modes: lane i carries channel channel[i] */
    float lambda[SPEC_MAX_LANES];
    float weight[SPEC_MAX_LANES][3];
    int grid_index[SPEC_MAX_LANES];
    float grid_t[SPEC_MAX_LANES];
} Wavelengths;

/* The uniforms of bundle number `index` (the pixel's sample, or the pass) of stream `stream`
 * (the pixel, or 0 for a pass-wide bundle): wl_mode_random_count of them into u. RANDOM draws
 * them with sampler_random from `path`; QMC derives them from (seed, stream, dimension) and
 * `index` alone and leaves `path` untouched; SAMPLER takes dimensions first_dim, first_dim + 1,
 * ... of `path`. */
void wl_uniforms(const WavelengthSampler *sampler, uint64_t seed, uint64_t stream,
                 uint64_t index, Sampler *path, int first_dim, float *u);

/* Draw a bundle from `u` (wl_mode_random_count(mode) uniforms in [0, 1)). */
void wl_sample(const WavelengthSampler *sampler, const float *u, Wavelengths *out);

/* The spectral part of the error alone, measured in the wavelength domain: `pixels`
 * independent pixels (streams) each average `samples` bundles of the XYZ estimate of radiance
 * `curve`; returns the RMSE (eq. 12) of those pixel estimates against the exact XYZ and stores
 * the pixels' mean XYZ and its standard error (for unbiasedness checks). The bench and the
 * tests use it to rank the modes on real spectra. */
double wl_measure_error(const WavelengthSampler *sampler, const Curve *curve, int samples,
                        int pixels, uint64_t seed, double mean[3], double standard_error[3]);

/* How a spectrum is turned into channel values in the rgb and xyz modes (render setup prepares
 * one curve set per role; in the spectral modes all roles share the same curves). */
typedef enum SpectrumRole {
    ROLE_EMISSION,     /* radiance: converted as COLOR_EMISSION (its tristimulus values) */
    ROLE_REFLECTANCE,  /* reflectance: converted as COLOR_REFLECTANCE (relative to a perfect
                          white under D65, clamped to [0, 1]) */
    ROLE_VALUE,        /* any other pointwise quantity (index of refraction, ...): evaluated
                          at the channel's representative wavelength */
    ROLE_COUNT
} SpectrumRole;

/* Channel values of `curve` used in `role`, for the channel mode `kind` (linear sRGB for rgb,
 * XYZ for xyz), over [lo, hi] nm: color_curve_channels with the matching quantity and space.
 * False for ROLE_VALUE, which keeps per-wavelength evaluation. */
bool spec_curve_channels(const struct Color *color, const Curve *curve, SpectrumRole role,
                         WavelengthModeKind kind, float lo, float hi, float channels[3]);

/* The render's prepared spectra: for each role, an array indexed like Scene.spectra. */
typedef struct CurveSet {
    const Curve *by_role[ROLE_COUNT];
} CurveSet;

/* Per-lane values (radiance, throughput, reflectance, ...). */
typedef struct Spec {
    int count;
    float v[SPEC_MAX_LANES];
} Spec;

/* The one-lane Spec holding lane `lane` of `s` times `scale`. */
static inline void spec_single_lane(Spec *out, const Spec *s, int lane, float scale)
{
    out->count = 1;
    out->v[0] = s->v[lane] * scale;
}

/* ---- splitting a bundle at a dispersive event ----------------------------------------------
 *
 * Where the lanes' refracted directions differ, a bundle cannot stay together. Policy:
 *   - up to SPEC_SPLIT_ALL_LIMIT lanes (every tristimulus:K up to K = 5, rgb, xyz, hero:N and
 *     spectral:N up to N = 16): the path splits into one single-lane path per lane, each with
 *     its own weights (exact: no added variance, costs one path per lane from there on);
 *   - more lanes (spectral:400): one lane is kept, chosen with probability proportional to its
 *     contribution s_i = throughput_i (w_iX + w_iY + w_iZ), and its weights are divided by
 *     that probability (unbiased; the others end).
 * A single-lane bundle never splits again. */
#define SPEC_SPLIT_ALL_LIMIT 16

/* The single-lane bundle of lane `lane` of `wl`, its X, Y, Z weights multiplied by `scale`. */
void wl_single_lane(const Wavelengths *wl, int lane, float scale, Wavelengths *out);

/* Choose one lane from uniform u with probability proportional to its contribution
 * throughput_i (w_iX + w_iY + w_iZ); *pick_pdf receives that probability. -1 when every lane's
 * contribution is zero. */
int wl_pick_lane(const Wavelengths *wl, const Spec *throughput, float u, float *pick_pdf);

/* Which lanes go on after a split, under the policy above: lanes first..last, their weights
 * (and throughput) multiplied by `scale`. For more than SPEC_SPLIT_ALL_LIMIT lanes one uniform
 * (the SLOT_SPLIT number of vertex `depth` of `path`, drawn only then) picks the lane. False
 * when no lane carries anything. */
typedef struct WlSplit {
    int first, last;
    float scale;
} WlSplit;

bool wl_split_plan(const Wavelengths *wl, const Spec *throughput, Sampler *path, int depth,
                   WlSplit *plan);

/* Evaluate `curve` at every lane of `wl`, times `scale` (channel lanes read curve->channel
 * when the curve has channel values). */
void spec_from_curve(Spec *out, const Wavelengths *wl, const Curve *curve, float scale);

static inline void spec_fill(Spec *s, int count, float value)
{
    s->count = count;
    for (int i = 0; i < count; i++) {
        s->v[i] = value;
    }
}
static inline void spec_copy(Spec *dst, const Spec *src)
{
    dst->count = src->count;
    for (int i = 0; i < src->count; i++) {
        dst->v[i] = src->v[i];
    }
}
/* out = a * s (out may not alias a) */
static inline void spec_scaled(Spec *out, const Spec *a, float s)
{
    out->count = a->count;
    for (int i = 0; i < a->count; i++) {
        out->v[i] = a->v[i] * s;
    }
}
/* a *= b */
static inline void spec_mul(Spec *a, const Spec *b)
{
    for (int i = 0; i < a->count; i++) {
        a->v[i] *= b->v[i];
    }
}
/* a *= s */
static inline void spec_scale(Spec *a, float s)
{
    for (int i = 0; i < a->count; i++) {
        a->v[i] *= s;
    }
}
/* acc += a * b * s */
static inline void spec_add_product(Spec *acc, const Spec *a, const Spec *b, float s)
{
    for (int i = 0; i < acc->count; i++) {
        acc->v[i] += a->v[i] * b->v[i] * s;
    }
}
/* Largest lane value (>= 0). Written with a comparison, not fmaxf, which is a libm call in
 * standard C mode; a NaN lane is skipped either way. */
static inline float spec_max(const Spec *s)
{
    float m = 0.0f;
    for (int i = 0; i < s->count; i++) {
        m = s->v[i] > m ? s->v[i] : m;
    }
    return m;
}
static inline float spec_average(const Spec *s)
{
    float sum = 0.0f;
    for (int i = 0; i < s->count; i++) {
        sum += s->v[i];
    }
    return s->count > 0 ? sum / (float)s->count : 0.0f;
}
static inline bool spec_is_black(const Spec *s)
{
    for (int i = 0; i < s->count; i++) {
        if (s->v[i] != 0.0f) {
            return false;
        }
    }
    return true;
}

/* XYZ contribution of a radiance bundle: xyz[c] = sum_i L_i * weight_i[c] (double sums). */
void spec_to_xyz(const Wavelengths *wl, const Spec *radiance, double xyz[3]);

#endif
