/* light: emitters — area lights (quads, spheres) and the uniform background — their emission,
 * light sampling for next-event estimation, and the pdfs MIS needs.
 *
 * Contract: a LightSet is built once per render from the Scene (light_set_init) and is
 * read-only afterwards (thread-safe). Emitter i is Scene.lights[i]; the background, when the
 * scene has one, is selection index `count`. Quad lights emit on the u x v side only, sphere
 * lights outward; both are Lambertian with radiance scale * emission(lambda).
 *
 * Two choices of an emitter. Photons (light_sample_emission) choose by power (luminance x area
 * x pi; background: luminance x 4 pi^2 R^2 for the scene's bounding radius R), so that every
 * photon carries the same luminous power. Next-event estimation (light_sample) chooses by what
 * each emitter can give the shading point p: its luminance times the share of p's hemisphere it
 * covers (light_reach_at), zero where p cannot see its emitting side, the background's the
 * whole hemisphere. By power, a sky that surrounds a large scene takes nearly every sample (its
 * R^2 dwarfs any lamp) while the lamps give most of the light. With up to LIGHT_LOCAL_MAX
 * entries the choice is made afresh at each point (O(entries) work); with more, by power. All
 * pdfs are per unit solid angle at the shading point and include the selection probability, so
 * light_pdf and light_background_pdf take p as well.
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
    Vec3 center;             /* sphere; quad: corner + u/2 + v/2 */
    float radius;
    float area;
    int spectrum;            /* index into the render's curves */
    float scale;
    double brightness;       /* luminance x scale, in double as scales may be enormous: the
                                weight light_reach_at's share is multiplied by */
    float offset;            /* spawn distance off the emitter's surface */
} Emitter;

/* Above this many entries (lights plus background) next-event estimation chooses by power. */
#define LIGHT_LOCAL_MAX 16

typedef struct LightSet {
    Emitter *emitters;       /* owned */
    int count;
    bool has_background;
    int background_spectrum;
    float background_scale;
    double background_brightness;  /* luminance x scale */
    DiscreteDist select;     /* by power, count (+1 with a background) entries; empty: nothing
                                emits */
    bool choose_locally;     /* next-event estimation chooses per point: 2..LIGHT_LOCAL_MAX
                                entries */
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

/* Sample a light seen from `p` with uniforms (u_select, u1, u2): the emitter chosen for p (see
 * the contract), then a point on it. False when the sample carries no light (back side of a
 * quad, point inside a sphere light, nothing to sample). */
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

/* Pdf that light_sample from `p` picks the background in a given direction (per unit solid
 * angle; the same for every direction). */
float light_background_pdf(const LightSet *set, Vec3 p);

/* The probability that light_sample from `p` chooses entry `entry` (an emitter's index, or
 * `count` for the background). */
float light_choice_pmf(const LightSet *set, int entry, Vec3 p);

/* What emitter `emitter` can give point p, as the share of p's hemisphere its emitting side
 * covers (for a quad: that of a disk of its area, facing p as the quad's centre does; 0 where p
 * is behind or in its plane; for a sphere: its cone's, 0 inside). In [0, 1]. */
float light_reach_at(const Emitter *e, Vec3 p);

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
