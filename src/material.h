/* material: BSDFs — evaluation, sampling and pdf — at a surface hit, for every lane at once.
 *
 * Contract: a Bsdf is set up per hit (mat_bsdf_init) from a scene Material and the render's
 * prepared curves, for one lane bundle; it holds the lane values it needs (e.g. the diffuse
 * albedo at each lane's wavelength) so NEE and the bounce share one evaluation. Directions are
 * world-space unit vectors pointing away from the surface. All surfaces are two-sided: the
 * shading normal is the geometric normal flipped toward wo. Values returned by eval and sample
 * include the |cos theta_i| factor. Reentrant; a Bsdf lives on the caller's stack.
 *
 * Only diffuse (Lambertian) is implemented; the render setup rejects other kinds before
 * rendering starts (dielectric, conductor and thin film arrive with their own issue).
 */
#ifndef SRC_MATERIAL_H
#define SRC_MATERIAL_H

#include "common.h"
#include "scene.h"
#include "spectrum.h"
#include "vecmath.h"

typedef struct Bsdf {
    MaterialKind kind;
    Frame frame;          /* frame.n: shading normal on wo's side */
    Spec albedo;          /* diffuse reflectance per lane */
} Bsdf;

/* True when the render can shade this material kind. */
bool mat_is_supported(MaterialKind kind);

/* Prepare the BSDF of `material` at a hit with geometric normal `ng`, seen from `wo`.
 * `curves` are the render's prepared spectra, per role, indexed like Scene.spectra. */
void mat_bsdf_init(Bsdf *bsdf, const Material *material, const CurveSet *curves,
                   const Wavelengths *wl, Vec3 ng, Vec3 wo);

/* True when the BSDF is a Dirac delta (no NEE possible). */
bool mat_is_delta(const Bsdf *bsdf);

/* f(wo, wi) |cos theta_i| per lane into `f`; returns the solid-angle pdf of mat_sample
 * choosing wi (0 when wi is on the other side). */
float mat_eval(const Bsdf *bsdf, Vec3 wo, Vec3 wi, Spec *f);

typedef struct BsdfSample {
    Vec3 wi;
    float pdf;            /* solid angle; meaningless for delta lobes */
    bool is_delta;
} BsdfSample;

/* Sample wi from (u1, u2); `weight` receives f |cos| / pdf per lane. False when no direction
 * is produced (the path ends). */
bool mat_sample(const Bsdf *bsdf, Vec3 wo, float u1, float u2, BsdfSample *sample, Spec *weight);

#endif
