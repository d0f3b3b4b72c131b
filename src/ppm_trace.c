/* ppm_trace: a photon-mapping pass's photon paths, shared by both index kinds (ppm_internal.h).
 * A photon leaves a light chosen by power with the pass's wavelength bundle and is followed with
 * Russian roulette; every non-specular hit (from the second vertex on when direct light is
 * sampled at the hit points) makes a record, which the pass's index kind keeps through the
 * PhotonSink: stored for the hit points' gather, or deposited straight into the hit points. At a
 * dispersive interface a photon splits by spectrum.h's policy (every lane up to 16 lanes, else
 * one chosen lane). Photon j of a pass is point j of the pass's own sequence, so the records,
 * in chunk order, are the same for any thread count. */

#include "ppm_internal.h"

#include "light.h"
#include "rng.h"

static void trace_photon(const Ppm *ppm, PhotonSink *sink, const Wavelengths *wl, int lane,
                         PathState st, Spec *power, const Hit *known, Sampler *smp,
                         PathCounters *counters);

/* A photon bundle at a dispersive interface: every lane (small bundles) or one lane by
 * contribution goes on alone. */
static void split_photon(const Ppm *ppm, PhotonSink *sink, const Hit *hit, const PathState *st,
                         const Spec *power, Sampler *smp, PathCounters *counters)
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
        trace_photon(ppm, sink, &one, lane, *st, &p, hit, smp, counters);
    }
}

/* Follow a photon (power per lane in `power`, consumed), handing a record to the sink at every
 * non-specular hit. `lane` >= 0 marks a single-lane photon after a split. */
static void trace_photon(const Ppm *ppm, PhotonSink *sink, const Wavelengths *wl, int lane,
                         PathState st, Spec *power, const Hit *known, Sampler *smp,
                         PathCounters *counters)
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
            split_photon(ppm, sink, &hit, &st, power, smp, counters);
            return;
        }
        /* With direct light sampled at the hit points, a photon counts from its second vertex
         * on (after a specular bounce too: caustics come only from photons). */
        if (st.depth > 0 || ppm->job->options->ppm_direct == PPM_DIRECT_PHOTONS) {
            bool kept = sink->store
                            ? ppm_gather_store(sink->store, ppm->lanes, &hit, st.dir, lane, power)
                            : ppm_deposit_photon(ppm->deposit, sink->deposit, &hit, st.dir, lane,
                                                 power, counters);
            sink->failed = sink->failed || !kept;
        }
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
                     &smp, counters);
    }
}
