/* Tests for the scene module: loading good scenes (values, indices, transforms, settings), the
 * malformed-scene corpus in tests/data/bad_*.yaml (each paired with its exact message), range
 * checks, bounds and the element API. Run from the repository root. */
#include <dirent.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include <criterion/criterion.h>

#include "diag.h"
#include "scene.h"
#include "testutil.h"

#define EPS 1e-5f

static Scene *load_ok(const char *path, Diag *diag)
{
    diag_init(diag);
    Scene *scene = scene_load(path, tu_data_dir(), diag);
    cr_assert_not_null(scene, "%s did not load: %s", path, diag->error);
    cr_assert_eq(diag->kind, DIAG_NONE);
    return scene;
}

static void assert_vec(Vec3 got, float x, float y, float z)
{
    cr_assert(fabsf(got.x - x) < EPS && fabsf(got.y - y) < EPS && fabsf(got.z - z) < EPS,
              "got (%g, %g, %g), expected (%g, %g, %g)", (double)got.x, (double)got.y,
              (double)got.z, (double)x, (double)y, (double)z);
}

static void assert_near(float got, float expected)
{
    cr_assert(fabsf(got - expected) <= EPS * fmaxf(1.0f, fabsf(expected)), "got %g, expected %g",
              (double)got, (double)expected);
}

static const SceneSpectrum *spectrum_at(const Scene *scene, const SpectrumRef *ref)
{
    cr_assert(ref->spectrum >= 0 && ref->spectrum < scene->spectrum_count, "bad index %d",
              ref->spectrum);
    return &scene->spectra[ref->spectrum];
}

static const Material *material(const Scene *scene, const char *name)
{
    int index = scene_find_material(scene, name);
    cr_assert(index >= 0, "no material '%s'", name);
    return &scene->materials[index];
}

static float constant_of(const Scene *scene, const SpectrumRef *ref)
{
    const SceneSpectrum *s = spectrum_at(scene, ref);
    cr_assert_eq(s->curve.kind, CURVE_CONSTANT);
    return s->curve.value;
}

/* ---- good scenes ----------------------------------------------------------------------------- */

Test(scene, minimal_defaults)
{
    Diag diag;
    Scene *scene = load_ok("tests/scenes/loader_minimal.yaml", &diag);
    cr_assert_str_eq(scene->path, "tests/scenes/loader_minimal.yaml");
    const SceneCamera *cam = &scene->camera;
    assert_vec(cam->location, 0, 1, -3.5f);
    assert_vec(cam->look_at, 0, 1, 0);
    assert_vec(cam->sky, 0, 1, 0);
    assert_near(cam->angle_deg, 40.0f);
    cr_assert(scene->render.given[OPT_RESOLUTION], "the camera's resolution, 640 x 480");
    cr_assert_eq(scene->render.values.width, 640);
    cr_assert_eq(scene->render.values.height, 480);
    cr_assert_eq(scene->render.values.origin[OPT_RESOLUTION].loc.line, cam->loc.line);
    cr_assert_eq(cam->loc.line, 3);   /* the file starts with a comment line */
    cr_assert_eq(cam->loc.col, 3);
    cr_assert_eq(scene->background.emission.spectrum, -1);
    cr_assert_eq(scene->spectrum_count + scene->material_count + scene->object_count +
                     scene->light_count + scene->mesh_count + scene->region_count,
                 0);
    for (int id = 0; id < OPTION_COUNT; id++) {
        cr_assert(id == OPT_RESOLUTION || !scene->render.given[id], "%s given",
                  options_field(id)->flag);
    }
    cr_assert_eq(diag.warning_count, 0);
    Vec3 lo;
    Vec3 hi;
    cr_assert(!scene_bounds(scene, &lo, &hi));
    scene_destroy(scene);
}

Test(scene, shapes_lights_regions_render)
{
    Diag diag;
    Scene *scene = load_ok("tests/scenes/loader_shapes.yaml", &diag);
    const SceneCamera *cam = &scene->camera;
    assert_vec(cam->sky, 1, 1, 0);
    assert_near(cam->angle_deg, 55.0f);
    cr_assert_eq(scene->render.values.width, 320);
    cr_assert_eq(scene->render.values.height, 240);

    cr_assert_eq(scene->object_count, 6);
    const Object *o = scene->objects;
    cr_assert_eq(o[0].shape.kind, SHAPE_SPHERE);
    assert_vec(o[0].shape.center, 0, 0.5f, 0);
    assert_near(o[0].shape.radius, 0.5f);
    cr_assert_eq(o[0].material, scene_find_material(scene, "white"));
    cr_assert_eq(o[0].loc.line, 14);
    cr_assert_eq(o[1].shape.kind, SHAPE_QUAD);
    assert_vec(o[1].shape.corner, -1, 0, -1);
    assert_vec(o[1].shape.u, 2, 0, 0);
    assert_vec(o[1].shape.v, 0, 0, 2);
    cr_assert_eq(o[1].material, scene_find_material(scene, "grey"));
    cr_assert_eq(o[2].shape.kind, SHAPE_BOX);
    assert_vec(o[2].shape.box_min, -1, 0, -1);
    assert_vec(o[2].shape.box_max, 1, 2, 1);
    for (int i = 3; i < 6; i++) {
        cr_assert_eq(o[i].shape.kind, SHAPE_MESH);
        cr_assert_eq(o[i].shape.mesh, i - 3);
    }
    cr_assert_eq(scene->mesh_count, 3);

    cr_assert_eq(scene->light_count, 2);
    const Light *quad = &scene->lights[0];
    cr_assert_eq(quad->shape.kind, SHAPE_QUAD);
    assert_vec(quad->shape.corner, -0.25f, 1.99f, -0.25f);
    assert_near(quad->scale, 10.0f);
    const SceneSpectrum *d65 = spectrum_at(scene, &quad->emission);
    cr_assert_str_eq(d65->name, "D65");
    cr_assert(d65->normalize_luminance);
    cr_assert_eq(d65->curve.kind, CURVE_PIECEWISE);
    assert_near(curve_eval(&d65->curve, 560.0f), 100.0f);
    const Light *ball = &scene->lights[1];
    cr_assert_eq(ball->shape.kind, SHAPE_SPHERE);
    assert_vec(ball->shape.center, 0, 3, 0);
    assert_near(ball->shape.radius, 0.05f);
    assert_near(ball->scale, 1.0f);
    cr_assert_str_eq(spectrum_at(scene, &ball->emission)->name, "A");

    const SceneSpectrum *e = spectrum_at(scene, &scene->background.emission);
    cr_assert_str_eq(e->name, "E");
    cr_assert(e->normalize_luminance);
    /* Raw table data (cmf/illuminant_e.csv is 100 everywhere); the renderer normalises it. */
    assert_near(curve_eval(&e->curve, 500.0f), 100.0f);
    assert_near(scene->background.scale, 0.25f);

    cr_assert_eq(scene->region_count, 2);
    cr_assert_str_eq(scene->regions[0].name, "full");
    cr_assert(scene->regions[0].x0 == 0 && scene->regions[0].y0 == 0 &&
              scene->regions[0].x1 == 320 && scene->regions[0].y1 == 240);
    cr_assert_eq(scene->regions[0].loc.line, 27);
    cr_assert_str_eq(scene->regions[1].name, "patch");
    cr_assert(scene->regions[1].x0 == 10 && scene->regions[1].y0 == 20 &&
              scene->regions[1].x1 == 30 && scene->regions[1].y1 == 40);

    const bool *given = scene->render.given;
    const RenderOptions *r = &scene->render.values;
    cr_assert(given[OPT_INTEGRATOR]);
    cr_assert_eq(r->integrator, INTEGRATOR_PPM);
    cr_assert_eq(r->origin[OPT_INTEGRATOR].source, OPTION_FROM_SCENE);
    cr_assert_eq(r->origin[OPT_INTEGRATOR].loc.line, 30);
    cr_assert_eq(r->origin[OPT_INTEGRATOR].loc.col, 15);
    cr_assert(given[OPT_WAVELENGTHS]);
    cr_assert_eq(r->wavelengths.kind, WL_TRISTIMULUS);
    cr_assert_eq(r->wavelengths.n, 1);
    cr_assert_eq(r->origin[OPT_WAVELENGTHS].loc.line, 31);
    cr_assert(given[OPT_RANGE]);
    assert_near(r->range_lo, 400.0f);
    assert_near(r->range_hi, 700.0f);
    cr_assert_eq(r->origin[OPT_RANGE].loc.line, 32);
    cr_assert(given[OPT_SPP] && r->spp == 64);
    cr_assert(given[OPT_PASSES] && r->passes == 100);
    cr_assert(given[OPT_TIME] && fabs(r->time_s - 60.0) < 1e-9);
    cr_assert(given[OPT_MAX_DEPTH] && r->max_depth == 16);
    cr_assert(given[OPT_SEED] && r->seed == UINT64_MAX);
    cr_assert(given[OPT_PHOTONS] && r->photons == 200000);
    cr_assert(given[OPT_ALPHA]);
    assert_near(r->alpha, 0.7f);
    cr_assert(given[OPT_RADIUS]);
    assert_near(r->radius, 0.05f);
    cr_assert_eq(diag.warning_count, 0);
    scene_destroy(scene);
}

/* True when the mesh has a vertex at p. */
static bool has_vertex(const Mesh *mesh, Vec3 p)
{
    for (int i = 0; i < mesh->vertex_count; i++) {
        const float *q = mesh->positions + 3 * (size_t)i;
        if (fabsf(q[0] - p.x) < EPS && fabsf(q[1] - p.y) < EPS && fabsf(q[2] - p.z) < EPS) {
            return true;
        }
    }
    return false;
}

/* Every vertex of the mesh is one of the four expected corners, and each corner is present. */
static void assert_tetra(const Mesh *mesh, const Vec3 corners[4])
{
    cr_assert_eq(mesh->triangle_count, 4);
    cr_assert_geq(mesh->vertex_count, 4);
    for (int c = 0; c < 4; c++) {
        cr_assert(has_vertex(mesh, corners[c]), "no vertex at (%g, %g, %g)",
                  (double)corners[c].x, (double)corners[c].y, (double)corners[c].z);
    }
    for (int i = 0; i < mesh->vertex_count; i++) {
        const float *q = mesh->positions + 3 * (size_t)i;
        bool known = false;
        for (int c = 0; c < 4 && !known; c++) {
            known = fabsf(q[0] - corners[c].x) < EPS && fabsf(q[1] - corners[c].y) < EPS &&
                    fabsf(q[2] - corners[c].z) < EPS;
        }
        cr_assert(known, "unexpected vertex (%g, %g, %g)", (double)q[0], (double)q[1],
                  (double)q[2]);
    }
    for (int i = 0; i < 3 * mesh->triangle_count; i++) {
        cr_assert_lt(mesh->indices[i], (uint32_t)mesh->vertex_count);
    }
}

Test(scene, mesh_transforms)
{
    Diag diag;
    Scene *scene = load_ok("tests/scenes/loader_shapes.yaml", &diag);
    cr_assert_eq(scene->mesh_count, 3);
    cr_assert_not_null(strstr(scene->meshes[0].path, "models/loader_tetra.ply"));
    /* scale 2, rotate 90 about y (x -> -z, z -> x), translate (1, 2, 3). */
    const Vec3 first[4] = {v3(1, 2, 3), v3(1, 2, 1), v3(1, 4, 3), v3(3, 2, 3)};
    assert_tetra(&scene->meshes[0], first);
    /* scale (1, 2, 3), then 90 about x (y -> z, z -> -y), then 90 about z (x -> y, y -> -x):
     * the order matters for (0, 0, 1), which ends at (3, 0, 0) and not at (0, -3, 0). */
    const Vec3 second[4] = {v3(0, 0, 0), v3(0, 1, 0), v3(0, 0, 2), v3(3, 0, 0)};
    assert_tetra(&scene->meshes[1], second);
    const Vec3 identity[4] = {v3(0, 0, 0), v3(1, 0, 0), v3(0, 1, 0), v3(0, 0, 1)};
    assert_tetra(&scene->meshes[2], identity);
    scene_destroy(scene);
}

Test(scene, spectrum_forms_and_aliases)
{
    Diag diag;
    Scene *scene = load_ok("tests/scenes/loader_spectra.yaml", &diag);
    cr_assert_eq(diag.warning_count, 0);

    /* Named aliases, defined before their targets, share the target's spectrum. */
    int white = scene_find_spectrum(scene, "white");
    cr_assert_geq(white, 0);
    cr_assert_eq(material(scene, "wall")->reflectance.spectrum, white);
    assert_near(scene->spectra[white].curve.value, 0.8f);
    cr_assert_eq(scene_find_spectrum(scene, "paper"), -1, "aliases add no spectrum");
    assert_near(constant_of(scene, &material(scene, "half")->reflectance), 0.5f);
    cr_assert_str_eq(spectrum_at(scene, &material(scene, "half")->reflectance)->name, "half");

    /* Built-ins are loaded once, whatever name chain leads to them. */
    int d65 = scene_find_spectrum(scene, "D65");
    cr_assert_geq(d65, 0);
    for (int i = 0; i < scene->light_count; i++) {
        cr_assert_eq(scene->lights[i].emission.spectrum, d65);
    }
    int named_d65 = 0;
    for (int i = 0; i < scene->spectrum_count; i++) {
        named_d65 += scene->spectra[i].name && strcmp(scene->spectra[i].name, "D65") == 0;
    }
    cr_assert_eq(named_d65, 1);
    cr_assert(scene->spectra[d65].normalize_luminance);
    assert_near(scene->lights[0].scale, 100.0f);
    assert_near(scene->lights[2].scale, 0.0f);
    cr_assert_eq(scene->lights[0].emission.loc.line, 54);
    cr_assert_eq(scene->lights[0].emission.loc.col, 62);

    /* file: relative to the scene, and found in the data directory. */
    const SceneSpectrum *green = spectrum_at(scene, &material(scene, "green")->reflectance);
    cr_assert_eq(green->curve.kind, CURVE_PIECEWISE);
    cr_assert_eq(green->curve.count, 5);
    assert_near(curve_eval(&green->curve, 550.0f), 0.6f);
    assert_near(curve_eval(&green->curve, 450.0f), 0.225f);
    cr_assert(!green->normalize_luminance);
    const SceneSpectrum *red = spectrum_at(scene, &material(scene, "red")->reflectance);
    cr_assert_str_eq(red->name, "ohta_red");
    cr_assert_eq(red->curve.count, 81);
    assert_near(curve_eval(&red->curve, 380.0f), 0.052f);
    const SceneSpectrum *low = spectrum_at(scene, &material(scene, "low")->reflectance);
    assert_near(curve_eval(&low->curve, 380.0f), 0.1f);
    assert_near(curve_eval(&low->curve, 780.0f), 0.2f);

    /* samples, inline and named. */
    const SceneSpectrum *bumpy = spectrum_at(scene, &material(scene, "bumpy")->reflectance);
    cr_assert_eq(bumpy->curve.count, 3);
    assert_near(bumpy->curve.lambda[1], 500.0f);
    assert_near(bumpy->curve.values[1], 0.45f);
    assert_near(curve_eval(&bumpy->curve, 300.0f), 0.05f);
    const SceneSpectrum *inl = spectrum_at(scene, &material(scene, "inline")->reflectance);
    cr_assert_null(inl->name);
    cr_assert_eq(inl->curve.count, 1);
    assert_near(curve_eval(&inl->curve, 700.0f), 0.3f);
    cr_assert_null(spectrum_at(scene, &material(scene, "number")->reflectance)->name);
    assert_near(constant_of(scene, &material(scene, "number")->reflectance), 0.25f);

    /* Dispersion formulas. */
    const Material *glass = material(scene, "glass");
    cr_assert_eq(glass->kind, MAT_DIELECTRIC);
    cr_assert_eq(glass->ior.loc.line, 30);
    cr_assert_eq(glass->ior.loc.col, 34);
    const SceneSpectrum *bk7 = spectrum_at(scene, &glass->ior);
    cr_assert_str_eq(bk7->name, "bk7");
    cr_assert_eq(bk7->curve.kind, CURVE_SELLMEIER);
    cr_assert(fabs(bk7->curve.sellmeier_b[0] - 1.03961212) < 1e-12);
    cr_assert(fabs(bk7->curve.sellmeier_c[2] - 103.560653) < 1e-9);
    cr_assert(fabsf(curve_eval(&bk7->curve, 587.6f) - 1.5168f) < 1e-3f);
    const SceneSpectrum *one = spectrum_at(scene, &material(scene, "simple")->ior);
    cr_assert(one->curve.sellmeier_b[1] == 0.0 && one->curve.sellmeier_c[1] == 0.0 &&
              one->curve.sellmeier_b[2] == 0.0 && one->curve.sellmeier_c[2] == 0.0);
    const SceneSpectrum *cauchy = spectrum_at(scene, &material(scene, "flint")->ior);
    cr_assert_eq(cauchy->curve.kind, CURVE_CAUCHY);
    cr_assert(fabs(cauchy->curve.cauchy_a - 1.5046) < 1e-12);
    cr_assert(fabs(cauchy->curve.cauchy_b - 0.0042) < 1e-12);

    /* Conductor and thin film. */
    const Material *mirror = material(scene, "mirror");
    cr_assert_eq(mirror->kind, MAT_CONDUCTOR);
    assert_near(constant_of(scene, &mirror->eta), 0.2f);
    assert_near(constant_of(scene, &mirror->k), 3.5f);
    const Material *coated = material(scene, "coated");
    cr_assert_eq(coated->kind, MAT_THIN_FILM);
    assert_near(constant_of(scene, &coated->film_ior), 1.38f);
    assert_near(coated->thickness_nm, 300.0f);
    cr_assert_eq(coated->substrate_eta.spectrum, glass->ior.spectrum);
    assert_near(constant_of(scene, &coated->substrate_k), 0.0f);
    const Material *metal = material(scene, "coated_metal");
    assert_near(metal->thickness_nm, 0.0f);
    assert_near(constant_of(scene, &metal->substrate_k), 3.0f);
    cr_assert_eq(metal->film_ior.spectrum, material(scene, "flint")->ior.spectrum);

    /* YAML anchors: the aliased object is a copy of the anchored one; *target is look_at. */
    cr_assert_eq(scene->object_count, 15);
    const Object *a = &scene->objects[0];
    const Object *b = &scene->objects[1];
    cr_assert_eq(a->shape.kind, SHAPE_SPHERE);
    cr_assert_eq(b->shape.kind, SHAPE_SPHERE);
    assert_vec(a->shape.center, 0, 1, 0);
    assert_vec(b->shape.center, 0, 1, 0);
    cr_assert_eq(a->material, b->material);
    cr_assert_eq(a->loc.line, 38);
    cr_assert_eq(b->loc.line, 38);
    for (int i = 0; i < scene->material_count; i++) {
        cr_assert_eq(scene->materials[i].kind < MAT_KIND_COUNT, true);
    }
    scene_destroy(scene);
}

/* A `file:` next to the scene wins over the data directory's file of the same name. */
Test(scene, file_spectrum_prefers_scene_directory)
{
    char dir[256];
    tu_tmp_path(dir, sizeof(dir), "scene_local_file");
    mkdir(dir, 0755);
    char csv[300];
    char yaml[300];
    snprintf(csv, sizeof(csv), "%s/colorchecker_ohta.csv", dir);
    snprintf(yaml, sizeof(yaml), "%s/scene.yaml", dir);
    cr_assert(tu_write_file(csv, "lambda_nm,red\n400,0.75\n"));
    cr_assert(tu_write_file(yaml,
                            "camera: {location: [0, 0, -1], look_at: [0, 0, 0]}\n"
                            "materials:\n"
                            "  m: {type: diffuse, reflectance: {file: colorchecker_ohta.csv,"
                            " column: red}}\n"
                            "objects:\n"
                            "  - {type: sphere, center: [0, 0, 0], radius: 1, material: m}\n"));
    Diag diag;
    Scene *scene = load_ok(yaml, &diag);
    const SceneSpectrum *s = spectrum_at(scene, &scene->materials[0].reflectance);
    cr_assert_eq(s->curve.count, 1);
    assert_near(curve_eval(&s->curve, 500.0f), 0.75f);
    scene_destroy(scene);
}

Test(scene, unused_material_warns)
{
    char path[256];
    tu_tmp_path(path, sizeof(path), "scene_unused.yaml");
    cr_assert(tu_write_file(path,
                            "camera: {location: [0, 0, -1], look_at: [0, 0, 0]}\n"
                            "materials:\n"
                            "  used: {type: diffuse, reflectance: 0.5}\n"
                            "  spare: {type: diffuse, reflectance: 0.5}\n"
                            "objects:\n"
                            "  - {type: sphere, center: [0, 0, 0], radius: 1, material: used}\n"));
    Diag diag;
    Scene *scene = load_ok(path, &diag);
    cr_assert_eq(diag.warning_count, 1);
    char expected[512];
    snprintf(expected, sizeof(expected),
             "%s:4:3: warning: materials.spare: material 'spare' is never used", path);
    cr_assert_str_eq(diag.warnings[0], expected);
    scene_destroy(scene);
}

Test(scene, missing_scene_file)
{
    Diag diag;
    diag_init(&diag);
    cr_assert_null(scene_load("tests/data/no_such_scene.yaml", tu_data_dir(), &diag));
    cr_assert_eq(diag.kind, DIAG_INPUT);
    cr_assert_str_eq(diag.error,
                     "tests/data/no_such_scene.yaml: error: cannot read scene: No such file or "
                     "directory");
}

/* ---- malformed scenes ------------------------------------------------------------------------ */

static int compare_names(const void *a, const void *b)
{
    return strcmp(*(const char *const *)a, *(const char *const *)b);
}

static bool ends_with(const char *s, const char *suffix)
{
    size_t n = strlen(s);
    size_t m = strlen(suffix);
    return n >= m && strcmp(s + n - m, suffix) == 0;
}

/* The first line of a file, without its newline; false when unreadable. */
static bool read_first_line(const char *path, char *out, size_t cap)
{
    FILE *file = fopen(path, "r");
    if (!file) {
        return false;
    }
    bool ok = fgets(out, (int)cap, file) != NULL;
    fclose(file);
    if (ok) {
        out[strcspn(out, "\r\n")] = '\0';
    }
    return ok;
}

Test(scene, bad_scenes_report_exact_messages)
{
    DIR *dir = opendir("tests/data");
    cr_assert_not_null(dir);
    char *names[512];
    int count = 0;
    const struct dirent *entry;
    while ((entry = readdir(dir)) != NULL) {
        if (strncmp(entry->d_name, "bad_", 4) == 0 && ends_with(entry->d_name, ".yaml")) {
            cr_assert_lt(count, 512);
            names[count] = malloc(strlen(entry->d_name) + 1);
            strcpy(names[count++], entry->d_name);
        }
    }
    closedir(dir);
    qsort(names, (size_t)count, sizeof(names[0]), compare_names);
    cr_assert_geq(count, 30, "only %d bad scenes", count);
    int failures = 0;
    for (int i = 0; i < count; i++) {
        char yaml[512];
        char expected_path[512];
        snprintf(yaml, sizeof(yaml), "tests/data/%s", names[i]);
        snprintf(expected_path, sizeof(expected_path), "%.*s.expected",
                 (int)(strlen(yaml) - strlen(".yaml")), yaml);
        char expected[DIAG_MSG_LEN];
        if (!read_first_line(expected_path, expected, sizeof(expected))) {
            cr_log_error("%s: missing %s", yaml, expected_path);
            failures++;
            continue;
        }
        Diag diag;
        diag_init(&diag);
        Scene *scene = scene_load(yaml, tu_data_dir(), &diag);
        if (scene) {
            cr_log_error("%s: loaded, expected: %s", yaml, expected);
            scene_destroy(scene);
            failures++;
        } else if (diag.kind != DIAG_INPUT || strcmp(diag.error, expected) != 0) {
            cr_log_error("%s (kind %d)\n  got:      %s\n  expected: %s", yaml, (int)diag.kind,
                         diag.error, expected);
            failures++;
        }
        free(names[i]);
    }
    cr_assert_eq(failures, 0, "%d of %d bad scenes misreported", failures, count);
}

/* ---- shipped scenes -------------------------------------------------------------------------- */

/* Load every *.yaml in `dir` (which may not exist); returns how many loaded, asserting each one
 * loads without warnings. */
static int load_all(const char *dir_path)
{
    DIR *dir = opendir(dir_path);
    if (!dir) {
        return 0;
    }
    int loaded = 0;
    const struct dirent *entry;
    while ((entry = readdir(dir)) != NULL) {
        if (!ends_with(entry->d_name, ".yaml")) {
            continue;
        }
        char path[512];
        snprintf(path, sizeof(path), "%s/%s", dir_path, entry->d_name);
        Diag diag;
        Scene *scene = load_ok(path, &diag);
        cr_assert_eq(diag.warning_count, 0, "%s: %d warnings, first: %s", path,
                     diag.warning_count, diag.warnings[0]);
        scene_destroy(scene);
        loaded++;
    }
    closedir(dir);
    return loaded;
}

Test(scene, shipped_scenes_load_without_warnings)
{
    load_all("scenes");
    int test_scenes = load_all("tests/scenes");
    cr_assert_geq(test_scenes, 3, "expected at least the loader_*.yaml test scenes, got %d",
                  test_scenes);
}

/* ---- range checks, bounds, element API ------------------------------------------------------- */

static Scene *scene_with_reflectance(const float *lambda, const float *values, int count)
{
    Diag diag;
    diag_init(&diag);
    Scene *scene = scene_create(&diag);
    cr_assert_not_null(scene);
    scene->path = "mem.yaml";
    SceneSpectrum s = {NULL, curve_piecewise(lambda, values, count), false, {"mem.yaml", 3, 5}};
    int index = scene_add_spectrum(scene, &s, &diag);
    cr_assert_eq(index, 0);
    Material m;
    memset(&m, 0, sizeof(m));
    m.kind = MAT_DIFFUSE;
    m.name = "red";
    m.reflectance.spectrum = index;
    m.reflectance.loc = (SrcLoc){"mem.yaml", 7, 9};
    cr_assert_eq(scene_add_material(scene, &m, &diag), 0);
    return scene;
}

Test(scene, check_range_depends_on_range)
{
    static const float lambda[] = {400.0f, 600.0f, 700.0f};
    static const float values[] = {0.5f, 1.5f, 0.5f};
    Scene *scene = scene_with_reflectance(lambda, values, 3);
    Diag diag;
    diag_init(&diag);
    /* Below 500 nm the curve stays <= 1. */
    cr_assert(scene_check_range(scene, 380.0f, 500.0f, &diag), "%s", diag.error);
    cr_assert_not(scene_check_range(scene, 380.0f, 780.0f, &diag));
    cr_assert_eq(diag.kind, DIAG_INPUT);
    cr_assert_str_eq(diag.error,
                     "mem.yaml:7:9: error: materials.red.reflectance: reflectance must lie in "
                     "[0, 1] over 380-780 nm, reaches 1.5 at 600 nm");
    scene_destroy(scene);
}

Test(scene, check_range_emission_and_k)
{
    Diag diag;
    diag_init(&diag);
    Scene *scene = scene_create(&diag);
    cr_assert_not_null(scene);
    SceneSpectrum neg = {NULL, curve_constant(-1.0f), false, {"mem.yaml", 1, 1}};
    SceneSpectrum pos = {NULL, curve_constant(1.0f), false, {"mem.yaml", 1, 1}};
    int n = scene_add_spectrum(scene, &neg, &diag);
    int p = scene_add_spectrum(scene, &pos, &diag);
    Material m;
    memset(&m, 0, sizeof(m));
    m.kind = MAT_CONDUCTOR;
    m.name = "metal";
    m.eta = (SpectrumRef){p, {"mem.yaml", 2, 3}};
    m.k = (SpectrumRef){n, {"mem.yaml", 2, 9}};
    cr_assert_eq(scene_add_material(scene, &m, &diag), 0);
    cr_assert_not(scene_check_range(scene, 380.0f, 780.0f, &diag));
    cr_assert_str_eq(diag.error, "mem.yaml:2:9: error: materials.metal.k: k must be >= 0, got -1");
    scene->materials[0].k.spectrum = p;
    Light light;
    memset(&light, 0, sizeof(light));
    light.shape.kind = SHAPE_SPHERE;
    light.shape.radius = 1.0f;
    light.emission = (SpectrumRef){n, {"mem.yaml", 5, 7}};
    cr_assert_eq(scene_add_light(scene, &light, &diag), 0);
    diag_init(&diag);
    cr_assert_not(scene_check_range(scene, 380.0f, 780.0f, &diag));
    cr_assert_str_eq(diag.error,
                     "mem.yaml:5:7: error: lights[0].emission: emission must be >= 0, got -1");
    scene->lights[0].emission.spectrum = p;
    scene->background.emission = (SpectrumRef){n, {"mem.yaml", 9, 13}};
    diag_init(&diag);
    cr_assert_not(scene_check_range(scene, 380.0f, 780.0f, &diag));
    cr_assert_str_eq(diag.error,
                     "mem.yaml:9:13: error: background.emission: emission must be >= 0, got -1");
    scene->background.emission.spectrum = -1;
    diag_init(&diag);
    cr_assert(scene_check_range(scene, 380.0f, 780.0f, &diag), "%s", diag.error);
    scene_destroy(scene);
}

Test(scene, bounds_cover_objects_lights_and_meshes)
{
    Diag diag;
    Scene *scene = load_ok("tests/scenes/loader_shapes.yaml", &diag);
    Vec3 lo;
    Vec3 hi;
    cr_assert(scene_bounds(scene, &lo, &hi));
    assert_vec(lo, -1, 0, -1);
    assert_vec(hi, 3, 4, 3);
    scene_destroy(scene);
}

Test(scene, element_api)
{
    cr_assert_str_eq(material_kind_names[MAT_DIFFUSE], "diffuse");
    cr_assert_str_eq(material_kind_names[MAT_DIELECTRIC], "dielectric");
    cr_assert_str_eq(material_kind_names[MAT_CONDUCTOR], "conductor");
    cr_assert_str_eq(material_kind_names[MAT_THIN_FILM], "thin_film");
    cr_assert_str_eq(shape_kind_names[SHAPE_SPHERE], "sphere");
    cr_assert_str_eq(shape_kind_names[SHAPE_QUAD], "quad");
    cr_assert_str_eq(shape_kind_names[SHAPE_BOX], "box");
    cr_assert_str_eq(shape_kind_names[SHAPE_MESH], "mesh");
    scene_destroy(NULL);

    Diag diag;
    diag_init(&diag);
    Scene *scene = scene_create(&diag);
    cr_assert_not_null(scene);
    cr_assert_eq(scene->background.emission.spectrum, -1);
    char names[40][16];
    for (int i = 0; i < 40; i++) {
        snprintf(names[i], sizeof(names[i]), "m%d", i);
        Material m;
        memset(&m, 0, sizeof(m));
        m.name = names[i];
        cr_assert_eq(scene_add_material(scene, &m, &diag), i);
        SceneSpectrum s = {names[i], curve_constant((float)i), false, {NULL, 0, 0}};
        cr_assert_eq(scene_add_spectrum(scene, &s, &diag), i);
    }
    cr_assert_eq(scene_find_material(scene, "m17"), 17);
    cr_assert_eq(scene_find_spectrum(scene, "m39"), 39);
    cr_assert_eq(scene_find_material(scene, "nope"), -1);
    cr_assert_eq(scene_find_spectrum(scene, "nope"), -1);
    assert_near(scene->spectra[25].curve.value, 25.0f);
    Region r = {"all", 0, 0, 4, 4, {NULL, 0, 0}};
    cr_assert_eq(scene_add_region(scene, &r, &diag), 0);
    Object o;
    memset(&o, 0, sizeof(o));
    o.shape.kind = SHAPE_BOX;
    o.shape.box_min = v3(-2, -3, -4);
    o.shape.box_max = v3(1, 1, 1);
    cr_assert_eq(scene_add_object(scene, &o, &diag), 0);
    Vec3 lo;
    Vec3 hi;
    cr_assert(scene_bounds(scene, &lo, &hi));
    assert_vec(lo, -2, -3, -4);
    assert_vec(hi, 1, 1, 1);
    cr_assert_eq(diag.kind, DIAG_NONE);
    scene_destroy(scene);
}
