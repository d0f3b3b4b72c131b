/* fuzz_scene: the scene loader, from memory (scene_load_text). The scene's directory is a
 * scratch directory holding small copies of the test data files under their test names (CSVs
 * under data/, PLY and OBJ files under models/), so `file:` references reach the CSV and mesh
 * readers; `colorchecker_ohta.csv` and the built-in spectra come from cmf/ as in a real load. */
#include <string.h>

#include "diag.h"
#include "harness.h"
#include "scene.h"

/* Test files copied into the scratch directory: {source, name in the scene's directory}. */
static const char *const SCRATCH_FILES[][2] = {
    {"tests/scenes/data/loader_green.csv", "data/loader_green.csv"},
    {"tests/scenes/data/loader_two.csv", "data/loader_two.csv"},
    {"tests/scenes/models/loader_tetra.ply", "models/loader_tetra.ply"},
    {"scenes/models/polyhedron.ply", "models/polyhedron.ply"},
    {"tests/data/meshes/quad_tri.obj", "models/quad_tri.obj"},
    {"tests/data/meshes/quad_tri.ply", "models/quad_tri.ply"},
    {"tests/data/empty.ply", "empty.ply"},
};

/* References stay inside the scratch directory and cmf/: an input naming a path that starts at
 * the root (a '/' not preceded by a name character) or that climbs ('..') is not run, so the
 * fuzzer never reads devices or files elsewhere on the machine. */
static bool stays_inside(const uint8_t *data, size_t size)
{
    for (size_t i = 0; i < size; i++) {
        if (data[i] == '.' && i + 1 < size && data[i + 1] == '.') {
            return false;
        }
        if (data[i] == '/') {
            uint8_t c = i > 0 ? data[i - 1] : ' ';
            bool name_char = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') ||
                             (c >= '0' && c <= '9') || c == '_' || c == '-' || c == '.';
            if (!name_char) {
                return false;
            }
        }
    }
    return true;
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    if (!stays_inside(data, size)) {
        return 0;
    }
    char path[1024];
    for (size_t i = 0; i < sizeof(SCRATCH_FILES) / sizeof(SCRATCH_FILES[0]); i++) {
        if (!fuzz_scratch_path(path, sizeof(path), "scene", SCRATCH_FILES[i][1]) ||
            !fuzz_copy_once(SCRATCH_FILES[i][0], path)) {
            fuzz_fail("cannot prepare", SCRATCH_FILES[i][1]);
        }
    }
    if (!fuzz_scratch_path(path, sizeof(path), "scene", "scene.yaml")) {
        fuzz_fail("cannot prepare", "scene.yaml");
    }
    Diag diag;
    diag_init(&diag);
    Scene *scene = scene_load_text(path, (const char *)data, size, "cmf", &diag);
    scene_destroy(scene);
    return 0;
}
