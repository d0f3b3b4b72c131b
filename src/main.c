/* cli: the `tristim` command — argument parsing, wiring of the library, progress output and
 * exit codes (0 success, 2 bad input: scene or option, 1 failure while running). The only file
 * that may call exit() and the only one with a mutable global: the SIGINT flag. */

#include <errno.h>
#include <math.h>
#include <signal.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "atomicfile.h"
#include "color.h"
#include "compare.h"
#include "datadir.h"
#include "diag.h"
#include "image.h"
#include "render.h"
#include "scene.h"

#define EXIT_INPUT 2
#define EXIT_RUNTIME 1

/* Set by the SIGINT handler, read between passes: an interrupted render still writes its
 * image. A second interrupt kills the process (the handler resets itself). */
static volatile sig_atomic_t interrupted = 0;

static void on_sigint(int sig)
{
    (void)sig;
    interrupted = 1;
    signal(SIGINT, SIG_DFL);
}

static const char USAGE[] =
    "usage: tristim render SCENE.yaml [options]\n"
    "       tristim compare IMAGE.exr REFERENCE.exr [options]\n"
    "       tristim merge OUT.exr IN.exr [IN.exr ...]\n"
    "       tristim --help | --version\n";

/* Split in parts: ISO C99 compilers need only support 4095-character literals. */
static const char *const HELP[] = {
    "tristim " TRISTIM_VERSION " - a spectral renderer that samples wavelengths from the CIE\n"
    "colour-matching functions (tristimulus value rendering) and writes CIE XYZ OpenEXR.\n"
    "\n"
    "usage: tristim render SCENE.yaml [options]\n"
    "       tristim compare IMAGE.exr REFERENCE.exr [options]\n"
    "       tristim merge OUT.exr IN.exr [IN.exr ...]\n"
    "\n"
    "render: output\n"
    "  -o, --output OUT.exr     EXR to write (default: the scene's name with .exr, in the\n"
    "                           current directory). Float channels X, Y, Z hold the result;\n"
    "                           half R, G, B hold linear sRGB for ordinary viewers.\n"
    "  --png OUT.png            also write an 8-bit sRGB preview\n"
    "  --exposure EV            preview exposure in stops (default 0)\n"
    "  --tonemap clamp|reinhard preview tone mapping (default clamp; reinhard is the\n"
    "                           photographic operator of Reinhard et al. 2002)\n"
    "\n"
    "render: sampling (each overrides the scene's render: block)\n"
    "  --spp N                  samples per pixel (default 64; 0 = no limit, needs --time)\n"
    "  --time SEC               stop after about SEC seconds (whichever limit comes first)\n"
    "  --wavelengths MODE       how each path's wavelengths are chosen:\n"
    "                             tristimulus:K      the paper's method: K wavelengths per\n"
    "                                                X, Y, Z drawn from the colour-matching\n"
    "                                                functions (the default, tristimulus:1)\n"
    "                             tristimulus-mis:K  the same wavelengths, each counted toward\n"
    "                                                X, Y and Z (balance heuristic): better\n"
    "                                                under spiky lights such as F12\n"
    "                             hero:N             N wavelengths stratified over the sum of\n"
    "                                                the three functions: best for smooth\n"
    "                                                spectra and high sample counts\n"
    "                             spectral:N         N stratified wavelengths over the range\n"
    "                                                (spectral:400 = the paper's 'Spectral')\n"
    "                             rgb, xyz           three channels, spectra converted before\n"
    "                                                rendering: fast, but biased (the paper's\n"
    "                                                'RGB' and 'XYZ')\n"
    "  --wavelength-sequence S  qmc (default): each pixel's wavelength numbers follow a\n"
    "                           randomised golden-ratio sequence over its samples; random:\n"
    "                           independent numbers, as in the paper\n"
    "  --range A:B              wavelength range in nm (default 380:780)\n"
    "  --max-depth N            surface interactions per path (default 16)\n"
    "  --seed S                 random seed (default 1); same seed = bit-identical image\n",
    "  --resolution WxH         override the camera resolution\n"
    "  --threads N              worker threads (default: all cores); never changes the image\n"
    "\n"
    "render: photon mapping (--integrator ppm)\n"
    "  --integrator pt|ppm      path tracing (default) or progressive photon mapping\n"
    "  --passes N               photon passes (default 100; 0 = no limit, needs --time)\n"
    "  --photons N              photons per pass (default 200000)\n"
    "  --alpha A                radius reduction in (0, 1) (default 0.7)\n"
    "  --radius R               initial gather radius in scene units (default: 3 pixel\n"
    "                           footprints at the scene's centre)\n"
    "  --radius-schedule S      progressive (per pixel, Hachisuka 2008; default) or global\n"
    "                           (one radius per pass, Knaus and Zwicker 2011)\n"
    "\n"
    "render: error while rendering\n"
    "  --reference REF.exr      an image to measure the error against (same size)\n"
    "  --curve OUT.csv          write rows seconds,samples,rmse,rmse_<region>... as the render\n"
    "                           runs (RMSE of paper eq. 12; regions from the scene's regions:,\n"
    "                           scaled to the output size); measuring time is excluded\n"
    "  --curve-every SEC        seconds of rendering between rows (default 1)\n"
    "\n"
    "compare: RMSE (eq. 12) and mean XYZ of IMAGE against REFERENCE, whole image and regions\n"
    "  --region NAME=x0,y0,x1,y1   a pixel rectangle (x1, y1 exclusive); may repeat\n"
    "  --regions-from SCENE.yaml   the scene's regions: (scaled when the size differs)\n"
    "  --error-map OUT.png         pseudo-colour map of the per-pixel error with a colour bar\n"
    "  --error-max V               fix the map's scale (default: the largest pixel error)\n"
    "  --json                      machine-readable output\n"
    "\n"
    "merge: the sample-weighted mean of renders of the same scene with different seeds (their\n"
    "  tristim.spp attributes are the weights): a long reference can be built in pieces.\n"
    "\n"
    "Other\n"
    "  --quiet                  no progress line (the one-line summary is still printed)\n"
    "  -h, --help               this text\n"
    "  --version                version and library versions\n"
    "\n"
    "Environment\n"
    "  TRISTIM_DATA_DIR         directory of the spectral tables (default: found beside the\n"
    "                           program, installed or in the source tree)\n"
    "\n"
    "Exit status: 0 success, 2 bad scene, image or option (nothing is written), 1 failure\n"
    "while running. Ctrl-C stops after the current pass and still writes the image.\n"
    "\n"
    "Examples\n"
    "  tristim render scenes/cornell.yaml -o out/cornell.exr --png out/cornell.png\n"
    "  tristim render scenes/cornell.yaml --wavelengths spectral:400 --time 60\n"
    "  tristim render scenes/cornell.yaml --time 30 --reference ref.exr --curve t1.csv\n"
    "  tristim compare out/cornell.exr ref.exr --regions-from scenes/cornell.yaml \\\n"
    "      --error-map out/error.png\n",
};

static void print_help(void)
{
    for (size_t i = 0; i < ARRAY_LEN(HELP); i++) {
        fputs(HELP[i], stdout);
    }
}

typedef struct CliOptions {
    const char *scene_path;
    const char *output;
    const char *png;
    float exposure;
    ToneMap tonemap;
    bool quiet;
    int threads;
    bool has_spp;
    int spp;
    bool has_time;
    double time_s;
    bool has_seed;
    uint64_t seed;
    bool has_wavelengths;
    WavelengthMode wavelengths;
    bool has_range;
    float range[2];
    bool has_resolution;
    int width, height;
    bool has_max_depth;
    int max_depth;
    bool has_sequence;
    WavelengthSequence sequence;
    const char *reference;
    const char *curve;
    double curve_every_s;
    bool has_integrator;
    IntegratorKind integrator;
    bool has_passes;
    int passes;
    bool has_photons;
    int64_t photons;
    bool has_alpha;
    float alpha;
    bool has_radius;
    float radius;
    bool has_radius_schedule;
    RadiusSchedule radius_schedule;
} CliOptions;

static int fail_option(const char *fmt, ...) __attribute__((format(printf, 1, 2)));

/* Report a bad option (with the usage lines) and return the input-error exit status. */
static int fail_option(const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    fprintf(stderr, "tristim: error: ");
    vfprintf(stderr, fmt, ap);
    fprintf(stderr, "\n%s", USAGE);
    va_end(ap);
    return EXIT_INPUT;
}

static bool parse_long(const char *text, long min, long max, long *out)
{
    char *end = NULL;
    errno = 0;
    long v = strtol(text, &end, 10);
    if (end == text || *end != '\0' || errno == ERANGE || v < min || v > max) {
        return false;
    }
    *out = v;
    return true;
}

static bool parse_double(const char *text, double *out)
{
    char *end = NULL;
    errno = 0;
    double v = strtod(text, &end);
    if (end == text || *end != '\0' || errno == ERANGE || !isfinite(v)) {
        return false;
    }
    *out = v;
    return true;
}

static const char *const OPTION_NAMES[] = {
    "--output", "--png", "--exposure", "--tonemap", "--spp", "--time", "--wavelengths",
    "--wavelength-sequence", "--range", "--max-depth", "--seed", "--resolution", "--threads",
    "--reference", "--curve", "--curve-every", "--integrator", "--passes", "--photons",
    "--alpha", "--radius", "--radius-schedule", "--quiet", "--help", "--version",
};

/* Parse `tristim render ...` arguments (argv[0] is "render"). Returns 0 or an exit status. */
static int parse_render_args(int argc, char **argv, CliOptions *o)
{
    memset(o, 0, sizeof(*o));
    o->tonemap = TONEMAP_CLAMP;
    o->curve_every_s = 1.0;
    for (int i = 1; i < argc; i++) {
        const char *arg = argv[i];
        const char *value = i + 1 < argc ? argv[i + 1] : NULL;
        bool takes_value = true;
        long n;
        double d;
        if (strcmp(arg, "-h") == 0 || strcmp(arg, "--help") == 0) {
            print_help();
            return -1;
        } else if (strcmp(arg, "--quiet") == 0) {
            o->quiet = true;
            takes_value = false;
        } else if (arg[0] != '-' || strcmp(arg, "-") == 0) {
            if (o->scene_path) {
                return fail_option("unexpected argument '%s' (the scene is '%s')", arg,
                                   o->scene_path);
            }
            o->scene_path = arg;
            takes_value = false;
        } else if (!value) {
            int known = strcmp(arg, "-o") == 0;
            for (size_t k = 0; k < ARRAY_LEN(OPTION_NAMES); k++) {
                known |= strcmp(arg, OPTION_NAMES[k]) == 0;
            }
            if (known) {
                return fail_option("option %s needs a value", arg);
            }
            /* Unknown: reported below with a hint. */
        }
        if (!takes_value) {
            continue;
        }
        if (strcmp(arg, "-o") == 0 || strcmp(arg, "--output") == 0) {
            o->output = value;
        } else if (strcmp(arg, "--png") == 0) {
            o->png = value;
        } else if (strcmp(arg, "--exposure") == 0) {
            if (!parse_double(value, &d) || fabs(d) > 64.0) {
                return fail_option("--exposure: expected stops in [-64, 64], got '%s'", value);
            }
            o->exposure = (float)d;
        } else if (strcmp(arg, "--tonemap") == 0) {
            int found = -1;
            for (int t = 0; t < TONEMAP_COUNT; t++) {
                if (strcmp(value, tonemap_names[t]) == 0) {
                    found = t;
                }
            }
            if (found < 0) {
                return fail_option("--tonemap: expected clamp or reinhard, got '%s'", value);
            }
            o->tonemap = (ToneMap)found;
        } else if (strcmp(arg, "--spp") == 0) {
            if (!parse_long(value, 0, 1L << 30, &n)) {
                return fail_option("--spp: expected a sample count >= 0, got '%s'", value);
            }
            o->has_spp = true;
            o->spp = (int)n;
        } else if (strcmp(arg, "--time") == 0) {
            if (!parse_double(value, &d) || !(d > 0.0)) {
                return fail_option("--time: expected seconds > 0, got '%s'", value);
            }
            o->has_time = true;
            o->time_s = d;
        } else if (strcmp(arg, "--wavelengths") == 0) {
            char why[256];
            if (!wl_mode_parse(value, &o->wavelengths, why, sizeof(why))) {
                return fail_option("--wavelengths: %s", why);
            }
            o->has_wavelengths = true;
        } else if (strcmp(arg, "--wavelength-sequence") == 0) {
            int found = -1;
            for (int q = 0; q < WL_SEQ_COUNT; q++) {
                if (strcmp(value, wl_sequence_names[q]) == 0) {
                    found = q;
                }
            }
            if (found < 0) {
                return fail_option("--wavelength-sequence: expected random or qmc, got '%s'",
                                   value);
            }
            o->has_sequence = true;
            o->sequence = (WavelengthSequence)found;
        } else if (strcmp(arg, "--integrator") == 0) {
            int found = -1;
            for (int k = 0; k < INTEGRATOR_KIND_COUNT; k++) {
                if (strcmp(value, integrator_names[k]) == 0) {
                    found = k;
                }
            }
            if (found < 0) {
                return fail_option("--integrator: expected pt or ppm, got '%s'", value);
            }
            o->has_integrator = true;
            o->integrator = (IntegratorKind)found;
        } else if (strcmp(arg, "--passes") == 0) {
            if (!parse_long(value, 0, 1L << 30, &n)) {
                return fail_option("--passes: expected a pass count >= 0, got '%s'", value);
            }
            o->has_passes = true;
            o->passes = (int)n;
        } else if (strcmp(arg, "--photons") == 0) {
            if (!parse_long(value, 1, 1L << 28, &n)) {
                return fail_option("--photons: expected photons per pass in [1, 2^28], got '%s'",
                                   value);
            }
            o->has_photons = true;
            o->photons = n;
        } else if (strcmp(arg, "--alpha") == 0) {
            if (!parse_double(value, &d) || !(d > 0.0 && d < 1.0)) {
                return fail_option("--alpha: expected a number in (0, 1), got '%s'", value);
            }
            o->has_alpha = true;
            o->alpha = (float)d;
        } else if (strcmp(arg, "--radius") == 0) {
            if (!parse_double(value, &d) || !(d > 0.0) || d > 3.4e38) {
                return fail_option("--radius: expected a radius > 0 in scene units, got '%s'",
                                   value);
            }
            o->has_radius = true;
            o->radius = (float)d;
        } else if (strcmp(arg, "--radius-schedule") == 0) {
            int found = -1;
            for (int k = 0; k < RADIUS_SCHEDULE_COUNT; k++) {
                if (strcmp(value, radius_schedule_names[k]) == 0) {
                    found = k;
                }
            }
            if (found < 0) {
                return fail_option("--radius-schedule: expected progressive or global, got '%s'",
                                   value);
            }
            o->has_radius_schedule = true;
            o->radius_schedule = (RadiusSchedule)found;
        } else if (strcmp(arg, "--reference") == 0) {
            o->reference = value;
        } else if (strcmp(arg, "--curve") == 0) {
            o->curve = value;
        } else if (strcmp(arg, "--curve-every") == 0) {
            if (!parse_double(value, &d) || !(d >= 0.0)) {
                return fail_option("--curve-every: expected seconds >= 0, got '%s'", value);
            }
            o->curve_every_s = d;
        } else if (strcmp(arg, "--range") == 0) {
            double lo, hi;
            char extra;
            if (sscanf(value, "%lf:%lf%c", &lo, &hi, &extra) != 2 || !isfinite(lo) ||
                !isfinite(hi) || !(lo > 0.0) || !(lo < hi)) {
                return fail_option("--range: expected A:B in nm with 0 < A < B, got '%s'",
                                   value);
            }
            o->has_range = true;
            o->range[0] = (float)lo;
            o->range[1] = (float)hi;
        } else if (strcmp(arg, "--max-depth") == 0) {
            if (!parse_long(value, 1, 1 << 20, &n)) {
                return fail_option("--max-depth: expected an integer >= 1, got '%s'", value);
            }
            o->has_max_depth = true;
            o->max_depth = (int)n;
        } else if (strcmp(arg, "--seed") == 0) {
            char *end = NULL;
            errno = 0;
            unsigned long long s = strtoull(value, &end, 10);
            if (end == value || *end != '\0' || errno == ERANGE || value[0] == '-') {
                return fail_option("--seed: expected an integer >= 0, got '%s'", value);
            }
            o->has_seed = true;
            o->seed = (uint64_t)s;
        } else if (strcmp(arg, "--resolution") == 0) {
            int w, h;
            char extra;
            if (sscanf(value, "%dx%d%c", &w, &h, &extra) != 2 || w < 1 || h < 1) {
                return fail_option("--resolution: expected WxH with positive integers, got "
                                   "'%s'", value);
            }
            o->has_resolution = true;
            o->width = w;
            o->height = h;
        } else if (strcmp(arg, "--threads") == 0) {
            if (!parse_long(value, 1, 4096, &n)) {
                return fail_option("--threads: expected an integer in [1, 4096], got '%s'",
                                   value);
            }
            o->threads = (int)n;
        } else {
            const char *hint = diag_closest(arg, OPTION_NAMES, (int)ARRAY_LEN(OPTION_NAMES));
            char buf[128] = "";
            if (hint) {
                snprintf(buf, sizeof(buf), " (did you mean '%s'?)", hint);
            }
            return fail_option("unknown option '%s'%s", arg, buf);
        }
        i++;
    }
    if (!o->scene_path) {
        return fail_option("no scene file given");
    }
    if ((o->curve != NULL) != (o->reference != NULL)) {
        return fail_option("--curve and --reference go together");
    }
    return 0;
}

/* ---- progress ------------------------------------------------------------------------------ */

typedef struct ProgressState {
    bool live;                 /* draw the live line (stderr is a terminal, not --quiet) */
    double last_draw;
    int last_length;
} ProgressState;

static double monotonic_seconds(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static void format_duration(double s, char *out, size_t len)
{
    if (!(s >= 0.0) || s > 1e8) {
        snprintf(out, len, "--:--");
        return;
    }
    long t = (long)(s + 0.5);
    if (t >= 3600) {
        snprintf(out, len, "%ld:%02ld:%02ld", t / 3600, (t / 60) % 60, t % 60);
    } else {
        snprintf(out, len, "%ld:%02ld", t / 60, t % 60);
    }
}

/* Scale a rate to k/M/G for display. */
static void format_rate(double rate, char *out, size_t len)
{
    if (rate >= 1e9) {
        snprintf(out, len, "%.2f G", rate * 1e-9);
    } else if (rate >= 1e6) {
        snprintf(out, len, "%.2f M", rate * 1e-6);
    } else if (rate >= 1e3) {
        snprintf(out, len, "%.1f k", rate * 1e-3);
    } else {
        snprintf(out, len, "%.0f ", rate);
    }
}

static void on_progress(const RenderProgress *p, void *user)
{
    ProgressState *state = user;
    if (!state->live) {
        return;
    }
    double now = monotonic_seconds();
    bool last = p->passes_total > 0 && p->passes_done >= p->passes_total;
    if (!last && now - state->last_draw < 0.1) {
        return;
    }
    state->last_draw = now;
    /* Fraction done by whichever limit is nearer. */
    double by_passes = p->passes_total > 0 ? (double)p->passes_done / p->passes_total : 0.0;
    double by_time = p->time_limit_s > 0.0 ? p->elapsed_s / p->time_limit_s : 0.0;
    double done = fmin(1.0, fmax(by_passes, by_time));
    double eta = done > 0.0 ? p->elapsed_s * (1.0 - done) / done : -1.0;
    char rate[48], eta_text[32], elapsed[32], passes[48];
    bool photons = p->photons_per_s > 0.0;
    format_rate(photons ? p->photons_per_s : p->samples_per_s, rate, sizeof(rate));
    strncat(rate, photons ? "photons/s" : "samples/s", sizeof(rate) - strlen(rate) - 1);
    format_duration(eta, eta_text, sizeof(eta_text));
    format_duration(p->elapsed_s, elapsed, sizeof(elapsed));
    const char *unit = photons ? "passes" : "spp";
    if (p->passes_total > 0) {
        snprintf(passes, sizeof(passes), "%d/%d %s", p->passes_done, p->passes_total, unit);
    } else {
        snprintf(passes, sizeof(passes), "%d %s", p->passes_done, unit);
    }
    char line[192];
    int len = snprintf(line, sizeof(line), "\r  %5.1f%%  %s  %s  elapsed %s  ETA %s",
                       100.0 * done, passes, rate, elapsed, eta_text);
    fputs(line, stderr);
    for (int i = len; i < state->last_length; i++) {
        fputc(' ', stderr);
    }
    state->last_length = len;
    fflush(stderr);
}

/* ---- the render command --------------------------------------------------------------------- */

static int exit_status_of(const Diag *diag)
{
    return diag->kind == DIAG_INPUT ? EXIT_INPUT : EXIT_RUNTIME;
}

static void print_warnings(const Diag *diag)
{
    for (int i = 0; i < diag->warning_count && i < DIAG_MAX_WARNINGS; i++) {
        fprintf(stderr, "%s\n", diag->warnings[i]);
    }
    if (diag->warning_count > DIAG_MAX_WARNINGS) {
        fprintf(stderr, "(%d more warnings)\n", diag->warning_count - DIAG_MAX_WARNINGS);
    }
}

static int report(const Diag *diag)
{
    print_warnings(diag);
    fprintf(stderr, "%s\n", diag->error);
    return exit_status_of(diag);
}

/* Default output: the scene file's base name with .exr, in the current directory. */
static void default_output(const char *scene_path, char *out, size_t len)
{
    const char *base = strrchr(scene_path, '/');
    base = base ? base + 1 : scene_path;
    const char *dot = strrchr(base, '.');
    int stem = dot && dot != base ? (int)(dot - base) : (int)strlen(base);
    snprintf(out, len, "%.*s.exr", stem, base);
}

static void apply_overrides(const CliOptions *cli, const Scene *scene, RenderOptions *opt)
{
    if (cli->has_wavelengths) {
        opt->wavelengths = cli->wavelengths;
    }
    if (cli->has_sequence) {
        opt->sequence = cli->sequence;
    }
    if (cli->has_range) {
        opt->range_lo = cli->range[0];
        opt->range_hi = cli->range[1];
    }
    if (cli->has_integrator) {
        opt->integrator = cli->integrator;
    }
    if (cli->has_time) {
        opt->time_s = cli->time_s;
        /* A time limit alone: no default sample or pass count. */
        if (!cli->has_spp && !scene->render.has_spp) {
            opt->spp = 0;
        }
        if (!cli->has_passes && !scene->render.has_passes) {
            opt->passes = 0;
        }
    }
    if (cli->has_passes) {
        opt->passes = cli->passes;
    }
    if (cli->has_photons) {
        opt->photons = cli->photons;
    }
    if (cli->has_alpha) {
        opt->alpha = cli->alpha;
    }
    if (cli->has_radius) {
        opt->radius = cli->radius;
    }
    if (cli->has_radius_schedule) {
        opt->radius_schedule = cli->radius_schedule;
    }
    if (cli->has_spp) {
        opt->spp = cli->spp;
    }
    if (cli->has_seed) {
        opt->seed = cli->seed;
    }
    if (cli->has_max_depth) {
        opt->max_depth = cli->max_depth;
    }
    if (cli->has_resolution) {
        opt->width = cli->width;
        opt->height = cli->height;
    }
}

/* ---- the error curve written while rendering ------------------------------------------------ */

/* Rows `seconds,samples,rmse,rmse_<region>...` against a reference, kept in memory and written
 * whole (atomically) after every checkpoint, so the file is always complete and grows as the
 * render runs. */
typedef struct CurveWriter {
    const char *path;
    Image reference;
    CmpRect regions[64];
    int region_count;
    char *text;                /* header and rows so far */
    size_t length, capacity;
    Diag diag;                 /* the first write failure, reported after the render */
} CurveWriter;

static bool curve_append(CurveWriter *w, const char *fmt, ...) __attribute__((format(printf, 2, 3)));

static bool curve_append(CurveWriter *w, const char *fmt, ...)
{
    char line[4096];
    va_list ap;
    va_start(ap, fmt);
    int len = vsnprintf(line, sizeof(line), fmt, ap);
    va_end(ap);
    if (len < 0 || (size_t)len >= sizeof(line)) {
        return diag_runtime(&w->diag, NULL, "%s: curve row too long", w->path);
    }
    if (w->length + (size_t)len + 1 > w->capacity) {
        size_t capacity = w->capacity ? 2 * w->capacity : 4096;
        while (capacity < w->length + (size_t)len + 1) {
            capacity *= 2;
        }
        char *grown = realloc(w->text, capacity);
        if (!grown) {
            return diag_runtime(&w->diag, NULL, "out of memory (curve)");
        }
        w->text = grown;
        w->capacity = capacity;
    }
    memcpy(w->text + w->length, line, (size_t)len + 1);
    w->length += (size_t)len;
    return true;
}

static bool curve_flush(CurveWriter *w)
{
    AtomicFile file;
    if (!atomic_begin(&file, w->path, &w->diag)) {
        return false;
    }
    FILE *f = fopen(file.temp_path, "w");
    bool ok = f && fwrite(w->text, 1, w->length, f) == w->length;
    ok = (f && fclose(f) == 0) && ok;
    if (!ok) {
        atomic_abort(&file);
        return diag_runtime(&w->diag, NULL, "cannot write '%s': %s", w->path, strerror(errno));
    }
    return atomic_commit(&file, &w->diag);
}

static void on_checkpoint(const RenderCheckpoint *cp, void *user)
{
    CurveWriter *w = user;
    if (diag_has_error(&w->diag)) {
        return;
    }
    CmpRect all = cmp_full_rect(w->reference.width, w->reference.height);
    CmpStats st;
    cmp_stats(cp->image, &w->reference, &all, &st);
    bool ok = curve_append(w, "%.6f,%d,%.9g", cp->seconds, cp->passes, st.rmse);
    for (int r = 0; ok && r < w->region_count; r++) {
        cmp_stats(cp->image, &w->reference, &w->regions[r], &st);
        ok = curve_append(w, ",%.9g", st.rmse);
    }
    if (ok && curve_append(w, "\n")) {
        curve_flush(w);
    }
}

/* Load the reference, check its size against the output and take the scene's regions. */
static bool curve_init(CurveWriter *w, const CliOptions *cli, const Scene *scene,
                       const RenderOptions *opt, Diag *diag)
{
    memset(w, 0, sizeof(*w));
    diag_init(&w->diag);
    w->path = cli->curve;
    if (!atomic_check_writable(cli->curve, diag) || !exr_read(cli->reference, &w->reference, diag)) {
        return false;
    }
    if (w->reference.width != opt->width || w->reference.height != opt->height) {
        return diag_input(diag, NULL, "the reference '%s' is %dx%d but the render is %dx%d",
                          cli->reference, w->reference.width, w->reference.height, opt->width,
                          opt->height);
    }
    if (!curve_append(w, "seconds,samples,rmse")) {
        *diag = w->diag;
        return false;
    }
    for (int r = 0; r < scene->region_count && r < (int)ARRAY_LEN(w->regions); r++) {
        const Region *region = &scene->regions[r];
        CmpRect rect;
        memset(&rect, 0, sizeof(rect));
        snprintf(rect.name, sizeof(rect.name), "%s", region->name);
        rect.x0 = region->x0;
        rect.y0 = region->y0;
        rect.x1 = region->x1;
        rect.y1 = region->y1;
        w->regions[w->region_count++] = cmp_scale_rect(&rect, scene->camera.width,
                                                       scene->camera.height, opt->width,
                                                       opt->height);
        if (!curve_append(w, ",rmse_%s", rect.name)) {
            *diag = w->diag;
            return false;
        }
    }
    return curve_append(w, "\n") || (*diag = w->diag, false);
}

static void curve_free(CurveWriter *w)
{
    image_free(&w->reference);
    free(w->text);
}

static int run_render(const CliOptions *cli)
{
    Diag diag;
    diag_init(&diag);
    char output[4096];
    if (cli->output) {
        snprintf(output, sizeof(output), "%s", cli->output);
    } else {
        default_output(cli->scene_path, output, sizeof(output));
    }
    char data_dir[4096];
    if (!datadir_find(data_dir, sizeof(data_dir), &diag)) {
        return report(&diag);
    }
    Scene *scene = scene_load(cli->scene_path, data_dir, &diag);
    if (!scene) {
        return report(&diag);
    }
    print_warnings(&diag);
    int status = 0;
    RenderContext *ctx = NULL;
    RenderOptions opt;
    Image image = {0, 0, NULL};
    RenderStats stats;
    CurveWriter curve;
    memset(&curve, 0, sizeof(curve));
    diag_init(&diag);
    if (!render_options_init(&opt, scene, &diag)) {
        status = report(&diag);
        goto done;
    }
    apply_overrides(cli, scene, &opt);
    /* Reject unwritable outputs before spending any time rendering. */
    if (!atomic_check_writable(output, &diag) ||
        (cli->png && !atomic_check_writable(cli->png, &diag))) {
        status = report(&diag);
        goto done;
    }
    ctx = render_context_create(data_dir, cli->threads, &diag);
    if (!ctx) {
        status = report(&diag);
        goto done;
    }
    if (!render_validate(ctx, scene, &opt, &diag)) {
        status = report(&diag);
        goto done;
    }
    if (cli->curve) {
        if (!curve_init(&curve, cli, scene, &opt, &diag)) {
            status = report(&diag);
            goto done;
        }
        opt.checkpoint = on_checkpoint;
        opt.checkpoint_user = &curve;
        opt.checkpoint_every_s = cli->curve_every_s;
    }
    ProgressState progress = {!cli->quiet && isatty(STDERR_FILENO), -1.0, 0};
    opt.progress = on_progress;
    opt.progress_user = &progress;
    opt.stop = &interrupted;
    signal(SIGINT, on_sigint);
    bool rendered = render_image(ctx, scene, &opt, &image, &stats, &diag);
    signal(SIGINT, SIG_DFL);
    if (progress.live && progress.last_length > 0) {
        fputc('\n', stderr);
    }
    if (!rendered) {
        status = report(&diag);
        goto done;
    }
    if (cli->curve && diag_has_error(&curve.diag)) {
        status = report(&curve.diag);
        goto done;
    }

    char mode[48], range[48], spp[32], seed[32], seconds[32], depth[32];
    wl_mode_format(&opt.wavelengths, mode, sizeof(mode));
    snprintf(range, sizeof(range), "%g:%g", (double)opt.range_lo, (double)opt.range_hi);
    snprintf(spp, sizeof(spp), "%d", stats.passes);
    char photons_text[32];
    snprintf(photons_text, sizeof(photons_text), "%lld", (long long)opt.photons);
    snprintf(seed, sizeof(seed), "%llu", (unsigned long long)opt.seed);
    snprintf(seconds, sizeof(seconds), "%.3f", stats.seconds);
    snprintf(depth, sizeof(depth), "%d", opt.max_depth);
    ImageMeta meta = {0};
    image_meta_add(&meta, "tristim.version", TRISTIM_VERSION);
    image_meta_add(&meta, "tristim.scene", cli->scene_path);
    image_meta_add(&meta, "tristim.integrator", integrator_names[opt.integrator]);
    image_meta_add(&meta, "tristim.wavelengths", mode);
    image_meta_add(&meta, "tristim.sequence", wl_sequence_names[opt.sequence]);
    image_meta_add(&meta, "tristim.range_nm", range);
    if (opt.integrator == INTEGRATOR_PPM) {
        /* Passes weigh a merge like samples do (exactly so with the global radius schedule). */
        image_meta_add(&meta, "tristim.passes", spp);
        image_meta_add(&meta, "tristim.photons", photons_text);
        image_meta_add(&meta, "tristim.radius", radius_schedule_names[opt.radius_schedule]);
    } else {
        image_meta_add(&meta, "tristim.spp", spp);
    }
    image_meta_add(&meta, "tristim.seed", seed);
    image_meta_add(&meta, "tristim.max_depth", depth);
    image_meta_add(&meta, "tristim.seconds", seconds);
    if (!exr_write(output, &image, &meta, &diag)) {
        status = report(&diag);
        goto done;
    }
    if (cli->png && !png_write_preview(cli->png, &image, cli->exposure, cli->tonemap, &diag)) {
        status = report(&diag);
        goto done;
    }
    char sample_rate[32], ray_rate[32];
    format_rate(stats.seconds > 0.0 ? (double)stats.paths / stats.seconds : 0.0, sample_rate,
                sizeof(sample_rate));
    format_rate(stats.seconds > 0.0 ? (double)stats.rays / stats.seconds : 0.0, ray_rate,
                sizeof(ray_rate));
    if (opt.integrator == INTEGRATOR_PPM) {
        char photon_rate[32];
        format_rate(stats.seconds > 0.0 ? (double)stats.photons / stats.seconds : 0.0,
                    photon_rate, sizeof(photon_rate));
        fprintf(stderr,
                "tristim: %s: %dx%d, ppm (%s radius, r0 %.3g), %s, %d passes of %lld photons%s "
                "in %.2f s (%sphotons/s, lookup %.0f%% of the time, %zu B per hit point, %zu B "
                "per photon, peak %.1f MB, %d lanes, %d threads) -> %s%s%s\n",
                cli->scene_path, opt.width, opt.height,
                radius_schedule_names[opt.radius_schedule], stats.initial_radius, mode,
                stats.passes, (long long)opt.photons, stats.stopped ? " (interrupted)" : "",
                stats.seconds, photon_rate,
                stats.seconds > 0.0 ? 100.0 * stats.lookup_seconds / stats.seconds : 0.0,
                stats.bytes_per_hit_point, stats.bytes_per_photon,
                (double)stats.peak_bytes / 1048576.0, stats.lanes, stats.threads, output,
                cli->png ? ", " : "", cli->png ? cli->png : "");
    } else {
        fprintf(stderr,
                "tristim: %s: %dx%d, %s, %s, %d spp%s in %.2f s (%ssamples/s, %srays/s, "
                "%d lanes, %d threads) -> %s%s%s\n",
                cli->scene_path, opt.width, opt.height, integrator_names[opt.integrator], mode,
                stats.passes, stats.stopped ? " (interrupted)" : "", stats.seconds, sample_rate,
                ray_rate, stats.lanes, stats.threads, output, cli->png ? ", " : "",
                cli->png ? cli->png : "");
    }
    if (stats.nonfinite > 0) {
        fprintf(stderr, "tristim: warning: %llu samples with NaN or Inf values were dropped\n",
                (unsigned long long)stats.nonfinite);
    }
done:
    curve_free(&curve);
    image_free(&image);
    render_context_destroy(ctx);
    scene_destroy(scene);
    return status;
}

/* ---- the compare command ------------------------------------------------------------------- */

#define CLI_MAX_REGIONS 64

typedef struct CompareArgs {
    const char *image;
    const char *reference;
    const char *regions_from;
    const char *error_map;
    double error_max;
    bool json;
    CmpRect regions[CLI_MAX_REGIONS];
    int region_count;
} CompareArgs;

static const char *const COMPARE_OPTIONS[] = {"--region", "--regions-from", "--error-map",
                                              "--error-max", "--json", "--help"};

static int parse_compare_args(int argc, char **argv, CompareArgs *a)
{
    memset(a, 0, sizeof(*a));
    int positional = 0;
    for (int i = 1; i < argc; i++) {
        const char *arg = argv[i];
        const char *value = i + 1 < argc ? argv[i + 1] : NULL;
        if (strcmp(arg, "-h") == 0 || strcmp(arg, "--help") == 0) {
            print_help();
            return -1;
        }
        if (strcmp(arg, "--json") == 0) {
            a->json = true;
            continue;
        }
        if (arg[0] != '-') {
            if (positional == 0) {
                a->image = arg;
            } else if (positional == 1) {
                a->reference = arg;
            } else {
                return fail_option("compare: unexpected argument '%s'", arg);
            }
            positional++;
            continue;
        }
        bool known = false;
        for (size_t k = 0; k < ARRAY_LEN(COMPARE_OPTIONS); k++) {
            known |= strcmp(arg, COMPARE_OPTIONS[k]) == 0;
        }
        if (!known) {
            const char *hint = diag_closest(arg, COMPARE_OPTIONS, (int)ARRAY_LEN(COMPARE_OPTIONS));
            return fail_option("compare: unknown option '%s'%s%s%s", arg,
                               hint ? " (did you mean '" : "", hint ? hint : "",
                               hint ? "'?)" : "");
        }
        if (!value) {
            return fail_option("option %s needs a value", arg);
        }
        i++;
        if (strcmp(arg, "--region") == 0) {
            char why[256];
            if (a->region_count == CLI_MAX_REGIONS) {
                return fail_option("--region: at most %d regions", CLI_MAX_REGIONS);
            }
            if (!cmp_parse_rect(value, &a->regions[a->region_count], why, sizeof(why))) {
                return fail_option("--region: %s", why);
            }
            a->region_count++;
        } else if (strcmp(arg, "--regions-from") == 0) {
            a->regions_from = value;
        } else if (strcmp(arg, "--error-map") == 0) {
            a->error_map = value;
        } else {
            if (!parse_double(value, &a->error_max) || !(a->error_max > 0.0)) {
                return fail_option("--error-max: expected a number > 0, got '%s'", value);
            }
        }
    }
    if (positional < 2) {
        return fail_option("compare needs IMAGE.exr and REFERENCE.exr");
    }
    return 0;
}

/* A JSON string literal of `text` (names and paths; control characters escaped). */
static void print_json_string(const char *text)
{
    putchar('"');
    for (const unsigned char *p = (const unsigned char *)text; *p; p++) {
        if (*p == '"' || *p == '\\') {
            printf("\\%c", *p);
        } else if (*p < 0x20) {
            printf("\\u%04x", *p);
        } else {
            putchar(*p);
        }
    }
    putchar('"');
}

/* JSON has no infinity: print null for a relative error against a zero mean. */
static void print_json_number(double v)
{
    if (isfinite(v)) {
        printf("%.9g", v);
    } else {
        printf("null");
    }
}

static int run_compare(const CompareArgs *a)
{
    Diag diag;
    diag_init(&diag);
    Image image = {0, 0, NULL};
    Image reference = {0, 0, NULL};
    Scene *scene = NULL;
    int status = 0;
    CmpRect rects[CLI_MAX_REGIONS * 2 + 1];
    int count = 0;
    if (!exr_read(a->image, &image, &diag) || !exr_read(a->reference, &reference, &diag) ||
        !cmp_check_sizes(&image, &reference, a->image, a->reference, &diag) ||
        (a->error_map && !atomic_check_writable(a->error_map, &diag))) {
        status = report(&diag);
        goto done;
    }
    rects[count++] = cmp_full_rect(image.width, image.height);
    for (int r = 0; r < a->region_count; r++) {
        rects[count++] = a->regions[r];
    }
    if (a->regions_from) {
        char data_dir[4096];
        if (!datadir_find(data_dir, sizeof(data_dir), &diag) ||
            !(scene = scene_load(a->regions_from, data_dir, &diag))) {
            status = report(&diag);
            goto done;
        }
        for (int r = 0; r < scene->region_count && r < CLI_MAX_REGIONS; r++) {
            const Region *region = &scene->regions[r];
            CmpRect rect;
            memset(&rect, 0, sizeof(rect));
            snprintf(rect.name, sizeof(rect.name), "%s", region->name);
            rect.x0 = region->x0;
            rect.y0 = region->y0;
            rect.x1 = region->x1;
            rect.y1 = region->y1;
            rects[count++] = cmp_scale_rect(&rect, scene->camera.width, scene->camera.height,
                                            image.width, image.height);
        }
    }
    for (int r = 0; r < count; r++) {
        if (!cmp_check_rect(&rects[r], image.width, image.height, &diag)) {
            status = report(&diag);
            goto done;
        }
    }
    if (a->error_map && !emap_write(a->error_map, &image, &reference, a->error_max, &diag)) {
        status = report(&diag);
        goto done;
    }
    if (a->json) {
        printf("{\"image\": ");
        print_json_string(a->image);
        printf(", \"reference\": ");
        print_json_string(a->reference);
        printf(", \"width\": %d, \"height\": %d, \"regions\": [", image.width, image.height);
    } else {
        printf("image      %s (%dx%d)\nreference  %s\n", a->image, image.width, image.height,
               a->reference);
        printf("%-14s %9s %12s %11s %11s %11s %11s %11s %11s %9s %9s %9s\n", "region", "pixels",
               "rmse", "X", "Y", "Z", "ref X", "ref Y", "ref Z", "rel.err X", "rel.err Y",
               "rel.err Z");
    }
    for (int r = 0; r < count; r++) {
        CmpStats st;
        cmp_stats(&image, &reference, &rects[r], &st);
        if (a->json) {
            printf("%s{\"name\": ", r ? ", " : "");
            print_json_string(rects[r].name);
            printf(", \"rect\": [%d, %d, %d, %d], \"pixels\": %ld, \"rmse\": ", rects[r].x0,
                   rects[r].y0, rects[r].x1, rects[r].y1, st.pixels);
            print_json_number(st.rmse);
            const char *keys[3] = {"mean", "reference_mean", "relative_error"};
            const double *values[3] = {st.mean, st.mean_ref, st.rel_error};
            for (int k = 0; k < 3; k++) {
                printf(", \"%s\": [", keys[k]);
                for (int c = 0; c < 3; c++) {
                    printf("%s", c ? ", " : "");
                    print_json_number(values[k][c]);
                }
                printf("]");
            }
            printf("}");
        } else {
            printf("%-14s %9ld %12.6g %11.5g %11.5g %11.5g %11.5g %11.5g %11.5g %9.3g %9.3g "
                   "%9.3g\n", rects[r].name, st.pixels, st.rmse, st.mean[0], st.mean[1],
                   st.mean[2], st.mean_ref[0], st.mean_ref[1], st.mean_ref[2], st.rel_error[0],
                   st.rel_error[1], st.rel_error[2]);
        }
    }
    if (a->json) {
        printf("]}\n");
    }
done:
    scene_destroy(scene);
    image_free(&image);
    image_free(&reference);
    return status;
}

/* ---- the merge command ----------------------------------------------------------------------- */

static int run_merge(int argc, char **argv)
{
    if (argc >= 2 && (strcmp(argv[1], "-h") == 0 || strcmp(argv[1], "--help") == 0)) {
        print_help();
        return 0;
    }
    if (argc < 3) {
        return fail_option("merge needs OUT.exr and at least one IN.exr");
    }
    const char *out_path = argv[1];
    int count = argc - 2;
    Diag diag;
    diag_init(&diag);
    Image *images = calloc((size_t)count, sizeof(Image));
    double *weights = calloc((size_t)count, sizeof(double));
    Image merged = {0, 0, NULL};
    int status = 0;
    double total = 0.0;
    if (!images || !weights) {
        diag_runtime(&diag, NULL, "out of memory");
        status = report(&diag);
        goto done;
    }
    if (!atomic_check_writable(out_path, &diag)) {
        status = report(&diag);
        goto done;
    }
    for (int k = 0; k < count; k++) {
        const char *path = argv[k + 2];
        char spp[64];
        double w = 0.0;
        if (!exr_read(path, &images[k], &diag)) {
            status = report(&diag);
            goto done;
        }
        bool counted = exr_read_string_attribute(path, "tristim.spp", spp, sizeof(spp)) ||
                       exr_read_string_attribute(path, "tristim.passes", spp, sizeof(spp));
        if (!counted || !parse_double(spp, &w) || !(w > 0.0)) {
            SrcLoc at = srcloc_file(path);
            diag_input(&diag, &at, "no valid 'tristim.spp' or 'tristim.passes' attribute: only "
                       "renders of tristim carry the sample count that weights a merge");
            status = report(&diag);
            goto done;
        }
        if (k > 0 && !cmp_check_sizes(&images[k], &images[0], path, argv[2], &diag)) {
            status = report(&diag);
            goto done;
        }
        weights[k] = w;
        total += w;
    }
    if (!cmp_merge(images, weights, count, &merged, &diag)) {
        status = report(&diag);
        goto done;
    }
    char spp_text[64];
    snprintf(spp_text, sizeof(spp_text), "%.17g", total);
    ImageMeta meta = {0};
    image_meta_add(&meta, "tristim.version", TRISTIM_VERSION);
    image_meta_add(&meta, "tristim.spp", spp_text);
    char merged_text[32];
    snprintf(merged_text, sizeof(merged_text), "%d", count);
    image_meta_add(&meta, "tristim.merged", merged_text);
    if (!exr_write(out_path, &merged, &meta, &diag)) {
        status = report(&diag);
        goto done;
    }
    fprintf(stderr, "tristim: merged %d images (%s spp in all) -> %s\n", count, spp_text,
            out_path);
done:
    for (int k = 0; images && k < count; k++) {
        image_free(&images[k]);
    }
    free(images);
    free(weights);
    image_free(&merged);
    return status;
}

int main(int argc, char **argv)
{
    if (argc < 2) {
        fputs(USAGE, stderr);
        return EXIT_INPUT;
    }
    if (strcmp(argv[1], "-h") == 0 || strcmp(argv[1], "--help") == 0 ||
        strcmp(argv[1], "help") == 0) {
        print_help();
        return 0;
    }
    if (strcmp(argv[1], "--version") == 0) {
        printf("tristim %s (Embree 3, OpenEXR 3 C API, FLANN, libyaml, libpng, Assimp)\n",
               TRISTIM_VERSION);
        return 0;
    }
    if (strcmp(argv[1], "render") == 0) {
        CliOptions cli;
        int status = parse_render_args(argc - 1, argv + 1, &cli);
        if (status != 0) {
            return status < 0 ? 0 : status;
        }
        return run_render(&cli);
    }
    if (strcmp(argv[1], "compare") == 0) {
        CompareArgs args;
        int status = parse_compare_args(argc - 1, argv + 1, &args);
        if (status != 0) {
            return status < 0 ? 0 : status;
        }
        return run_compare(&args);
    }
    if (strcmp(argv[1], "merge") == 0) {
        return run_merge(argc - 1, argv + 1);
    }
    fprintf(stderr, "tristim: error: unknown command '%s'\n%s", argv[1], USAGE);
    return EXIT_INPUT;
}
