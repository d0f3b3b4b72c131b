/* photon_lookup: fixed-radius neighbour search over 3-D points, on FLANN's C bindings.
 *
 * This is the only file that includes FLANN. A PointIndex is an exact kd-tree
 * (FLANN_INDEX_KDTREE_SINGLE) over a caller's array of points (x, y, z floats); plook_within
 * returns the indices of every point strictly within `radius` of a query — exactly: FLANN is
 * asked with a slightly larger radius and every candidate is then tested in double precision,
 * and a full result buffer is retried bigger, so no point inside is missed and none outside is
 * kept. Indices come back sorted ascending, so anything summed over them has the same rounding
 * whatever FLANN's internal order.
 *
 * Threads: building an index must not overlap with searching it; after plook_build any number
 * of threads may search concurrently, each with its own PlookScratch, and separate indices may
 * be built concurrently (FLANN is called with cores = 1 and no logging, REFERENCE.md §C). The
 * index borrows the caller's points for the exact test (they must stay unchanged while it
 * lives); FLANN keeps its own reordered copy for the tree.
 */
#ifndef SRC_PHOTON_LOOKUP_H
#define SRC_PHOTON_LOOKUP_H

#include "common.h"

struct Diag;

typedef struct PointIndex PointIndex;

/* Per-thread search buffers (grown on demand; plook_scratch_free releases them). */
typedef struct PlookScratch {
    int *indices;
    float *dists;
    int capacity;
} PlookScratch;

/* Build over `count` points (3 floats each, borrowed). NULL (Diag runtime error) on failure; a
 * count of 0 gives an empty index whose searches find nothing. */
PointIndex *plook_build(const float *points, int count, struct Diag *diag);
void plook_destroy(PointIndex *index);

/* Indices of the points strictly within `radius` of `query`, ascending, into scratch->indices;
 * returns how many (or -1 when the scratch cannot grow: out of memory). */
int plook_within(const PointIndex *index, const float query[3], float radius,
                 PlookScratch *scratch);

void plook_scratch_free(PlookScratch *scratch);

/* Bytes the index holds (FLANN's point copy and tree, an estimate), for statistics. */
size_t plook_bytes(const PointIndex *index);

#endif
