/* render_stats: what a render reports about itself (timings, counts, memory), filled by the
 * integrators and returned by render_image.
 *
 * Contract: plain data owned by the caller; render_image zeroes it before the render. Counts
 * are totals over all threads; times are wall-clock seconds unless named cpu_.
 */
#ifndef SRC_RENDER_STATS_H
#define SRC_RENDER_STATS_H

#include <stddef.h>

#include "common.h"
#include "path_counters.h"
#include "wl_auto.h"

typedef struct RenderStats {
    double seconds;             /* wall time of the rendering passes */
    double cpu_seconds;         /* process CPU time over the same span */
    int passes;                 /* samples per pixel (pt) or passes (ppm) completed */
    PathCounters counters;      /* rays, paths, lanes shaded, ... (path_counters.h) */
    /* ppm */
    uint64_t photons;           /* emitted */
    double lookup_seconds;      /* building and searching the index (hit points or photons) */
    int hit_index_passes;       /* passes that indexed the hit points (the rest: the photons) */
    double initial_radius;      /* the r0 used */
    double final_min_radius;    /* smallest pixel radius at the end (the last pass's, global) */
    size_t bytes_per_hit_point;
    size_t bytes_per_photon;    /* per photon record, in passes that index the photons */
    size_t peak_bytes;          /* largest pass working set: hit points, photons or deposits,
                                   the index */
    int threads;
    int lanes;                  /* lanes per bundle */
    int64_t primitives;         /* triangles and spheres in the scene's BVH */
    bool stopped;               /* ended by the stop flag (passes 0: before a whole pass) */
    int checkpoint_failures;    /* checkpoint saves that failed (each a warning; the render
                                   went on) */
    WlAutoReport wavelengths_auto;  /* --wavelengths auto: the pilot and the choice (count 0
                                       otherwise); the counts above are the final render's */
} RenderStats;

#endif
