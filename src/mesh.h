/* mesh: triangle-mesh import (PLY ASCII and binary, OBJ) through Assimp's C API.
 *
 * This is the only file that includes Assimp. mesh_load reads every triangle of every mesh in the
 * file (polygons are triangulated, points and lines dropped), applies `world_from_object` to the
 * vertices and stores the result in `arena` as a scene Mesh (world space, padded for Embree).
 * Not thread-safe (Assimp keeps per-call error state); called only while loading a scene.
 */
#ifndef SRC_MESH_H
#define SRC_MESH_H

#include "common.h"
#include "scene.h"
#include "vecmath.h"

struct Arena;
struct Diag;

/* Import `path`. `loc` is the scene node that named the file: errors (missing or unreadable
 * file, a file Assimp cannot parse, no triangles, non-finite or out-of-range coordinates, more
 * than 2^31 - 1 vertices or triangles) are input errors reported there and name the file. */
bool mesh_load(const char *path, const SrcLoc *loc, const Xform *world_from_object,
               struct Arena *arena, Mesh *mesh, struct Diag *diag);

#endif
