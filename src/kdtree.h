/* kdtree: exact radius and k-nearest search over 3-D points on FLANN's kd-trees; the only file
 * that includes FLANN.
 *
 * A KdTree indexes a caller's array of points (3 floats each, x y z, world space), numbered
 * 0 .. count-1, in groups: group g is the consecutive range [first[g], first[g + 1]) and is
 * searched on its own (the photon lookup has one group; the hit grid one per radius class).
 * Each group is cut into consecutive parts, one exact kd-tree (FLANN_INDEX_KDTREE_SINGLE, eps 0)
 * per part, built in parallel on a pool because FLANN builds a tree on one thread: with a pool
 * of T threads a group of n of the count points gets max(1, round(T n / count)) parts, at most
 * n (no pool: one part per group), so a build takes about 1 / T of one tree's time and a query
 * of a group visits its parts in turn.
 *
 * Exactness and order: kdtree_within answers the indices i of the group with |p_i - q| < radius,
 * the distance computed by kdtree_distance2 (in double from the stored floats), each once and
 * ascending. FLANN is asked with a slightly larger radius and every candidate is re-tested here;
 * a full answer buffer is retried bigger. kdtree_kth_distance answers the exact k-th smallest of
 * those distances (FLANN's k nearest bound it, an exact radius query settles it). So answers are
 * functions of the points, the group, the query and the radius (or k and cap) alone: not of the
 * part count, the thread count or FLANN's internal order. This holds while FLANN's float
 * squared distances stay finite: coordinates of points and queries below 2^60 in magnitude.
 *
 * Ownership: the points are borrowed: they must stay valid and unchanged from kdtree_build until
 * the next build, kdtree_clear or kdtree_destroy (FLANN searches its own reordered copy; the
 * exact test reads the caller's). A KdTree owns its trees and part table; a KdScratch owns one
 * thread's search buffers, and an answer borrowed from it stays valid until its next query.
 *
 * Threads: kdtree_build runs par_for on its pool, so it must not be called from inside a
 * par_for, and it and kdtree_clear must not overlap queries of the same tree. Between builds any
 * number of threads may query concurrently, each with its own KdScratch. FLANN is called with
 * cores = 1 (DEFAULT_FLANN_PARAMETERS' cores = 0 starts an OpenMP region on every query) and no
 * logging (FLANN 1.9's C wrapper sets the global log level from every call's parameters, so
 * every call passes the same).
 */
#ifndef SRC_KDTREE_H
#define SRC_KDTREE_H

#include "common.h"

struct Diag;
struct ParPool;

/* What a built tree holds per point, an estimate for statistics (and the block kdtree_build
 * asks for first): FLANN's pointer per point (8 bytes), its reordered copy (12), its index
 * permutation (4) and its nodes (about 8 at leaves of 20 points). */
#define KDTREE_BYTES_PER_POINT 32

typedef struct KdTree KdTree;
typedef struct KdScratch KdScratch;

/* |p - q|^2 in double from the floats: the one distance every exact test of the photon lookup
 * and the hit grid decides by (either index kind), so their answers agree to the last bit. */
static inline double kdtree_distance2(const float p[3], const float q[3])
{
    double dx = (double)p[0] - (double)q[0];
    double dy = (double)p[1] - (double)q[1];
    double dz = (double)p[2] - (double)q[2];
    return dx * dx + dy * dy + dz * dz;
}

/* An empty tree (no groups). NULL (Diag runtime error) when out of memory. */
KdTree *kdtree_create(struct Diag *diag);
/* Frees the trees and the tree; NULL is a no-op. */
void kdtree_destroy(KdTree *tree);
/* Frees the trees of the current build: no groups until the next build. */
void kdtree_clear(KdTree *tree);

/* Indexes points[0 .. first[group_count]) (borrowed, see above) in `group_count` >= 0 groups,
 * group g being [first[g], first[g + 1]) (first[0] == 0, non-decreasing; `first` is read
 * during the call only), on the threads of `pool` (NULL: one part per group, built here).
 * False (Diag runtime error) when out of memory or FLANN fails; the tree is then empty. */
bool kdtree_build(KdTree *tree, struct ParPool *pool, const float *points, const int *first,
                  int group_count, struct Diag *diag);

/* Points indexed by the current build (0 when empty). */
int kdtree_count(const KdTree *tree);

/* Per-thread search buffers, grown on demand. NULL (Diag runtime error) when out of memory. */
KdScratch *kdtree_scratch_create(struct Diag *diag);
/* NULL is a no-op. */
void kdtree_scratch_destroy(KdScratch *scratch);

/* The indices of group `group`'s points strictly within `radius` of `query`, ascending, into
 * *indices (borrowed from `scratch`). Returns how many, or -1 when the scratch cannot grow.
 * A radius of 0, a negative radius or NaN finds nothing. */
int kdtree_within(const KdTree *tree, int group, const float query[3], float radius,
                  KdScratch *scratch, const int **indices);

/* The distance from `query` to its k-th nearest point of group `group` (k >= 1; the square root
 * of the k-th smallest kdtree_distance2) when that is below `cap`, into *distance; +infinity
 * when it is not, or the group has fewer than k points. False when the scratch cannot grow. */
bool kdtree_kth_distance(const KdTree *tree, int group, const float query[3], int k, float cap,
                         KdScratch *scratch, double *distance);

/* Bytes the trees hold for the current build (KDTREE_BYTES_PER_POINT per point). */
size_t kdtree_bytes(const KdTree *tree);

#endif
