/* wl_auto: `--wavelengths auto` — the candidate modes, the counted-work cost model and the
 * choice among the candidates by a pilot's measurements.
 *
 * The method (the paper's open problem: how many wavelengths, drawn how): for each candidate
 * the pilot (render.c) renders two independent small images and measures
 *   variance  v_c, per sample, of a pixel's XYZ estimate (eq. 12's mean over pixels and X, Y, Z):
 *             v_c = s * mean((A - B)^2) / 2 for two estimates A, B of s samples each;
 *   cost      c_c, per sample, from counted work (rays, priced by the depth of the scene's
 *             BVH; lanes shaded, lanes drawn by CDF inversion, lanes of thin-film and of
 *             smooth-conductor BSDFs, photon records stored, records returned by lookups)
 *             times per-unit weights in ns (WlCosts);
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
#include "spectrum.h"

/* Per-unit costs in ns, from `make bench` (section 6, "auto costs": release build, one thread,
 * each run's least CPU time of three rounds, on the shared 2-core reference machine; it prints
 * its own free fit beside these constants and each run's predicted / measured time). A lane
 * costs little next to a ray: shading is vectorised over lanes, a ray is not; drawing a lane
 * by CDF inversion costs thirty lanes' shading, which is why spectral:16 is cheaper than
 * hero:15 in cheap scenes. A thin film's lane is the exception: its interference Fresnel
 * (optics_thin_film, double precision, both polarisations) costs about two rays' worth.
 *
 * A ray's cost grows with the scene's BVH: 123 ns plus 8.1 a level, log2(1 + primitives)
 * (159 ns in cornell's 20 primitives, 256 ns among the thin-film scene's 86 000 triangles).
 * Timed per closest-hit call in the thin-film scene, a ray that ends on the 70 000-triangle
 * bunny took 1.05 us, on the 16 000-triangle torus 0.76 us, on the floor 0.32 us, a miss
 * 0.24 us; in cornell 0.19-0.27 us. With one price for every ray (172 ns) the model put the
 * thin-film scene's spectral:16 at 2.6 times tristimulus-mis:1's cost per sample where its
 * CPU time is 1.9-2.1 times (now 2.07), and auto chose tristimulus-mis:1 there at 64 spp for
 * every seed tried, where spectral:16 is 1.5 times as efficient. The ray, level and film
 * weights were fitted by least squares (relative residuals) to section 6's 16 pt runs, each
 * at its least time over four bench runs, with the lane and draw weights held at the earlier
 * fit's (the fit then predicts those runs within 0.88-1.27, the thin-film scene's seven
 * within 0.91-1.08): a free fit
 * put the lane at 5-7.8 ns over three runs (the machine's speed changed by 1.5x between
 * them, and the lane weight is what separates few from many lanes in the cheap scenes), and
 * the ppm weights are the earlier fit's too (refitted they came out unstable, a photon
 * record at -82 to 44 ns: collinear with the lookups in section 6's four ppm runs).
 *
 * A smooth conductor's lane costs about 130 ns where its BSDF is set up: two curve lookups (eta
 * and k at the lane's wavelength) and the complex Fresnel term in double precision
 * (optics_fresnel_conductor). Priced as an ordinary lane, the model put spectral:16 on
 * tests/scenes/silicon_spheres.yaml at 0.39 of its CPU time where tristimulus:1 was at 0.74.
 * Section 6 fits it on that scene's three runs on top of its free fit of the other weights,
 * and scales it to these constants by the median ratio of their prediction to the free fit's
 * over the pt runs: 146.5 ns x 0.75 = 110 and 184.3 x 0.83 = 152 in two runs, whose mean this
 * is. */
#define WL_AUTO_COST_RAY_NS 123.0       /* one closest-hit or shadow ray, its hit set-up */
#define WL_AUTO_COST_RAY_LEVEL_NS 8.1   /* and per level of the BVH (WlWork.bvh_levels) */
#define WL_AUTO_COST_LANE_NS 1.9        /* one lane shaded: BSDF, emission, gather per lane */
#define WL_AUTO_COST_PHOTON_NS 75.0     /* one photon record stored and indexed */
#define WL_AUTO_COST_LOOKUP_NS 145.0    /* one photon record returned by a gather's lookup */
#define WL_AUTO_COST_DRAW_NS 60.0       /* one lane drawn by CDF inversion (a search) */
#define WL_AUTO_COST_FILM_NS 257.0      /* one thin-film lane: its interference Fresnel */
#define WL_AUTO_COST_CONDUCTOR_NS 130.0 /* one smooth-conductor lane: its complex Fresnel */

/* The most candidates a report holds. */
#define WL_AUTO_MAX_CANDIDATES 8

/* Counted work of a render (RenderStats' counters). */
typedef struct WlWork {
    uint64_t rays;
    uint64_t lanes;
    uint64_t photons_stored;
    uint64_t lookup_records;
    uint64_t lanes_drawn;
    uint64_t film_lanes;
    uint64_t conductor_lanes;
    double bvh_levels;   /* log2(1 + primitives in the scene's BVH): a ray costs
                            ray + ray_level * bvh_levels */
} WlWork;

/* The work of a render: its counts and the primitives of its scene's BVH (bvh_levels). */
WlWork wl_auto_work(uint64_t rays, int64_t primitives, uint64_t lanes, uint64_t photons_stored,
                    uint64_t lookup_records, uint64_t lanes_drawn, uint64_t film_lanes,
                    uint64_t conductor_lanes);

/* Per-unit weights, ns. */
typedef struct WlCosts {
    double ray, ray_level, lane, photon, lookup, draw, film, conductor;
} WlCosts;

/* The constants above; a lane weight > 0 replaces WL_AUTO_COST_LANE_NS. */
WlCosts wl_auto_costs(double lane_ns);

/* The cost of `work` in ns under `costs`. */
double wl_auto_cost(const WlCosts *costs, const WlWork *work);

/* The candidates, in report order, into modes[0..WL_AUTO_MAX_CANDIDATES); returns how many:
 * tristimulus:1, tristimulus:5, tristimulus-mis:1, tristimulus-mis:5, hero:3, hero:15,
 * spectral:16. */
int wl_auto_candidates(WavelengthMode *modes);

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
    int chosen;                 /* index into candidates */
    int rounds;                 /* pilot rounds run: 1, or 2 (successive halving) */
    int pilot_width[2], pilot_height[2];  /* each round's images */
    int pilot_step[2];          /* 1: a downscaled frame; > 1: the frame's pixels on a lattice
                                   of this step (pt's round 2) */
    int pilot_samples[2];       /* samples (ppm: passes) a pixel of each of a candidate's two
                                   images, each round */
    double pilot_share;         /* pilot's counted cost / the final render's */
    double pilot_seconds;       /* the pilot's wall time (taken off a time limit; never
                                   decides anything) */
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

/* The table of --explain-wavelengths: one row per candidate (mode, variance, cost, relative
 * efficiency, the chosen one marked), with the pilot's size. */
void wl_auto_format_table(const WlAutoReport *report, char *out, size_t cap);

#endif
