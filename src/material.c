#include "material.h"

#include <math.h>

#include "sampling.h"

bool mat_is_supported(MaterialKind kind)
{
    switch (kind) {
    case MAT_DIFFUSE:
        return true;
    case MAT_DIELECTRIC:
    case MAT_CONDUCTOR:
    case MAT_THIN_FILM:
    case MAT_KIND_COUNT:
        break;
    }
    return false;
}

void mat_bsdf_init(Bsdf *bsdf, const Material *material, const CurveSet *curves,
                   const Wavelengths *wl, Vec3 ng, Vec3 wo)
{
    bsdf->kind = material->kind;
    Vec3 n = v3_dot(ng, wo) >= 0.0f ? ng : v3_neg(ng);
    bsdf->frame = frame_from_normal(n);
    switch (material->kind) {
    case MAT_DIFFUSE:
        spec_from_curve(&bsdf->albedo, wl,
                        &curves->by_role[ROLE_REFLECTANCE][material->reflectance.spectrum], 1.0f);
        break;
    case MAT_DIELECTRIC:
    case MAT_CONDUCTOR:
    case MAT_THIN_FILM:
    case MAT_KIND_COUNT:
        ASSERT(!"unsupported material reached the integrator");
        spec_fill(&bsdf->albedo, wl->count, 0.0f);
        break;
    }
}

bool mat_is_delta(const Bsdf *bsdf)
{
    switch (bsdf->kind) {
    case MAT_DIFFUSE:
        return false;
    case MAT_DIELECTRIC:
    case MAT_CONDUCTOR:
    case MAT_THIN_FILM:
        return true;  /* all smooth in format v1 */
    case MAT_KIND_COUNT:
        break;
    }
    return false;
}

float mat_eval(const Bsdf *bsdf, Vec3 wo, Vec3 wi, Spec *f)
{
    (void)wo;
    float cos_i = v3_dot(wi, bsdf->frame.n);
    if (cos_i <= 0.0f) {
        spec_fill(f, bsdf->albedo.count, 0.0f);
        return 0.0f;
    }
    /* Lambertian: f = albedo / pi. */
    spec_copy(f, &bsdf->albedo);
    spec_scale(f, cos_i * INV_PI_F);
    return smp_cosine_hemisphere_pdf(cos_i);
}

bool mat_sample(const Bsdf *bsdf, Vec3 wo, float u1, float u2, BsdfSample *sample, Spec *weight)
{
    (void)wo;
    Vec3 local = smp_cosine_hemisphere(u1, u2);
    if (!(local.z > 0.0f)) {
        return false;
    }
    sample->wi = frame_to_world(&bsdf->frame, local);
    sample->pdf = smp_cosine_hemisphere_pdf(local.z);
    sample->is_delta = false;
    /* f cos / pdf = (albedo / pi) cos / (cos / pi) = albedo. */
    spec_copy(weight, &bsdf->albedo);
    return true;
}
