/* material: BSDFs — evaluation, sampling and pdf — at a surface hit, for every lane at once.
 *
 * Contract: a Bsdf is set up per hit (mat_bsdf_init) from a scene Material and the render's
 * prepared curves, for one lane bundle and one outgoing direction wo; it holds the lane values
 * it needs (the diffuse albedo, or the Fresnel reflectance and index of every lane) so NEE and
 * the bounce share one evaluation. Directions are world-space unit vectors pointing away from
 * the surface. Values returned by eval and sample include the |cos theta_i| factor. Reentrant;
 * a Bsdf lives on the caller's stack.
 *
 * Materials (scene format v1):
 *   diffuse     Lambertian, two-sided: the shading normal is the geometric normal flipped
 *               toward wo.
 *   dielectric  smooth interface with vacuum/air outside (the side the geometric normal points
 *               to); exact unpolarised Fresnel per lane, total internal reflection; reflection
 *               or refraction is chosen with probability P = the lanes' mean Fresnel
 *               reflectance, and lane i is weighted F_i / P or (1 - F_i) / (1 - P). When the
 *               lanes' indices differ (`dispersive`) their refracted directions differ, so the
 *               integrator must split the bundle first (spectrum.h's split policy) and sample
 *               each single-lane part. Radiance crossing into a medium of index n is scaled by
 *               1/n^2 (TRANSPORT_RADIANCE; photons carry power and are not scaled).
 *   conductor   smooth mirror with the exact conductor Fresnel of eta + i k per lane.
 *   thin_film   smooth mirror: a dielectric film of `thickness` on a substrate eta + i k,
 *               reflectance by the Airy summation of the film's multiple reflections, s and p
 *               averaged (optics.h); opaque — what is not reflected enters the semi-infinite
 *               substrate and is absorbed. Evaluated per lane at its wavelength (channel
 *               lanes: at their representative wavelength).
 * Conductor and thin film are two-sided like diffuse; all three smooth kinds are delta BSDFs.
 *
 * Shading normals (smooth meshes): every lobe is oriented by the shading normal, bent toward
 * the geometric normal where wo's mirror image would fall below the surface (Keller et al.
 * 2017); the geometric normal decides sides. A direction that leaves on the wrong side of the
 * real surface (a diffuse sample below it, a reflection below it, a refraction back above it)
 * carries nothing, so no light passes through a surface; photons from a diffuse bounce carry
 * Veach's adjoint factor |wo.ns| |wi.ng| / (|wo.ng| |wi.ns|). With ns = ng all of this is the
 * flat BSDF exactly.
 */
#ifndef SRC_MATERIAL_H
#define SRC_MATERIAL_H

#include "common.h"
#include "scene.h"
#include "spectrum.h"
#include "vecmath.h"

/* What the path carries: radiance from the camera side (path tracing, PPM eye paths) or
 * power from the lights (photons). Only refraction treats them differently. */
typedef enum TransportMode { TRANSPORT_RADIANCE, TRANSPORT_IMPORTANCE, TRANSPORT_MODE_COUNT }
    TransportMode;

typedef struct Bsdf {
    MaterialKind kind;
    Frame frame;          /* frame.n: shading normal on wo's side */
    Vec3 ng;              /* geometric normal on wo's side: what decides sides */
    float cos_o;          /* |wo . n| */
    Spec albedo;          /* diffuse: reflectance; smooth kinds: Fresnel reflectance per lane */
    Spec eta;             /* dielectric: relative index eta_t / eta_i per lane (wo's side is i);
                             conductor, thin film: the (substrate) index eta */
    Spec aux;             /* conductor, thin film: k (kept here so setup needs no large locals) */
    bool dispersive;      /* dielectric: the lanes' indices differ: split before sampling */
} Bsdf;

/* Prepare the BSDF of `material` at a hit with geometric normal `ng` and shading normal `ns`
 * (ns . ng >= 0; ns = ng on flat surfaces), seen from `wo`. `curves` are the render's
 * prepared spectra, per role, indexed like Scene.spectra. */
void mat_bsdf_init(Bsdf *bsdf, const Material *material, const CurveSet *curves,
                   const Wavelengths *wl, Vec3 ng, Vec3 ns, Vec3 wo);

/* True when the BSDF is a Dirac delta (no NEE possible). */
bool mat_is_delta(const Bsdf *bsdf);

/* f(wo, wi) |cos theta_i| per lane into `f`; returns the solid-angle pdf of mat_sample
 * choosing wi (0 when wi is on the other side, and always for delta BSDFs). */
float mat_eval(const Bsdf *bsdf, Vec3 wo, Vec3 wi, Spec *f);

typedef struct BsdfSample {
    Vec3 wi;
    float pdf;            /* solid angle; meaningless for delta lobes */
    bool is_delta;
    bool refracted;       /* dielectric: the sample crossed the interface */
    float eta_scale;      /* radiance refraction: eta^2 of the crossing, 1 otherwise; the
                             throughput times the product of these is the path's physical
                             attenuation (what Russian roulette should look at) */
} BsdfSample;

/* Sample wi from (u1, u2); `weight` receives f |cos| / pdf per lane. False when no direction
 * is produced (the path ends). Precondition: !bsdf->dispersive (split first). */
bool mat_sample(const Bsdf *bsdf, Vec3 wo, float u1, float u2, TransportMode mode,
                BsdfSample *sample, Spec *weight);

#endif
