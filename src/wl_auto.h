/* wl_auto: `--wavelengths auto` — the candidate modes, the counted-work cost model and the
 * choice among the candidates by a pilot's measurements.
 *
 * The method (the paper's open problem: how many wavelengths, drawn how): for each candidate
 * the pilot (wl_pilot.c) renders two independent small images and measures
 *   variance  v_c, per sample, of a pixel's XYZ estimate (eq. 12's mean over pixels and X, Y, Z):
 *             v_c = s * mean((A - B)^2) / 2 for two estimates A, B of s samples each;
 *   cost      c_c, per sample, from counted work (the path counters, path_counters.h: rays,
 *             priced by the depth of the scene's BVH; lanes shaded, lanes drawn by CDF
 *             inversion, lanes of thin-film and of smooth-conductor BSDFs, photon records
 *             stored, records returned by lookups) times per-unit weights in ns (WlCosts);
 * and the render uses the candidate of least v_c * c_c: the error after time T is
 * sqrt(v_c c_c / T), so efficiency 1 / (v_c c_c) is what a fixed time buys. Nothing here reads
 * a clock: for given work counts and images the choice is the same on any machine and for any
 * thread count. The weights are constants measured by `make bench` (section "auto costs") on
 * the reference machine; the lane weight can be overridden (render.auto_lane_cost), and the
 * ratio of lane to ray cost is what decides between few and many lanes.
 *
 * Plain data, no allocation, reentrant.
 */
#ifndef SRC_WL_AUTO_H
#define SRC_WL_AUTO_H

#include <stddef.h>

#include "common.h"
#include "path_counters.h"
#include "spectrum.h"

/* Per-unit costs in ns, fitted by `make bench` section 6 ("auto costs": release build, one
 * thread, each run's least CPU time of three rounds, on the shared 2-core reference machine; it
 * prints its own free fit beside these constants and each run's predicted / measured time; the
 * fits behind the constants are in docs/measurements.md, auto cost model). A lane costs little
 * next to a ray: shading is vectorised over lanes, a ray is not; drawing a lane by CDF
 * inversion costs thirty lanes' shading, which is why spectral:16 is cheaper than hero:15 in
 * cheap scenes. A thin film's lane is the exception: its interference Fresnel
 * (optics_thin_film, double precision, both polarisations) costs about two rays' worth.
 *
 * A ray's cost grows with the scene's BVH, so it is priced per level, log2(1 + primitives):
 * 159 ns in cornell's 20 primitives, 256 ns among the thin-film scene's 86 000 triangles. With
 * one price for every ray the model would overprice the many-lane modes in the thin-film scene
 * and choose a 3-lane mode there where spectral:16 is more efficient. The ray, level and
 * thin-film weights are a least-squares fit (relative residuals) to section 6's pt runs with the
 * lane and draw weights held fixed: fitted freely, the lane weight follows the shared machine's
 * speed from run to run, and it is what separates few from many lanes in the cheap scenes. The ppm
 * weights (photon, lookup) are held fixed too: in section 6's ppm runs photon records are
 * collinear with lookups, so a fit of both is unstable.
 *
 * A smooth conductor's lane costs about 130 ns where its BSDF is set up: two curve lookups (eta
 * and k at the lane's wavelength) and the complex Fresnel term in double precision
 * (optics_fresnel_conductor); priced as an ordinary lane, it would make many-lane modes look
 * cheap on metals. Section 6 fits it on tests/scenes/silicon_spheres.yaml on top of its free
 * fit of the other weights and scales it to these constants by the median ratio of their
 * prediction to the free fit's over the pt runs; the constant is the mean of such scaled fits. */
#define WL_AUTO_COST_RAY_NS 123.0       /* one closest-hit or shadow ray, its hit set-up */
#define WL_AUTO_COST_RAY_LEVEL_NS 8.1   /* and per level of the BVH (WlWork.bvh_levels) */
#define WL_AUTO_COST_LANE_NS 1.9        /* one lane shaded: BSDF, emission, gather per lane */
#define WL_AUTO_COST_PHOTON_NS 75.0     /* one photon record stored and indexed */
#define WL_AUTO_COST_LOOKUP_NS 145.0    /* one photon record returned by a gather's lookup */
#define WL_AUTO_COST_DRAW_NS 60.0       /* one lane drawn by CDF inversion (a search) */
#define WL_AUTO_COST_THIN_FILM_NS 257.0 /* one thin-film lane: its interference Fresnel */
#define WL_AUTO_COST_CONDUCTOR_NS 130.0 /* one smooth-conductor lane: its complex Fresnel */

/* The most candidates a report holds. */
#define WL_AUTO_MAX_CANDIDATES 8

/* Counted work of a render (RenderStats' counters). */
typedef struct WlWork {
    PathCounters counts;
    double bvh_levels;   /* log2(1 + primitives in the scene's BVH) */
} WlWork;

/* The work of a render: its counts and the primitives of its scene's BVH (bvh_levels). */
WlWork wl_auto_work(const PathCounters *counts, int64_t primitives);

/* A price in ns for each path counter (0: not priced). */
typedef struct WlPrices {
#define WL_AUTO_PRICE_FIELD(name, price_ns, level_price_ns) double name;
    PATH_COUNTERS(WL_AUTO_PRICE_FIELD)
#undef WL_AUTO_PRICE_FIELD
} WlPrices;

/* Per-unit weights, ns: the list's prices (path_counters.h). */
typedef struct WlCosts {
    WlPrices per_unit;
    WlPrices per_level;          /* per unit and per level of the BVH */
} WlCosts;

/* The list's prices (the constants above); a lane weight > 0 replaces WL_AUTO_COST_LANE_NS. */
WlCosts wl_auto_costs(double lane_ns);

/* The cost of `work` in ns under `costs`: over the path counters, in list order, the sum of
 * (per_unit + per_level * bvh_levels) * count. */
double wl_auto_cost(const WlCosts *costs, const WlWork *work);

/* The candidates, in report order, into modes[0..WL_AUTO_MAX_CANDIDATES); returns how many:
 * tristimulus:1, tristimulus:5, tristimulus-mis:1, tristimulus-mis:5, hero:3, hero:15,
 * spectral:16. */
int wl_auto_candidates(WavelengthMode *modes);

/* A scene rule: what auto knows of a render before any pilot, and which candidates it then
 * ranks. */
typedef enum WlAutoRule {
    WL_AUTO_RULE_NONE,          /* every candidate */
    WL_AUTO_RULE_PPM_SPLITS,    /* ppm in a scene whose materials split lanes (a dispersive
                                   dielectric): the many-lane candidates only. A split stores
                                   one photon record per lane, and a pixel's initial radius is
                                   the distance to its K-th nearest record, so many-lane modes
                                   start with smaller radii where split light falls and keep
                                   less bias for the whole render: a bias the same in every
                                   render of a mode, which a variance pilot cannot see. */
    WL_AUTO_RULE_COUNT
} WlAutoRule;

/* The fewest lanes of a many-lane candidate (tristimulus:5, tristimulus-mis:5: 15). */
#define WL_AUTO_MANY_LANES 15

/* The rule for a render: `ppm` whether it is one, `splits_lanes` whether its scene's materials
 * split lanes over its range (scene_splits_lanes). */
WlAutoRule wl_auto_rule(bool ppm, bool splits_lanes);

/* The candidates `rule` admits, in report order (a subsequence of wl_auto_candidates'), into
 * modes[0..WL_AUTO_MAX_CANDIDATES); returns how many (>= 1). */
int wl_auto_candidates_under(WlAutoRule rule, WavelengthMode *modes);

/* The rule in words for --explain-wavelengths: "" for WL_AUTO_RULE_NONE. */
const char *wl_auto_rule_text(WlAutoRule rule);

/* Variance per sample of a pixel estimate from two independent estimates `a` and `b` of
 * `samples` samples each: samples * mean over the `values` entries of (a - b)^2 / 2. */
double wl_auto_pair_variance(const float *a, const float *b, size_t values, int samples);

typedef struct WlAutoCandidate {
    WavelengthMode mode;
    int round;                  /* the last pilot round it took part in: 1 or 2 */
    double variance;            /* per sample, of a pixel's XYZ (eq. 12 units squared), in
                                   that round */
    double cost_ns;             /* per sample (a camera sample, or a pass per pixel in ppm) */
    double efficiency;          /* relative: 1 / (variance cost), best of its round = 1 */
} WlAutoCandidate;

/* What auto measured and chose. count == 0: the render did not use auto. */
typedef struct WlAutoReport {
    int count;
    WlAutoRule rule;            /* the scene rule that chose the candidates */
    int chosen;                 /* index into candidates */
    int rounds;                 /* pilot rounds run: 1, or 2 (successive halving) */
    int pilot_width[2], pilot_height[2];  /* each round's images */
    int pilot_step[2];          /* 1: a downscaled frame; > 1: the frame's pixels on a lattice
                                   of this step (pt's round 2) */
    int pilot_samples[2];       /* samples (ppm: passes) a pixel of each of a candidate's two
                                   images, each round */
    double pilot_share;         /* pilot's counted cost / the final render's */
    double pilot_seconds;       /* the pilot's wall time (taken off a time limit and counted
                                   in an error curve's time; never decides the image) */
    double pilot_counted_seconds;   /* its counted cost, in seconds of the cost model */
    double pilot_cpu_seconds;   /* its CPU time (reported) */
    WlAutoCandidate candidates[WL_AUTO_MAX_CANDIDATES];
} WlAutoReport;

/* Choose among the candidates of the latest round (the highest `round`; a round's images
 * share one resolution, so only their variances compare): the one of least variance * cost
 * (ties: the cheaper, then the earlier), and set their efficiencies relative to it; those of
 * earlier rounds keep theirs. Requires count >= 1. */
void wl_auto_choose(WlAutoReport *report);

/* The chosen mode. */
const WavelengthMode *wl_auto_chosen(const WlAutoReport *report);

/* One line: "hero:15 (auto; efficiency tristimulus:1 0.41, ...)". */
void wl_auto_format_line(const WlAutoReport *report, char *out, size_t cap);

/* The table of --explain-wavelengths: the scene rule where there is one, then one row per
 * candidate (mode, variance, cost, relative efficiency, the chosen one marked), with the
 * pilot's size. */
void wl_auto_format_table(const WlAutoReport *report, char *out, size_t cap);

/* One line, the counted work of a render priced by `costs`: "counted work: NAME COUNT x PRICE
 * ns, ... (BVH levels L); modelled S s, measured CPU C s", a term per priced counter with its
 * price for this scene (per unit plus per level times the levels), then the paths. */
void wl_auto_format_work(const WlCosts *costs, const WlWork *work, double cpu_seconds,
                         char *out, size_t cap);

#endif
