#include "options.h"

#include <float.h>
#include <limits.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>

#include "diag.h"
#include "numparse.h"

const char *const integrator_names[INTEGRATOR_KIND_COUNT] = {
    [INTEGRATOR_PT] = "pt",
    [INTEGRATOR_PPM] = "ppm",
};

const char *const radius_schedule_names[RADIUS_SCHEDULE_COUNT] = {
    [RADIUS_PROGRESSIVE] = "progressive",
    [RADIUS_GLOBAL] = "global",
};

const char *const ppm_direct_names[PPM_DIRECT_COUNT] = {
    [PPM_DIRECT_SAMPLE] = "sample",
    [PPM_DIRECT_PHOTONS] = "photons",
};

const char *const ppm_caustics_names[PPM_CAUSTICS_COUNT] = {
    [PPM_CAUSTICS_CONNECT] = "connect",
    [PPM_CAUSTICS_GATHER] = "gather",
};

const char *const ppm_index_names[PPM_INDEX_COUNT] = {
    [PPM_INDEX_AUTO] = "auto",
    [PPM_INDEX_HIT_POINTS] = "hit-points",
    [PPM_INDEX_PHOTONS] = "photons",
};

const char *const tonemap_names[TONEMAP_COUNT] = {
    [TONEMAP_CLAMP] = "clamp",
    [TONEMAP_REINHARD] = "reinhard",
};

const char *const option_command_names[OPTION_COMMAND_COUNT] = {
    [OPTION_COMMAND_RENDER] = "render",
    [OPTION_COMMAND_COMPARE] = "compare",
    [OPTION_COMMAND_MERGE] = "merge",
};

const char *const option_section_names[OPTION_SECTION_COUNT] = {
    [OPTION_SECTION_OUTPUT] = "render: output",
    [OPTION_SECTION_CHECKPOINTS] = "render: checkpoints (resume a killed render bit for bit)",
    [OPTION_SECTION_SAMPLING] = "render: sampling (each overrides the scene's render: block)",
    [OPTION_SECTION_PHOTONS] = "render: photon mapping (--integrator ppm)",
    [OPTION_SECTION_ERROR] = "render: error while rendering",
    [OPTION_SECTION_OTHER] = "render: other",
    [OPTION_SECTION_COMPARE] = "compare: options",
    [OPTION_SECTION_MERGE] = "merge: options",
};

OptionCommand options_section_command(OptionSection section)
{
    switch (section) {
    case OPTION_SECTION_OUTPUT:
    case OPTION_SECTION_CHECKPOINTS:
    case OPTION_SECTION_SAMPLING:
    case OPTION_SECTION_PHOTONS:
    case OPTION_SECTION_ERROR:
    case OPTION_SECTION_OTHER:
        return OPTION_COMMAND_RENDER;
    case OPTION_SECTION_COMPARE:
        return OPTION_COMMAND_COMPARE;
    case OPTION_SECTION_MERGE:
        return OPTION_COMMAND_MERGE;
    case OPTION_SECTION_COUNT:
        break;
    }
    ASSERT(!"bad option section");
    return OPTION_COMMAND_RENDER;
}

const char *const ppm_lookup_names[PPM_LOOKUP_COUNT] = {
    [PPM_LOOKUP_GRID] = "grid",
    [PPM_LOOKUP_FLANN] = "flann",
};

#define OFFSET(field) offsetof(RenderOptions, field)
#define COMMAND(field) offsetof(CommandOptions, field)
#define SAMPLING OPTION_SECTION_SAMPLING
#define PHOTONS OPTION_SECTION_PHOTONS

/* Limits of the integer fields: counts beyond these are mistakes, not renders. */
#define OPTIONS_MAX_COUNT 1073741824.0     /* 2^30 samples or passes */
#define OPTIONS_MAX_DEPTH 1048576.0        /* 2^20 interactions */
#define OPTIONS_MAX_PHOTONS 268435456.0    /* 2^28: each pass keeps its photons in memory */

/* One row per option, in OptionId order. Members left out are zero: no limits, no names, no
 * default (the value stays 0, "none"), not a double. */
static const OptionField FIELDS[OPTION_ROW_COUNT] = {
    {
        .id = OPT_INTEGRATOR,
        .scene_path = "render.integrator",
        .flag = "--integrator",
        .metavar = "pt|ppm",
        .type = OPTION_CHOICE,
        .offset = OFFSET(integrator),
        .what = "integrator",
        .names = integrator_names,
        .name_count = INTEGRATOR_KIND_COUNT,
        .default_text = "pt",
        .section = SAMPLING,
        .help = "path tracing (default) or progressive photon mapping",
    },
    {
        .id = OPT_WAVELENGTHS,
        .scene_path = "render.wavelengths",
        .flag = "--wavelengths",
        .metavar = "MODE",
        .type = OPTION_WAVELENGTHS,
        .offset = OFFSET(wavelengths),
        .what = "wavelength mode",
        .default_text = "tristimulus:1",
        .section = SAMPLING,
        .help = "how each path's wavelengths are chosen:\n"
                "  tristimulus:K      the paper's method: K wavelengths per\n"
                "                     X, Y, Z drawn from the colour-matching\n"
                "                     functions (the default, tristimulus:1)\n"
                "  tristimulus-mis:K  the same wavelengths, each counted toward\n"
                "                     X, Y and Z (balance heuristic): better\n"
                "                     under spiky lights such as F12\n"
                "  hero:N             N wavelengths stratified over the sum of\n"
                "                     the three functions: best for smooth\n"
                "                     spectra and high sample counts\n"
                "  spectral:N         N stratified wavelengths over the range\n"
                "                     (spectral:400 = the paper's 'Spectral')\n"
                "  rgb, xyz           three channels, spectra converted before\n"
                "                     rendering: fast, but biased (the paper's\n"
                "                     'RGB' and 'XYZ')\n"
                "  auto               a pilot (about 6% of the counted cost, up to\n"
                "                     10% for short pt renders below 160x120)\n"
                "                     measures variance x counted cost of\n"
                "                     tristimulus:1/5, tristimulus-mis:1/5, hero:3/15,\n"
                "                     spectral:16 and renders with the best; ppm in a\n"
                "                     scene with dispersive glass ranks the 15- and\n"
                "                     16-lane ones only (--explain-wavelengths)",
    },
    {
        .id = OPT_WAVELENGTH_SEQUENCE,
        .scene_path = "render.wavelength_sequence",
        .flag = "--wavelength-sequence",
        .metavar = "S",
        .type = OPTION_CHOICE,
        .offset = OFFSET(sequence),
        .what = "wavelength sequence",
        .names = wl_sequence_names,
        .name_count = WL_SEQ_COUNT,
        .default_text = "sampler",
        .section = SAMPLING,
        .help = "where the wavelength numbers come from: sampler (default),\n"
                "dimensions of the path sampler's sequence; qmc: a randomised\n"
                "golden-ratio sequence per pixel over its samples; random:\n"
                "independent numbers, as in the paper",
    },
    {
        .id = OPT_RANGE,
        .scene_path = "render.range",
        .flag = "--range",
        .metavar = "A:B",
        .type = OPTION_RANGE,
        .offset = OFFSET(range_lo),
        .max = FLT_MAX,
        .min_open = true,
        .what = "wavelength range",
        .default_text = "380:780",
        .section = SAMPLING,
        .help = "wavelength range in nm, 0 < A < B (default 380:780)",
    },
    {
        .id = OPT_SPP,
        .scene_path = "render.spp",
        .flag = "--spp",
        .metavar = "N",
        .type = OPTION_INT,
        .offset = OFFSET(spp),
        .max = OPTIONS_MAX_COUNT,
        .what = "sample count",
        .default_text = "64",
        .section = SAMPLING,
        .help = "samples per pixel, pt (default 64; 0 = no limit, needs a time\n"
                "limit; with only a time limit there is no sample limit)",
    },
    {
        .id = OPT_FIRST_SAMPLE,
        .scene_path = "render.first_sample",
        .flag = "--first-sample",
        .metavar = "A",
        .type = OPTION_INT,
        .offset = OFFSET(first_sample),
        .max = OPTIONS_MAX_COUNT,
        .what = "first sample",
        .default_text = "0",
        .section = SAMPLING,
        .help = "pt: render samples [A, A + spp) of every pixel's sequence\n"
                "(default 0); ranges that tile [0, N) merge into the N-sample\n"
                "render (tristim merge), so one render can be spread over jobs",
    },
    {
        .id = OPT_TIME,
        .scene_path = "render.time",
        .flag = "--time",
        .metavar = "SEC",
        .type = OPTION_NUMBER,
        .offset = OFFSET(time_s),
        .is_double = true,
        .max = FLT_MAX,
        .min_open = true,
        .what = "time limit",
        .section = SAMPLING,
        .help = "stop after about SEC seconds (whichever limit comes first)",
    },
    {
        .id = OPT_MAX_DEPTH,
        .scene_path = "render.max_depth",
        .flag = "--max-depth",
        .metavar = "N",
        .type = OPTION_INT,
        .offset = OFFSET(max_depth),
        .min = 1,
        .max = OPTIONS_MAX_DEPTH,
        .what = "path depth",
        .default_text = "16",
        .section = SAMPLING,
        .help = "surface interactions per path (default 16)",
    },
    {
        .id = OPT_SEED,
        .scene_path = "render.seed",
        .flag = "--seed",
        .metavar = "S",
        .type = OPTION_SEED,
        .offset = OFFSET(seed),
        .what = "seed",
        .default_text = "1",
        .section = SAMPLING,
        .help = "random seed in [0, 2^64 - 1] (default 1); the same seed gives a\n"
                "bit-identical image for any thread count",
    },
    {
        .id = OPT_SAMPLER,
        .scene_path = "render.sampler",
        .flag = "--sampler",
        .metavar = "sobol|random",
        .type = OPTION_CHOICE,
        .offset = OFFSET(sampler),
        .what = "sampler",
        .names = sampler_names,
        .name_count = SAMPLER_KIND_COUNT,
        .default_text = "sobol",
        .section = SAMPLING,
        .help = "the numbers every path dimension uses: sobol (default), Owen-\n"
                "scrambled Sobol' points over pixel, wavelengths, light and BSDF\n"
                "samples and roulette; random: independent numbers",
    },
    {
        .id = OPT_RESOLUTION,
        .scene_path = "camera.resolution",
        .flag = "--resolution",
        .metavar = "WxH",
        .type = OPTION_RESOLUTION,
        .offset = OFFSET(width),
        .min = 1,
        .max = OPTIONS_MAX_SIDE,
        .what = "resolution",
        .section = SAMPLING,
        .help = "override the camera resolution",
    },
    {
        .id = OPT_PASSES,
        .scene_path = "render.passes",
        .flag = "--passes",
        .metavar = "N",
        .type = OPTION_INT,
        .offset = OFFSET(passes),
        .max = OPTIONS_MAX_COUNT,
        .what = "pass count",
        .default_text = "100",
        .section = PHOTONS,
        .help = "photon passes (default 100; 0 = no limit, needs a time limit;\n"
                "with only a time limit there is no pass limit)",
    },
    {
        .id = OPT_FIRST_PASS,
        .scene_path = "render.first_pass",
        .flag = "--first-pass",
        .metavar = "A",
        .type = OPTION_INT,
        .offset = OFFSET(first_pass),
        .max = OPTIONS_MAX_COUNT,
        .what = "first pass",
        .default_text = "0",
        .section = PHOTONS,
        .help = "render passes [A, A + passes) (default 0); needs the global\n"
                "radius schedule: a progressive radius depends on every earlier\n"
                "pass, so such a render cannot be split",
    },
    {
        .id = OPT_PHOTONS,
        .scene_path = "render.photons",
        .flag = "--photons",
        .metavar = "N",
        .type = OPTION_INT64,
        .offset = OFFSET(photons),
        .min = 1,
        .max = OPTIONS_MAX_PHOTONS,
        .what = "photon count",
        .default_text = "200000",
        .section = PHOTONS,
        .help = "photons per pass, at most 2^28 (default 200000)",
    },
    {
        .id = OPT_ALPHA,
        .scene_path = "render.alpha",
        .flag = "--alpha",
        .metavar = "A",
        .type = OPTION_NUMBER,
        .offset = OFFSET(alpha),
        .max = 1.0,
        .min_open = true,
        .max_open = true,
        .what = "alpha",
        .default_text = "0.7",
        .section = PHOTONS,
        .help = "radius reduction in (0, 1) (default 0.7)",
    },
    {
        .id = OPT_RADIUS,
        .scene_path = "render.radius",
        .flag = "--radius",
        .metavar = "R",
        .type = OPTION_NUMBER,
        .offset = OFFSET(radius),
        .max = FLT_MAX,
        .min_open = true,
        .what = "radius",
        .section = PHOTONS,
        .help = "initial gather radius in scene units (default: 3 pixel\n"
                "footprints at the scene's centre)",
    },
    {
        .id = OPT_RADIUS_ADAPT,
        .scene_path = "render.radius_adapt",
        .flag = "--radius-adapt",
        .metavar = "F",
        .type = OPTION_NUMBER,
        .offset = OFFSET(radius_adapt),
        .max = 1000.0,
        .what = "radius adaptation",
        .default_text = "2",
        .section = PHOTONS,
        .help = "without --radius: where photons crowd, a pixel's first gather\n"
                "holds at most F times the median pixel's photons (its radius\n"
                "starts smaller; progressive schedule; default 2; 0: off)",
    },
    {
        .id = OPT_RADIUS_SCHEDULE,
        .scene_path = "render.radius_schedule",
        .flag = "--radius-schedule",
        .metavar = "S",
        .type = OPTION_CHOICE,
        .offset = OFFSET(radius_schedule),
        .what = "radius schedule",
        .names = radius_schedule_names,
        .name_count = RADIUS_SCHEDULE_COUNT,
        .default_text = "progressive",
        .section = PHOTONS,
        .help = "progressive (per pixel, Hachisuka 2008; default) or global\n"
                "(one radius per pass, Knaus and Zwicker 2011)",
    },
    {
        .id = OPT_PPM_DIRECT,
        .scene_path = "render.ppm_direct",
        .flag = "--ppm-direct",
        .metavar = "sample|photons",
        .type = OPTION_CHOICE,
        .offset = OFFSET(ppm_direct),
        .what = "direct-light method",
        .names = ppm_direct_names,
        .name_count = PPM_DIRECT_COUNT,
        .default_text = "sample",
        .section = PHOTONS,
        .help = "direct light at the hit points: sample (default), a light\n"
                "sample and a BSDF sample with MIS as pt takes it, photons\n"
                "counting from their second vertex on (as SPPM); photons:\n"
                "gathered from every photon, as in the paper",
    },
    {
        .id = OPT_PPM_CAUSTICS,
        .scene_path = "render.ppm_caustics",
        .flag = "--ppm-caustics",
        .metavar = "connect|gather",
        .type = OPTION_CHOICE,
        .offset = OFFSET(ppm_caustics),
        .what = "caustic estimate",
        .names = ppm_caustics_names,
        .name_count = PPM_CAUSTICS_COUNT,
        .default_text = "connect",
        .section = PHOTONS,
        .help = "caustics on surfaces seen directly: connect (default), each\n"
                "photon that reached a diffuse surface through specular ones\n"
                "goes to the pixel it projects into (one shadow ray), averaged\n"
                "over the whole pixel; gather: by the hit points' gathers, as\n"
                "in the paper",
    },
    {
        .id = OPT_PPM_INDEX,
        .scene_path = "render.ppm_index",
        .flag = "--ppm-index",
        .metavar = "auto|hit-points|photons",
        .type = OPTION_CHOICE,
        .offset = OFFSET(ppm_index),
        .what = "photon-mapping index",
        .names = ppm_index_names,
        .name_count = PPM_INDEX_COUNT,
        .default_text = "auto",
        .section = PHOTONS,
        .help = "which set a pass indexes: photons (records, looked up by\n"
                "each hit point, in batches of 256 MB or half a photon a\n"
                "pixel; faster with many pixels), hit-points (photons look up\n"
                "the hit points as they are traced: no records, the least\n"
                "memory), or auto (default): hit-points from 64 photons a\n"
                "pixel on. The images agree up to rounding",
    },
    {
        .id = OPT_PPM_LOOKUP,
        .scene_path = "render.ppm_lookup",
        .flag = "--ppm-lookup",
        .metavar = "grid|flann",
        .type = OPTION_CHOICE,
        .offset = OFFSET(ppm_lookup),
        .what = "photon-mapping lookup",
        .names = ppm_lookup_names,
        .name_count = PPM_LOOKUP_COUNT,
        .default_text = "grid",
        .section = PHOTONS,
        .help = "how either index is searched: grid (default, the faster: hash\n"
                "grids) or flann (FLANN's exact kd-trees, built in parallel).\n"
                "The same answers in the same order: the images are\n"
                "bit-identical",
    },
    {
        .id = OPT_AUTO_LANE_COST,
        .scene_path = "render.auto_lane_cost",
        .flag = "--auto-lane-cost",
        .metavar = "NS",
        .type = OPTION_NUMBER,
        .offset = OFFSET(auto_lane_cost),
        .is_double = true,
        .max = 1e9,
        .what = "lane cost",
        .default_text = "0",
        .section = SAMPLING,
        .help = "wavelengths auto: cost of shading one lane in ns, against 123 ns +\n"
                "8.1 ns per BVH level per ray (default 0: the constant, 1.9 ns, that\n"
                "make bench fits)",
    },
    /* ---- the render command's own (CommandOptions) ---- */
    {
        .id = OPT_OUTPUT,
        .flag = "--output",
        .alias = "-o",
        .metavar = "OUT.exr",
        .type = OPTION_TEXT,
        .offset = COMMAND(output),
        .section = OPTION_SECTION_OUTPUT,
        .help = "EXR to write (default: the scene's name with .exr, in the\n"
                "current directory). Float channels X, Y, Z hold the result;\n"
                "half R, G, B hold linear sRGB for ordinary viewers.",
    },
    {
        .id = OPT_PNG,
        .flag = "--png",
        .metavar = "OUT.png",
        .type = OPTION_TEXT,
        .offset = COMMAND(png),
        .section = OPTION_SECTION_OUTPUT,
        .help = "also write an 8-bit sRGB preview",
    },
    {
        .id = OPT_EXPOSURE,
        .flag = "--exposure",
        .metavar = "EV",
        .type = OPTION_NUMBER,
        .offset = COMMAND(exposure),
        .min = -64.0,
        .max = 64.0,
        .what = "exposure",
        .default_text = "0",
        .section = OPTION_SECTION_OUTPUT,
        .help = "preview exposure in stops (default 0)",
    },
    {
        .id = OPT_TONEMAP,
        .flag = "--tonemap",
        .metavar = "clamp|reinhard",
        .type = OPTION_CHOICE,
        .offset = COMMAND(tonemap),
        .what = "tone mapping",
        .names = tonemap_names,
        .name_count = TONEMAP_COUNT,
        .default_text = "clamp",
        .section = OPTION_SECTION_OUTPUT,
        .help = "preview tone mapping (default clamp; reinhard is the\n"
                "photographic operator of Reinhard et al. 2002)",
    },
    {
        .id = OPT_THREADS,
        .flag = "--threads",
        .metavar = "N",
        .type = OPTION_INT,
        .offset = COMMAND(threads),
        .min = 1,
        .max = 4096,
        .what = "thread count",
        .section = OPTION_SECTION_OUTPUT,
        .help = "worker threads (default: all cores); never changes the image",
    },
    {
        .id = OPT_DRY_RUN,
        .flag = "--dry-run",
        .type = OPTION_SWITCH,
        .offset = COMMAND(dry_run),
        .section = OPTION_SECTION_OUTPUT,
        .help = "load the scene, check every option and output, print the\n"
                "resolved options and where each came from; render nothing",
    },
    {
        .id = OPT_CHECKPOINT,
        .flag = "--checkpoint",
        .metavar = "FILE",
        .type = OPTION_TEXT,
        .offset = COMMAND(checkpoint),
        .section = OPTION_SECTION_CHECKPOINTS,
        .help = "save the render's whole state to FILE (atomically) after\n"
                "the first pass, every --checkpoint-every seconds and at the\n"
                "end; SIGINT or SIGTERM abandons the pass in flight and\n"
                "writes the image and FILE as of the last whole pass",
    },
    {
        .id = OPT_CHECKPOINT_EVERY,
        .flag = "--checkpoint-every",
        .metavar = "SEC",
        .type = OPTION_NUMBER,
        .offset = COMMAND(checkpoint_every_s),
        .is_double = true,
        .max = FLT_MAX,
        .what = "checkpoint interval",
        .default_text = "60",
        .section = OPTION_SECTION_CHECKPOINTS,
        .help = "seconds of rendering between saves (default 60; 0: every\n"
                "pass)",
    },
    {
        .id = OPT_RESUME,
        .flag = "--resume",
        .metavar = "FILE",
        .type = OPTION_TEXT,
        .offset = COMMAND(resume),
        .section = OPTION_SECTION_CHECKPOINTS,
        .help = "continue the render saved in FILE: the same scene, options\n"
                "and seed (only --spp, --passes and --time may differ) and\n"
                "this very program; the result equals an uninterrupted run\n"
                "bit for bit. A bad, truncated or foreign FILE: exit 2.\n"
                "Usually with --checkpoint FILE, to go on saving",
    },
    {
        .id = OPT_REFERENCE,
        .flag = "--reference",
        .metavar = "REF.exr",
        .type = OPTION_TEXT,
        .offset = COMMAND(reference),
        .section = OPTION_SECTION_ERROR,
        .help = "an image to measure the error against (same size)",
    },
    {
        .id = OPT_CURVE,
        .flag = "--curve",
        .metavar = "OUT.csv",
        .type = OPTION_TEXT,
        .offset = COMMAND(curve),
        .section = OPTION_SECTION_ERROR,
        .help = "write rows seconds,samples,rmse,rmse_<region>... as the render\n"
                "runs (RMSE of paper eq. 12; regions from the scene's regions:,\n"
                "scaled to the output size); measuring time is excluded,\n"
                "auto's pilot included",
    },
    {
        .id = OPT_CURVE_EVERY,
        .flag = "--curve-every",
        .metavar = "SEC",
        .type = OPTION_NUMBER,
        .offset = COMMAND(curve_every_s),
        .is_double = true,
        .max = FLT_MAX,
        .what = "curve interval",
        .default_text = "1",
        .section = OPTION_SECTION_ERROR,
        .help = "seconds of rendering between rows (default 1)",
    },
    {
        .id = OPT_QUIET,
        .flag = "--quiet",
        .type = OPTION_SWITCH,
        .offset = COMMAND(quiet),
        .section = OPTION_SECTION_OTHER,
        .help = "no progress line (the one-line summary is still printed)",
    },
    {
        .id = OPT_EXPLAIN_WAVELENGTHS,
        .flag = "--explain-wavelengths",
        .type = OPTION_SWITCH,
        .offset = COMMAND(explain_wavelengths),
        .section = OPTION_SECTION_OTHER,
        .help = "after the render, print --wavelengths auto's table: the scene\n"
                "rule that chose the candidates, if any, then each candidate's\n"
                "variance and counted cost per sample and its efficiency\n"
                "relative to the chosen one",
    },
    {
        .id = OPT_HELP,
        .flag = "--help",
        .alias = "-h",
        .type = OPTION_SWITCH,
        .offset = COMMAND(help),
        .section = OPTION_SECTION_OTHER,
        .help = "this text",
    },
    {
        .id = OPT_REGION,
        .flag = "--region",
        .metavar = "NAME=x0,y0,x1,y1",
        .type = OPTION_TEXT_LIST,
        .offset = COMMAND(regions),
        .what = "region",
        .section = OPTION_SECTION_COMPARE,
        .help = "a pixel rectangle (x1, y1 exclusive); may repeat",
    },
    {
        .id = OPT_REGIONS_FROM,
        .flag = "--regions-from",
        .metavar = "SCENE.yaml",
        .type = OPTION_TEXT,
        .offset = COMMAND(regions_from),
        .section = OPTION_SECTION_COMPARE,
        .help = "the scene's regions: (scaled when the size differs)",
    },
    {
        .id = OPT_ERROR_MAP,
        .flag = "--error-map",
        .metavar = "OUT.png",
        .type = OPTION_TEXT,
        .offset = COMMAND(error_map),
        .section = OPTION_SECTION_COMPARE,
        .help = "pseudo-colour map of the per-pixel error with a colour bar",
    },
    {
        .id = OPT_ERROR_MAX,
        .flag = "--error-max",
        .metavar = "V",
        .type = OPTION_NUMBER,
        .offset = COMMAND(error_max),
        .is_double = true,
        .max = FLT_MAX,
        .min_open = true,
        .what = "error scale",
        .section = OPTION_SECTION_COMPARE,
        .help = "fix the map's scale (default: the largest pixel error)",
    },
    {
        .id = OPT_JSON,
        .flag = "--json",
        .type = OPTION_SWITCH,
        .offset = COMMAND(json),
        .section = OPTION_SECTION_COMPARE,
        .help = "machine-readable output (with --wavelengths auto's\n"
                "candidates when IMAGE was rendered with it)",
    },
    {
        .id = OPT_COMPARE_HELP,
        .flag = "--help",
        .alias = "-h",
        .type = OPTION_SWITCH,
        .offset = COMMAND(help),
        .section = OPTION_SECTION_COMPARE,
        .help = "this text",
    },
    {
        .id = OPT_MERGE_HELP,
        .flag = "--help",
        .alias = "-h",
        .type = OPTION_SWITCH,
        .offset = COMMAND(help),
        .section = OPTION_SECTION_MERGE,
        .help = "this text",
    },
};

const OptionField *options_field(OptionId id)
{
    ASSERT(id >= 0 && id < OPTION_ROW_COUNT && FIELDS[id].id == id);
    return &FIELDS[id];
}

const char *options_key(const OptionField *field)
{
    static const char prefix[] = "render.";
    size_t n = sizeof(prefix) - 1;
    const char *path = field->scene_path;
    return path && strncmp(path, prefix, n) == 0 ? path + n : NULL;
}

const OptionField *options_find_key(const char *key)
{
    for (int i = 0; i < OPTION_COUNT; i++) {
        const char *own = options_key(&FIELDS[i]);
        if (own && strcmp(own, key) == 0) {
            return &FIELDS[i];
        }
    }
    return NULL;
}

static bool is_command_row(const OptionField *field, OptionCommand command)
{
    return options_section_command(field->section) == command;
}

const OptionField *options_find_flag(OptionCommand command, const char *flag)
{
    for (int i = 0; i < OPTION_ROW_COUNT; i++) {
        const char *alias = FIELDS[i].alias;
        bool named = strcmp(FIELDS[i].flag, flag) == 0 || (alias && strcmp(alias, flag) == 0);
        if (named && is_command_row(&FIELDS[i], command)) {
            return &FIELDS[i];
        }
    }
    return NULL;
}

int options_keys(const char **out)
{
    int count = 0;
    for (int i = 0; i < OPTION_COUNT; i++) {
        if (options_key(&FIELDS[i])) {
            out[count++] = options_key(&FIELDS[i]);
        }
    }
    return count;
}

int options_flags(OptionCommand command, const char **out)
{
    int count = 0;
    for (int i = 0; i < OPTION_ROW_COUNT; i++) {
        if (!is_command_row(&FIELDS[i], command)) {
            continue;
        }
        out[count++] = FIELDS[i].flag;
        if (FIELDS[i].alias) {
            out[count++] = FIELDS[i].alias;
        }
    }
    return count;
}

/* ---- parsing --------------------------------------------------------------------------------- */

static void *field_ptr(RenderOptions *options, const OptionField *field)
{
    return (unsigned char *)options + field->offset;
}

static const void *field_cptr(const RenderOptions *options, const OptionField *field)
{
    return (const unsigned char *)options + field->offset;
}

static bool number_ok(const OptionField *field, double v)
{
    bool above_min = field->min_open ? v > field->min : v >= field->min;
    bool below_max = field->max_open ? v < field->max : v <= field->max;
    return above_min && below_max;
}

/* "a number > 0", "a number in (0, 1)": the limits of a number field (or range end). */
static void number_expected(const OptionField *field, char *out, size_t cap)
{
    if (field->max < (double)FLT_MAX) {
        snprintf(out, cap, "a number in %c%g, %g%c", field->min_open ? '(' : '[', field->min,
                 field->max, field->max_open ? ')' : ']');
    } else {
        snprintf(out, cap, "a number %s %g", field->min_open ? ">" : ">=", field->min);
    }
}

void options_expected(const OptionField *field, int part, char *out, size_t cap)
{
    switch (field->type) {
    case OPTION_INT:
    case OPTION_INT64:
        snprintf(out, cap, "an integer >= %.0f", field->min);
        return;
    case OPTION_SEED:
        snprintf(out, cap, "an integer >= 0");
        return;
    case OPTION_NUMBER:
        number_expected(field, out, cap);
        return;
    case OPTION_CHOICE:
        snprintf(out, cap, "%s name", field->what);
        return;
    case OPTION_WAVELENGTHS:
        snprintf(out, cap, "a wavelength mode such as tristimulus:1");
        return;
    case OPTION_RANGE:
        if (part < 0) {
            snprintf(out, cap, "A:B in nm");
        } else {
            number_expected(field, out, cap);
        }
        return;
    case OPTION_RESOLUTION:
        if (part < 0) {
            snprintf(out, cap, "WxH");
        } else {
            snprintf(out, cap, "an integer >= 1");
        }
        return;
    case OPTION_TEXT:
    case OPTION_TEXT_LIST:
    case OPTION_SWITCH:
    case OPTION_TYPE_COUNT:
        break;   /* any text is one of theirs: nothing is expected */
    }
    ASSERT(!"bad option type");
}

/* Fill `error` (part, kind, text) and return false. */
static bool fail_format(OptionError *error, int part, bool is_expectation, const char *fmt, ...)
    __attribute__((format(printf, 4, 5)));

static bool fail_format(OptionError *error, int part, bool is_expectation, const char *fmt, ...)
{
    error->part = part;
    error->is_expectation = is_expectation;
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(error->text, sizeof(error->text), fmt, ap);
    va_end(ap);
    return false;
}

/* The field's own expectation (options_expected) for `part`. */
static bool fail_expected(OptionError *error, const OptionField *field, int part)
{
    char expected[sizeof(error->text)];
    options_expected(field, part, expected, sizeof(expected));
    return fail_format(error, part, true, "%s", expected);
}

/* A number within the field's limits; part says which end of a range it is. */
static bool parse_number(const OptionField *field, const char *text, int part, double *out,
                         OptionError *error)
{
    double value = 0.0;
    NumScan scan = num_scan(text, &value);
    if (scan == NUM_NOT_FINITE) {
        return fail_format(error, part, true, "a finite number");
    }
    if (scan == NUM_TOO_LARGE) {
        return fail_format(error, part, true, "a number of magnitude at most %g",
                           (double)FLT_MAX);
    }
    if (scan != NUM_OK || !number_ok(field, value)) {
        return fail_expected(error, field, part);
    }
    *out = value;
    return true;
}

static bool parse_integer(const OptionField *field, const char *text, int64_t lo, int64_t hi,
                          int part, int64_t *out, OptionError *error)
{
    IntScan scan = num_scan_integer(text, lo, hi, out);
    if (scan == INT_ABOVE) {
        return fail_format(error, part, true, "an integer in [%lld, %lld]", (long long)lo,
                           (long long)hi);
    }
    if (scan != INT_OK) {
        return fail_expected(error, field, part);
    }
    return true;
}

/* Split "A<sep>B" into two NUL-terminated texts; false unless there is exactly one separator. */
static bool split_pair(const char *text, char sep, char *a, char *b, size_t cap)
{
    const char *mid = strchr(text, sep);
    if (!mid || strchr(mid + 1, sep) || (size_t)(mid - text) >= cap || strlen(mid + 1) >= cap) {
        return false;
    }
    memcpy(a, text, (size_t)(mid - text));
    a[mid - text] = '\0';
    snprintf(b, cap, "%s", mid + 1);
    return true;
}

/* The two texts of a two-part value: `parts` itself (count 2) or parts[0] split at `sep` into
 * a and b (count 1). False (expectation error) when parts[0] has no single `sep`. */
static bool two_parts(const OptionField *field, const char *const *parts, int count, char sep,
                      char a[128], char b[128], const char *out[2], OptionError *error)
{
    if (count == 2) {
        out[0] = parts[0];
        out[1] = parts[1];
        return true;
    }
    if (!split_pair(parts[0], sep, a, b, 128)) {
        return fail_expected(error, field, -1);
    }
    out[0] = a;
    out[1] = b;
    return true;
}

static bool parse_range(const OptionField *field, const char *const *parts, int count,
                        float *lo_hi, OptionError *error)
{
    char a[128];
    char b[128];
    const char *ends[2] = {NULL, NULL};
    if (!two_parts(field, parts, count, ':', a, b, ends, error)) {
        return false;
    }
    double value[2];
    for (int i = 0; i < 2; i++) {
        if (!parse_number(field, ends[i], count == 2 ? i : -1, &value[i], error)) {
            if (count != 2) {
                return fail_expected(error, field, -1);
            }
            return false;
        }
    }
    float lo = (float)value[0];
    float hi = (float)value[1];
    if (!(lo < hi)) {
        return fail_format(error, -1, false, "expected lo < hi, got [%g, %g]", (double)lo,
                           (double)hi);
    }
    lo_hi[0] = lo;
    lo_hi[1] = hi;
    return true;
}

/* Width and height within the image limits; the messages are the scene format's. */
static bool check_resolution(const int side[2], OptionError *error)
{
    static const char *const what[2] = {"width", "height"};
    for (int i = 0; i < 2; i++) {
        if (side[i] < 1) {
            return fail_format(error, i, false, "expected an integer >= 1, got %d", side[i]);
        }
        if (side[i] > OPTIONS_MAX_SIDE) {
            return fail_format(error, i, false, "image %s %d exceeds the limit of %d pixels",
                               what[i], side[i], OPTIONS_MAX_SIDE);
        }
    }
    int64_t pixels = (int64_t)side[0] * side[1];
    if (pixels > OPTIONS_MAX_PIXELS) {
        return fail_format(error, -1, false,
                           "%d x %d = %lld pixels exceeds the limit of %lld (2^27)", side[0],
                           side[1], (long long)pixels, (long long)OPTIONS_MAX_PIXELS);
    }
    return true;
}

static bool parse_resolution(const OptionField *field, const char *const *parts, int count,
                             int *out, OptionError *error)
{
    char a[128];
    char b[128];
    const char *sides[2] = {NULL, NULL};
    if (!two_parts(field, parts, count, 'x', a, b, sides, error)) {
        return false;
    }
    int side[2];
    for (int i = 0; i < 2; i++) {
        int64_t v = 0;
        if (!parse_integer(field, sides[i], 1, INT_MAX, count == 2 ? i : -1, &v, error)) {
            if (count != 2) {
                return fail_expected(error, field, -1);
            }
            return false;
        }
        side[i] = (int)v;
    }
    if (!check_resolution(side, error)) {
        return false;
    }
    out[0] = side[0];
    out[1] = side[1];
    return true;
}

static bool parse_choice(const OptionField *field, const char *text, int *out, OptionError *error)
{
    if (text[0] == '\0') {
        return fail_expected(error, field, -1);
    }
    for (int i = 0; i < field->name_count; i++) {
        if (strcmp(text, field->names[i]) == 0) {
            *out = i;
            return true;
        }
    }
    char hint[512];
    diag_suggest(hint, sizeof(hint), text, field->names, field->name_count, "expected one of");
    return fail_format(error, -1, false, "unknown %s '%s'%s", field->what, text, hint);
}

/* Parse `field`'s value from parts[0..count) into `dst`, where the field's value is stored (a
 * switch's parts are none). */
static bool parse_value(void *dst, const OptionField *field, const char *const *parts, int count,
                        OptionError *error)
{
    bool is_pair = field->type == OPTION_RANGE || field->type == OPTION_RESOLUTION;
    ASSERT(field->type == OPTION_SWITCH ? count == 0 : count == 1 || (count == 2 && is_pair));
    (void)is_pair;   /* only the assertion reads it */
    const char *text = count > 0 ? parts[0] : NULL;
    bool ok = false;
    switch (field->type) {
    case OPTION_INT:
    case OPTION_INT64: {
        int64_t v = 0;
        ok = parse_integer(field, text, (int64_t)field->min, (int64_t)field->max, -1, &v, error);
        if (ok && field->type == OPTION_INT) {
            *(int *)dst = (int)v;
        } else if (ok) {
            *(int64_t *)dst = v;
        }
        break;
    }
    case OPTION_SEED: {
        IntScan scan = num_scan_u64(text, (uint64_t *)dst);
        ok = scan == INT_OK;
        if (scan == INT_ABOVE) {
            fail_format(error, -1, true, "an integer in [0, %llu]",
                        (unsigned long long)UINT64_MAX);
        } else if (!ok) {
            fail_expected(error, field, -1);
        }
        break;
    }
    case OPTION_NUMBER: {
        double v = 0.0;
        ok = parse_number(field, text, -1, &v, error);
        if (ok && field->is_double) {
            *(double *)dst = v;
        } else if (ok) {
            *(float *)dst = (float)v;
        }
        break;
    }
    case OPTION_CHOICE: {
        int which = 0;
        ok = parse_choice(field, text, &which, error);
        if (ok) {
            /* Every choice field is an enum; C99 enums with these constants are int-sized. */
            *(int *)dst = which;
        }
        break;
    }
    case OPTION_WAVELENGTHS:
        if (text[0] == '\0') {
            ok = fail_expected(error, field, -1);
            break;
        }
        ok = wl_mode_parse(text, (WavelengthMode *)dst, error->text, sizeof(error->text));
        if (!ok) {
            error->part = -1;
            error->is_expectation = false;
        }
        break;
    case OPTION_RANGE: {
        float lo_hi[2] = {0.0f, 0.0f};
        ok = parse_range(field, parts, count, lo_hi, error);
        if (ok) {   /* lo and hi are adjacent floats (range_lo, range_hi) */
            memcpy(dst, lo_hi, sizeof(lo_hi));
        }
        break;
    }
    case OPTION_RESOLUTION: {
        int side[2] = {0, 0};
        ok = parse_resolution(field, parts, count, side, error);
        if (ok) {   /* width and height are adjacent ints */
            memcpy(dst, side, sizeof(side));
        }
        break;
    }
    case OPTION_TEXT:
        *(const char **)dst = text;
        ok = true;
        break;
    case OPTION_TEXT_LIST: {
        OptionTextList *list = dst;
        ok = list->count < OPTION_LIST_MAX;
        if (ok) {
            list->items[list->count++] = text;
        } else {
            fail_format(error, -1, false, "at most %d %ss", OPTION_LIST_MAX, field->what);
        }
        break;
    }
    case OPTION_SWITCH:
        *(bool *)dst = true;
        ok = true;
        break;
    case OPTION_TYPE_COUNT:
        ASSERT(!"bad option type");
        break;
    }
    return ok;
}

bool options_parse(OptionSet *set, const OptionField *field, const char *const *parts,
                   int count, const OptionOrigin *origin, OptionError *error)
{
    ASSERT(field->id < OPTION_COUNT);
    if (!parse_value(field_ptr(&set->values, field), field, parts, count, error)) {
        return false;
    }
    set->given[field->id] = true;
    set->values.origin[field->id] = *origin;
    return true;
}

bool options_parse_command(CommandOptions *command, const OptionField *field, const char *text,
                           OptionError *error)
{
    ASSERT(field->id >= OPTION_COUNT && (text == NULL) == (field->type == OPTION_SWITCH));
    const char *parts[1] = {text};
    return parse_value((unsigned char *)command + field->offset, field, parts, text ? 1 : 0,
                       error);
}

/* ---- combining sources ----------------------------------------------------------------------- */

/* Bytes a field's value occupies in RenderOptions. */
static size_t field_size(const OptionField *field)
{
    switch (field->type) {
    case OPTION_INT:
    case OPTION_CHOICE:
        return sizeof(int);
    case OPTION_INT64:
        return sizeof(int64_t);
    case OPTION_SEED:
        return sizeof(uint64_t);
    case OPTION_NUMBER:
        return field->is_double ? sizeof(double) : sizeof(float);
    case OPTION_WAVELENGTHS:
        return sizeof(WavelengthMode);
    case OPTION_RANGE:
        return 2 * sizeof(float);
    case OPTION_RESOLUTION:
        return 2 * sizeof(int);
    case OPTION_TEXT:
    case OPTION_TEXT_LIST:
    case OPTION_SWITCH:
    case OPTION_TYPE_COUNT:
        break;   /* not a setting's type */
    }
    ASSERT(!"bad option type");
    return 0;
}

static void copy_field(RenderOptions *dst, const RenderOptions *src, const OptionField *field)
{
    memcpy(field_ptr(dst, field), field_cptr(src, field), field_size(field));
    dst->origin[field->id] = src->origin[field->id];
}

void options_overlay(OptionSet *dst, const OptionSet *src)
{
    for (int i = 0; i < OPTION_COUNT; i++) {
        if (src->given[i]) {
            copy_field(&dst->values, &src->values, &FIELDS[i]);
            dst->given[i] = true;
        }
    }
}

void options_defaults(RenderOptions *options)
{
    memset(options, 0, sizeof(*options));
    OptionSet set;
    memset(&set, 0, sizeof(set));
    OptionOrigin origin = {OPTION_FROM_DEFAULT, {NULL, 0, 0}};
    for (int i = 0; i < OPTION_COUNT; i++) {
        const OptionField *field = &FIELDS[i];
        if (!field->default_text) {
            continue;
        }
        OptionError error;
        const char *parts[1] = {field->default_text};
        bool ok = options_parse(&set, field, parts, 1, &origin, &error);
        ASSERT(ok && "a default in the options table does not parse");
        (void)ok;
        copy_field(options, &set.values, field);
    }
}

void options_command_defaults(CommandOptions *command)
{
    memset(command, 0, sizeof(*command));
    for (int i = OPTION_COUNT; i < OPTION_ROW_COUNT; i++) {
        if (FIELDS[i].default_text) {
            OptionError error;
            bool ok = options_parse_command(command, &FIELDS[i], FIELDS[i].default_text, &error);
            ASSERT(ok && "a default in the options table does not parse");
            (void)ok;
        }
    }
}

void options_resolve(const OptionSet *set, RenderOptions *options)
{
    options_defaults(options);
    for (int i = 0; i < OPTION_COUNT; i++) {
        if (set->given[i]) {
            copy_field(options, &set->values, &FIELDS[i]);
        }
    }
    /* Without any limit a render would never end, hence the default counts; a time limit
     * alone means "render for that long". */
    if (set->given[OPT_TIME] && !set->given[OPT_SPP]) {
        options->spp = 0;
    }
    if (set->given[OPT_TIME] && !set->given[OPT_PASSES]) {
        options->passes = 0;
    }
}

/* ---- checks and messages --------------------------------------------------------------------- */

bool options_error(Diag *diag, const RenderOptions *options, OptionId id, const char *fmt, ...)
{
    const OptionField *field = options_field(id);
    char text[DIAG_MSG_LEN];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(text, sizeof(text), fmt, ap);
    va_end(ap);
    const OptionOrigin *origin = &options->origin[id];
    switch (origin->source) {
    case OPTION_FROM_SCENE:
        return diag_input(diag, &origin->loc, "%s: %s", field->scene_path, text);
    case OPTION_FROM_FLAG:
        return diag_input(diag, NULL, "%s: %s", field->flag, text);
    case OPTION_FROM_DEFAULT:
    case OPTION_SOURCE_COUNT:
        break;
    }
    return diag_input(diag, NULL, "%s: %s", field->scene_path, text);
}

/* Re-check one field's stored value with the parser's own rules (an embedding program may have
 * assigned anything). */
static bool check_field(const RenderOptions *options, const OptionField *field, Diag *diag)
{
    const void *p = field_cptr(options, field);
    char expected[128];
    options_expected(field, 0, expected, sizeof(expected));
    switch (field->type) {
    case OPTION_INT:
    case OPTION_INT64: {
        int64_t v = field->type == OPTION_INT ? *(const int *)p : *(const int64_t *)p;
        if ((double)v < field->min || (double)v > field->max) {
            return options_error(diag, options, field->id, "expected an integer in [%.0f, %.0f], "
                                 "got %lld", field->min, field->max, (long long)v);
        }
        return true;
    }
    case OPTION_NUMBER: {
        double v = field->is_double ? *(const double *)p : (double)*(const float *)p;
        /* 0 is the "none" value of the optional numbers (time, radius). */
        bool none = v == 0.0 && !field->default_text;
        if (!none && !(isfinite(v) && number_ok(field, v))) {
            return options_error(diag, options, field->id, "expected %s, got %g", expected, v);
        }
        return true;
    }
    case OPTION_CHOICE: {
        int v = *(const int *)p;
        if (v < 0 || v >= field->name_count) {
            return options_error(diag, options, field->id, "invalid %s %d", field->what, v);
        }
        return true;
    }
    case OPTION_RANGE: {
        const float *lo_hi = p;
        if (!(isfinite(lo_hi[0]) && isfinite(lo_hi[1]) && number_ok(field, lo_hi[0]) &&
              lo_hi[0] < lo_hi[1])) {
            return options_error(diag, options, field->id, "expected 0 < lo < hi, got [%g, %g]",
                                 (double)lo_hi[0], (double)lo_hi[1]);
        }
        return true;
    }
    case OPTION_RESOLUTION: {
        OptionError error;
        if (!check_resolution(p, &error)) {
            return options_error(diag, options, field->id, "%s", error.text);
        }
        return true;
    }
    case OPTION_SEED:
    case OPTION_WAVELENGTHS:
        return true;   /* every value is valid, or checked by the wavelength sampler */
    case OPTION_TEXT:
    case OPTION_TEXT_LIST:
    case OPTION_SWITCH:
    case OPTION_TYPE_COUNT:
        break;   /* not a setting's type */
    }
    ASSERT(!"bad option type");
    return false;
}

bool options_check(const RenderOptions *options, Diag *diag)
{
    for (int i = 0; i < OPTION_COUNT; i++) {
        if (!check_field(options, &FIELDS[i], diag)) {
            return false;
        }
    }
    bool ppm = options->integrator == INTEGRATOR_PPM;
    int limit = ppm ? options->passes : options->spp;
    if (limit == 0 && !(options->time_s > 0.0)) {
        return options_error(diag, options, ppm ? OPT_PASSES : OPT_SPP,
                             "0 without a time limit: a render needs a positive %s or time "
                             "limit", ppm ? "pass count" : "sample count");
    }
    if (ppm && options->first_sample != 0) {
        return options_error(diag, options, OPT_FIRST_SAMPLE,
                             "is for path tracing; a photon-mapping range starts at a pass "
                             "(first_pass, --first-pass)");
    }
    if (!ppm && options->first_pass != 0) {
        return options_error(diag, options, OPT_FIRST_PASS,
                             "is for photon mapping; a path-tracing range starts at a sample "
                             "(first_sample, --first-sample)");
    }
    if (ppm && options->first_pass != 0 && options->radius_schedule != RADIUS_GLOBAL) {
        return options_error(diag, options, OPT_FIRST_PASS,
                             "a progressive-radius render cannot be split into pass ranges: "
                             "each pass's radius depends on every earlier pass; use the global "
                             "radius schedule (--radius-schedule global) to split it");
    }
    int64_t first = ppm ? options->first_pass : options->first_sample;
    if (first + limit > (int64_t)OPTIONS_MAX_COUNT) {
        return options_error(diag, options, ppm ? OPT_FIRST_PASS : OPT_FIRST_SAMPLE,
                             "the range ends past %.0f (2^30)", OPTIONS_MAX_COUNT);
    }
    return true;
}

bool options_applies(IntegratorKind integrator, OptionId id)
{
    if (id == OPT_SPP || id == OPT_FIRST_SAMPLE) {
        return integrator == INTEGRATOR_PT;
    }
    /* The photon-mapping rows share their --help section. */
    if (options_field(id)->section == OPTION_SECTION_PHOTONS) {
        return integrator == INTEGRATOR_PPM;
    }
    return true;
}

/* ---- text ------------------------------------------------------------------------------------ */

static void format_value(const RenderOptions *options, OptionId id, bool exact, char *out,
                         size_t cap)
{
    ASSERT(id < OPTION_COUNT);
    const OptionField *field = options_field(id);
    const void *p = field_cptr(options, field);
    switch (field->type) {
    case OPTION_INT:
        snprintf(out, cap, "%d", *(const int *)p);
        return;
    case OPTION_INT64:
        snprintf(out, cap, "%lld", (long long)*(const int64_t *)p);
        return;
    case OPTION_SEED:
        snprintf(out, cap, "%llu", (unsigned long long)*(const uint64_t *)p);
        return;
    case OPTION_NUMBER:
        if (field->is_double) {
            snprintf(out, cap, exact ? "%.17g" : "%.9g", *(const double *)p);
        } else {   /* 0.7f reads "0.7" with 7 digits; 9 tell every float apart */
            snprintf(out, cap, exact ? "%.9g" : "%.7g", (double)*(const float *)p);
        }
        return;
    case OPTION_CHOICE: {
        int v = *(const int *)p;
        snprintf(out, cap, "%s", v >= 0 && v < field->name_count ? field->names[v] : "?");
        return;
    }
    case OPTION_WAVELENGTHS:
        wl_mode_format(p, out, cap);
        return;
    case OPTION_RANGE:
        snprintf(out, cap, exact ? "%.9g:%.9g" : "%g:%g", (double)options->range_lo,
                 (double)options->range_hi);
        return;
    case OPTION_RESOLUTION:
        snprintf(out, cap, "%dx%d", options->width, options->height);
        return;
    case OPTION_TEXT:
    case OPTION_TEXT_LIST:
    case OPTION_SWITCH:
    case OPTION_TYPE_COUNT:
        break;   /* not a setting's type */
    }
    ASSERT(!"bad option type");
}

void options_format_value(const RenderOptions *options, OptionId id, char *out, size_t cap)
{
    format_value(options, id, false, out, cap);
}

void options_format_exact(const RenderOptions *options, OptionId id, char *out, size_t cap)
{
    format_value(options, id, true, out, cap);
}

void options_format_resolved(const RenderOptions *options, char *out, size_t cap)
{
    size_t used = 0;
    if (cap > 0) {
        out[0] = '\0';
    }
    for (int id = 0; id < OPTION_COUNT; id++) {
        const OptionField *field = &FIELDS[id];
        const OptionOrigin *origin = &options->origin[id];
        char value[64];
        options_format_value(options, (OptionId)id, value, sizeof(value));
        str_appendf(out, cap, &used, "  %-28s %-16s ", field->scene_path, value);
        if (origin->source == OPTION_FROM_SCENE) {
            str_appendf(out, cap, &used, "%s:%d:%d\n", origin->loc.file, origin->loc.line,
                        origin->loc.col);
        } else {
            str_appendf(out, cap, &used, "%s\n",
                        origin->source == OPTION_FROM_FLAG ? field->flag : "default");
        }
    }
}


/* The column (0-based) where the help text starts, after "  --flag METAVAR": compare's
 * flags have longer values. */
static int help_column(OptionCommand command)
{
    return command == OPTION_COMMAND_COMPARE ? 30 : 27;
}

/* One row of --help: the flag (after its alias) and its value, then the help text from
 * `column`, continuation lines aligned. */
static void format_help_row(const OptionField *field, int column, char *out, size_t cap,
                            size_t *used)
{
    char head[64];
    snprintf(head, sizeof(head), "  %s%s%s%s%s", field->alias ? field->alias : "",
             field->alias ? ", " : "", field->flag, field->metavar ? " " : "",
             field->metavar ? field->metavar : "");
    str_appendf(out, cap, used, "%-*s", column - 1, head);
    if ((int)strlen(head) > column - 1) {
        str_appendf(out, cap, used, "\n%*s", column - 1, "");
    }
    for (const char *line = field->help; *line;) {
        const char *end = strchr(line, '\n');
        int len = end ? (int)(end - line) : (int)strlen(line);
        str_appendf(out, cap, used, " %.*s\n", len, line);
        line += len;
        if (*line == '\n') {
            line++;
            str_appendf(out, cap, used, "%*s", column - 1, "");
        }
    }
}

size_t options_format_help(OptionCommand command, char *out, size_t cap)
{
    size_t used = 0;
    if (cap > 0) {
        out[0] = '\0';
    }
    /* The table is in OptionId order, which the checkpoint identity and the merge key hash, so
     * a section's rows need not be adjacent (a later option joins an earlier section): each
     * section is printed once, in OptionSection order, with all of its rows. */
    bool first = true;
    for (int section = 0; section < OPTION_SECTION_COUNT; section++) {
        if (options_section_command((OptionSection)section) != command) {
            continue;
        }
        str_appendf(out, cap, &used, "%s%s\n", first ? "" : "\n",
                    option_section_names[section]);
        first = false;
        for (int i = 0; i < OPTION_ROW_COUNT; i++) {
            if ((int)FIELDS[i].section == section) {
                format_help_row(&FIELDS[i], help_column(command), out, cap, &used);
            }
        }
    }
    return used;
}
