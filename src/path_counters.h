/* path_counters: the counts of a render's path machinery (rays, lanes shaded, splits, ...), each
 * named once, in one list.
 *
 * Contract: PATH_COUNTERS(X) is the list, and everything that handles every counter expands it:
 * the record PathCounters (below); the sum over the workers (integ_counters_add); the checkpoint
 * sections of pt and ppm, which hold the record as it is (u64 totals in list order: a resume
 * refuses a file from a list of another length by the section's size, and the command line any
 * other build's by its identity); RenderStats' `counters`, a render's totals; the cost model of
 * `--wavelengths auto` (wl_auto.c); bench's section 6. A new counter is one line here plus the
 * code that counts it.
 *
 * X(name, price_ns, level_price_ns): the field, then what the cost model charges per unit
 * counted, in ns of CPU time: price_ns, plus level_price_ns per level of the scene's BVH
 * (log2(1 + primitives): a ray's traversal); 0 and 0: not priced. The prices name wl_auto.h's
 * WL_AUTO_COST_* constants, so only code that includes wl_auto.h expands them; wl_auto_cost
 * adds the terms in list order (reordering the priced counters changes its rounding). The
 * comment above each line says what it counts; serial code between parallel loops counts into
 * worker 0's record.
 *
 * Plain data, header-only; each worker writes only its own record.
 */
#ifndef SRC_PATH_COUNTERS_H
#define SRC_PATH_COUNTERS_H

#include "common.h"

#define PATH_COUNTERS(X)                                                                          \
    /* closest-hit and shadow rays */                                                             \
    X(rays, WL_AUTO_COST_RAY_NS, WL_AUTO_COST_RAY_LEVEL_NS)                                       \
    /* camera samples (pt) or eye paths (ppm) */                                                  \
    X(paths, 0.0, 0.0)                                                                            \
    /* samples dropped because a value was NaN or Inf */                                          \
    X(nonfinite, 0.0, 0.0)                                                                        \
    /* lane bundles split at dispersive interfaces */                                             \
    X(splits, 0.0, 0.0)                                                                           \
    /* lanes shaded: per hit and shadow ray, and per photon record deposited or gathered */       \
    X(lanes, WL_AUTO_COST_LANE_NS, 0.0)                                                           \
    /* ppm: photon records made at diffuse surfaces (stored, or deposited into hit points) */     \
    X(photons_stored, WL_AUTO_COST_PHOTON_NS, 0.0)                                                \
    /* ppm: photon records the gathers' lookups returned */                                       \
    X(lookup_records, WL_AUTO_COST_LOOKUP_NS, 0.0)                                                \
    /* pt: lanes drawn by CDF inversion (wl_mode_inverted_lanes) */                               \
    X(lanes_drawn, WL_AUTO_COST_DRAW_NS, 0.0)                                                     \
    /* lanes of thin-film BSDFs set up (each one's interference Fresnel, optics_thin_film) */     \
    X(thin_film_lanes, WL_AUTO_COST_THIN_FILM_NS, 0.0)                                            \
    /* lanes of smooth-conductor BSDFs set up (each one's curve lookups, complex Fresnel) */      \
    X(conductor_lanes, WL_AUTO_COST_CONDUCTOR_NS, 0.0)

/* The counters of one worker, or their totals. */
typedef struct PathCounters {
#define PATH_COUNTER_FIELD(name, price_ns, level_price_ns) uint64_t name;
    PATH_COUNTERS(PATH_COUNTER_FIELD)
#undef PATH_COUNTER_FIELD
} PathCounters;

#endif
