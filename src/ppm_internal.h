/* ppm_internal: what the files of progressive photon mapping share; private to the ppm module.
 *
 * Contract: ppm is one module in four files, whose one entry point, ppm_render, integrator.h
 * declares. ppm.c drives a render: the pass loop, the eye paths and their hit points, the
 * per-pixel statistics and radii, the checkpoint and the resolve; it owns the Ppm below. A
 * pass's photons are traced by ppm_trace.c, which hands every photon record to the pass's index
 * kind through a PhotonSink. The two index kinds are interchangeable strategies (their images
 * agree up to rounding; options.h's PpmIndex), each in its own file with its own state, opaque
 * here:
 *   - ppm_gather.c (PpmGather): the photon records are stored and indexed by the photon lookup
 *     (photon_lookup.h), and each hit point gathers the records within its radius;
 *   - ppm_deposit.c (PpmDeposit): the hit points are indexed by the hit grid (hit_grid.h), and
 *     each record is deposited, as it is traced, into the hit points whose ball holds it.
 * One kind serves a whole render (ppm.c's index_hit_points is a function of the options), so
 * ppm.c creates only that one; it is created after the Ppm's shared arrays and destroyed before
 * them, and keeps a pointer back to the Ppm. Either kind searches its index by the lookup kind
 * of render.ppm_lookup (ppm_lookup_kind: hash grids or FLANN's kd-trees), which gives the same
 * answers in the same order, so the image is bit-identical for either. Both kinds add a pass's
 * flux and photon count to a pixel's statistics through ppm_update_pixel and set a new pixel's
 * radius through ppm_radius_from_kth, so their radii and counts follow one rule.
 *
 * Threading: a pass runs its parallel loops one after the other (parallel.h); inside one, a
 * worker writes only its rows' pixels (and their hit points), its own chunks of photons (a
 * local copy, written back), its reduction ranges, or its own PathCounters. The Ppm's pass-wide
 * fields (the bundle, the radius, the pass) are read-only while a loop runs; `failed` may be set
 * by any worker (only ever to true).
 *
 * Determinism: photons are traced in chunks of PPM_PHOTON_CHUNK whose records are numbered in
 * chunk order, and every sum a pixel makes runs in an order fixed by the photons alone, so the
 * image is bit-identical for any thread count.
 */
#ifndef SRC_PPM_INTERNAL_H
#define SRC_PPM_INTERNAL_H

#include <stddef.h>
#include <time.h>

#include "integrator.h"
#include "photon_lookup.h"
#include "ppm_radius.h"

struct Diag;
struct GatherChunk;
struct DepositChunk;
struct PpmGather;
struct PpmDeposit;

/* Photons per chunk: the unit of tracing work, and of the records' order. */
#define PPM_PHOTON_CHUNK 4096
/* Image rows per task of the per-pixel parallel loops. */
#define PPM_ROWS_PER_CHUNK 1
/* Passes that index the hit points (deposit passes) trace their photons in batches of this many
 * chunks, reducing the batch's deposits before the next one, so their memory is bounded by a
 * batch whatever the photons per pass. The photon index's batches hold at least as many, and
 * the first this many chunks of a pass set new pixels' initial radii in both kinds. */
#define PPM_BATCH_CHUNKS 8

/* Streams of random numbers (the third seed index keeps them apart). */
typedef enum PpmStream {
    PPM_STREAM_WAVELENGTHS = 0,
    PPM_STREAM_EYE = 1,
    PPM_STREAM_PHOTON = 2
} PpmStream;

typedef struct PixelStat {
    PpmProgress gather;  /* N and R (progressive); tau: the flux (progressive) or the sum of
                          * the pass estimates (global) */
    double direct[3];    /* emission seen directly or through specular chains, summed */
} PixelStat;

/* A pixel's visible point of the current pass. Its per-lane response (throughput times the
 * Lambertian f, including any split weight) is hp_response[pixel * lanes + i]. */
typedef struct HitPoint {
    bool valid;
    bool connected;      /* seen directly, its caustic photons come by the camera connection
                            (ppm_caustics: connect): its gather leaves them out */
    int lane;            /* -1: every lane of the pass bundle; otherwise the one lane kept */
    Vec3 p;
    Vec3 n;              /* unit normal on the eye's side */
} HitPoint;

/* The further hit points of one row's split eye paths. An eye path that splits at a dispersive
 * interface into single-lane paths (spectrum.h's policy: every lane up to 16 lanes) has one hit
 * point per lane: the first is the pixel's HitPoint, the others are appended here, in pixel
 * order (a row is traced left to right by one worker), each with its one lane's response. */
typedef struct LaneHits {
    int count, capacity;
    int *pixel;
    HitPoint *hp;
    float *response;
    bool failed;         /* out of memory (reported after the pass) */
} LaneHits;

/* A caustic photon's flux toward the pixel its position projects into (ppm_caustics:
 * connect), as XYZ. */
typedef struct CameraSplat {
    int pixel;
    float xyz[3];
} CameraSplat;

/* The camera splats one chunk of photons made, in tracing order. */
typedef struct SplatList {
    int count, capacity;
    CameraSplat *splats;
    bool failed;         /* out of memory (reported after the pass) */
} SplatList;

/* A render's state between passes and within one (ppm.c's ppm_render owns it). */
typedef struct Ppm {
    const RenderJob *job;
    int width, height, lanes;
    PixelStat *stats;
    HitPoint *hits;
    float *hp_response;
    LaneHits *lane_hits;         /* one per row */
    int chunk_count;             /* photon chunks per pass */
    bool connect_caustics;       /* ppm_caustics: connect, in a scene with specular surfaces */
    SplatList *splats;           /* per chunk of the pass (connect_caustics), else NULL */
    double *connected;           /* 3 per pixel (connect_caustics), else NULL: the flux toward
                                    the pixel of the caustic photons connected to the camera,
                                    summed over the passes (XYZ) */
    /* The render's index kind: exactly one is set (index_hit_points). */
    struct PpmGather *gather;    /* photon records indexed, hit points gather */
    struct PpmDeposit *deposit;  /* hit points indexed, photons deposit */
    PathCounters *counters;      /* one per worker */
    Wavelengths wl;              /* the pass's bundle */
    uint32_t eye_points[SOBOL_DIMS];  /* the pass's unscrambled Sobol' points (eye paths) */
    double r0;                   /* initial radius (progressive with radius_photons: the
                                    largest initial radius) */
    double radius_adapt;         /* radius_adapt option; 0: every pixel starts at r0 */
    int radius_photons;          /* K of the initial radius; 0: not chosen yet, or no
                                    adaptation */
    int *crowd;                  /* per pixel, while K is chosen (ppm_choose_k): photons within
                                    r0 of its new hit point, -1 for none */
    double pass_radius;          /* global schedule: this pass's radius */
    int pass;
    uint64_t photons_emitted;
    double lookup_seconds;
    int64_t hit_index_passes;    /* passes that indexed the hit points */
    size_t peak_bytes;
    bool failed;
    struct Diag *diag;
} Ppm;

/* Where the photon records of one chunk go while a worker traces it: exactly one of `store`
 * and `deposit` is set, by the pass's index kind, pointing at the worker's local copy of the
 * chunk. */
typedef struct PhotonSink {
    struct GatherChunk *store;     /* photon-record passes: stored (ppm_gather_store) */
    struct DepositChunk *deposit;  /* hit-point passes: deposited (ppm_deposit_photon) */
    bool failed;                   /* a record could not be kept (out of memory): the chunk's
                                      further photons are not traced */
    SplatList *splats;             /* the chunk's camera splats (set by ppm_trace_chunk) */
} PhotonSink;

/* Monotonic wall time in seconds, for the lookup's share of a pass. */
static inline double ppm_now_seconds(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* ---- ppm.c: the radius and the per-pixel statistics ------------------------------------------ */

/* The kind both indexes are searched by, render.ppm_lookup (a function of the options alone). */
PlookKind ppm_lookup_kind(const RenderOptions *options);

/* The initial radius for a K-th nearest photon at `distance` (double, INFINITY: none): at most
 * r0, at least r0 / 1000, and a float (gathers test |p - q| < (float)radius) no larger than the
 * distance, so the K-th photon itself is never counted. */
double ppm_radius_from_kth(const Ppm *ppm, double distance);

/* K of the initial radius from ppm->crowd (its first `pixels` entries, reordered): radius_adapt
 * times the median count over the pixels with a new hit point, within [16, 256]; unchanged
 * when there is none. */
void ppm_choose_k(Ppm *ppm, size_t pixels);

/* A pixel's pass: flux phi (XYZ) and mean photon count mean_m over its hit points, gathered
 * within `radius`, into its statistics (nothing when phi is not finite). */
void ppm_update_pixel(const Ppm *ppm, PixelStat *stat, const double phi[3], double mean_m,
                      double radius);

/* ---- ppm_trace.c: photon paths --------------------------------------------------------------- */

/* Traces the photons of chunk `chunk` of the pass (PPM_PHOTON_CHUNK of them, fewer in the last)
 * from the lights, with the pass's bundle, handing every record to `sink` in tracing order.
 * A record is caustic where the photon reached its diffuse surface through specular surfaces
 * only and connect_caustics is set; each caustic record seen by the camera also makes a camera
 * splat, in the chunk's list ppm->splats[chunk]. */
void ppm_trace_chunk(const Ppm *ppm, int chunk, PhotonSink *sink, PathCounters *counters);

/* ---- ppm_gather.c: photon records indexed, hit points gather --------------------------------- */

/* The photon-record index kind for `ppm` (its sizes and chunk count set). NULL with a Diag
 * runtime error when out of memory. */
struct PpmGather *ppm_gather_create(Ppm *ppm, struct Diag *diag);
/* NULL is a no-op. */
void ppm_gather_destroy(struct PpmGather *gather);

/* One pass's photons, traced batch by batch, stored and gathered by the pass's hit points into
 * the pixels' statistics; *bytes: the largest batch's lookup. False when the pass failed (with
 * ppm->failed and a Diag error) or was cancelled. */
bool ppm_gather_pass(struct PpmGather *gather, size_t *bytes);

/* Keeps a record of the photon at `hit` (arriving along `dir`, lane `lane`, -1 for all, with
 * `power`; `caustic`: left out by connected hit points) in the chunk. False once the chunk is
 * out of memory. */
bool ppm_gather_store(struct GatherChunk *chunk, int lanes, const Hit *hit, Vec3 dir, int lane,
                      const Spec *power, bool caustic);

/* The photon index's bytes per record at `lanes` lanes with a lookup of `kind` (the record, the
 * lookup's copy and, for PLOOK_FLANN, its trees). */
size_t ppm_gather_bytes_per_photon(int lanes, PlookKind kind);

/* ---- ppm_deposit.c: hit points indexed, photons deposit -------------------------------------- */

/* The hit-point index kind for `ppm` (its sizes and chunk count set). NULL with a Diag runtime
 * error when out of memory. */
struct PpmDeposit *ppm_deposit_create(Ppm *ppm, struct Diag *diag);
/* NULL is a no-op. */
void ppm_deposit_destroy(struct PpmDeposit *deposit);

/* One pass with `lane_hit_count` further hit points (LaneHits): the hit points indexed, the
 * photons traced batch by batch and deposited, the sums into the pixels' statistics; *bytes:
 * the hit points' index and the largest batch's deposits. False when the pass failed (with
 * ppm->failed and a Diag error) or was cancelled. */
bool ppm_deposit_pass(struct PpmDeposit *deposit, size_t lane_hit_count, size_t *bytes);

/* Deposits the photon record at `hit` (arriving along `dir`, lane `lane`, -1 for all, with
 * `power`) into the pass's hit points whose ball holds it, in the chunk's lists; a `caustic`
 * one not into connected hit points (only, where their radius is not set yet, for it). False
 * once the chunk is out of memory. */
bool ppm_deposit_photon(const struct PpmDeposit *deposit, struct DepositChunk *chunk,
                        const Hit *hit, Vec3 dir, int lane, const Spec *power, bool caustic,
                        PathCounters *counters);

#endif
