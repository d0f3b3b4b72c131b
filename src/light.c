#include "light.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "color.h"
#include "diag.h"
#include "scene.h"

/* Same relative spawn offset as geometry.c uses for surfaces. */
#define LIGHT_OFFSET_RELATIVE 0x1p-16f

bool light_set_init(LightSet *set, const Scene *scene, const Curve *curves, const Color *color,
                    float lo, float hi, Diag *diag)
{
    memset(set, 0, sizeof(*set));
    int n = scene->light_count;
    set->count = n;
    set->emitters = calloc((size_t)n + 1, sizeof(Emitter));
    double *power = calloc((size_t)n + 1, sizeof(double));
    if (!set->emitters || !power) {
        free(power);
        light_set_free(set);
        return diag_runtime(diag, NULL, "out of memory");
    }
    for (int i = 0; i < n; i++) {
        const Light *light = &scene->lights[i];
        Emitter *e = &set->emitters[i];
        e->spectrum = light->emission.spectrum;
        e->scale = light->scale;
        if (light->shape.kind == SHAPE_SPHERE) {
            e->is_sphere = true;
            e->center = light->shape.center;
            e->radius = light->shape.radius;
            e->area = 4.0f * PI_F * e->radius * e->radius;
            e->offset = (v3_max_abs(e->center) + e->radius) * LIGHT_OFFSET_RELATIVE;
        } else {
            ASSERT(light->shape.kind == SHAPE_QUAD);
            e->corner = light->shape.corner;
            e->u = light->shape.u;
            e->v = light->shape.v;
            Vec3 c = v3_cross(e->u, e->v);
            e->area = v3_length(c);
            e->normal = v3_scale(c, 1.0f / e->area);
            e->center = v3_madd(v3_madd(e->corner, e->u, 0.5f), e->v, 0.5f);
            Vec3 far = v3_add(v3_add(e->corner, e->u), e->v);
            float extent = fmaxf(fmaxf(v3_max_abs(e->corner), v3_max_abs(far)),
                                 fmaxf(v3_max_abs(v3_add(e->corner, e->u)),
                                       v3_max_abs(v3_add(e->corner, e->v))));
            e->offset = extent * LIGHT_OFFSET_RELATIVE;
        }
        double luminance = color_luminance(color, &curves[e->spectrum], lo, hi);
        e->brightness = (double)e->scale * fmax(luminance, 0.0);
        power[i] = (double)PI_F * (double)e->area * (double)e->scale * fmax(luminance, 0.0);
    }
    int entries = n;
    Vec3 lo3, hi3;
    double radius = 1.0;
    set->scene_center = v3(0, 0, 0);
    if (scene_bounds(scene, &lo3, &hi3)) {
        radius = fmax(0.5 * (double)v3_length(v3_sub(hi3, lo3)), 1e-30);
        set->scene_center = v3_scale(v3_add(lo3, hi3), 0.5f);
    }
    set->scene_radius = (float)radius;
    if (scene->background.emission.spectrum >= 0 && scene->background.scale > 0.0f) {
        set->has_background = true;
        set->background_spectrum = scene->background.emission.spectrum;
        set->background_scale = scene->background.scale;
        double luminance = color_luminance(color, &curves[set->background_spectrum], lo, hi);
        set->background_brightness = (double)set->background_scale * fmax(luminance, 0.0);
        power[n] = 4.0 * (double)PI_F * (double)PI_F * radius * radius *
                   (double)set->background_scale * fmax(luminance, 0.0);
        entries = n + 1;
    }
    bool ok = discrete_init(&set->select, power, entries, diag);
    free(power);
    if (!ok) {
        light_set_free(set);
        return false;
    }
    set->choose_locally = set->select.count > 1 && entries <= LIGHT_LOCAL_MAX;
    return true;
}

void light_set_free(LightSet *set)
{
    free(set->emitters);
    discrete_free(&set->select);
    memset(set, 0, sizeof(*set));
}

/* 1 - cos(theta_max) of the cone a sphere of radius r subtends at distance d > r, without
 * cancellation: sin^2 / (1 + cos). */
static float sphere_cone_one_minus_cos(float r, float d)
{
    float sin2 = (r / d) * (r / d);
    float cos_max = sqrtf(maxf(1.0f - sin2, 0.0f));
    return sin2 / (1.0f + cos_max);
}

float light_reach_at(const Emitter *e, Vec3 p)
{
    if (e->is_sphere) {
        float d = v3_length(v3_sub(e->center, p));
        if (!(d > e->radius * (1.0f + 1e-6f))) {
            return 0.0f;
        }
        return sphere_cone_one_minus_cos(e->radius, d);
    }
    float h = v3_dot(v3_sub(p, e->corner), e->normal);
    if (!(h > 0.0f)) {
        return 0.0f;  /* behind the emitting side, or in its plane */
    }
    Vec3 to_center = v3_sub(e->center, p);
    float d2 = v3_dot(to_center, to_center);
    /* A disk of area A seen at distance d and tilt cos = h / d covers 1 - 1/sqrt(1 + x) of the
     * hemisphere, x = A cos / (pi d^2), written without the cancellation for small x. */
    float x = e->area * h / (PI_F * d2 * sqrtf(d2));
    if (!(x < 1e30f)) {
        return 1.0f;
    }
    float s = sqrtf(1.0f + x);
    return x / (s * (s + 1.0f));
}

/* Next-event estimation's weights of the entries at p into w (in double: luminance scales may
 * be enormous or tiny); returns their sum. The same operations in the same order for sampling
 * and for the pdfs, so both see the same probabilities. */
static double local_weights(const LightSet *set, Vec3 p, double w[LIGHT_LOCAL_MAX])
{
    double total = 0.0;
    for (int i = 0; i < set->count; i++) {
        const Emitter *e = &set->emitters[i];
        w[i] = e->brightness * (double)light_reach_at(e, p);
        total += w[i];
    }
    if (set->has_background) {
        w[set->count] = set->background_brightness;
        total += w[set->count];
    }
    return total;
}

/* Choose an entry for p with u in [0, 1): -1 when none can give p light. */
static int choose_entry(const LightSet *set, Vec3 p, float u, float *pmf)
{
    if (!set->choose_locally) {
        return discrete_sample(&set->select, u, pmf);
    }
    double w[LIGHT_LOCAL_MAX];
    double total = local_weights(set, p, w);
    if (!(total > 0.0) || !isfinite(total)) {
        return -1;
    }
    int entries = set->count + (set->has_background ? 1 : 0);
    double target = (double)u * total;
    double below = 0.0;
    int chosen = -1;
    for (int i = 0; i < entries; i++) {
        if (w[i] > 0.0) {
            chosen = i;  /* rounding that leaves target above the last sum takes the last */
            below += w[i];
            if (target < below) {
                break;
            }
        }
    }
    *pmf = (float)(w[chosen] / total);
    return chosen;
}

float light_choice_pmf(const LightSet *set, int entry, Vec3 p)
{
    if (!set->choose_locally) {
        return discrete_pmf(&set->select, entry);
    }
    double w[LIGHT_LOCAL_MAX];
    double total = local_weights(set, p, w);
    if (!(total > 0.0) || !isfinite(total)) {
        return 0.0f;
    }
    return (float)(w[entry] / total);
}

bool light_sample(const LightSet *set, Vec3 p, float u_select, float u1, float u2,
                  LightSample *sample)
{
    if (set->select.count == 0) {
        return false;
    }
    float pmf;
    int index = choose_entry(set, p, u_select, &pmf);
    if (index < 0 || !(pmf > 0.0f)) {
        return false;
    }
    if (index == set->count) {
        sample->emitter = -1;
        sample->wi = smp_uniform_sphere(u1, u2);
        sample->infinite = true;
        sample->target = p;
        sample->pdf = pmf * SMP_UNIFORM_SPHERE_PDF;
        return true;
    }
    const Emitter *e = &set->emitters[index];
    sample->emitter = index;
    sample->infinite = false;
    if (e->is_sphere) {
        Vec3 to_center = v3_sub(e->center, p);
        float d = v3_length(to_center);
        if (!(d > e->radius * (1.0f + 1e-6f))) {
            return false;  /* inside (or on) the sphere: it emits outward only */
        }
        float one_minus_cos = sphere_cone_one_minus_cos(e->radius, d);
        Vec3 axis = v3_scale(to_center, 1.0f / d);
        Frame frame = frame_from_normal(axis);
        Vec3 wi = frame_to_world(&frame, smp_uniform_cone(u1, u2, one_minus_cos));
        /* First intersection with the sphere along wi, in double: t = d cos - sqrt(r^2 -
         * d^2 sin^2); clamp the discriminant for directions on the cone's rim. */
        double cos_t = (double)v3_dot(wi, axis);
        double dd = (double)d;
        double rr = (double)e->radius;
        double disc = rr * rr - dd * dd * (1.0 - cos_t * cos_t);
        double t = dd * cos_t - sqrt(fmax(0.0, disc));
        Vec3 q = v3_madd(p, wi, (float)t);
        Vec3 n = v3_normalize(v3_sub(q, e->center));
        sample->wi = wi;
        sample->target = v3_madd(q, n, e->offset);
        sample->pdf = pmf / (2.0f * PI_F * one_minus_cos);
        return sample->pdf > 0.0f && isfinite(sample->pdf);
    }
    Vec3 q = v3_add(v3_add(e->corner, v3_scale(e->u, u1)), v3_scale(e->v, u2));
    Vec3 to_light = v3_sub(q, p);
    float dist2 = v3_dot(to_light, to_light);
    if (!(dist2 > 0.0f)) {
        return false;
    }
    float dist = sqrtf(dist2);
    Vec3 wi = v3_scale(to_light, 1.0f / dist);
    float cos_light = -v3_dot(wi, e->normal);
    if (cos_light <= 0.0f) {
        return false;  /* the back of a one-sided quad */
    }
    sample->wi = wi;
    sample->target = v3_madd(q, e->normal, e->offset);
    sample->pdf = pmf * dist2 / (e->area * cos_light);
    return sample->pdf > 0.0f && isfinite(sample->pdf);
}

double light_set_power(const LightSet *set)
{
    return set->select.total;
}

bool light_sample_emission(const LightSet *set, float u_select, float u1, float u2, float u3,
                           float u4, EmissionSample *sample)
{
    if (set->select.count == 0) {
        return false;
    }
    float pmf;
    int index = discrete_sample(&set->select, u_select, &pmf);
    if (index == set->count) {
        /* The background: a uniform direction of travel, entering through the disk of the
         * scene's bounding sphere that faces it; pdf 1/(4 pi) x 1/(pi R^2). */
        Vec3 dir = smp_uniform_sphere(u1, u2);
        Frame frame = frame_from_normal(dir);
        float r = set->scene_radius * sqrtf(u3);
        float phi = 2.0f * PI_F * u4;
        Vec3 disk = v3_add(v3_scale(frame.s, r * cosf(phi)), v3_scale(frame.t, r * sinf(phi)));
        sample->emitter = -1;
        sample->dir = dir;
        sample->normal = dir;
        sample->origin = v3_add(v3_madd(set->scene_center, dir, -set->scene_radius), disk);
        sample->offset = 0.0f;
        sample->power_scale = 4.0f * PI_F * PI_F * set->scene_radius * set->scene_radius / pmf;
        return true;
    }
    const Emitter *e = &set->emitters[index];
    Vec3 n;
    if (e->is_sphere) {
        n = smp_uniform_sphere(u1, u2);
        sample->origin = v3_madd(e->center, n, e->radius);
    } else {
        n = e->normal;
        sample->origin = v3_add(v3_add(e->corner, v3_scale(e->u, u1)), v3_scale(e->v, u2));
    }
    /* Lambertian emission: cosine-weighted about the normal; with the uniform area pdf 1/A the
     * weight L cos / (pdf_A pdf_w) is L A pi. */
    Frame frame = frame_from_normal(n);
    sample->emitter = index;
    sample->normal = n;
    sample->dir = frame_to_world(&frame, smp_cosine_hemisphere(u3, u4));
    sample->offset = e->offset;
    sample->power_scale = PI_F * e->area / pmf;
    return true;
}

float light_pdf(const LightSet *set, int emitter, Vec3 p, Vec3 q)
{
    const Emitter *e = &set->emitters[emitter];
    float pmf = light_choice_pmf(set, emitter, p);
    if (pmf <= 0.0f) {
        return 0.0f;
    }
    if (e->is_sphere) {
        float d = v3_length(v3_sub(e->center, p));
        if (!(d > e->radius * (1.0f + 1e-6f))) {
            return 0.0f;
        }
        return pmf / (2.0f * PI_F * sphere_cone_one_minus_cos(e->radius, d));
    }
    Vec3 to_light = v3_sub(q, p);
    float dist2 = v3_dot(to_light, to_light);
    float cos_light = -v3_dot(to_light, e->normal) / sqrtf(dist2);
    if (!(cos_light > 0.0f)) {
        return 0.0f;
    }
    return pmf * dist2 / (e->area * cos_light);
}

float light_background_pdf(const LightSet *set, Vec3 p)
{
    if (!set->has_background) {
        return 0.0f;
    }
    return light_choice_pmf(set, set->count, p) * SMP_UNIFORM_SPHERE_PDF;
}

void light_emission(const LightSet *set, int emitter, const CurveSet *curves,
                    const Wavelengths *wl, Spec *radiance)
{
    const Emitter *e = &set->emitters[emitter];
    spec_from_curve(radiance, wl, &curves->by_role[ROLE_EMISSION][e->spectrum], e->scale);
}

void light_background(const LightSet *set, const CurveSet *curves, const Wavelengths *wl,
                      Spec *radiance)
{
    if (!set->has_background) {
        spec_fill(radiance, wl->count, 0.0f);
        return;
    }
    spec_from_curve(radiance, wl, &curves->by_role[ROLE_EMISSION][set->background_spectrum],
                    set->background_scale);
}
