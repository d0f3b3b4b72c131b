#include "scene.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "diag.h"

const char *const material_kind_names[MAT_KIND_COUNT] = {
    [MAT_DIFFUSE] = "diffuse",
    [MAT_DIELECTRIC] = "dielectric",
    [MAT_CONDUCTOR] = "conductor",
    [MAT_THIN_FILM] = "thin_film",
};

const char *const shape_kind_names[SHAPE_KIND_COUNT] = {
    [SHAPE_SPHERE] = "sphere",
    [SHAPE_QUAD] = "quad",
    [SHAPE_BOX] = "box",
    [SHAPE_MESH] = "mesh",
};

/* ---- lifetime -------------------------------------------------------------------------------- */

Scene *scene_create(Diag *diag)
{
    Scene *scene = calloc(1, sizeof(*scene));
    if (!scene) {
        diag_runtime(diag, NULL, "out of memory (scene)");
        return NULL;
    }
    arena_init(&scene->arena);
    scene->background.emission.spectrum = -1;
    scene->background.scale = 1.0f;
    return scene;
}

void scene_destroy(Scene *scene)
{
    if (!scene) {
        return;
    }
    free(scene->spectra);
    free(scene->materials);
    free(scene->objects);
    free(scene->lights);
    free(scene->meshes);
    free(scene->regions);
    arena_free(&scene->arena);
    free(scene);
}

/* ---- adding and finding elements ------------------------------------------------------------- */

/* Append one element of `size` bytes to a malloc'd array; returns its index or -1. */
static int append(void **items, int *count, int *capacity, const void *element, size_t size,
                  Diag *diag)
{
    if (!array_reserve(items, capacity, *count + 1, size, diag)) {
        return -1;
    }
    memcpy((unsigned char *)*items + (size_t)*count * size, element, size);
    return (*count)++;
}

int scene_add_spectrum(Scene *scene, const SceneSpectrum *spectrum, Diag *diag)
{
    return append((void **)&scene->spectra, &scene->spectrum_count, &scene->spectrum_capacity,
                  spectrum, sizeof(*spectrum), diag);
}

int scene_add_material(Scene *scene, const Material *material, Diag *diag)
{
    return append((void **)&scene->materials, &scene->material_count,
                  &scene->material_capacity, material, sizeof(*material), diag);
}

int scene_add_object(Scene *scene, const Object *object, Diag *diag)
{
    return append((void **)&scene->objects, &scene->object_count, &scene->object_capacity,
                  object, sizeof(*object), diag);
}

int scene_add_light(Scene *scene, const Light *light, Diag *diag)
{
    return append((void **)&scene->lights, &scene->light_count, &scene->light_capacity, light,
                  sizeof(*light), diag);
}

int scene_add_mesh(Scene *scene, const Mesh *mesh, Diag *diag)
{
    return append((void **)&scene->meshes, &scene->mesh_count, &scene->mesh_capacity, mesh,
                  sizeof(*mesh), diag);
}

int scene_add_region(Scene *scene, const Region *region, Diag *diag)
{
    return append((void **)&scene->regions, &scene->region_count, &scene->region_capacity,
                  region, sizeof(*region), diag);
}

int scene_find_spectrum(const Scene *scene, const char *name)
{
    for (int i = 0; i < scene->spectrum_count; i++) {
        if (scene->spectra[i].name && strcmp(scene->spectra[i].name, name) == 0) {
            return i;
        }
    }
    return -1;
}

int scene_find_material(const Scene *scene, const char *name)
{
    for (int i = 0; i < scene->material_count; i++) {
        if (scene->materials[i].name && strcmp(scene->materials[i].name, name) == 0) {
            return i;
        }
    }
    return -1;
}

/* ---- range checks ---------------------------------------------------------------------------- */

/* What a spectrum must satisfy over the wavelength range. */
typedef enum Bound {
    BOUND_UNIT,       /* in [0, 1]: reflectances */
    BOUND_NONNEG,     /* >= 0: emission, extinction coefficients */
    BOUND_POSITIVE,   /* > 0: refractive indices */
} Bound;

/* The first wavelength in [lo, hi] where `curve` takes `target` (the extreme curve_range
 * reported), scanning in ascending order the points curve_range considers: lo, the knots inside
 * or 1 nm steps for the analytic formulas, hi. Returns lo when nothing matches exactly. */
static float where_reached(const Curve *curve, float lo, float hi, float target)
{
    if (curve_eval(curve, lo) == target) {
        return lo;
    }
    if (curve->kind == CURVE_PIECEWISE) {
        for (int i = 0; i < curve->count; i++) {
            float l = curve->lambda[i];
            if (l > lo && l < hi && curve->values[i] * curve->scale == target) {
                return l;
            }
        }
    } else if (curve->kind != CURVE_CONSTANT) {
        for (float l = ceilf(lo); l < hi; l += 1.0f) {
            if (curve_eval(curve, l) == target) {
                return l;
            }
        }
    }
    return curve_eval(curve, hi) == target ? hi : lo;
}

/* First wavelength of the scan where the analytic curve is not finite, or NAN when it is
 * finite everywhere (fminf in curve_range would silently skip a NaN). */
static float first_nonfinite(const Curve *curve, float lo, float hi)
{
    if (!isfinite(curve_eval(curve, lo))) {
        return lo;
    }
    if (!isfinite(curve_eval(curve, hi))) {
        return hi;
    }
    if (curve->kind == CURVE_SELLMEIER || curve->kind == CURVE_CAUCHY) {
        for (float l = ceilf(lo); l < hi; l += 1.0f) {
            if (!isfinite(curve_eval(curve, l))) {
                return l;
            }
        }
    }
    return NAN;
}

/* Check one reference against `bound` on [lo, hi]; `path` and `what` name it in the message. */
static bool check_ref(const Scene *scene, const SpectrumRef *ref, Bound bound, float lo,
                      float hi, const char *path, const char *what, Diag *diag)
{
    if (ref->spectrum < 0) {
        return true;
    }
    ASSERT(ref->spectrum < scene->spectrum_count);
    const Curve *curve = &scene->spectra[ref->spectrum].curve;
    float bad_at = first_nonfinite(curve, lo, hi);
    if (!isnan(bad_at)) {
        return diag_input(diag, &ref->loc, "%s: %s must be finite over %g-%g nm, is %g at %g nm",
                          path, what, (double)lo, (double)hi,
                          (double)curve_eval(curve, bad_at), (double)bad_at);
    }
    float mn;
    float mx;
    curve_range(curve, lo, hi, &mn, &mx);
    const char *rule = NULL;
    float value = 0.0f;
    switch (bound) {
    case BOUND_UNIT:
        if (mn < 0.0f || mx > 1.0f) {
            rule = "must lie in [0, 1]";
            value = mn < 0.0f ? mn : mx;
        }
        break;
    case BOUND_NONNEG:
        if (mn < 0.0f) {
            rule = "must be >= 0";
            value = mn;
        }
        break;
    case BOUND_POSITIVE:
        if (!(mn > 0.0f)) {
            rule = "must be > 0";
            value = mn;
        }
        break;
    }
    if (!rule) {
        return true;
    }
    float at = where_reached(curve, lo, hi, value);
    if (curve->kind == CURVE_CONSTANT) {
        return diag_input(diag, &ref->loc, "%s: %s %s, got %g", path, what, rule, (double)value);
    }
    return diag_input(diag, &ref->loc, "%s: %s %s over %g-%g nm, reaches %g at %g nm", path, what,
                      rule, (double)lo, (double)hi, (double)value, (double)at);
}

/* Check one material field; the message path is materials.<name>.<field>. */
static bool check_material_ref(const Scene *scene, const Material *m, const SpectrumRef *ref,
                               const char *field, Bound bound, float lo, float hi, Diag *diag)
{
    char path[256];
    snprintf(path, sizeof(path), "materials.%s.%s", m->name ? m->name : "?", field);
    return check_ref(scene, ref, bound, lo, hi, path, field, diag);
}

bool scene_check_range(const Scene *scene, float lo, float hi, Diag *diag)
{
    for (int i = 0; i < scene->material_count; i++) {
        const Material *m = &scene->materials[i];
        bool ok = true;
        switch (m->kind) {
        case MAT_DIFFUSE:
            ok = check_material_ref(scene, m, &m->reflectance, "reflectance", BOUND_UNIT, lo, hi,
                                    diag);
            break;
        case MAT_DIELECTRIC:
            ok = check_material_ref(scene, m, &m->ior, "ior", BOUND_POSITIVE, lo, hi, diag);
            break;
        case MAT_CONDUCTOR:
            ok = check_material_ref(scene, m, &m->eta, "eta", BOUND_POSITIVE, lo, hi, diag) &&
                 check_material_ref(scene, m, &m->k, "k", BOUND_NONNEG, lo, hi, diag);
            break;
        case MAT_THIN_FILM:
            ok = check_material_ref(scene, m, &m->film_ior, "film_ior", BOUND_POSITIVE, lo, hi,
                                    diag) &&
                 check_material_ref(scene, m, &m->substrate_eta, "substrate_eta",
                                    BOUND_POSITIVE, lo, hi, diag) &&
                 check_material_ref(scene, m, &m->substrate_k, "substrate_k", BOUND_NONNEG, lo,
                                    hi, diag);
            break;
        case MAT_KIND_COUNT:
            ASSERT(!"bad material kind");
            break;
        }
        if (!ok) {
            return false;
        }
    }
    for (int i = 0; i < scene->light_count; i++) {
        char path[64];
        snprintf(path, sizeof(path), "lights[%d].emission", i);
        if (!check_ref(scene, &scene->lights[i].emission, BOUND_NONNEG, lo, hi, path, "emission",
                       diag)) {
            return false;
        }
    }
    return check_ref(scene, &scene->background.emission, BOUND_NONNEG, lo, hi,
                     "background.emission", "emission", diag);
}

bool scene_splits_lanes(const Scene *scene, float lo, float hi)
{
    for (int i = 0; i < scene->object_count; i++) {
        int material = scene->objects[i].material;
        if (material < 0) {
            continue;
        }
        const Material *m = &scene->materials[material];
        if (m->kind != MAT_DIELECTRIC || m->ior.spectrum < 0) {
            continue;
        }
        float min_ior;
        float max_ior;
        curve_range(&scene->spectra[m->ior.spectrum].curve, lo, hi, &min_ior, &max_ior);
        if (min_ior != max_ior) {
            return true;
        }
    }
    return false;
}

bool scene_has_specular(const Scene *scene)
{
    for (int i = 0; i < scene->object_count; i++) {
        int material = scene->objects[i].material;
        if (material >= 0 && scene->materials[material].kind != MAT_DIFFUSE) {
            return true;
        }
    }
    return false;
}

/* ---- bounds ---------------------------------------------------------------------------------- */

static void grow(Vec3 *lo, Vec3 *hi, bool *any, Vec3 p)
{
    if (!*any) {
        *lo = p;
        *hi = p;
        *any = true;
        return;
    }
    *lo = v3_min(*lo, p);
    *hi = v3_max(*hi, p);
}

static void shape_bounds(const Scene *scene, const Shape *shape, Vec3 *lo, Vec3 *hi, bool *any)
{
    switch (shape->kind) {
    case SHAPE_SPHERE: {
        Vec3 r = v3(shape->radius, shape->radius, shape->radius);
        grow(lo, hi, any, v3_sub(shape->center, r));
        grow(lo, hi, any, v3_add(shape->center, r));
        break;
    }
    case SHAPE_QUAD:
        grow(lo, hi, any, shape->corner);
        grow(lo, hi, any, v3_add(shape->corner, shape->u));
        grow(lo, hi, any, v3_add(shape->corner, shape->v));
        grow(lo, hi, any, v3_add(v3_add(shape->corner, shape->u), shape->v));
        break;
    case SHAPE_BOX:
        grow(lo, hi, any, shape->box_min);
        grow(lo, hi, any, shape->box_max);
        break;
    case SHAPE_MESH: {
        if (shape->mesh < 0 || shape->mesh >= scene->mesh_count) {
            break;
        }
        const Mesh *mesh = &scene->meshes[shape->mesh];
        for (int i = 0; i < mesh->vertex_count; i++) {
            const float *p = mesh->positions + 3 * (size_t)i;
            grow(lo, hi, any, v3(p[0], p[1], p[2]));
        }
        break;
    }
    case SHAPE_KIND_COUNT:
        ASSERT(!"bad shape kind");
        break;
    }
}

bool scene_bounds(const Scene *scene, Vec3 *lo, Vec3 *hi)
{
    bool any = false;
    *lo = v3(0.0f, 0.0f, 0.0f);
    *hi = v3(0.0f, 0.0f, 0.0f);
    for (int i = 0; i < scene->object_count; i++) {
        shape_bounds(scene, &scene->objects[i].shape, lo, hi, &any);
    }
    for (int i = 0; i < scene->light_count; i++) {
        shape_bounds(scene, &scene->lights[i].shape, lo, hi, &any);
    }
    return any;
}
