/* fuzz_mesh: PLY and OBJ import through mesh_load (Assimp behind tristim's checks). Input that
 * starts with "ply" is read as a .ply file, anything else as .obj; the transform is a scale and
 * a translation, as a scene's mesh object applies. */
#include <string.h>

#include "arena.h"
#include "diag.h"
#include "harness.h"
#include "mesh.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    bool ply = size >= 3 && memcmp(data, "ply", 3) == 0;
    char path[1024];
    if (!fuzz_scratch_path(path, sizeof(path), "mesh", ply ? "input.ply" : "input.obj") ||
        !fuzz_write_file(path, data, size)) {
        fuzz_fail("cannot write", path);
    }
    Xform world_from_object = {{{2.0f, 0.0f, 0.0f, 1.0f},
                                {0.0f, 2.0f, 0.0f, -1.0f},
                                {0.0f, 0.0f, 2.0f, 0.5f}}};
    SrcLoc loc = {"scene.yaml", 1, 1};
    Arena arena;
    arena_init(&arena);
    Mesh mesh;
    Diag diag;
    diag_init(&diag);
    (void)mesh_load(path, &loc, &world_from_object, &arena, &mesh, &diag);
    arena_free(&arena);
    return 0;
}
