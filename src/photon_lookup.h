/* photon_lookup: the photon index, exact fixed-radius search over a pass's 3-D points, on FLANN.
 *
 * This is the only file that includes FLANN, and the only one that knows how the index is laid
 * out: a PhotonLookup holds one copy of the points, each with a fixed-size payload that the
 * caller reads back with the answer (photon mapping: a photon's direction and power), and
 * indexes it either with a hash grid (a linear build, see plook_build: what photon mapping
 * uses) or by splitting it into consecutive slices ("parts"), one exact kd-tree
 * (FLANN_INDEX_KDTREE_SINGLE) per slice, built in parallel (FLANN builds on one thread).
 * Callers number the points 0..count-1 (global indices) in the order they write them; queries
 * answer with slots, the index's own numbering (the global index for the trees), which
 * plook_payload maps to payloads (a caller that needs a point's identity puts it there). The grid stores points and payloads again in cell order, so a
 * query and the reads of its answer run through contiguous memory.
 *
 * Building a point set, per pass: plook_fill returns the lookup's buffers for `count` points
 * and their payloads; the caller writes point i at [3i, 3i+3) (x, y, z, world space) and its
 * payload at [i * payload_bytes, (i + 1) * payload_bytes), then calls plook_build. The number
 * of parts is the pool's thread count; results never depend on it.
 *
 * Exactness and order: plook_within returns every point strictly within `radius` of the query
 * (|p - q| < radius, computed in double from the stored floats), each once. FLANN is asked
 * with a slightly larger radius and every candidate is re-tested here; a full result buffer is
 * retried bigger. The order is the index's: for the trees ascending global index, for the grid
 * bucket by bucket (ascending) and ascending global index within a bucket. So the result, order
 * included, is a function of the points, the query, the radius and the index kind only — not
 * of the part count, the thread count or FLANN's internal order — and anything summed over it
 * in result order rounds the same way for any thread count.
 *
 * Ownership: a PhotonLookup owns its point copy, its trees, its part table and its grid
 * (plook_create / plook_destroy); the grid's buffers are kept from one build to the next (a
 * build allocates only when it needs more), so a lookup holds what its largest build held
 * until it is destroyed. A PlookScratch owns one thread's search buffers
 * (plook_scratch_create / plook_scratch_destroy); the slots a query returns are borrowed
 * from the scratch and stay valid until that scratch's next query or its destruction.
 *
 * Threads: plook_fill and plook_build must not overlap any query on the same lookup, and
 * plook_build runs par_for on the pool, so it must not be called from inside a par_for. After
 * plook_build any number of threads may query concurrently, each with its own PlookScratch.
 * FLANN is called with cores = 1 (DEFAULT_FLANN_PARAMETERS' cores = 0 means all cores, an
 * OpenMP region for every single-point query) and no logging (FLANN 1.9's C wrapper sets the
 * global log level from every call's parameters, so every caller passes the same).
 */
#ifndef SRC_PHOTON_LOOKUP_H
#define SRC_PHOTON_LOOKUP_H

#include "common.h"

struct Diag;
struct ParPool;

typedef struct PhotonLookup PhotonLookup;
typedef struct PlookScratch PlookScratch;

/* An empty lookup (0 points: every query finds nothing). NULL (Diag runtime error) on failure. */
PhotonLookup *plook_create(struct Diag *diag);
/* Frees the lookup, its points and trees; NULL is a no-op. */
void plook_destroy(PhotonLookup *lookup);

/* Discards the current point set and returns the lookup's buffer for `count` >= 0 points
 * (3 * count floats, x y z per point, in global index order) and, in *payload (when not NULL),
 * the buffer for their payloads (payload_bytes each, 0 allowed, same order), to be written by
 * the caller and then indexed by plook_build. The buffers are owned by the lookup and valid
 * until plook_build (the grid frees them), the next plook_fill or plook_destroy. NULL (Diag runtime error) when out of memory;
 * the lookup is then empty. Until plook_build returns true, queries find nothing. */
float *plook_fill(PhotonLookup *lookup, int count, size_t payload_bytes, void **payload,
                  struct Diag *diag);

/* Indexes the points written since plook_fill for radius queries up to `max_radius` (larger
 * ones stay exact, only slower).
 *   - By default: a hash grid with cells of side max_radius, built by one counting sort in
 *     global index order (linear, no tree; its every step runs on the threads of `pool`,
 *     NULL: this one, with the same result) that copies points and payloads into cell order: a
 *     query visits the buckets of the cells its ball touches (at most 8 for a radius up to
 *     max_radius).
 *   - With `trees` (or a max_radius that is not > 0): FLANN exact kd-trees, one per part, one
 *     part per thread of `pool` (NULL: one part, built on this thread). The same answers to
 *     every query, slower to build (measured in bench section 4): the independent check of
 *     the grid in the tests and the bench.
 * False (Diag runtime error) when out of memory or FLANN fails; the lookup is then empty. */
bool plook_build(PhotonLookup *lookup, struct ParPool *pool, float max_radius, bool trees,
                 struct Diag *diag);

/* Consecutive points and their payloads (payload_bytes each) in a caller's buffers. */
typedef struct PlookSpan {
    const float *points;       /* 3 floats per point */
    const void *payload;
    int count;
} PlookSpan;

/* plook_fill and plook_build's grid in one step, over the concatenation of `spans` (global
 * index: the position in it): the grid copies points and payloads from the spans, which are
 * read during the call only, so no filled copy exists beside them. Cells of side max_radius
 * (not > 0: one cell for all). The result is the grid plook_build would build over the same
 * points filled in the same order. False (Diag runtime error) when out of memory. */
bool plook_build_spans(PhotonLookup *lookup, struct ParPool *pool, const PlookSpan *spans,
                       int span_count, size_t payload_bytes, float max_radius,
                       struct Diag *diag);

/* Number of points in the current set (0 before any build). */
int plook_count(const PhotonLookup *lookup);

/* Per-thread search buffers, grown on demand. NULL (Diag runtime error) on failure. */
PlookScratch *plook_scratch_create(struct Diag *diag);
/* NULL is a no-op. */
void plook_scratch_destroy(PlookScratch *scratch);

/* The slots of the points strictly within `radius` of `query` (world space), in the index's
 * order (see above), into *slots (borrowed from `scratch`, see above). Returns how many, or -1
 * when the scratch cannot grow (out of memory). A radius of 0, a negative radius or NaN finds
 * nothing. */
int plook_within(const PhotonLookup *lookup, const float query[3], float radius,
                 PlookScratch *scratch, const int **slots);

/* The payload of the point at `slot` (payload_bytes of plook_fill, valid until the next
 * plook_fill, plook_build or plook_destroy). */
const void *plook_payload(const PhotonLookup *lookup, int slot);

/* The distance from `query` to its k-th nearest point (k >= 1; |p - q| computed in double from
 * the stored floats) when that is below `cap`, into *distance; +infinity when it is not (or the
 * set has fewer than k points). The grid answers it from the points within `cap`, the trees by
 * FLANN's k nearest: the same number, a function of the point set, the query, k and cap only
 * (not of the index or the part count). False when the scratch cannot grow (out of memory). */
bool plook_kth_distance(const PhotonLookup *lookup, const float query[3], int k, float cap,
                        PlookScratch *scratch, double *distance);

/* Bytes the lookup holds for its current point set (its point copy and the grid, or FLANN's
 * reordered copy, permutation and tree: an estimate), for statistics. */
size_t plook_bytes(const PhotonLookup *lookup);
/* The same per point for an index built with or without `trees` over points with payloads of
 * `payload_bytes`: plook_bytes(l) == plook_count(l) * plook_bytes_per_point(trees, bytes). */
size_t plook_bytes_per_point(bool trees, size_t payload_bytes);

#endif
