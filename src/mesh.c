#include "mesh.h"

#include <limits.h>
#include <math.h>

#include <assimp/cimport.h>
#include <assimp/postprocess.h>
#include <assimp/scene.h>

#include "arena.h"
#include "diag.h"
#include "mesh_scan.h"

/* World-space coordinates must stay within +-MESH_MAX_ABS_COORD: Embree's triangle test forms
 * triple products of coordinate differences, and (2e12)^3 = 8e36 is still below FLT_MAX. */
#define MESH_MAX_ABS_COORD 1e12f

/* Deeper node hierarchies are rejected so a hostile file cannot exhaust the stack. */
#define MESH_MAX_NODE_DEPTH 512

/* Post-processing applied after the raw data has been validated. JoinIdenticalVertices
 * re-indexes (the OBJ importer emits one vertex per face corner); it reads vertices through face
 * indices, so it must not see out-of-range indices, and it silently merges a NaN vertex into its
 * neighbour. Hence the two-step import. Polygons are split into triangle fans here (add_mesh), not
 * by aiProcess_Triangulate, which aborts the process on an assertion for some malformed faces
 * (Assimp 5.2.5, found by tests/fuzz/fuzz_mesh.c). Node transforms are applied by walk_node, not
 * aiProcess_PreTransformVertices, which rejects point clouds with an obscure message instead of
 * letting us say "no triangles". */
#define MESH_POST_STEPS aiProcess_JoinIdenticalVertices

/* State of one pass over the node hierarchy. With positions == NULL the pass only counts; the
 * second pass fills the arrays sized by the first. */
typedef struct MeshWalk {
    const struct aiScene *scene;
    const char *path;
    const SrcLoc *loc;
    Diag *diag;
    int vertex_count;      /* vertices (and triangles) visited so far, <= INT32_MAX */
    int triangle_count;
    float *positions;      /* fill pass: 3 * total vertices (+ padding) */
    uint32_t *indices;     /* fill pass: 3 * total triangles */
    float *normals;        /* fill pass: 3 * total vertices */
} MeshWalk;

/* Only the affine part is kept: the importers we support produce no projective node matrices. */
static Xform xform_from_ai(const struct aiMatrix4x4 *m)
{
    Xform x = {{{(float)m->a1, (float)m->a2, (float)m->a3, (float)m->a4},
                {(float)m->b1, (float)m->b2, (float)m->b3, (float)m->b4},
                {(float)m->c1, (float)m->c2, (float)m->c3, (float)m->c4}}};
    return x;
}

/* Checks on the data as imported, before any post-processing step reads it: every face index is
 * in range, every vertex is finite, and some face has at least three corners. */
static bool check_raw(const struct aiScene *scene, const char *path, const SrcLoc *loc,
                      Diag *diag)
{
    bool has_polygon = false;
    for (unsigned m = 0; m < scene->mNumMeshes; m++) {
        const struct aiMesh *mesh = scene->mMeshes[m];
        if (!mesh || (mesh->mNumVertices > 0 && !mesh->mVertices) ||
            (mesh->mNumFaces > 0 && !mesh->mFaces)) {
            return diag_input(diag, loc, "cannot load mesh '%s': mesh %u is incomplete", path, m);
        }
        for (unsigned i = 0; i < mesh->mNumVertices; i++) {
            const struct aiVector3D *p = &mesh->mVertices[i];
            if (!isfinite(p->x) || !isfinite(p->y) || !isfinite(p->z)) {
                return diag_input(diag, loc, "mesh '%s': vertex (%g, %g, %g) is not finite", path,
                                  (double)p->x, (double)p->y, (double)p->z);
            }
        }
        for (unsigned f = 0; f < mesh->mNumFaces; f++) {
            const struct aiFace *face = &mesh->mFaces[f];
            if (face->mNumIndices > 0 && !face->mIndices) {
                return diag_input(diag, loc, "cannot load mesh '%s': face %u is incomplete", path,
                                  f);
            }
            for (unsigned k = 0; k < face->mNumIndices; k++) {
                if (face->mIndices[k] >= mesh->mNumVertices) {
                    return diag_input(diag, loc,
                                      "mesh '%s': face %u refers to vertex %u, but there are "
                                      "only %u vertices",
                                      path, f, face->mIndices[k], mesh->mNumVertices);
                }
            }
            has_polygon = has_polygon || face->mNumIndices >= 3;
        }
    }
    if (!has_polygon) {
        return diag_input(diag, loc, "mesh '%s' has no triangles", path);
    }
    return true;
}

/* Triangles of the fans of the mesh's polygons (n corners give n - 2), saturating at UINT_MAX
 * (more than add_mesh accepts). Points and lines give none. */
static unsigned count_triangles(const struct aiMesh *mesh)
{
    unsigned count = 0;
    for (unsigned f = 0; f < mesh->mNumFaces; f++) {
        unsigned n = mesh->mFaces[f].mNumIndices;
        unsigned add = n >= 3 ? n - 2 : 0;
        count = add > UINT_MAX - count ? UINT_MAX : count + add;
    }
    return count;
}

/* The cofactor matrix of x's linear part, det(A) A^-T: it maps the cross product of two edges
 * to the cross product of the transformed edges, (A a) x (A b) = cof(A) (a x b), so a file's
 * normal keeps its side of the transformed face even under a mirroring transform. */
static Vec3 cofactor_apply(const Xform *x, Vec3 n)
{
    const float (*a)[4] = x->m;
    Vec3 c0 = v3(a[1][1] * a[2][2] - a[1][2] * a[2][1], a[1][2] * a[2][0] - a[1][0] * a[2][2],
                 a[1][0] * a[2][1] - a[1][1] * a[2][0]);
    Vec3 c1 = v3(a[0][2] * a[2][1] - a[0][1] * a[2][2], a[0][0] * a[2][2] - a[0][2] * a[2][0],
                 a[0][1] * a[2][0] - a[0][0] * a[2][1]);
    Vec3 c2 = v3(a[0][1] * a[1][2] - a[0][2] * a[1][1], a[0][2] * a[1][0] - a[0][0] * a[1][2],
                 a[0][0] * a[1][1] - a[0][1] * a[1][0]);
    return v3(v3_dot(c0, n), v3_dot(c1, n), v3_dot(c2, n));
}

/* Unit vertex normals of one appended mesh (vertices [base, base + count) of the walk): the
 * file's normal where it has a finite, non-zero one, otherwise the area-weighted mean of the
 * adjacent faces' normals (each face adds (b - a) x (c - a), twice its area times its unit
 * normal). A vertex with neither (only degenerate faces) gets (0, 0, 0): the geometry then
 * shades it with the face normal. */
static void fill_normals(MeshWalk *walk, const struct aiMesh *mesh, const Xform *world_from_mesh,
                         uint32_t base, const uint32_t *first, const uint32_t *end)
{
    float *normals = walk->normals + 3 * (size_t)base;
    const float *positions = walk->positions;
    for (unsigned i = 0; i < 3 * mesh->mNumVertices; i++) {
        normals[i] = 0.0f;
    }
    for (const uint32_t *t = first; t < end; t += 3) {
        Vec3 p[3];
        for (int k = 0; k < 3; k++) {
            const float *q = positions + 3 * (size_t)t[k];
            p[k] = v3(q[0], q[1], q[2]);
        }
        Vec3 n = v3_cross(v3_sub(p[1], p[0]), v3_sub(p[2], p[0]));
        if (!v3_is_finite(n)) {
            continue;
        }
        for (int k = 0; k < 3; k++) {
            float *out = walk->normals + 3 * (size_t)t[k];
            out[0] += n.x;
            out[1] += n.y;
            out[2] += n.z;
        }
    }
    for (unsigned i = 0; i < mesh->mNumVertices; i++) {
        float *out = normals + 3 * (size_t)i;
        Vec3 n = v3(out[0], out[1], out[2]);
        if (mesh->mNormals) {
            const struct aiVector3D *f = &mesh->mNormals[i];
            Vec3 file = cofactor_apply(world_from_mesh, v3((float)f->x, (float)f->y, (float)f->z));
            float len = v3_length(file);
            if (isfinite(len) && len > 0.0f) {
                n = file;
            }
        }
        float len = v3_length(n);
        n = isfinite(len) && len > 0.0f ? v3_scale(n, 1.0f / len) : v3(0.0f, 0.0f, 0.0f);
        out[0] = n.x;
        out[1] = n.y;
        out[2] = n.z;
    }
}

/* Append one instance of `mesh` placed by `world_from_mesh`. Meshes without triangles (points,
 * lines) contribute nothing, not even vertices. */
static bool add_mesh(MeshWalk *walk, const struct aiMesh *mesh, const Xform *world_from_mesh)
{
    unsigned triangles = count_triangles(mesh);
    if (triangles == 0) {
        return true;
    }
    if (mesh->mNumVertices > (unsigned)(INT32_MAX - walk->vertex_count)) {
        return diag_input(walk->diag, walk->loc, "mesh '%s' has more than %d vertices", walk->path,
                          INT32_MAX);
    }
    if (triangles > (unsigned)(INT32_MAX - walk->triangle_count)) {
        return diag_input(walk->diag, walk->loc, "mesh '%s' has more than %d triangles",
                          walk->path, INT32_MAX);
    }
    if (walk->positions) {
        float *out = walk->positions + 3 * (size_t)walk->vertex_count;
        for (unsigned i = 0; i < mesh->mNumVertices; i++) {
            const struct aiVector3D *p = &mesh->mVertices[i];
            Vec3 w = xform_point(world_from_mesh, v3((float)p->x, (float)p->y, (float)p->z));
            if (!v3_is_finite(w)) {
                return diag_input(walk->diag, walk->loc,
                                  "mesh '%s': vertex (%g, %g, %g) is not finite after the "
                                  "transform",
                                  walk->path, (double)p->x, (double)p->y, (double)p->z);
            }
            if (v3_max_abs(w) > MESH_MAX_ABS_COORD) {
                return diag_input(walk->diag, walk->loc,
                                  "mesh '%s': vertex (%g, %g, %g) is out of range after the "
                                  "transform (expected |coordinate| <= %g, got %g)",
                                  walk->path, (double)p->x, (double)p->y, (double)p->z,
                                  (double)MESH_MAX_ABS_COORD, (double)v3_max_abs(w));
            }
            out[3 * (size_t)i + 0] = w.x;
            out[3 * (size_t)i + 1] = w.y;
            out[3 * (size_t)i + 2] = w.z;
        }
        uint32_t base = (uint32_t)walk->vertex_count;
        uint32_t *idx = walk->indices + 3 * (size_t)walk->triangle_count;
        /* A polygon v0 v1 ... v(n-1) becomes the fan (v0, vk, vk+1), k = 1 .. n - 2. */
        for (unsigned f = 0; f < mesh->mNumFaces; f++) {
            const struct aiFace *face = &mesh->mFaces[f];
            for (unsigned k = 1; k + 1 < face->mNumIndices; k++) {
                *idx++ = base + face->mIndices[0];
                *idx++ = base + face->mIndices[k];
                *idx++ = base + face->mIndices[k + 1];
            }
        }
        fill_normals(walk, mesh, world_from_mesh, base,
                     walk->indices + 3 * (size_t)walk->triangle_count, idx);
    }
    walk->vertex_count += (int)mesh->mNumVertices;
    walk->triangle_count += (int)triangles;
    return true;
}

/* Visit `node` and its subtree; a mesh referenced by several nodes is instanced once per node. */
static bool walk_node(MeshWalk *walk, const struct aiNode *node, const Xform *world_from_parent,
                      int depth)
{
    if (depth > MESH_MAX_NODE_DEPTH) {
        return diag_input(walk->diag, walk->loc,
                          "cannot load mesh '%s': node hierarchy deeper than %d levels",
                          walk->path, MESH_MAX_NODE_DEPTH);
    }
    Xform parent_from_node = xform_from_ai(&node->mTransformation);
    Xform world_from_node = xform_compose(world_from_parent, &parent_from_node);
    for (unsigned i = 0; i < node->mNumMeshes; i++) {
        unsigned m = node->mMeshes[i];
        if (m >= walk->scene->mNumMeshes) {
            return diag_input(walk->diag, walk->loc,
                              "cannot load mesh '%s': node refers to mesh %u of %u", walk->path,
                              m, walk->scene->mNumMeshes);
        }
        if (!add_mesh(walk, walk->scene->mMeshes[m], &world_from_node)) {
            return false;
        }
    }
    for (unsigned c = 0; c < node->mNumChildren; c++) {
        if (node->mChildren[c] && !walk_node(walk, node->mChildren[c], &world_from_node,
                                             depth + 1)) {
            return false;
        }
    }
    return true;
}

/* Count, allocate, fill. Called with a post-processed scene; never releases it. */
static bool build_mesh(const struct aiScene *scene, const char *path, const SrcLoc *loc,
                       const Xform *world_from_object, Arena *arena, Mesh *mesh, Diag *diag)
{
    if (!scene->mRootNode) {
        return diag_input(diag, loc, "mesh '%s' has no triangles", path);
    }
    MeshWalk walk = {scene, path, loc, diag, 0, 0, NULL, NULL, NULL};
    if (!walk_node(&walk, scene->mRootNode, world_from_object, 0)) {
        return false;
    }
    if (walk.triangle_count == 0) {
        return diag_input(diag, loc, "mesh '%s' has no triangles", path);
    }
    int vertex_count = walk.vertex_count;
    int triangle_count = walk.triangle_count;

    size_t float_count;
    size_t index_count;
    if (!arena_mul_ok((size_t)vertex_count, 3, &float_count) || float_count == SIZE_MAX ||
        !arena_mul_ok((size_t)triangle_count, 3, &index_count)) {
        return diag_runtime(diag, loc, "mesh '%s' is too large for this machine", path);
    }
    /* One float of padding: Embree reads 16 bytes from the start of the last vertex. */
    float *positions = arena_alloc(arena, float_count + 1, sizeof(float), diag);
    if (!positions) {
        return false;
    }
    uint32_t *indices = arena_alloc(arena, index_count, sizeof(uint32_t), diag);
    if (!indices) {
        return false;
    }
    float *normals = arena_alloc(arena, float_count, sizeof(float), diag);
    if (!normals) {
        return false;
    }
    char *path_copy = arena_strdup(arena, path, diag);
    if (!path_copy) {
        return false;
    }

    walk.vertex_count = 0;
    walk.triangle_count = 0;
    walk.positions = positions;
    walk.indices = indices;
    walk.normals = normals;
    if (!walk_node(&walk, scene->mRootNode, world_from_object, 0)) {
        return false;
    }
    ASSERT(walk.vertex_count == vertex_count && walk.triangle_count == triangle_count);

    mesh->path = path_copy;
    mesh->vertex_count = vertex_count;
    mesh->triangle_count = triangle_count;
    mesh->positions = positions;
    mesh->indices = indices;
    mesh->normals = normals;
    return true;
}

bool mesh_load(const char *path, const SrcLoc *loc, const Xform *world_from_object,
               Arena *arena, Mesh *mesh, Diag *diag)
{
    if (!mesh_scan_check(path, loc, diag)) {
        return false;
    }
    /* No logger is attached, so Assimp prints nothing; its messages reach us only through
     * aiGetErrorString. */
    const struct aiScene *scene = aiImportFile(path, 0);
    if (!scene) {
        const char *reason = aiGetErrorString();
        return diag_input(diag, loc, "cannot load mesh '%s': %s", path,
                          reason && reason[0] ? reason : "unknown Assimp error");
    }
    if (!check_raw(scene, path, loc, diag)) {
        aiReleaseImport(scene);
        return false;
    }
    /* On failure aiApplyPostProcessing has already released the scene. */
    const struct aiScene *processed = aiApplyPostProcessing(scene, MESH_POST_STEPS);
    if (!processed) {
        const char *reason = aiGetErrorString();
        return diag_input(diag, loc, "cannot load mesh '%s': Assimp post-processing failed%s%s",
                          path, reason && reason[0] ? ": " : "", reason ? reason : "");
    }
    bool ok = build_mesh(processed, path, loc, world_from_object, arena, mesh, diag);
    aiReleaseImport(processed);
    return ok;
}
