#include "material.h"

#include <math.h>

#include "optics.h"
#include "sampling.h"

/* The smooth kinds' per-lane Fresnel setup, out of line: the diffuse case, which every path
 * takes, then stays a small leaf-like function with far fewer instructions per call. */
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

/* The shading normal a BSDF uses: ns (already on ng's side) on wo's side, bent toward ng where
 * the mirror image of wo about it would fall below the geometric surface (Keller et al. 2017,
 * "The Iray light transport simulation and rendering system", section A.3): the mirror
 * direction is lifted to MAT_MIN_COS above the surface and the normal is the half vector of
 * wo and it. Flat surfaces (ns == ng) are returned unchanged. */
#define MAT_MIN_COS 0.01f

static Vec3 adapt_normal(Vec3 ns, Vec3 ng, Vec3 wo)
{
    if (ns.x == ng.x && ns.y == ng.y && ns.z == ng.z) {
        return ns;
    }
    float cos_o = v3_dot(wo, ns);
    Vec3 r = v3_sub(v3_scale(ns, 2.0f * cos_o), wo);
    float cos_r = v3_dot(r, ng);
    if (cos_o > 0.0f && cos_r >= MAT_MIN_COS) {
        return ns;
    }
    Vec3 lifted = v3_madd(r, ng, MAT_MIN_COS - cos_r);
    float len = v3_length(lifted);
    if (!(len > 0.0f)) {
        return ng;
    }
    Vec3 h = v3_add(wo, v3_scale(lifted, 1.0f / len));
    len = v3_length(h);
    return len > 0.0f && isfinite(len) ? v3_scale(h, 1.0f / len) : ng;
}

void mat_bsdf_init(Bsdf *bsdf, const Material *material, const CurveSet *curves,
                   const Wavelengths *wl, Vec3 ng, Vec3 ns, Vec3 wo)
{
    bsdf->kind = material->kind;
    float side = v3_dot(ng, wo);
    bsdf->ng = side >= 0.0f ? ng : v3_neg(ng);
    Vec3 n = adapt_normal(side >= 0.0f ? ns : v3_neg(ns), bsdf->ng, wo);
    bsdf->frame = frame_from_normal(n);
    bsdf->cos_o = minf(fabsf(v3_dot(n, wo)), 1.0f);
    bsdf->dispersive = false;
    if (material->kind == MAT_DIFFUSE) {
        spec_from_curve(&bsdf->albedo, wl,
                        &curves->by_role[ROLE_REFLECTANCE][material->reflectance.spectrum], 1.0f);
        return;
    }
    /* A dielectric's wo outside (on the normal's side) means the path is about to enter. */
    init_smooth(bsdf, material, curves, wl, side >= 0.0f);
}

/* True when the BSDF's shading normal is its geometric normal (flat surfaces, or a smooth
 * mesh where they agree): the side tests below are then implied and skipped. */
static inline bool is_flat(const Bsdf *bsdf)
{
    return bsdf->frame.n.x == bsdf->ng.x && bsdf->frame.n.y == bsdf->ng.y &&
           bsdf->frame.n.z == bsdf->ng.z;
}

/* wi leaves on wo's side of the real surface (or, refracted, on the other). */
static inline bool on_side(const Bsdf *bsdf, Vec3 wi, bool refracted)
{
    float c = v3_dot(wi, bsdf->ng);
    return is_flat(bsdf) || (refracted ? c < 0.0f : c > 0.0f);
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
    /* wi must leave on wo's side of the real surface too: no light through it. */
    if (bsdf->kind != MAT_DIFFUSE || cos_i <= 0.0f || !on_side(bsdf, wi, false)) {
        /* Delta lobes have no density toward a given direction. */
        spec_fill(f, bsdf->albedo.count, 0.0f);
        return 0.0f;
    }
    /* Lambertian: f = albedo / pi. */
    spec_scaled(f, &bsdf->albedo, cos_i * INV_PI_F);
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
        return on_side(bsdf, sample->wi, false);
    }
    float p_reflect = spec_average(&bsdf->albedo);
    weight->count = lanes;
    if (u1 < p_reflect) {
        sample->wi = mirror(bsdf, wo);
        for (int i = 0; i < lanes; i++) {
            weight->v[i] = bsdf->albedo.v[i] / p_reflect;
        }
        return on_side(bsdf, sample->wi, false);
    }
    sample->refracted = true;
    /* All lanes share one index here (the bundle is not dispersive), hence one direction. */
    float eta = bsdf->eta.v[0];
    if (!refract(wo, bsdf->frame.n, bsdf->cos_o, eta, &sample->wi)) {
        return false;   /* total internal reflection: then P = 1, refraction is never drawn */
    }
    if (!on_side(bsdf, sample->wi, true)) {
        return false;   /* a bent shading normal refracted it back to wo's side */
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
    if (!on_side(bsdf, sample->wi, false)) {
        return false;   /* below the real surface (only with a shading normal) */
    }
    sample->pdf = smp_cosine_hemisphere_pdf(local.z);
    sample->is_delta = false;
    sample->refracted = false;
    sample->eta_scale = 1.0f;
    /* f cos / pdf = (albedo / pi) cos / (cos / pi) = albedo. */
    spec_copy(weight, &bsdf->albedo);
    if (mode == TRANSPORT_IMPORTANCE && !is_flat(bsdf)) {
        /* The adjoint of a shading normal (Veach 1997, sec. 5.3): photons are weighted by
         * |wo.ns| |wi.ng| / (|wo.ng| |wi.ns|), so that they deposit what radiance sees. */
        float cos_og = v3_dot(wo, bsdf->ng);
        if (!(cos_og > 0.0f)) {
            return false;
        }
        spec_scale(weight, bsdf->cos_o * v3_dot(sample->wi, bsdf->ng) / (cos_og * local.z));
    }
    return true;
}
