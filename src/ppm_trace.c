/* ppm_trace: a photon-mapping pass's photon paths, shared by both index kinds (ppm_internal.h).
 * A photon leaves a light chosen by power with the pass's wavelength bundle and is followed with
 * Russian roulette; every non-specular hit (from the second vertex on when direct light is
 * sampled at the hit points) makes a record, which the pass's index kind keeps through the
 * PhotonSink: stored for the hit points' gather, or deposited straight into the hit points. At a
 * dispersive interface a photon splits by spectrum.h's policy (every lane up to 16 lanes, else
 * one chosen lane). Photon j of a pass is point j of the pass's own sequence, so the records,
 * in chunk order, are the same for any thread count.
 *
 * Caustics seen directly (ppm_caustics: connect). A pixel's value is the mean radiance over its
 * footprint. Where that footprint is a caustic's focus, a spot smaller than the pixel, a gather
 * around one jittered hit point a pass estimates it badly: most passes' hit points miss the
 * spot, a few land in it, and the error falls slowly whatever the radius. A photon that reached
 * a diffuse surface through specular surfaces only (a caustic record) is therefore also
 * connected to the camera, as light tracing does: one shadow ray to the pinhole, and, where it
 * is unblocked and inside the image, its flux toward the camera goes to the pixel its position
 * projects into. With the pinhole's image plane at distance 1 along the view, a pixel of area
 * A there sees a surface point x at distance d, view angle theta_c and surface angle theta_x
 * through dp = cos theta_x dA_x / (d^2 cos^3 theta_c), so a photon of flux Phi adds
 *     f Phi cos theta_x / (A d^2 cos^3 theta_c),   f = albedo / pi,
 * to its pixel's mean radiance: every photon of the spot counts toward its pixel, with the
 * pixel's box filter (the eye paths' uniform jitter) exactly. The hit points the camera sees
 * directly leave caustic records out of their gathers (a record's flag), so each caustic
 * photon counts once: by the connection where its surface is seen directly, by the gathers
 * where it is seen through specular surfaces (a hit point after a specular bounce gathers it). */

#include "ppm_internal.h"

#include <math.h>
#include <stdlib.h>

#include "light.h"
#include "rng.h"

static void trace_photon(const Ppm *ppm, PhotonSink *sink, const Wavelengths *wl, int lane,
                         PathState st, Spec *power, const Hit *known, bool specular_only,
                         Sampler *smp, PathCounters *counters);

static bool splat_reserve(SplatList *list)
{
    if (list->count < list->capacity) {
        return true;
    }
    int capacity = list->capacity ? 2 * list->capacity : 256;
    CameraSplat *grown = list->capacity < INT32_MAX / 2
                             ? realloc(list->splats, sizeof(CameraSplat) * (size_t)capacity)
                             : NULL;
    if (!grown) {
        list->failed = true;
        return false;
    }
    list->splats = grown;
    list->capacity = capacity;
    return true;
}

/* The caustic record at `hit` (photon arriving along `dir`, lane `lane` of the pass bundle or
 * -1, `power`, the diffuse BSDF there set up for the photon's side) connected to the camera:
 * a splat of its flux toward the camera into the pixel it projects into, where the camera sees
 * the photon's side of the surface, unblocked (the file's comment has the weight). */
static void connect_to_camera(const Ppm *ppm, SplatList *list, const Hit *hit, const Bsdf *bsdf,
                              int lane, const Spec *power, PathCounters *counters)
{
    const Camera *cam = &ppm->job->camera;
    Vec3 to_camera = v3_sub(cam->origin, hit->p);
    float d2 = v3_dot(to_camera, to_camera);
    if (!(d2 > 0.0f)) {
        return;
    }
    float d = sqrtf(d2);
    Vec3 w = v3_scale(to_camera, 1.0f / d);
    /* The Lambertian f is non-zero toward the photon's side only (as a gather's side test). */
    float cos_x = v3_dot(w, bsdf->ng);
    if (!(cos_x > 0.0f) || !(v3_dot(w, bsdf->frame.n) > 0.0f)) {
        return;
    }
    int x;
    int y;
    float cos_c;
    if (!cam_pixel_of(cam, v3_neg(w), &x, &y, &cos_c)) {
        return;
    }
    Vec3 origin = geom_spawn(hit, w);
    counters->rays++;
    if (geom_occluded(ppm->job->geom, origin, v3_sub(cam->origin, origin), 1.0f)) {
        return;
    }
    float g = cos_x / (cam_pixel_area(cam) * d2 * cos_c * cos_c * cos_c) * INV_PI_F;
    const Wavelengths *wl = &ppm->wl;
    float xyz[3] = {0.0f, 0.0f, 0.0f};
    int lanes = lane >= 0 ? 1 : wl->count;
    counters->lanes += (uint64_t)lanes;
    for (int i = 0; i < lanes; i++) {
        const float *weight = wl->weight[lane >= 0 ? lane : i];
        float flux = power->v[i] * bsdf->albedo.v[i] * g;
        for (int c = 0; c < 3; c++) {
            xyz[c] += flux * weight[c];
        }
    }
    if (!(isfinite(xyz[0]) && isfinite(xyz[1]) && isfinite(xyz[2])) || !splat_reserve(list)) {
        return;
    }
    list->splats[list->count++] = (CameraSplat){y * cam->width + x, {xyz[0], xyz[1], xyz[2]}};
}

/* A photon bundle at a dispersive interface: every lane (small bundles) or one lane by
 * contribution goes on alone. */
static void split_photon(const Ppm *ppm, PhotonSink *sink, const Hit *hit, const PathState *st,
                         const Spec *power, bool specular_only, Sampler *smp,
                         PathCounters *counters)
{
    const Wavelengths *wl = &ppm->wl;
    counters->splits++;
    WlSplit plan;
    if (!wl_split_plan(wl, power, smp, st->depth, &plan)) {
        return;
    }
    Wavelengths one;
    Spec p;
    for (int lane = plan.first; lane <= plan.last; lane++) {
        if (power->v[lane] == 0.0f) {
            continue;
        }
        /* The gather weighs photons with the pass bundle's weights: the pick's 1/p goes into
         * the power. */
        wl_single_lane(wl, lane, 1.0f, &one);
        spec_single_lane(&p, power, lane, plan.scale);
        trace_photon(ppm, sink, &one, lane, *st, &p, hit, specular_only, smp, counters);
    }
}

/* Follow a photon (power per lane in `power`, consumed), handing a record to the sink at every
 * non-specular hit. `lane` >= 0 marks a single-lane photon after a split; `specular_only`: no
 * diffuse bounce so far. */
static void trace_photon(const Ppm *ppm, PhotonSink *sink, const Wavelengths *wl, int lane,
                         PathState st, Spec *power, const Hit *known, bool specular_only,
                         Sampler *smp, PathCounters *counters)
{
    const RenderJob *job = ppm->job;
    Spec weight;
    for (;;) {
        Hit hit;
        Bsdf bsdf;
        PathEvent event = integ_follow(job, wl, &st, power, known, TRANSPORT_IMPORTANCE, smp,
                                       &hit, &bsdf, NULL, NULL, counters);
        known = NULL;
        if (event == PATH_END) {
            return;
        }
        if (event == PATH_SPLIT) {
            split_photon(ppm, sink, &hit, &st, power, specular_only, smp, counters);
            return;
        }
        /* With direct light sampled at the hit points, a photon counts from its second vertex
         * on (after a specular bounce too: caustics come only from photons). */
        if (st.depth > 0 || ppm->job->options->ppm_direct == PPM_DIRECT_PHOTONS) {
            bool caustic = ppm->connect_caustics && specular_only && st.depth > 0;
            bool kept = sink->store ? ppm_gather_store(sink->store, ppm->lanes, &hit, st.dir,
                                                       lane, power, caustic)
                                    : ppm_deposit_photon(ppm->deposit, sink->deposit, &hit,
                                                         st.dir, lane, power, caustic, counters);
            sink->failed = sink->failed || !kept;
            if (caustic) {
                connect_to_camera(ppm, sink->splats, &hit, &bsdf, lane, power, counters);
            }
        }
        specular_only = false;
        Vec3 wo = v3_neg(st.dir);
        float u1;
        float u2;
        sampler_vertex2(smp, st.depth, SLOT_BSDF_U, &u1, &u2);
        BsdfSample bs;
        if (!mat_sample(&bsdf, wo, u1, u2, TRANSPORT_IMPORTANCE, &bs, &weight) ||
            !integ_continue(&st, power, &hit, &bs, &weight, smp)) {
            return;
        }
    }
}

void ppm_trace_chunk(const Ppm *ppm, int chunk, PhotonSink *sink, PathCounters *counters)
{
    const RenderJob *job = ppm->job;
    const LightSet *lights = &job->lights;
    int64_t total = job->options->photons;
    uint64_t sequence = integ_sequence_seed(job, (uint64_t)ppm->pass, INTEG_STREAM_PHOTON);
    int64_t first = (int64_t)chunk * PPM_PHOTON_CHUNK;
    int64_t last = first + PPM_PHOTON_CHUNK < total ? first + PPM_PHOTON_CHUNK : total;
    /* The chunk's photons are consecutive points of one sequence: each takes its unscrambled
     * points from the last photon's (sampler.h). */
    SamplerPointCache points = {{0}, {0}};
    bool seeded = integ_draws_own_stream(job, false);   /* a photon's wavelengths are the pass's */
    /* The chunk's splats, worked on as a local copy (neighbouring chunks' lists share cache
     * lines) and written back. */
    SplatList splats = {0};
    if (ppm->splats) {
        splats = ppm->splats[chunk];
        splats.count = 0;
    }
    sink->splats = &splats;
    /* After a failed allocation the pass fails: the chunk's other photons would each retry it,
     * so they are not traced. */
    for (int64_t j = first; j < last && !sink->failed; j++) {
        /* Photon j of the pass is point j of the pass's own scrambled sequence. */
        Rng stream = seeded ? rng_seed(job->options->seed, (uint64_t)ppm->pass, (uint64_t)j,
                                       PPM_STREAM_PHOTON)
                            : RNG_UNSEEDED;
        Sampler smp = sampler_init(job->options->sampler, sequence, (uint64_t)j, stream,
                                   SAMPLE_DIM_PHOTON_END, NULL);
        sampler_use_cache(&smp, &points);
        float us =
            sampler_get_if(&smp, SAMPLE_DIM_PHOTON_LIGHT, light_set_choice_matters(lights));
        float u1;
        float u2;
        sampler_get2(&smp, SAMPLE_DIM_PHOTON_POINT, &u1, &u2);
        float u3;
        float u4;
        sampler_get2(&smp, SAMPLE_DIM_PHOTON_DIR, &u3, &u4);
        EmissionSample es;
        if (!light_sample_emission(lights, us, u1, u2, u3, u4, &es)) {
            continue;
        }
        Spec power;
        if (es.emitter >= 0) {
            light_emission(lights, es.emitter, &job->curves, &ppm->wl, &power);
        } else {
            light_background(lights, &job->curves, &ppm->wl, &power);
        }
        spec_scale(&power, es.power_scale);
        Vec3 origin = v3_madd(es.origin, es.normal, es.offset);
        trace_photon(ppm, sink, &ppm->wl, -1, integ_path_start(origin, es.dir), &power, NULL,
                     true, &smp, counters);
    }
    if (ppm->splats) {
        ppm->splats[chunk] = splats;
    }
    sink->splats = NULL;
}
