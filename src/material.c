#include "material.h"

#include <math.h>

#include "optics.h"
#include "sampling.h"

/* The smooth kinds' per-lane Fresnel setup, out of line: the diffuse case, which every path
 * takes, then stays a small leaf-like function (measured: half the instructions per call). */
static void __attribute__((noinline))
init_smooth(Bsdf *bsdf, const Material *material, const CurveSet *curves, const Wavelengths *wl,
            bool entering)
{
    const Curve *values = curves->by_role[ROLE_VALUE];
    int lanes = wl->count;
    double cos_i = (double)bsdf->cos_o;
    bsdf->albedo.count = lanes;
    switch (material->kind) {
    case MAT_DIELECTRIC:
        spec_from_curve(&bsdf->eta, wl, &values[material->ior.spectrum], 1.0f);
        for (int i = 0; i < lanes; i++) {
            float ior = bsdf->eta.v[i];
            float eta = entering ? ior : 1.0f / ior;
            bsdf->eta.v[i] = eta;
            bsdf->albedo.v[i] = (float)optics_fresnel_dielectric(cos_i, 1.0, (double)eta, NULL);
            bsdf->dispersive = bsdf->dispersive || eta != bsdf->eta.v[0];
        }
        return;
    case MAT_CONDUCTOR:
        spec_from_curve(&bsdf->eta, wl, &values[material->eta.spectrum], 1.0f);
        spec_from_curve(&bsdf->aux, wl, &values[material->k.spectrum], 1.0f);
        for (int i = 0; i < lanes; i++) {
            bsdf->albedo.v[i] = (float)optics_fresnel_conductor(cos_i, 1.0, (double)bsdf->eta.v[i],
                                                                (double)bsdf->aux.v[i]);
        }
        return;
    case MAT_THIN_FILM: {
        /* albedo first holds the film index, aux the substrate's k. */
        spec_from_curve(&bsdf->albedo, wl, &values[material->film_ior.spectrum], 1.0f);
        spec_from_curve(&bsdf->eta, wl, &values[material->substrate_eta.spectrum], 1.0f);
        spec_from_curve(&bsdf->aux, wl, &values[material->substrate_k.spectrum], 1.0f);
        double thickness = (double)material->thickness_nm;
        for (int i = 0; i < lanes; i++) {
            bsdf->albedo.v[i] = (float)optics_thin_film(cos_i, 1.0, (double)bsdf->albedo.v[i],
                                                        thickness, (double)bsdf->eta.v[i],
                                                        (double)bsdf->aux.v[i],
                                                        (double)wl->lambda[i]);
        }
        return;
    }
    case MAT_DIFFUSE:
    case MAT_KIND_COUNT:
        break;
    }
    ASSERT(!"not a smooth material");
}

void mat_bsdf_init(Bsdf *bsdf, const Material *material, const CurveSet *curves,
                   const Wavelengths *wl, Vec3 ng, Vec3 wo)
{
    bsdf->kind = material->kind;
    float side = v3_dot(ng, wo);
    Vec3 n = side >= 0.0f ? ng : v3_neg(ng);
    bsdf->frame = frame_from_normal(n);
    bsdf->cos_o = minf(fabsf(side), 1.0f);
    bsdf->dispersive = false;
    if (material->kind == MAT_DIFFUSE) {
        spec_from_curve(&bsdf->albedo, wl,
                        &curves->by_role[ROLE_REFLECTANCE][material->reflectance.spectrum], 1.0f);
        return;
    }
    /* A dielectric's wo outside (on the normal's side) means the path is about to enter. */
    init_smooth(bsdf, material, curves, wl, side >= 0.0f);
}

bool mat_is_delta(const Bsdf *bsdf)
{
    switch (bsdf->kind) {
    case MAT_DIFFUSE:
        return false;
    case MAT_DIELECTRIC:
    case MAT_CONDUCTOR:
    case MAT_THIN_FILM:
        return true;
    case MAT_KIND_COUNT:
        break;
    }
    return false;
}

float mat_eval(const Bsdf *bsdf, Vec3 wo, Vec3 wi, Spec *f)
{
    (void)wo;
    float cos_i = v3_dot(wi, bsdf->frame.n);
    if (bsdf->kind != MAT_DIFFUSE || cos_i <= 0.0f) {
        /* Delta lobes have no density toward a given direction. */
        spec_fill(f, bsdf->albedo.count, 0.0f);
        return 0.0f;
    }
    /* Lambertian: f = albedo / pi. */
    spec_copy(f, &bsdf->albedo);
    spec_scale(f, cos_i * INV_PI_F);
    return smp_cosine_hemisphere_pdf(cos_i);
}

static Vec3 mirror(const Bsdf *bsdf, Vec3 wo)
{
    return v3_sub(v3_scale(bsdf->frame.n, 2.0f * v3_dot(wo, bsdf->frame.n)), wo);
}

/* Snell's law for relative index eta = eta_t / eta_i: false on total internal reflection. */
static bool refract(Vec3 wo, Vec3 n, float cos_i, float eta, Vec3 *wt)
{
    float sin2_t = (1.0f - cos_i * cos_i) / (eta * eta);
    if (sin2_t >= 1.0f) {
        return false;
    }
    float cos_t = sqrtf(1.0f - sin2_t);
    *wt = v3_add(v3_scale(wo, -1.0f / eta), v3_scale(n, cos_i / eta - cos_t));
    *wt = v3_normalize(*wt);
    return true;
}

/* Delta lobes: mirror reflection, or the dielectric's choice of reflection and refraction. */
static bool sample_smooth(const Bsdf *bsdf, Vec3 wo, float u1, TransportMode mode,
                          BsdfSample *sample, Spec *weight)
{
    int lanes = bsdf->albedo.count;
    sample->pdf = 1.0f;
    sample->is_delta = true;
    sample->refracted = false;
    sample->eta_scale = 1.0f;
    if (bsdf->kind != MAT_DIELECTRIC) {
        sample->wi = mirror(bsdf, wo);
        spec_copy(weight, &bsdf->albedo);
        return true;
    }
    float p_reflect = spec_average(&bsdf->albedo);
    weight->count = lanes;
    if (u1 < p_reflect) {
        sample->wi = mirror(bsdf, wo);
        for (int i = 0; i < lanes; i++) {
            weight->v[i] = bsdf->albedo.v[i] / p_reflect;
        }
        return true;
    }
    sample->refracted = true;
    /* All lanes share one index here (the bundle is not dispersive), hence one direction. */
    float eta = bsdf->eta.v[0];
    if (!refract(wo, bsdf->frame.n, bsdf->cos_o, eta, &sample->wi)) {
        return false;   /* total internal reflection: then P = 1, refraction is never drawn */
    }
    float scale = (mode == TRANSPORT_RADIANCE ? 1.0f / (eta * eta) : 1.0f) / (1.0f - p_reflect);
    if (mode == TRANSPORT_RADIANCE) {
        sample->eta_scale = eta * eta;
    }
    for (int i = 0; i < lanes; i++) {
        weight->v[i] = (1.0f - bsdf->albedo.v[i]) * scale;
    }
    return true;
}

bool mat_sample(const Bsdf *bsdf, Vec3 wo, float u1, float u2, TransportMode mode,
                BsdfSample *sample, Spec *weight)
{
    ASSERT(!bsdf->dispersive);
    if (bsdf->kind != MAT_DIFFUSE) {
        return sample_smooth(bsdf, wo, u1, mode, sample, weight);
    }
    Vec3 local = smp_cosine_hemisphere(u1, u2);
    if (!(local.z > 0.0f)) {
        return false;
    }
    sample->wi = frame_to_world(&bsdf->frame, local);
    sample->pdf = smp_cosine_hemisphere_pdf(local.z);
    sample->is_delta = false;
    sample->refracted = false;
    sample->eta_scale = 1.0f;
    /* f cos / pdf = (albedo / pi) cos / (cos / pi) = albedo. */
    spec_copy(weight, &bsdf->albedo);
    return true;
}
