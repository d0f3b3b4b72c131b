/* photon_lookup: the photon index, exact fixed-radius search over a pass's 3-D points, by a hash
 * grid or by FLANN's kd-trees (PlookKind).
 *
 * A PhotonLookup holds one copy of the points, each with a fixed-size payload that the caller
 * reads back with the answer (photon mapping: a photon's direction and power). Callers number
 * the points 0..count-1 (global indices) in the order they write them. Every build first sorts
 * the points into the grid's slot order (a stable counting sort by the hash bucket of their cell
 * of side max_radius: see plook_build) and stores points and payloads again in that order, each
 * point beside its payload, so a query and the reads of its answer run through contiguous
 * memory; queries answer with slots, positions in that order, which plook_payload maps to
 * payloads (a caller that needs a point's identity puts it there). The lookup's kind
 * (plook_set_kind) then decides what answers a query:
 *   - PLOOK_GRID: the grid's buckets (a query visits those of the cells its ball touches);
 *   - PLOOK_FLANN: FLANN's exact kd-trees (kdtree.h) over the slot-ordered points, one per part of
 *     consecutive slots, one part per thread of the build's pool, built in parallel.
 *
 * Building a point set, per pass: plook_fill returns the lookup's buffers for `count` points
 * and their payloads; the caller writes point i at [3i, 3i+3) (x, y, z, world space) and its
 * payload at [i * payload_bytes, (i + 1) * payload_bytes), then calls plook_build; or
 * plook_build_spans copies them from the caller's buffers. The pool's thread count changes
 * nothing in any answer.
 *
 * Exactness and order, the same for both kinds: plook_within returns every point strictly
 * within `radius` of the query (|p - q| < radius, kdtree_distance2: in double from the stored
 * floats), each once, in ascending slot order. The grid visits its buckets in ascending order,
 * and a bucket's slots are consecutive and ascending (its fallback for huge radii scans every
 * slot in order); the trees' parts are consecutive slot ranges, each part's answer is sorted and
 * the parts merged in order. Both test every candidate exactly (the grid decides the clear
 * cases by a float distance whose error is far inside its margin, see search_grid). So for the
 * same points filled in the same order, the same max_radius, query and radius, both kinds
 * return the same slots in the same order, with the same payloads: anything summed over an
 * answer in its order rounds the same way for either kind and any thread count.
 * plook_kth_distance returns the same number for both kinds too.
 *
 * Ownership: a PhotonLookup owns its point copies, its grid and its trees (plook_create /
 * plook_destroy); the grid's buffers are kept from one build to the next (a build allocates
 * only when it needs more), so a lookup holds what its largest build held until it is
 * destroyed. A PlookScratch owns one thread's search buffers (plook_scratch_create /
 * plook_scratch_destroy); the slots a query returns are borrowed from the scratch and stay
 * valid until that scratch's next query or its destruction.
 *
 * Threads: plook_fill and the builds must not overlap any query on the same lookup, and the
 * builds run par_for on the pool, so they must not be called from inside a par_for. After a
 * build any number of threads may query concurrently, each with its own PlookScratch.
 */
#ifndef SRC_PHOTON_LOOKUP_H
#define SRC_PHOTON_LOOKUP_H

#include "common.h"

struct Diag;
struct ParPool;

typedef struct PhotonLookup PhotonLookup;
typedef struct PlookScratch PlookScratch;

/* What answers the queries (see above); both give the same answers in the same order. */
typedef enum PlookKind {
    PLOOK_GRID,    /* the hash grid: a linear build, a query reads a few buckets */
    PLOOK_FLANN,   /* FLANN's exact kd-trees over the grid's slot order, built in parallel */
    PLOOK_KIND_COUNT
} PlookKind;

/* "grid", "flann": the kinds' names, for options and reports. */
extern const char *const plook_kind_names[PLOOK_KIND_COUNT];

/* An empty lookup (0 points: every query finds nothing) of kind PLOOK_GRID. NULL (Diag runtime
 * error) on failure. */
PhotonLookup *plook_create(struct Diag *diag);
/* Frees the lookup, its points, grid and trees; NULL is a no-op. */
void plook_destroy(PhotonLookup *lookup);

/* The kind of the builds that follow. A built set is discarded (queries find nothing until the
 * next build). */
void plook_set_kind(PhotonLookup *lookup, PlookKind kind);

/* Discards the current point set and returns the lookup's buffer for `count` >= 0 points
 * (3 * count floats, x y z per point, in global index order) and, in *payload (when not NULL),
 * the buffer for their payloads (payload_bytes each, 0 allowed, same order), to be written by
 * the caller and then indexed by plook_build. The buffers are owned by the lookup and valid
 * until plook_build (which frees them once sorted), the next plook_fill or plook_destroy. NULL
 * (Diag runtime error) when out of memory; the lookup is then empty. Until plook_build returns
 * true, queries find nothing. */
float *plook_fill(PhotonLookup *lookup, int count, size_t payload_bytes, void **payload,
                  struct Diag *diag);

/* Indexes the points written since plook_fill for radius queries up to `max_radius` (larger
 * ones stay exact, only slower), by the lookup's kind:
 *   - the slot order for both: one counting sort into the buckets of cells of side max_radius
 *     (not > 0: one cell for all), stable in global index; linear, every step but the prefix
 *     sums on the threads of `pool` (NULL: this one, with the same result); its scatter moves
 *     the points through runs of consecutive buckets, with a buffer of at most 1 MB per thread
 *     held during the build only;
 *   - PLOOK_GRID: the buckets answer (a query visits those of the cells its ball touches, at
 *     most 8 for a radius up to max_radius);
 *   - PLOOK_FLANN: kd-trees over consecutive slots, one per thread of `pool` (NULL: one, built
 *     on this thread), built in parallel.
 * False (Diag runtime error) when out of memory or FLANN fails; the lookup is then empty. */
bool plook_build(PhotonLookup *lookup, struct ParPool *pool, float max_radius,
                 struct Diag *diag);

/* Consecutive points and their payloads (payload_bytes each) in a caller's buffers. */
typedef struct PlookSpan {
    const float *points;       /* 3 floats per point */
    const void *payload;
    int count;
} PlookSpan;

/* plook_fill and plook_build in one step, over the concatenation of `spans` (global index: the
 * position in it): the sort copies points and payloads from the spans, which are read during
 * the call only, so no filled copy exists beside them. The result is the index plook_build
 * would build with the same max_radius over the same points filled in the same order.
 * False (Diag runtime error) when out of memory or FLANN fails; the lookup is then empty. */
bool plook_build_spans(PhotonLookup *lookup, struct ParPool *pool, const PlookSpan *spans,
                       int span_count, size_t payload_bytes, float max_radius,
                       struct Diag *diag);

/* Number of points in the current set (0 before any build). */
int plook_count(const PhotonLookup *lookup);

/* Per-thread search buffers, grown on demand. NULL (Diag runtime error) on failure. */
PlookScratch *plook_scratch_create(struct Diag *diag);
/* NULL is a no-op. */
void plook_scratch_destroy(PlookScratch *scratch);

/* The slots of the points strictly within `radius` of `query` (world space), ascending (see
 * above), into *slots (borrowed from `scratch`, see above). Returns how many, or -1 when the
 * scratch cannot grow (out of memory). A radius of 0, a negative radius or NaN finds nothing.
 * The flann kind is exact for coordinates below 2^60 in magnitude (kdtree.h). */
int plook_within(const PhotonLookup *lookup, const float query[3], float radius,
                 PlookScratch *scratch, const int **slots);

/* The payload of the point at `slot` (payload_bytes of the build, valid until the next
 * plook_fill, build or plook_destroy). */
const void *plook_payload(const PhotonLookup *lookup, int slot);

/* The distance from `query` to its k-th nearest point (k >= 1; the square root of the k-th
 * smallest kdtree_distance2) when that is below `cap`, into *distance; +infinity when it is not
 * (or the set has fewer than k points). The grid answers it from the points within `cap`, the
 * trees from FLANN's k nearest (kdtree_kth_distance): the same number, a function of the point
 * set, the query, k and cap only. False when the scratch cannot grow (out of memory). */
bool plook_kth_distance(const PhotonLookup *lookup, const float query[3], int k, float cap,
                        PlookScratch *scratch, double *distance);

/* Bytes the lookup holds for its current point set (its point copies and the grid's buckets,
 * and with the flann kind the points' copy the trees index and FLANN's reordered copy,
 * permutation and nodes: an estimate), for statistics. */
size_t plook_bytes(const PhotonLookup *lookup);
/* The same per point for an index of `kind` over points with payloads of `payload_bytes`:
 * plook_bytes(l) == plook_count(l) * plook_bytes_per_point(kind, bytes). */
size_t plook_bytes_per_point(PlookKind kind, size_t payload_bytes);

#endif
