/* hit_grid: a pass's hit points, indexed by the space their gather balls cover, so that a photon
 * finds the hit points whose ball holds it while it is traced (photon mapping then stores no
 * photon records: see ppm_deposit.c).
 *
 * The points are balls (centre, radius). Space is cut into cubic cells of side `cell`, chosen by
 * the build as the median radius; cells hash into a power-of-two number of buckets, about
 * two per occupied cell. A ball is listed once for every cell its bounding box overlaps, with a
 * copy of its centre and radius (so a query reads one contiguous run) and the cell's 64-bit
 * hash as a tag (a ball that holds the position may also be listed for another cell sharing
 * the bucket: the tag keeps one of the two; cells with equal hashes share listings, and a ball
 * is listed once for them). The bucket of
 * a position's cell therefore lists every ball that contains the position, once with the
 * position's cell tag, among others: the caller applies the exact test and then keeps the
 * listings with the position's tag. A ball whose box overlaps more than
 * HGRID_MAX_CELLS cells (a few, much larger than the median) is kept in a "wide" list instead,
 * which every query returns as well (no tag test).
 *
 * Determinism: the cell, the buckets and every list (in ascending ball index) are functions of
 * the balls alone, built on the calling thread.
 *
 * Ownership: a HitGrid owns its lists (hgrid_create / hgrid_destroy); hgrid_build replaces
 * them. Candidates returned by a query are borrowed from the grid until its next build. Any
 * number of threads may query concurrently between builds. */
#ifndef SRC_HIT_GRID_H
#define SRC_HIT_GRID_H

#include <stddef.h>

#include "common.h"

struct Diag;

#define HGRID_MAX_CELLS 512

typedef struct HitGrid HitGrid;

/* One listing of a ball: its centre and radius as given to hgrid_build (the ball's index and
 * the listing's cell tag are in parallel arrays, read only for the listings that hold the
 * query: a query scans 16 bytes per listing). */
typedef struct HgridItem {
    float centre[3];
    float radius;
} HgridItem;

/* The listings that may hold one position: cell[0 .. cell_count), with their balls cell_ball[]
 * and their cells' tags cell_tag[]; and wide[0 .. wide_count) with wide_ball[]. Among the
 * listings that hold the position, those from `cell` with cell_tag[k] == tag and those from
 * `wide` name each ball that holds it exactly once. */
typedef struct HgridCandidates {
    const HgridItem *cell;
    const int *cell_ball;
    const uint64_t *cell_tag;
    int cell_count;
    uint64_t tag;
    const HgridItem *wide;
    const int *wide_ball;
    int wide_count;
} HgridCandidates;

/* An empty grid (every query finds nothing). NULL (Diag runtime error) when out of memory. */
HitGrid *hgrid_create(struct Diag *diag);
/* NULL is a no-op. */
void hgrid_destroy(HitGrid *grid);

/* Indexes `count` balls: ball i has centre centres[3i .. 3i+3) and radius radii[i]; a radius
 * that is not > 0 (or not finite), or a centre that is not finite, leaves ball i out. The
 * arrays are read during the call only. False (Diag runtime error) when out of memory; the
 * grid is then empty. */
bool hgrid_build(HitGrid *grid, const float *centres, const float *radii, int count,
                 struct Diag *diag);

/* After radii[] shrank (no radius grew, no ball was added or removed): the listings take the
 * new radii; they still cover every ball. */
void hgrid_shrink(HitGrid *grid, const float *radii);

/* The candidates for position `q` (see HgridCandidates). */
HgridCandidates hgrid_candidates(const HitGrid *grid, const float q[3]);

/* The cell side of the current build (0 when empty), for statistics and tests. */
float hgrid_cell(const HitGrid *grid);
/* Bytes the grid holds for its current build. */
size_t hgrid_bytes(const HitGrid *grid);

#endif
