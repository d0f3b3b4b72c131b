#include "geometry.h"

#include <float.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include <embree3/rtcore.h>

#include "diag.h"
#include "rng.h"
#include "sampling.h"
#include "scene.h"

/* Spawn offset relative to the magnitude of a primitive's coordinates: 2^-16 is ~128 float
 * ulps, far above the rounding of a recomputed hit point, far below any feature size. */
#define GEOM_OFFSET_RELATIVE 0x1p-16f

struct GeomDevice {
    RTCDevice device;
    Diag *build_diag;      /* where the error callback reports; set only while building */
};

typedef enum PrimKind { PRIM_TRIANGLES, PRIM_SPHERE, PRIM_KIND_COUNT } PrimKind;

/* What an Embree geometry id stands for. */
typedef struct PrimInfo {
    PrimKind kind;
    int object;             /* or -1 */
    int light;              /* or -1 */
    const float *positions; /* triangles: xyz per vertex */
    const uint32_t *indices;
    const float *normals;   /* triangles: unit vertex normals, or NULL (flat) */
    Vec3 center;            /* sphere */
    float radius;
    float offset;           /* spawn distance */
} PrimInfo;

struct Geometry {
    GeomDevice *device;
    RTCScene scene;
    PrimInfo *prims;
    int prim_count;         /* Embree geometries, one PrimInfo each */
    int64_t primitives;     /* triangles and spheres in them */
    void **blocks;          /* vertex and index arrays built here for quads and boxes */
    int block_count;
    Vec3 bounds_lo, bounds_hi;
};

/* Embree 3 has no error-string function: its codes by name (rtcore_device.h). */
static const char *embree_error_name(enum RTCError code)
{
    switch (code) {
    case RTC_ERROR_NONE:
        return "RTC_ERROR_NONE";
    case RTC_ERROR_UNKNOWN:
        return "RTC_ERROR_UNKNOWN";
    case RTC_ERROR_INVALID_ARGUMENT:
        return "RTC_ERROR_INVALID_ARGUMENT";
    case RTC_ERROR_INVALID_OPERATION:
        return "RTC_ERROR_INVALID_OPERATION";
    case RTC_ERROR_OUT_OF_MEMORY:
        return "RTC_ERROR_OUT_OF_MEMORY";
    case RTC_ERROR_UNSUPPORTED_CPU:
        return "RTC_ERROR_UNSUPPORTED_CPU (the CPU lacks SSE2)";
    case RTC_ERROR_CANCELLED:
        return "RTC_ERROR_CANCELLED";
    }
    return "an unknown Embree error";
}

static void on_embree_error(void *user, enum RTCError code, const char *message)
{
    GeomDevice *device = user;
    if (device->build_diag) {
        diag_runtime(device->build_diag, NULL, "Embree: %s: %s", embree_error_name(code),
                     message ? message : "(no message)");
    }
}

GeomDevice *geom_device_create(int threads, Diag *diag)
{
    GeomDevice *device = calloc(1, sizeof(*device));
    if (!device) {
        diag_runtime(diag, NULL, "out of memory");
        return NULL;
    }
    char config[64] = "";
    if (threads > 0) {
        snprintf(config, sizeof(config), "threads=%d", threads);
    }
    device->device = rtcNewDevice(config[0] ? config : NULL);
    if (!device->device) {
        diag_runtime(diag, NULL, "cannot create an Embree device: %s",
                     embree_error_name(rtcGetDeviceError(NULL)));
        free(device);
        return NULL;
    }
    rtcSetDeviceErrorFunction(device->device, on_embree_error, device);
    return device;
}

void geom_device_destroy(GeomDevice *device)
{
    if (!device) {
        return;
    }
    rtcReleaseDevice(device->device);
    free(device);
}

/* Four quad corners and two triangles; normal (v1 - v0) x (v2 - v0) = u x v. */
static int quad_vertices(Vec3 corner, Vec3 u, Vec3 v, float *out)
{
    Vec3 p[4] = {corner, v3_add(corner, u), v3_add(v3_add(corner, u), v), v3_add(corner, v)};
    for (int i = 0; i < 4; i++) {
        out[3 * i + 0] = p[i].x;
        out[3 * i + 1] = p[i].y;
        out[3 * i + 2] = p[i].z;
    }
    return 4;
}

static const uint32_t QUAD_INDICES[6] = {0, 1, 2, 0, 2, 3};

/* Six outward faces, each a quad (corner, u, v) with u x v pointing out of the box. */
static void box_faces(Vec3 lo, Vec3 hi, Vec3 corner[6], Vec3 u[6], Vec3 v[6])
{
    Vec3 d = v3_sub(hi, lo);
    Vec3 dx = v3(d.x, 0, 0);
    Vec3 dy = v3(0, d.y, 0);
    Vec3 dz = v3(0, 0, d.z);
    /* -x, +x, -y, +y, -z, +z */
    corner[0] = lo;                 u[0] = dz; v[0] = dy;
    corner[1] = v3_add(lo, dx);     u[1] = dy; v[1] = dz;
    corner[2] = lo;                 u[2] = dx; v[2] = dz;
    corner[3] = v3_add(lo, dy);     u[3] = dz; v[3] = dx;
    corner[4] = lo;                 u[4] = dy; v[4] = dx;
    corner[5] = v3_add(lo, dz);     u[5] = dx; v[5] = dy;
}

static float max_abs_coordinate(const float *positions, int vertex_count)
{
    float m = 0.0f;
    for (int i = 0; i < 3 * vertex_count; i++) {
        m = fmaxf(m, fabsf(positions[i]));
    }
    return m;
}

static void grow_bounds(Geometry *geom, Vec3 lo, Vec3 hi)
{
    geom->bounds_lo = v3_min(geom->bounds_lo, lo);
    geom->bounds_hi = v3_max(geom->bounds_hi, hi);
}

/* Commit `g`, attach it to the scene (which keeps the only reference) and start its PrimInfo.
 * NULL when Embree reported an error. */
static PrimInfo *commit_and_attach(Geometry *geom, RTCGeometry g, PrimKind kind, int object,
                                   int light, Diag *diag)
{
    rtcCommitGeometry(g);
    unsigned id = rtcAttachGeometry(geom->scene, g);
    rtcReleaseGeometry(g);
    if (diag_has_error(diag)) {
        return NULL;
    }
    /* Ids count from 0 in attach order, so prims[] is indexed by geomID. */
    ASSERT((int)id == geom->prim_count);
    PrimInfo *info = &geom->prims[id];
    geom->prim_count++;
    info->kind = kind;
    info->object = object;
    info->light = light;
    return info;
}

/* Attach a triangle geometry over (possibly shared) buffers; records its PrimInfo. */
static bool attach_triangles(Geometry *geom, const float *positions, const float *normals,
                             int vertex_count, const uint32_t *indices, int triangle_count,
                             int object, int light, Diag *diag)
{
    RTCGeometry g = rtcNewGeometry(geom->device->device, RTC_GEOMETRY_TYPE_TRIANGLE);
    if (!g) {
        return diag_runtime(diag, NULL, "cannot create an Embree triangle geometry");
    }
    rtcSetSharedGeometryBuffer(g, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, positions, 0,
                               3 * sizeof(float), (size_t)vertex_count);
    rtcSetSharedGeometryBuffer(g, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, indices, 0,
                               3 * sizeof(uint32_t), (size_t)triangle_count);
    PrimInfo *info = commit_and_attach(geom, g, PRIM_TRIANGLES, object, light, diag);
    if (!info) {
        return false;
    }
    geom->primitives += triangle_count;
    info->positions = positions;
    info->indices = indices;
    info->normals = normals;
    info->offset = fmaxf(max_abs_coordinate(positions, vertex_count), FLT_MIN) *
                   GEOM_OFFSET_RELATIVE;
    Vec3 lo = v3(INFINITY, INFINITY, INFINITY);
    Vec3 hi = v3(-INFINITY, -INFINITY, -INFINITY);
    for (int i = 0; i < vertex_count; i++) {
        Vec3 p = v3(positions[3 * i], positions[3 * i + 1], positions[3 * i + 2]);
        lo = v3_min(lo, p);
        hi = v3_max(hi, p);
    }
    grow_bounds(geom, lo, hi);
    return true;
}

static bool attach_sphere(Geometry *geom, Vec3 center, float radius, int object, int light,
                          Diag *diag)
{
    RTCGeometry g = rtcNewGeometry(geom->device->device, RTC_GEOMETRY_TYPE_SPHERE_POINT);
    if (!g) {
        return diag_runtime(diag, NULL, "cannot create an Embree sphere geometry");
    }
    float *c = rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT4,
                                       4 * sizeof(float), 1);
    if (!c) {
        rtcReleaseGeometry(g);
        return diag_runtime(diag, NULL, "cannot allocate an Embree sphere buffer");
    }
    c[0] = center.x;
    c[1] = center.y;
    c[2] = center.z;
    c[3] = radius;
    PrimInfo *info = commit_and_attach(geom, g, PRIM_SPHERE, object, light, diag);
    if (!info) {
        return false;
    }
    geom->primitives++;
    info->center = center;
    info->radius = radius;
    info->offset = (v3_max_abs(center) + radius) * GEOM_OFFSET_RELATIVE;
    Vec3 r = v3(radius, radius, radius);
    grow_bounds(geom, v3_sub(center, r), v3_add(center, r));
    return true;
}

/* A zeroed array owned by the Geometry, with one spare element: Embree reads 16 bytes from the
 * last FLOAT3 vertex. */
static void *new_block(Geometry *geom, size_t count, size_t size, Diag *diag)
{
    void *block = calloc(count + 1, size);
    if (!block) {
        diag_runtime(diag, NULL, "out of memory");
        return NULL;
    }
    geom->blocks[geom->block_count++] = block;
    return block;
}

static bool attach_shape(Geometry *geom, const Scene *scene, const Shape *shape, int object,
                         int light, Diag *diag)
{
    switch (shape->kind) {
    case SHAPE_SPHERE:
        return attach_sphere(geom, shape->center, shape->radius, object, light, diag);
    case SHAPE_QUAD: {
        float *v = new_block(geom, 3 * 4, sizeof(float), diag);
        if (!v) {
            return false;
        }
        quad_vertices(shape->corner, shape->u, shape->v, v);
        return attach_triangles(geom, v, NULL, 4, QUAD_INDICES, 2, object, light, diag);
    }
    case SHAPE_BOX: {
        /* One triangle geometry per box: 6 faces x 4 vertices, 12 triangles. */
        float *v = new_block(geom, 3 * 24, sizeof(float), diag);
        uint32_t *indices = new_block(geom, 3 * 12, sizeof(uint32_t), diag);
        if (!v || !indices) {
            return false;
        }
        Vec3 corner[6], u[6], w[6];
        box_faces(shape->box_min, shape->box_max, corner, u, w);
        for (int f = 0; f < 6; f++) {
            quad_vertices(corner[f], u[f], w[f], v + 12 * f);
        }
        for (int f = 0; f < 6; f++) {
            for (int i = 0; i < 6; i++) {
                indices[6 * f + i] = (uint32_t)(4 * f) + QUAD_INDICES[i];
            }
        }
        return attach_triangles(geom, v, NULL, 24, indices, 12, object, light, diag);
    }
    case SHAPE_MESH: {
        const Mesh *mesh = &scene->meshes[shape->mesh];
        return attach_triangles(geom, mesh->positions, mesh->normals, mesh->vertex_count,
                                mesh->indices, mesh->triangle_count, object, light, diag);
    }
    case SHAPE_KIND_COUNT:
        break;
    }
    ASSERT(!"bad shape kind");
    return false;
}

Geometry *geom_create(GeomDevice *device, const Scene *scene, Diag *diag)
{
    Geometry *geom = calloc(1, sizeof(*geom));
    int total = scene->object_count + scene->light_count;
    if (!geom) {
        diag_runtime(diag, NULL, "out of memory");
        return NULL;
    }
    geom->device = device;
    geom->bounds_lo = v3(INFINITY, INFINITY, INFINITY);
    geom->bounds_hi = v3(-INFINITY, -INFINITY, -INFINITY);
    geom->prims = calloc((size_t)total + 1, sizeof(PrimInfo));
    geom->blocks = calloc(2 * (size_t)total + 1, sizeof(void *));
    if (!geom->prims || !geom->blocks) {
        diag_runtime(diag, NULL, "out of memory");
        geom_destroy(geom);
        return NULL;
    }
    device->build_diag = diag;
    geom->scene = rtcNewScene(device->device);
    bool ok = geom->scene != NULL;
    if (ok) {
        /* ROBUST: traversal without the optimisations that cost accuracy, so rays do not slip
         * through the shared edges of closed meshes (Embree 3, rtcSetSceneFlags(3)). */
        rtcSetSceneFlags(geom->scene, RTC_SCENE_FLAG_ROBUST);
        rtcSetSceneBuildQuality(geom->scene, RTC_BUILD_QUALITY_HIGH);
    }
    for (int i = 0; ok && i < scene->object_count; i++) {
        ok = attach_shape(geom, scene, &scene->objects[i].shape, i, -1, diag);
    }
    for (int i = 0; ok && i < scene->light_count; i++) {
        ok = attach_shape(geom, scene, &scene->lights[i].shape, -1, i, diag);
    }
    if (ok) {
        rtcCommitScene(geom->scene);
        ok = !diag_has_error(diag);
    }
    device->build_diag = NULL;
    if (!ok) {
        if (!diag_has_error(diag)) {
            diag_runtime(diag, NULL, "cannot build the Embree scene");
        }
        geom_destroy(geom);
        return NULL;
    }
    return geom;
}

void geom_destroy(Geometry *geom)
{
    if (!geom) {
        return;
    }
    if (geom->scene) {
        rtcReleaseScene(geom->scene);
    }
    for (int i = 0; i < geom->block_count; i++) {
        free(geom->blocks[i]);
    }
    free(geom->blocks);
    free(geom->prims);
    free(geom);
}

static inline Vec3 vertex(const PrimInfo *info, uint32_t index)
{
    const float *p = info->positions + 3 * (size_t)index;
    return v3(p[0], p[1], p[2]);
}

/* A ray from t = 0 to t_max. The mask must be non-zero to hit anything: Debian's Embree is built
 * with ray masks, and a primitive is hit only where ray mask & geometry mask != 0 (Embree 3,
 * rtcSetGeometryMask(3)). */
static void init_ray(struct RTCRay *ray, Vec3 origin, Vec3 dir, float t_max)
{
    ray->org_x = origin.x;
    ray->org_y = origin.y;
    ray->org_z = origin.z;
    ray->dir_x = dir.x;
    ray->dir_y = dir.y;
    ray->dir_z = dir.z;
    ray->tnear = 0.0f;
    ray->tfar = t_max;
    ray->time = 0.0f;
    ray->mask = 0xFFFFFFFFu;
    ray->id = 0;
    ray->flags = 0;
}

static void init_rayhit(struct RTCRayHit *rh, Vec3 origin, Vec3 dir, float t_max)
{
    init_ray(&rh->ray, origin, dir, t_max);
    rh->hit.geomID = RTC_INVALID_GEOMETRY_ID;
    rh->hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
}

/* The interpolated vertex normal at barycentrics (u, v), unit, on ng's side of the triangle;
 * ng itself where the interpolation has no direction (zero or non-finite: degenerate faces, or
 * vertex normals that cancel). */
static Vec3 shading_normal(const float *normals, const uint32_t *tri, float u, float v, Vec3 ng)
{
    const float *n0 = normals + 3 * (size_t)tri[0];
    const float *n1 = normals + 3 * (size_t)tri[1];
    const float *n2 = normals + 3 * (size_t)tri[2];
    float w = 1.0f - u - v;
    Vec3 n = v3(w * n0[0] + u * n1[0] + v * n2[0], w * n0[1] + u * n1[1] + v * n2[1],
                w * n0[2] + u * n1[2] + v * n2[2]);
    float len = v3_length(n);
    if (!(len > 0.0f) || !isfinite(len)) {
        return ng;
    }
    n = v3_scale(n, 1.0f / len);
    return v3_dot(n, ng) < 0.0f ? v3_neg(n) : n;
}

bool geom_intersect(const Geometry *geom, Vec3 origin, Vec3 dir, float t_max, Hit *hit)
{
    struct RTCIntersectContext context;
    rtcInitIntersectContext(&context);
    struct RTCRayHit rh;
    init_rayhit(&rh, origin, dir, t_max);
    rtcIntersect1(geom->scene, &context, &rh);
    if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID) {
        return false;
    }
    const PrimInfo *info = &geom->prims[rh.hit.geomID];
    hit->t = rh.ray.tfar;
    hit->object = info->object;
    hit->light = info->light;
    hit->offset = info->offset;
    Vec3 ng = v3(rh.hit.Ng_x, rh.hit.Ng_y, rh.hit.Ng_z);
    float len = v3_length(ng);
    hit->ng = len > 0.0f ? v3_scale(ng, 1.0f / len) : v3_scale(dir, -1.0f / v3_length(dir));
    hit->ns = hit->ng;
    switch (info->kind) {
    case PRIM_TRIANGLES: {
        const uint32_t *tri = info->indices + 3 * (size_t)rh.hit.primID;
        Vec3 a = vertex(info, tri[0]);
        Vec3 b = vertex(info, tri[1]);
        Vec3 c = vertex(info, tri[2]);
        float u = rh.hit.u;
        float v = rh.hit.v;
        /* From the vertices, not origin + t dir: the error then scales with the triangle's
         * coordinates, not with the ray's length. */
        hit->p = v3_add(v3_add(v3_scale(a, 1.0f - u - v), v3_scale(b, u)), v3_scale(c, v));
        if (info->normals) {
            hit->ns = shading_normal(info->normals, tri, u, v, hit->ng);
        }
        break;
    }
    case PRIM_SPHERE: {
        Vec3 p = v3_madd(origin, dir, rh.ray.tfar);
        Vec3 d = v3_sub(p, info->center);
        float dist = v3_length(d);
        if (!(dist > 0.0f)) {
            d = v3(rh.hit.Ng_x, rh.hit.Ng_y, rh.hit.Ng_z);
            dist = v3_length(d);
        }
        hit->p = v3_madd(info->center, d, info->radius / dist);
        break;
    }
    case PRIM_KIND_COUNT:
        break;
    }
    return true;
}

bool geom_occluded(const Geometry *geom, Vec3 origin, Vec3 dir, float t_max)
{
    struct RTCIntersectContext context;
    rtcInitIntersectContext(&context);
    struct RTCRay ray;
    init_ray(&ray, origin, dir, t_max);
    rtcOccluded1(geom->scene, &context, &ray);
    return ray.tfar < 0.0f;
}

int64_t geom_primitive_count(const Geometry *geom)
{
    return geom->primitives;
}

double geom_bench_raw_rays(const Geometry *geom, long count, uint64_t seed, long *hits)
{
    Rng rng = rng_seed(seed, 0x6265, 0, 0);
    Vec3 lo = geom->bounds_lo;
    Vec3 extent = v3_sub(geom->bounds_hi, geom->bounds_lo);
    struct RTCIntersectContext context;
    rtcInitIntersectContext(&context);
    long hit_count = 0;
    struct timespec t0, t1;
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t0);
    for (long i = 0; i < count; i++) {
        float ux = rng_uniform(&rng), uy = rng_uniform(&rng), uz = rng_uniform(&rng);
        Vec3 d = smp_uniform_sphere(rng_uniform(&rng), rng_uniform(&rng));
        struct RTCRayHit rh;
        Vec3 o = v3(lo.x + ux * extent.x, lo.y + uy * extent.y, lo.z + uz * extent.z);
        init_rayhit(&rh, o, d, INFINITY);
        rtcIntersect1(geom->scene, &context, &rh);
        hit_count += rh.hit.geomID != RTC_INVALID_GEOMETRY_ID;
    }
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t1);
    double seconds = (double)(t1.tv_sec - t0.tv_sec) + 1e-9 * (double)(t1.tv_nsec - t0.tv_nsec);
    *hits = hit_count;
    return seconds > 0.0 ? (double)count / seconds : 0.0;
}
