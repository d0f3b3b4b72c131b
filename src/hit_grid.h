/* hit_grid: a pass's hit points, indexed by the space their gather balls cover, so that a photon
 * finds the hit points whose ball holds it while it is traced (photon mapping then stores no
 * photon records: see ppm_deposit.c). Two index kinds (PlookKind, photon_lookup.h; chosen
 * by hgrid_set_kind) find the same holders in the same order.
 *
 * The points are balls (centre, radius). A ball that is not > 0 in radius (or not finite), or
 * whose centre is not finite, is left out. The build picks a cell side, a few times the median
 * radius (hit_grid.c), and an origin, the lowest centre; a ball whose bounding box overlaps more
 * than HGRID_MAX_CELLS of those cells (a few, much larger than the median) is "wide": both kinds
 * keep the wide balls in one list, ascending in ball index, which every query returns (no tag
 * test). The other balls are indexed by the kind:
 *   - PLOOK_GRID: cells hash into a power-of-two number of buckets, about two per occupied
 *     cell. A ball is listed once for every cell its bounding box overlaps, with a copy of its
 *     centre and radius (so a query reads one contiguous run) and the cell's 64-bit hash as a
 *     tag (a ball that holds the position may also be listed for another cell sharing the
 *     bucket: the tag keeps one of the two; cells with equal hashes share listings, and a ball
 *     is listed once for them). The bucket of a position's cell therefore lists every ball that
 *     contains the position, once with the position's cell tag, among others, ascending in ball
 *     index. Built on the calling thread.
 *   - PLOOK_FLANN (hit_grid_flann.c): the balls' centres in FLANN's exact kd-trees
 *     (kdtree.h), built in parallel on the pool, one group of trees per radius class (the
 *     power of two at or below a radius; a small class joins the group of larger radii above
 *     it). A query asks each group for the centres strictly within the group's largest radius
 *     (at the build): every ball that holds the position is among them, since
 *     |q - c| < r <= that radius in the same double arithmetic (kdtree_distance2), and a
 *     class spans a factor of two in radius, so the candidates are not many more than the
 *     holders. The candidates are merged into ascending ball index, each ball once, untagged.
 * The caller applies the exact test to the candidates (|q - centre| < radius in double, as
 * kdtree_distance2 computes it), and then keeps a cell listing when its tag matches (or there
 * are no tags). The holders so found are, for both kinds and any pool: the non-wide ones in
 * ascending ball index, then the wide ones in ascending ball index: the same balls in the same
 * order, so anything accumulated over them in order is the same for either kind.
 *
 * Determinism: the cell, the groups, the buckets and every list are functions of the balls
 * alone; the pool's thread count changes nothing in any answer.
 *
 * Ownership: a HitGrid owns its lists and trees (hgrid_create / hgrid_destroy); hgrid_build
 * replaces them. It borrows the pool given to hgrid_set_kind until the next hgrid_set_kind or
 * its destruction. An HgridScratch owns one thread's query buffers. Candidates returned by a
 * query are borrowed from the grid until its next build, or hgrid_shrink (the grid kind's), or from
 * the scratch until its next query (the flann kind's). Any number of threads may query
 * concurrently between builds, each with its own scratch; hgrid_build runs par_for on its pool,
 * so it must not be called from inside a par_for. */
#ifndef SRC_HIT_GRID_H
#define SRC_HIT_GRID_H

#include <stddef.h>

#include "common.h"
#include "photon_lookup.h"

struct Diag;
struct ParPool;

#define HGRID_MAX_CELLS 512

typedef struct HitGrid HitGrid;
typedef struct HgridScratch HgridScratch;

/* One listing of a ball: its centre and radius as given to hgrid_build (the ball's index and
 * the listing's cell tag are in parallel arrays, read only for the listings that hold the
 * query: a query scans 16 bytes per listing). */
typedef struct HgridItem {
    float centre[3];
    float radius;
} HgridItem;

/* The listings that may hold one position: cell[0 .. cell_count), with their balls cell_ball[]
 * and their cells' tags cell_tag[] (NULL for the flann kind: no tag test); and
 * wide[0 .. wide_count) with wide_ball[]. Among the listings that hold the position, those from
 * `cell` with cell_tag[k] == tag (or no tags) and those from `wide` name each ball that holds
 * it exactly once, in the order described above. */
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

/* An empty grid (every query finds nothing) of kind PLOOK_GRID. NULL (Diag runtime error) when
 * out of memory. */
HitGrid *hgrid_create(struct Diag *diag);
/* NULL is a no-op. */
void hgrid_destroy(HitGrid *grid);

/* The kind of the builds that follow, and the pool the flann kind builds its trees on
 * (borrowed; NULL: the building thread; the grid kind always builds on that thread). A built
 * index is discarded (queries find nothing until the next build). */
void hgrid_set_kind(HitGrid *grid, PlookKind kind, struct ParPool *pool);

/* Indexes `count` balls by the grid's kind: ball i has centre centres[3i .. 3i+3) and radius
 * radii[i]; a radius that is not > 0 (or not finite), or a centre that is not finite, leaves
 * ball i out. The arrays are read during the call only. False (Diag runtime error) when out of
 * memory or FLANN fails; the grid is then empty. Once the pool's cancel flag is set
 * (par_cancelled) the build stops within a fraction of a second and leaves the grid empty. */
bool hgrid_build(HitGrid *grid, const float *centres, const float *radii, int count,
                 struct Diag *diag);

/* After radii[] shrank (no radius grew, no ball was added or removed): the listings take the
 * new radii; they still cover every ball (the flann kind's groups keep their build radii). */
void hgrid_shrink(HitGrid *grid, const float *radii);

/* Per-thread query buffers (the flann kind's candidates), grown on demand. NULL (Diag runtime
 * error) when out of memory. */
HgridScratch *hgrid_scratch_create(struct Diag *diag);
/* NULL is a no-op. */
void hgrid_scratch_destroy(HgridScratch *scratch);

/* The candidates for position `q` (see HgridCandidates) into *out, using `scratch` (this
 * thread's; the grid kind reads nothing from it). False when the scratch cannot grow (out of
 * memory); *out is then empty. */
bool hgrid_query(const HitGrid *grid, const float q[3], HgridScratch *scratch,
                 HgridCandidates *out);

/* The cell side of the current build (0 when empty), for statistics and tests. */
float hgrid_cell(const HitGrid *grid);
/* Bytes the grid holds for its current build. */
size_t hgrid_bytes(const HitGrid *grid);

#endif
