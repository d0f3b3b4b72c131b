/* geometry: ray queries against the scene's surfaces, on Embree 3.
 *
 * This is the only file that includes Embree. A GeomDevice wraps one Embree device (create one
 * per process and share it); a Geometry is one committed Embree scene built from a Scene's
 * objects and lights. Quads and boxes become triangles (front of a quad = the u x v side; box
 * faces point outward), meshes are shared with the Scene's padded buffers, spheres are Embree
 * sphere points. Building is not thread-safe; after geom_create returns, geom_intersect and
 * geom_occluded may be called from any number of threads (the Geometry is read-only).
 * The Scene must outlive the Geometry (mesh buffers are shared, not copied).
 *
 * Self-intersection: a hit point is recomputed from the primitive (barycentrics on triangles,
 * re-projection onto spheres) and carries an offset distance proportional to the magnitude of
 * the primitive's coordinates; geom_spawn moves a ray origin by that distance along the
 * geometric normal, to the side the new ray leaves on. Rays then start at t = 0. This is
 * scale-invariant: the same image results at scene scale 1e-3 and 1e4.
 *
 * Shading normals: a mesh with vertex normals (Mesh.normals) is shaded smooth with `ns`; the
 * geometric normal stays what decides sides (which side a ray leaves on, what is inside glass),
 * so interpolated normals never let light through a surface (material.h says how).
 */
#ifndef SRC_GEOMETRY_H
#define SRC_GEOMETRY_H

#include "common.h"
#include "vecmath.h"

struct Diag;
struct Scene;

typedef struct GeomDevice GeomDevice;
typedef struct Geometry Geometry;

typedef struct Hit {
    float t;             /* ray parameter, in units of |dir| */
    Vec3 p;              /* world-space hit point, on the surface */
    Vec3 ng;             /* unit geometric normal: quad u x v, box outward, sphere outward */
    Vec3 ns;             /* unit shading normal, on ng's side (ns . ng >= 0): a smooth mesh's
                            vertex normals interpolated with the barycentrics; ng elsewhere */
    float offset;        /* spawn distance that clears this surface's rounding error */
    int object;          /* index into Scene.objects, or -1 */
    int light;           /* index into Scene.lights, or -1 */
} Hit;

/* One Embree device. `threads` caps Embree's build threads (0 = all). */
GeomDevice *geom_device_create(int threads, struct Diag *diag);
void geom_device_destroy(GeomDevice *device);

/* Build and commit the scene's geometry. NULL (Diag runtime error carrying Embree's message)
 * on failure. */
Geometry *geom_create(GeomDevice *device, const struct Scene *scene, struct Diag *diag);
void geom_destroy(Geometry *geom);

/* Closest hit along origin + t dir, t in (0, t_max). False on a miss. */
bool geom_intersect(const Geometry *geom, Vec3 origin, Vec3 dir, float t_max, Hit *hit);

/* True when anything blocks origin + t dir for t in (0, t_max). */
bool geom_occluded(const Geometry *geom, Vec3 origin, Vec3 dir, float t_max);

/* A ray origin just off the surface of `hit`, on the side `dir` points to. */
static inline Vec3 geom_spawn(const Hit *hit, Vec3 dir)
{
    float side = v3_dot(dir, hit->ng) >= 0.0f ? hit->offset : -hit->offset;
    return v3_madd(hit->p, hit->ng, side);
}

/* Number of primitives in the BVH: triangles (quads and boxes included) and spheres. The cost
 * model of `--wavelengths auto` prices a ray by it (wl_auto.h). */
int64_t geom_primitive_count(const Geometry *geom);

/* Benchmark: trace `count` random rays (origins uniform in the scene bounds, directions uniform
 * on the sphere, seeded by `seed`) with bare rtcIntersect1 calls on one thread and return the
 * rate in rays per second of thread CPU time; *hits receives the number that hit. */
double geom_bench_raw_rays(const Geometry *geom, long count, uint64_t seed, long *hits);

#endif
