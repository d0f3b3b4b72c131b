/* light: emitters — area lights (quads, spheres) and the uniform background — their emission,
 * light sampling for next-event estimation, and the pdfs MIS needs.
 *
 * Contract: a LightSet is built once per render from the Scene (light_set_init) and is
 * read-only afterwards (thread-safe). Emitter i is Scene.lights[i]; the background, when the
 * scene has one, is selection index `count`. Lights are chosen with probability proportional to
 * their power (luminance x area x pi; background: luminance x 4 pi^2 R^2 for the scene's
 * bounding radius R). Quad lights emit on the u x v side only, sphere lights outward; both are
 * Lambertian with radiance scale * emission(lambda). All pdfs are per unit solid angle at the
 * shading point and include the selection probability.
 */
#ifndef SRC_LIGHT_H
#define SRC_LIGHT_H

#include "common.h"
#include "sampling.h"
#include "spectrum.h"
#include "vecmath.h"

struct Color;
struct Diag;
struct Scene;

typedef struct Emitter {
    bool is_sphere;
    Vec3 corner, u, v;       /* quad */
    Vec3 normal;             /* quad: unit u x v */
    Vec3 center;             /* sphere */
    float radius;
    float area;
    int spectrum;            /* index into the render's curves */
    float scale;
    float offset;            /* spawn distance off the emitter's surface */
} Emitter;

typedef struct LightSet {
    Emitter *emitters;       /* owned */
    int count;
    bool has_background;
    int background_spectrum;
    float background_scale;
    DiscreteDist select;     /* count (+1 with a background) entries; empty: nothing emits */
    Vec3 scene_center;       /* bounding sphere of the scene, for photons from the background */
    float scene_radius;
} LightSet;

/* Build from the scene; `curves` are the render's prepared spectra evaluated per wavelength
 * (ROLE_VALUE), used for the lights' luminance over [lo, hi] with `color`. */
bool light_set_init(LightSet *set, const struct Scene *scene, const Curve *curves,
                    const struct Color *color, float lo, float hi, struct Diag *diag);
void light_set_free(LightSet *set);

/* True when some light can be sampled. */
static inline bool light_set_has_lights(const LightSet *set)
{
    return set->select.count > 0;
}

/* True when the selection number (u_select below) can change which light is chosen: more
 * than one entry. With one, any number picks it with probability 1. */
static inline bool light_set_choice_matters(const LightSet *set)
{
    return set->select.count > 1;
}

typedef struct LightSample {
    int emitter;             /* index, or -1 for the background */
    Vec3 wi;                 /* unit direction from the shading point toward the light */
    Vec3 target;             /* shadow-ray end point (just off the light), unused for background */
    bool infinite;           /* background: the shadow ray runs to infinity */
    float pdf;               /* solid angle, includes selection */
} LightSample;

/* Sample a light seen from `p` with uniforms (u_select, u1, u2). False when the sample carries
 * no light (back side of a quad, point inside a sphere light, nothing to sample). */
bool light_sample(const LightSet *set, Vec3 p, float u_select, float u1, float u2,
                  LightSample *sample);

/* A photon leaving a light (photon mapping): where it starts, where it goes, and the factor
 * that makes its power: per lane, power = emission(lambda) * power_scale, with emission the
 * light's radiance (light_emission / light_background). */
typedef struct EmissionSample {
    int emitter;             /* index, or -1 for the background */
    Vec3 origin;             /* on the light (or outside the scene, for the background) */
    Vec3 normal;             /* the light's surface normal at origin (dir for the background) */
    Vec3 dir;                /* unit direction of travel */
    float offset;            /* spawn distance off the light's surface */
    float power_scale;       /* area lights: pi A / p_select; background: 4 pi^2 R^2 / p_select */
} EmissionSample;

/* Sample a photon: light by power (u_select), point (u1, u2), cosine-weighted direction about
 * the light's normal (u3, u4) — Lambertian emitters — or, for the background, a uniform
 * direction and a point on the disk of the scene's bounding sphere facing it. With selection by
 * power the luminance carried by every photon is the same: the lights' total luminous power
 * (light_set_power). False when nothing emits. */
bool light_sample_emission(const LightSet *set, float u_select, float u1, float u2, float u3,
                           float u4, EmissionSample *sample);

/* The total power of all emitters, luminance-weighted (the weights of light selection). */
double light_set_power(const LightSet *set);

/* Pdf that light_sample from `p` picks emitter `emitter` at surface point `q` (on the front),
 * per unit solid angle. */
float light_pdf(const LightSet *set, int emitter, Vec3 p, Vec3 q);

/* Pdf that light_sample picks the background in direction wi (per unit solid angle). */
float light_background_pdf(const LightSet *set);

/* Radiance of emitter `emitter` per lane (the caller checks the front side). */
void light_emission(const LightSet *set, int emitter, const CurveSet *curves,
                    const Wavelengths *wl, Spec *radiance);

/* Radiance of the background per lane (black without one). */
void light_background(const LightSet *set, const CurveSet *curves, const Wavelengths *wl,
                      Spec *radiance);

/* True when a ray travelling along `dir` that hits an emitter with geometric normal `ng` (as
 * geom_intersect reports it: u x v for quads, outward for spheres) sees the emitting side. */
static inline bool light_is_front(Vec3 dir, Vec3 ng)
{
    return v3_dot(dir, ng) < 0.0f;
}

#endif
