/* scene: the plain scene description, as loaded from a scene file (format v1).
 *
 * Contract: a Scene owns everything it refers to (strings, spectra sample arrays, mesh buffers)
 * through its arena and its malloc'd element arrays; scene_destroy frees it all. Elements refer
 * to each other by int index (-1 = none), never by pointer, so arrays can grow while loading.
 * Geometry is in world space (mesh transforms are applied at load time). Every element keeps the
 * SrcLoc of its YAML node so later checks can point at it. A loaded Scene is immutable and may
 * be read from any number of threads.
 *
 * Units: lengths in scene units, angles in degrees, wavelengths in nm, radiance in
 * W sr^-1 m^-2 nm^-1 times `scale`.
 */
#ifndef SRC_SCENE_H
#define SRC_SCENE_H

#include "arena.h"
#include "common.h"
#include "curve.h"
#include "mesh.h"
#include "options.h"
#include "vecmath.h"

struct Diag;

/* ---- spectra ------------------------------------------------------------------------------- */

typedef struct SceneSpectrum {
    const char *name;            /* key in `spectra:`, built-in name, or NULL for inline ones */
    Curve curve;                 /* raw data; built-in illuminants as tabulated */
    bool normalize_luminance;    /* built-in illuminant: scaled to luminance Y = 1 at render setup */
    SrcLoc loc;                  /* where it was defined (or first referenced, for built-ins) */
} SceneSpectrum;

/* A reference from a material, light or background to a spectrum, with the position of the
 * referring YAML node (for range checks that fail later). */
typedef struct SpectrumRef {
    int spectrum;                /* index into Scene.spectra, -1 = none */
    SrcLoc loc;
} SpectrumRef;

/* ---- materials ----------------------------------------------------------------------------- */

typedef enum MaterialKind {
    MAT_DIFFUSE,
    MAT_DIELECTRIC,
    MAT_CONDUCTOR,
    MAT_THIN_FILM,
    MAT_KIND_COUNT
} MaterialKind;

extern const char *const material_kind_names[MAT_KIND_COUNT];

typedef struct Material {
    MaterialKind kind;
    const char *name;
    SrcLoc loc;
    SpectrumRef reflectance;     /* diffuse */
    SpectrumRef ior;             /* dielectric */
    SpectrumRef eta, k;          /* conductor */
    SpectrumRef film_ior;        /* thin_film */
    SpectrumRef substrate_eta, substrate_k;
    float thickness_nm;          /* thin_film */
} Material;

/* ---- shapes, objects, lights --------------------------------------------------------------- */

typedef enum ShapeKind {
    SHAPE_SPHERE,
    SHAPE_QUAD,
    SHAPE_BOX,
    SHAPE_MESH,
    SHAPE_KIND_COUNT
} ShapeKind;

extern const char *const shape_kind_names[SHAPE_KIND_COUNT];

typedef struct Shape {
    ShapeKind kind;
    Vec3 center;                 /* sphere */
    float radius;                /* sphere, > 0 */
    Vec3 corner, u, v;           /* quad: points corner + s u + t v, s, t in [0, 1] */
    Vec3 box_min, box_max;       /* box, min < max componentwise */
    int mesh;                    /* mesh: index into Scene.meshes */
} Shape;

typedef struct Object {
    Shape shape;
    int material;                /* index into Scene.materials */
    SrcLoc loc;
} Object;

typedef struct Light {
    Shape shape;                 /* SHAPE_QUAD (emits on the u x v side) or SHAPE_SPHERE (outward) */
    SpectrumRef emission;
    float scale;                 /* >= 0 */
    SrcLoc loc;
} Light;

/* ---- camera, background, regions ------------------------------------------- */

typedef struct SceneCamera {
    Vec3 location, look_at, sky;
    float angle_deg;             /* horizontal field of view, (0, 180) */
    SrcLoc loc;                  /* camera.resolution is a render setting: Scene.render */
} SceneCamera;

typedef struct Background {
    SpectrumRef emission;        /* -1: black */
    float scale;
} Background;

/* A pixel rectangle [x0, x1) x [y0, y1) for error measurement. */
typedef struct Region {
    const char *name;
    int x0, y0, x1, y1;
    SrcLoc loc;
} Region;


/* ---- the scene ------------------------------------------------------------------------------ */

typedef struct Scene {
    Arena arena;                 /* strings, sample arrays, mesh buffers */
    const char *path;            /* the scene file as given */
    uint64_t source_hash;        /* rng_hash_bytes of the file's bytes: checkpoints and merges
                                    tell renders of other scene files apart by it */

    SceneCamera camera;
    Background background;

    SceneSpectrum *spectra;      int spectrum_count;  int spectrum_capacity;
    Material *materials;         int material_count;  int material_capacity;
    Object *objects;             int object_count;    int object_capacity;
    Light *lights;               int light_count;     int light_capacity;
    Mesh *meshes;                int mesh_count;      int mesh_capacity;
    Region *regions;             int region_count;    int region_capacity;

    OptionSet render;            /* the render settings the scene gives, each with its origin:
                                    its render: block, and camera.resolution (always given:
                                    640 x 480 at the camera's node when the file has none) */
} Scene;

/* An empty scene (no camera yet); NULL on OOM. */
Scene *scene_create(struct Diag *diag);

/* Free the scene and everything it owns; NULL is a no-op. */
void scene_destroy(Scene *scene);

/* Append elements; each returns the new index, or -1 (Diag error) on OOM. The element is copied. */
int scene_add_spectrum(Scene *scene, const SceneSpectrum *spectrum, struct Diag *diag);
int scene_add_material(Scene *scene, const Material *material, struct Diag *diag);
int scene_add_object(Scene *scene, const Object *object, struct Diag *diag);
int scene_add_light(Scene *scene, const Light *light, struct Diag *diag);
int scene_add_mesh(Scene *scene, const Mesh *mesh, struct Diag *diag);
int scene_add_region(Scene *scene, const Region *region, struct Diag *diag);

/* Index of the spectrum or material with this name, or -1. */
int scene_find_spectrum(const Scene *scene, const char *name);
int scene_find_material(const Scene *scene, const char *name);

/* Checks that depend on the wavelength range (known only once command-line options are
 * applied): every diffuse reflectance lies in [0, 1] on [lo, hi], every emission is >= 0.
 * Errors point at the referring YAML node. */
bool scene_check_range(const Scene *scene, float lo, float hi, struct Diag *diag);

/* Whether some object's material splits a lane bundle on [lo, hi] nm: a dielectric whose index
 * of refraction is not constant there (its lanes refract apart: spectrum.h's split). */
bool scene_splits_lanes(const Scene *scene, float lo, float hi);

/* Whether some object's material is specular (not diffuse): only then can light reach a diffuse
 * surface through specular ones (a caustic). */
bool scene_has_specular(const Scene *scene);

/* Axis-aligned bounds of all objects and lights (world space). False when the scene is empty. */
bool scene_bounds(const Scene *scene, Vec3 *lo, Vec3 *hi);

/* Load a scene file (format v1, see scenes/FORMAT.md). `data_dir` is the directory holding
 * the cmf/ tables (built-in spectra and the fallback for `file:` paths). Returns NULL with a
 * located Diag error on any problem; nothing is half-loaded. Warnings go to the Diag too. */
Scene *scene_load(const char *path, const char *data_dir, struct Diag *diag);

/* The same for a scene held in memory: `text` (`len` bytes, no terminator needed, borrowed for
 * the call) is read as if it were the file at `path`, which names it in messages and whose
 * directory resolves the scene's relative `file:` references. */
Scene *scene_load_text(const char *path, const char *text, size_t len, const char *data_dir,
                       struct Diag *diag);

#endif
