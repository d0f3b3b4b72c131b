/* mesh: triangle-mesh import (PLY ASCII and binary, OBJ) through Assimp's C API.
 *
 * This is the only file that includes Assimp. mesh_load has mesh_scan check the file first
 * (mesh_scan.h: what Assimp cannot be given), then reads every triangle of every mesh in the
 * file (polygons split into triangle fans, which is exact for convex polygons; points and lines
 * dropped), applies `world_from_object` to the vertices and stores the result in `arena` as a
 * Mesh (world space, padded for Embree; the scene keeps one per mesh file it loads), with one
 * unit shading normal per vertex: the file's (PLY nx ny nz, OBJ vn) transformed by the inverse
 * transpose, or else the area-weighted mean of the faces around the vertex. Vertices that
 * Assimp finds identical (position and normal) are joined first, so a mesh written as separate
 * triangles still gets smooth normals.
 * Not thread-safe (Assimp keeps per-call error state); called only while loading a scene.
 */
#ifndef SRC_MESH_H
#define SRC_MESH_H

#include "common.h"
#include "vecmath.h"

struct Arena;
struct Diag;

/* A triangle mesh in world space. positions has 3 * vertex_count floats plus one float of
 * padding (Embree reads 16 bytes from the last vertex); indices has 3 * triangle_count entries. */
typedef struct Mesh {
    const char *path;            /* resolved file path */
    int vertex_count;
    int triangle_count;
    float *positions;            /* scene arena */
    uint32_t *indices;           /* scene arena */
    float *normals;              /* 3 * vertex_count: unit world-space vertex normals ((0, 0, 0)
                                    where no face defines one), or NULL: shade with the face
                                    normal (scene arena) */
} Mesh;

/* Import `path`. `loc` is the scene node that named the file: errors (missing or unreadable
 * file, a file the scan refuses (mesh_scan.h), a file Assimp cannot parse, no triangles,
 * non-finite or out-of-range coordinates, more than 2^31 - 1 vertices or triangles) are input
 * errors reported there and name the file. */
bool mesh_load(const char *path, const SrcLoc *loc, const Xform *world_from_object,
               struct Arena *arena, Mesh *mesh, struct Diag *diag);

#endif
