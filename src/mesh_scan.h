/* mesh_scan: the checks a mesh file passes before Assimp reads it (mesh_load's first step).
 *
 * Assimp 5.2.5 mishandles malformed files beyond what a caller can recover from: its PLY reader
 * never returns on a header without `end_header` and reads a binary body without bounds (a list
 * count is an allocation size; at the file's end it reads on through its buffer), its OBJ reader
 * corrupted the heap after NUL and 0xff bytes, and both silently drop or misread what they do
 * not understand (found by tests/fuzz/fuzz_mesh.c). So the file is scanned first, with the C
 * library only, and refused unless Assimp will read it as this scan does. The rules are the ones
 * scenes/FORMAT.md ("Meshes") lists:
 *   - OBJ (a file that does not start with "ply" and is not named .dae), PLY headers and ASCII
 *     PLY bodies are text; OBJ is checked statement by statement (keywords, numbers, corner
 *     forms, indices given before use, line length, '\r' only before '\n', no '\' line joins);
 *   - a PLY header holds one format line and only header lines, element counts the file could
 *     hold, and ends with end_header; ASCII body lines are short and hold no huge integers;
 *   - a binary PLY body (the name ends in .ply) is walked against its header: every element's
 *     instances in header order, list counts non-negative with their items inside the file, and
 *     nothing after the last element.
 * What Assimp then imports (finite coordinates, face indices in range) is checked by mesh.c.
 *
 * Errors go to `diag` at `loc` (the scene node that named the file) and name the file: text
 * lines and header lines as "cannot load mesh 'PATH': PATH:LINE:COL: ..." (1-based; a few name
 * only the line), a binary body as "cannot load mesh 'PATH': PATH: byte offset N: ..." (0-based).
 * They are input errors (exit status 2), as is a missing or unreadable file ("cannot read mesh
 * 'PATH': ..."); only a read error inside a binary body is a runtime error (exit status 1).
 * Keeps no state (the scan's, some 25 KB, is on the stack); thread-safe.
 */
#ifndef SRC_MESH_SCAN_H
#define SRC_MESH_SCAN_H

#include "common.h"

struct Diag;

/* True when the file at `path` may be given to Assimp; false with `diag` filled otherwise.
 * Reads the whole file (a binary PLY body by seeking); the file is closed on return. */
bool mesh_scan_check(const char *path, const SrcLoc *loc, struct Diag *diag);

#endif
