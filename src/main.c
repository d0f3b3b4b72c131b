/* cli: the `tristim` command — argument parsing, wiring of the library, progress output and
 * exit codes (0 success, 2 bad input: scene or option, 1 failure while running). The only file
 * that may call exit() and the only one with a mutable global: the SIGINT/SIGTERM flag. Render
 * options come from the options table (options.h), which also writes their part of --help. */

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
#include "compare.h"
#include "datadir.h"
#include "diag.h"
#include "error_curve.h"
#include "image.h"
#include "numparse.h"
#include "options.h"
#include "progress.h"
#include "render.h"
#include "render_meta.h"
#include "wl_auto.h"
#include "render_state.h"
#include "rng.h"
#include "scene.h"

#define EXIT_INPUT 2
#define EXIT_RUNTIME 1

/* Set by the SIGINT and SIGTERM handler to the signal's number, read by the render (between
 * passes, and between chunks of work when it keeps a checkpoint): an interrupted render still
 * writes its image and checkpoint, then exits with 128 + the number, as a shell reports a
 * process killed by it, so scripts and schedulers can tell it from a finished one. It is a
 * global because a signal handler can reach nothing else, and storing it is all the handler
 * does: a volatile sig_atomic_t store is the one thing C lets a handler do safely (no I/O, no
 * allocation, no locks). A second signal kills the process (the handler resets itself). */
static volatile sig_atomic_t interrupted = 0;

static void on_stop_signal(int sig)
{
    interrupted = sig;
    signal(sig, SIG_DFL);
}

static const char USAGE[] =
    "usage: tristim render SCENE.yaml [options]\n"
    "       tristim compare IMAGE.exr REFERENCE.exr [options]\n"
    "       tristim merge OUT.exr IN.exr [IN.exr ...]\n"
    "       tristim help [COMMAND] | --help | --version\n";

/* Each command's --help, in parts: ISO C99 compilers need only support 4095-character
 * literals. A NULL part stands for the render options' sections, which the options table
 * writes (options_format_help). docs/usage.md is generated from these texts (make usage). */

static const char *const HELP_OVERVIEW[] = {
    "tristim " TRISTIM_VERSION " - a spectral renderer that samples wavelengths from the CIE\n"
    "colour-matching functions (tristimulus value rendering) and writes CIE XYZ OpenEXR.\n"
    "\n",
    USAGE,
    "\n"
    "Commands (tristim COMMAND --help, or tristim help COMMAND, lists a command's options)\n"
    "  render    render a scene file to an EXR of CIE XYZ (and an sRGB PNG preview) for a\n"
    "            sample count or a time, with checkpoints, sample ranges and error curves\n"
    "  compare   the RMSE (paper eq. 12) and mean XYZ of an image against a reference, over\n"
    "            the whole image and regions, and a map of the per-pixel error\n"
    "  merge     the sample-weighted mean of renders of one scene: other seeds, or ranges\n"
    "            of one sequence that together make a longer render\n"
    "  help      this text, or a command's\n"
    "\n"
    "Options\n"
    "  -h, --help               this text\n"
    "  --version                version and library versions\n"
    "\n"
    "Environment\n"
    "  TRISTIM_DATA_DIR         directory of the spectral tables (default: found beside the\n"
    "                           program, installed or in the source tree)\n"
    "\n"
    "Exit status: 0 success, 2 bad input (a scene, image or option; nothing is written), 1\n"
    "failure while running (I/O, memory); 130 or 143 for a render stopped by SIGINT or\n"
    "SIGTERM (its image is written). Each command's help says which inputs it checks.\n"
    "\n"
    "Examples\n"
    "  tristim render scenes/cornell.yaml -o out/cornell.exr --png out/cornell.png\n"
    "  tristim render scenes/cornell.yaml --wavelengths spectral:400 --time 60\n"
    "  tristim compare out/cornell.exr ref.exr --regions-from scenes/cornell.yaml \\\n"
    "      --error-map out/error.png\n"
    "  tristim merge ref.exr part0.exr part1.exr part2.exr part3.exr\n",
};

static const char *const HELP_RENDER[] = {
    "usage: tristim render SCENE.yaml [options]\n"
    "\n"
    "Render the scene file SCENE.yaml and write the image as CIE XYZ OpenEXR. The options\n"
    "below under 'render: sampling' and 'render: photon mapping' override the scene's\n"
    "render: block, value by value; --dry-run prints each one's value and where it came\n"
    "from. The EXR's tristim.* attributes record how it was rendered, for compare and merge.\n"
    "\n"
    "render: output\n"
    "  -o, --output OUT.exr     EXR to write (default: the scene's name with .exr, in the\n"
    "                           current directory). Float channels X, Y, Z hold the result;\n"
    "                           half R, G, B hold linear sRGB for ordinary viewers.\n"
    "  --png OUT.png            also write an 8-bit sRGB preview\n"
    "  --exposure EV            preview exposure in stops (default 0)\n"
    "  --tonemap clamp|reinhard preview tone mapping (default clamp; reinhard is the\n"
    "                           photographic operator of Reinhard et al. 2002)\n"
    "  --threads N              worker threads (default: all cores); never changes the image\n"
    "  --dry-run                load the scene, check every option and output, print the\n"
    "                           resolved options and where each came from; render nothing\n"
    "\n"
    "render: checkpoints (resume a killed render bit for bit)\n"
    "  --checkpoint FILE        save the render's whole state to FILE (atomically) after\n"
    "                           the first pass, every --checkpoint-every seconds and at the\n"
    "                           end; SIGINT or SIGTERM abandons the pass in flight and\n"
    "                           writes the image and FILE as of the last whole pass\n"
    "  --checkpoint-every SEC   seconds of rendering between saves (default 60; 0: every\n"
    "                           pass)\n"
    "  --resume FILE            continue the render saved in FILE: the same scene, options\n"
    "                           and seed (only --spp, --passes and --time may differ) and\n"
    "                           this very program; the result equals an uninterrupted run\n"
    "                           bit for bit. A bad, truncated or foreign FILE: exit 2.\n"
    "                           Usually with --checkpoint FILE, to go on saving\n"
    "\n",
    NULL,
    "\n"
    "render: error while rendering\n"
    "  --reference REF.exr      an image to measure the error against (same size)\n"
    "  --curve OUT.csv          write rows seconds,samples,rmse,rmse_<region>... as the render\n"
    "                           runs (RMSE of paper eq. 12; regions from the scene's regions:,\n"
    "                           scaled to the output size); measuring time is excluded\n"
    "  --curve-every SEC        seconds of rendering between rows (default 1)\n"
    "\n"
    "render: other\n"
    "  --quiet                  no progress line (the one-line summary is still printed)\n"
    "  --explain-wavelengths    after the render, print --wavelengths auto's table: each\n"
    "                           candidate's variance and counted cost per sample and its\n"
    "                           efficiency relative to the chosen one\n"
    "  -h, --help               this text\n"
    "\n"
    "Exit status: 0 success, 2 bad scene or option (nothing is written), 1 failure while\n"
    "running. Ctrl-C or SIGTERM stops after the current pass (at once with --checkpoint),\n"
    "still writes the image (and the checkpoint) and exits with 130 or 143 (128 + the\n"
    "signal), so a script can tell a stopped render from a finished one.\n"
    "\n"
    "Examples\n"
    "  tristim render scenes/cornell.yaml -o out/cornell.exr --png out/cornell.png\n"
    "  tristim render scenes/cornell.yaml --wavelengths spectral:400 --time 60\n"
    "  tristim render scenes/cornell.yaml --integrator ppm --passes 200 --photons 500000\n"
    "  tristim render scenes/cornell.yaml --time 30 --reference ref.exr --curve t1.csv\n"
    "  tristim render scenes/cornell.yaml --spp 4096 --checkpoint c.state --resume c.state\n"
    "  tristim render scenes/cornell.yaml --first-sample 1024 --spp 1024 -o part1.exr\n",
};

static const char *const HELP_COMPARE[] = {
    "usage: tristim compare IMAGE.exr REFERENCE.exr [options]\n"
    "\n"
    "The error of IMAGE against REFERENCE (the same size), over the whole image (region\n"
    "'all') and each region: the RMSE of paper eq. 12, sqrt(S / 3n) where S sums\n"
    "(image - reference)^2 over the region's n pixels and X, Y, Z; the mean X, Y, Z of\n"
    "both and the relative error of IMAGE's means; then the largest difference in units in\n"
    "the last place. A table on stdout, or JSON.\n"
    "\n"
    "compare: options\n"
    "  --region NAME=x0,y0,x1,y1   a pixel rectangle (x1, y1 exclusive); may repeat\n"
    "  --regions-from SCENE.yaml   the scene's regions: (scaled when the size differs)\n"
    "  --error-map OUT.png         pseudo-colour map of the per-pixel error with a colour bar\n"
    "  --error-max V               fix the map's scale (default: the largest pixel error)\n"
    "  --json                      machine-readable output (with --wavelengths auto's\n"
    "                              candidates when IMAGE was rendered with it)\n"
    "  -h, --help                  this text\n"
    "\n"
    "compare: warnings (on stderr; the output and the exit status stay the same)\n"
    "  When both images carry tristim's tristim.* attributes, compare warns when\n"
    "  - they converge to different images: another scene file name, wavelength range\n"
    "    (tristim.range_nm) or path depth (tristim.max_depth); the RMSE then measures that\n"
    "    difference besides the noise\n"
    "  - REFERENCE was rendered in rgb or xyz and IMAGE in another mode: those modes\n"
    "    convert spectra to three channels before rendering and converge elsewhere\n"
    "  - REFERENCE has fewer samples (passes) than IMAGE: the RMSE is then mostly the\n"
    "    reference's own noise (are the two the right way round?)\n"
    "  - IMAGE's samples are also in REFERENCE (the same options and seed, overlapping\n"
    "    ranges), enough to make the RMSE 1% or more too low: sharing k of IMAGE's n\n"
    "    samples and REFERENCE's N scales the expected squared error by 1 - 2k / (n + N);\n"
    "    render the reference with another --seed or a disjoint --first-sample range.\n"
    "    (The very same range twice, as from another build, is a check of reproducibility\n"
    "    and passes.)\n"
    "  - and in any case, last, one line naming every other option the two show\n"
    "    differently (integrator, mode, sequence, spp or passes, photons, radius schedule,\n"
    "    seed, first sample): a short render against a long reference in another mode is\n"
    "    what comparing against a reference is for, and the line says what was compared.\n"
    "  Images without the attributes (from other programs) are not checked.\n"
    "\n"
    "Exit status: 0 success, 2 an unreadable image, different sizes, a bad region or\n"
    "option, 1 failure while writing the error map.\n"
    "\n"
    "Examples\n"
    "  tristim compare out/cornell.exr ref.exr --regions-from scenes/cornell.yaml\n"
    "  tristim compare out/cornell.exr ref.exr --error-map out/error.png --json\n",
};

static const char *const HELP_MERGE[] = {
    "usage: tristim merge OUT.exr IN.exr [IN.exr ...]\n"
    "\n"
    "Write to OUT.exr the sample-weighted mean of renders of one scene with the same options\n"
    "(each IN's tristim.spp, or tristim.passes for ppm, is its weight): renders with other\n"
    "seeds, or ranges of one sequence (render --first-sample A --spp N renders samples\n"
    "[A, A + N); --first-pass for ppm with --radius-schedule global). Ranges that tile\n"
    "[0, N) give the N-sample render to 1 ulp. OUT.exr records the total, and the range\n"
    "when the inputs make one range of one seed, so a merge of merges is checked too.\n"
    "\n"
    "merge: options\n"
    "  -h, --help               this text\n"
    "\n"
    "Exit status: 0 success, 2 bad input: an unreadable image or one without a sample count,\n"
    "different sizes, overlapping ranges of one seed (a sample would count twice), renders of\n"
    "another scene or options (the message names the attribute that differs); nothing is\n"
    "written then. 1 failure while writing.\n"
    "\n"
    "Example\n"
    "  tristim render scenes/cornell.yaml --spp 512 -o a.exr\n"
    "  tristim render scenes/cornell.yaml --first-sample 512 --spp 512 -o b.exr\n"
    "  tristim merge ref.exr a.exr b.exr        (the --spp 1024 render, to 1 ulp)\n",
};

typedef struct CommandHelp {
    const char *command;        /* NULL: tristim's own */
    const char *const *parts;
    size_t count;
} CommandHelp;

static const CommandHelp HELPS[] = {
    {NULL, HELP_OVERVIEW, ARRAY_LEN(HELP_OVERVIEW)},
    {"render", HELP_RENDER, ARRAY_LEN(HELP_RENDER)},
    {"compare", HELP_COMPARE, ARRAY_LEN(HELP_COMPARE)},
    {"merge", HELP_MERGE, ARRAY_LEN(HELP_MERGE)},
};

/* Print the help of `command` (NULL: the overview) on stdout. False for an unknown command. */
static bool print_help(const char *command)
{
    const CommandHelp *help = NULL;
    for (size_t k = 0; k < ARRAY_LEN(HELPS); k++) {
        bool own = command ? HELPS[k].command && strcmp(HELPS[k].command, command) == 0
                           : !HELPS[k].command;
        help = own ? &HELPS[k] : help;
    }
    if (!help) {
        return false;
    }
    for (size_t i = 0; i < help->count; i++) {
        if (help->parts[i]) {
            fputs(help->parts[i], stdout);
            continue;
        }
        char options_help[16384];
        size_t need = options_format_help(options_help, sizeof(options_help));
        ASSERT(need < sizeof(options_help));
        (void)need;
        fputs(options_help, stdout);
    }
    return true;
}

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

/* The command line's own flags (output and running); the render options are the table's. */
static const char *const CLI_FLAGS[] = {
    "-o", "--output", "--png", "--exposure", "--tonemap", "--threads", "--reference", "--curve",
    "--curve-every", "--checkpoint", "--checkpoint-every", "--resume", "--quiet", "--dry-run",
    "--explain-wavelengths", "--help",
};

typedef struct CliOptions {
    const char *scene_path;
    const char *output;
    const char *png;
    float exposure;
    ToneMap tonemap;
    bool quiet;
    bool dry_run;
    bool explain_wavelengths;   /* --explain-wavelengths: print auto's table */
    int threads;
    const char *reference;
    const char *curve;
    double curve_every_s;
    const char *checkpoint;     /* --checkpoint FILE */
    double checkpoint_every_s;
    const char *resume;         /* --resume FILE */
    OptionSet render;           /* render options given on the command line */
} CliOptions;

/* One of the table's render options: 0, or the exit status for a bad value. */
static int parse_render_option(CliOptions *o, const OptionField *field, const char *value)
{
    OptionOrigin origin = {OPTION_FROM_FLAG, {NULL, 0, 0}};
    OptionError error;
    const char *parts[1] = {value};
    if (options_parse(&o->render, field, parts, 1, &origin, &error)) {
        return 0;
    }
    if (error.is_expectation) {
        return fail_option("%s: expected %s, got '%s'", field->flag, error.text, value);
    }
    return fail_option("%s: %s", field->flag, error.text);
}

/* One of CLI_FLAGS with its value: 0, 1 when `arg` is not one of them, or an exit status. */
static int parse_cli_flag(CliOptions *o, const char *arg, const char *value)
{
    double d = 0.0;
    int64_t n = 0;
    if (strcmp(arg, "-o") == 0 || strcmp(arg, "--output") == 0) {
        o->output = value;
    } else if (strcmp(arg, "--png") == 0) {
        o->png = value;
    } else if (strcmp(arg, "--exposure") == 0) {
        if (num_scan(value, &d) != NUM_OK || fabs(d) > 64.0) {
            return fail_option("--exposure: expected stops in [-64, 64], got '%s'", value);
        }
        o->exposure = (float)d;
    } else if (strcmp(arg, "--tonemap") == 0) {
        int found = -1;
        for (int t = 0; t < TONEMAP_COUNT; t++) {
            found = strcmp(value, tonemap_names[t]) == 0 ? t : found;
        }
        if (found < 0) {
            return fail_option("--tonemap: expected clamp or reinhard, got '%s'", value);
        }
        o->tonemap = (ToneMap)found;
    } else if (strcmp(arg, "--threads") == 0) {
        if (num_scan_integer(value, 1, 4096, &n) != INT_OK) {
            return fail_option("--threads: expected an integer in [1, 4096], got '%s'", value);
        }
        o->threads = (int)n;
    } else if (strcmp(arg, "--reference") == 0) {
        o->reference = value;
    } else if (strcmp(arg, "--curve") == 0) {
        o->curve = value;
    } else if (strcmp(arg, "--curve-every") == 0) {
        if (num_scan(value, &d) != NUM_OK || !(d >= 0.0)) {
            return fail_option("--curve-every: expected seconds >= 0, got '%s'", value);
        }
        o->curve_every_s = d;
    } else if (strcmp(arg, "--checkpoint") == 0) {
        o->checkpoint = value;
    } else if (strcmp(arg, "--checkpoint-every") == 0) {
        if (num_scan(value, &d) != NUM_OK || !(d >= 0.0)) {
            return fail_option("--checkpoint-every: expected seconds >= 0, got '%s'", value);
        }
        o->checkpoint_every_s = d;
    } else if (strcmp(arg, "--resume") == 0) {
        o->resume = value;
    } else {
        return 1;
    }
    return 0;
}

static int fail_unknown(const char *arg)
{
    const char *names[ARRAY_LEN(CLI_FLAGS) + OPTION_COUNT];
    int count = options_flags(names);
    for (size_t k = 0; k < ARRAY_LEN(CLI_FLAGS); k++) {
        names[count++] = CLI_FLAGS[k];
    }
    const char *hint = diag_closest(arg, names, count);
    return fail_option("unknown option '%s'%s%s%s", arg, hint ? " (did you mean '" : "",
                       hint ? hint : "", hint ? "'?)" : "");
}

static bool is_cli_flag(const char *arg)
{
    for (size_t k = 0; k < ARRAY_LEN(CLI_FLAGS); k++) {
        if (strcmp(arg, CLI_FLAGS[k]) == 0) {
            return true;
        }
    }
    return options_find_flag(arg) != NULL;
}

/* Parse `tristim render ...` arguments (argv[0] is "render"). Returns 0, -1 after --help, or an
 * exit status. */
static int parse_render_args(int argc, char **argv, CliOptions *o)
{
    memset(o, 0, sizeof(*o));
    o->tonemap = TONEMAP_CLAMP;
    o->curve_every_s = 1.0;
    o->checkpoint_every_s = 60.0;
    for (int i = 1; i < argc; i++) {
        const char *arg = argv[i];
        const char *value = i + 1 < argc ? argv[i + 1] : NULL;
        if (strcmp(arg, "-h") == 0 || strcmp(arg, "--help") == 0) {
            print_help("render");
            return -1;
        }
        if (strcmp(arg, "--explain-wavelengths") == 0) {
            o->explain_wavelengths = true;
            continue;
        }
        if (strcmp(arg, "--quiet") == 0 || strcmp(arg, "--dry-run") == 0) {
            o->quiet |= arg[2] == 'q';
            o->dry_run |= arg[2] == 'd';
            continue;
        }
        if (arg[0] != '-' || strcmp(arg, "-") == 0) {
            if (o->scene_path) {
                return fail_option("unexpected argument '%s' (the scene is '%s')", arg,
                                   o->scene_path);
            }
            o->scene_path = arg;
            continue;
        }
        if (!is_cli_flag(arg)) {
            return fail_unknown(arg);
        }
        if (!value) {
            return fail_option("option %s needs a value", arg);
        }
        const OptionField *field = options_find_flag(arg);
        int status = field ? parse_render_option(o, field, value) : parse_cli_flag(o, arg, value);
        if (status != 0) {
            return status;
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
    char line[192];
    progress_format(p, line, sizeof(line));
    int len = (int)strlen(line);
    fprintf(stderr, "\r%s", line);
    for (int i = len; i < state->last_length; i++) {
        fputc(' ', stderr);
    }
    state->last_length = len;
    fflush(stderr);
}

/* ---- the render command --------------------------------------------------------------------- */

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
    return diag->kind == DIAG_INPUT ? EXIT_INPUT : EXIT_RUNTIME;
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

/* Everything a render command holds; released by render_job_free. */
typedef struct RenderCommand {
    const CliOptions *cli;
    char output[4096];
    char data_dir[4096];
    Scene *scene;
    RenderContext *ctx;
    RenderOptions options;
    RenderHooks hooks;
    ErrorCurve *curve;
    ProgressState progress;
    Image image;
    RenderStats stats;
    RenderState resume;         /* --resume's state (loaded when has_resume) */
    bool has_resume;
} RenderCommand;

static void render_command_free(RenderCommand *cmd)
{
    if (cmd->has_resume) {
        render_state_free(&cmd->resume);
    }
    error_curve_destroy(cmd->curve);
    image_free(&cmd->image);
    render_context_destroy(cmd->ctx);
    scene_destroy(cmd->scene);
}

/* A hash of the running program's bytes (0 when they cannot be read): a checkpoint resumes
 * only in the build that wrote it. */
static uint64_t program_hash(void)
{
    FILE *f = fopen("/proc/self/exe", "rb");
    if (!f) {
        return 0;
    }
    uint64_t h = RNG_HASH_START;
    unsigned char buffer[65536];
    size_t got;
    while ((got = fread(buffer, 1, sizeof(buffer), f)) > 0) {
        h = rng_hash_bytes(h, buffer, got);
    }
    bool ok = !ferror(f);
    fclose(f);
    return ok ? h : 0;
}

/* Load the scene, resolve and check the options, open the context, the error curve and the
 * checkpoint to resume: every input error is found here, before any time is spent rendering or
 * any file is written. */
static bool render_command_prepare(RenderCommand *cmd, Diag *diag)
{
    const CliOptions *cli = cmd->cli;
    if (cli->output) {
        snprintf(cmd->output, sizeof(cmd->output), "%s", cli->output);
    } else {
        default_output(cli->scene_path, cmd->output, sizeof(cmd->output));
    }
    if (!datadir_find(cmd->data_dir, sizeof(cmd->data_dir), diag) ||
        !(cmd->scene = scene_load(cli->scene_path, cmd->data_dir, diag))) {
        return false;
    }
    print_warnings(diag);
    diag_init(diag);
    render_options_resolve(&cmd->options, cmd->scene, &cli->render);
    if (!options_check(&cmd->options, diag) ||
        !atomic_check_writable(cmd->output, diag) ||
        (cli->png && !atomic_check_writable(cli->png, diag)) ||
        !(cmd->ctx = render_context_create(cmd->data_dir, cli->threads, diag)) ||
        !render_validate(cmd->ctx, cmd->scene, &cmd->options, diag)) {
        return false;
    }
    if (cli->curve) {
        cmd->curve = error_curve_create(cli->curve, cli->reference, cmd->scene,
                                        cmd->options.width, cmd->options.height, diag);
        if (!cmd->curve) {
            return false;
        }
        cmd->hooks.estimate = error_curve_on_estimate;
        cmd->hooks.estimate_save = error_curve_save_state;
        cmd->hooks.estimate_load = error_curve_load_state;
        cmd->hooks.estimate_user = cmd->curve;
        cmd->hooks.estimate_every_s = cli->curve_every_s;
    }
    if (cli->checkpoint || cli->resume) {
        cmd->hooks.build_hash = program_hash();
    }
    if (cli->checkpoint) {
        if (!atomic_check_writable(cli->checkpoint, diag)) {
            return false;
        }
        cmd->hooks.checkpoint_path = cli->checkpoint;
        cmd->hooks.checkpoint_every_s = cli->checkpoint_every_s;
    }
    if (cli->resume) {
        if (!render_state_load(&cmd->resume, cli->resume, &cmd->options,
                               cmd->scene->source_hash, cmd->hooks.build_hash, diag)) {
            return false;
        }
        cmd->has_resume = true;
        cmd->hooks.resume = &cmd->resume;
    }
    return true;
}

static bool render_command_run(RenderCommand *cmd, Diag *diag)
{
    ProgressState progress = {!cmd->cli->quiet && isatty(STDERR_FILENO), -1.0, 0};
    cmd->progress = progress;
    cmd->hooks.progress = on_progress;
    cmd->hooks.progress_user = &cmd->progress;
    cmd->hooks.stop = &interrupted;
    signal(SIGINT, on_stop_signal);
    signal(SIGTERM, on_stop_signal);
    bool rendered = render_image(cmd->ctx, cmd->scene, &cmd->options, &cmd->hooks, &cmd->image,
                                 &cmd->stats, diag);
    signal(SIGINT, SIG_DFL);
    signal(SIGTERM, SIG_DFL);
    if (cmd->progress.live && cmd->progress.last_length > 0) {
        fputc('\n', stderr);
    }
    const Diag *curve_failure = cmd->curve ? error_curve_failure(cmd->curve) : NULL;
    if (rendered && curve_failure) {
        *diag = *curve_failure;
        return false;
    }
    return rendered;
}

/* The one-line summary: what was rendered, how fast, where it went. */
static void render_command_summary(const RenderCommand *cmd)
{
    const char *png = cmd->cli->png;
    char summary[1024];
    progress_format_summary(&cmd->options, &cmd->stats, summary, sizeof(summary));
    fprintf(stderr, "tristim: %s: %s -> %s%s%s\n", cmd->cli->scene_path, summary, cmd->output,
            png ? ", " : "", png ? png : "");
    if (cmd->stats.nonfinite > 0) {
        fprintf(stderr, "tristim: warning: %llu samples with NaN or Inf values were dropped\n",
                (unsigned long long)cmd->stats.nonfinite);
    }
}

/* --explain-wavelengths: auto's table on stdout (or why there is none). */
static void explain_wavelengths(const RenderCommand *cmd)
{
    const WlAutoReport *report = &cmd->stats.wavelengths_auto;
    if (report->count == 0) {
        char mode[64];
        options_format_value(&cmd->options, OPT_WAVELENGTHS, mode, sizeof(mode));
        printf("wavelengths %s: a fixed mode, nothing was chosen (--wavelengths auto "
               "chooses)\n", mode);
        return;
    }
    char table[4096];
    wl_auto_format_table(report, table, sizeof(table));
    fputs(table, stdout);
}

/* --dry-run: every option's value and origin, one per line, on stdout. */
static void print_resolved(const RenderCommand *cmd)
{
    printf("%s: %s, nothing rendered (--dry-run)\n", cmd->cli->scene_path, cmd->output);
    for (int id = 0; id < OPTION_COUNT; id++) {
        const OptionField *field = options_field((OptionId)id);
        const OptionOrigin *origin = &cmd->options.origin[id];
        char value[64];
        options_format_value(&cmd->options, (OptionId)id, value, sizeof(value));
        printf("  %-28s %-16s ", field->scene_path, value);
        if (origin->source == OPTION_FROM_SCENE) {
            printf("%s:%d:%d\n", origin->loc.file, origin->loc.line, origin->loc.col);
        } else {
            printf("%s\n", origin->source == OPTION_FROM_FLAG ? field->flag : "default");
        }
    }
}

static int run_render(const CliOptions *cli)
{
    Diag diag;
    diag_init(&diag);
    RenderCommand cmd;
    memset(&cmd, 0, sizeof(cmd));
    cmd.cli = cli;
    int status = 0;
    RenderMeta meta;
    if (!render_command_prepare(&cmd, &diag) ||
        (!cli->dry_run && !render_command_run(&cmd, &diag))) {
        status = report(&diag);
    } else if (cli->dry_run) {
        print_resolved(&cmd);
    } else {
        render_meta_init(&meta, cmd.scene, &cmd.options, &cmd.stats);
        if (!exr_write(cmd.output, &cmd.image, &meta.meta, &diag) ||
            (cli->png &&
             !png_write_preview(cli->png, &cmd.image, cli->exposure, cli->tonemap, &diag))) {
            status = report(&diag);
        } else {
            render_command_summary(&cmd);
            if (cli->explain_wavelengths) {
                explain_wavelengths(&cmd);
            }
            if (cmd.stats.stopped && interrupted) {
                status = 128 + (int)interrupted;
            }
        }
    }
    render_command_free(&cmd);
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
            print_help("compare");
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
            if (num_scan(value, &a->error_max) != NUM_OK || !(a->error_max > 0.0)) {
                return fail_option("--error-max: expected a number > 0, got '%s'", value);
            }
        }
    }
    if (positional < 2) {
        return fail_option("compare needs IMAGE.exr and REFERENCE.exr");
    }
    return 0;
}

/* The whole image, the --region rectangles, then the scene's regions; all checked. */
static bool compare_rects(const CompareArgs *a, const Image *image, CmpRect *rects, int *count,
                          Diag *diag)
{
    *count = 0;
    rects[(*count)++] = cmp_full_rect(image->width, image->height);
    for (int r = 0; r < a->region_count; r++) {
        rects[(*count)++] = a->regions[r];
    }
    if (a->regions_from) {
        char data_dir[4096];
        Scene *scene = NULL;
        if (!datadir_find(data_dir, sizeof(data_dir), diag) ||
            !(scene = scene_load(a->regions_from, data_dir, diag))) {
            return false;
        }
        *count += cmp_scene_regions(scene, image->width, image->height, rects + *count,
                                    CLI_MAX_REGIONS);
        scene_destroy(scene);
    }
    for (int r = 0; r < *count; r++) {
        if (!cmp_check_rect(&rects[r], image->width, image->height, diag)) {
            return false;
        }
    }
    return true;
}

static int run_compare(const CompareArgs *a)
{
    Diag diag;
    diag_init(&diag);
    Image image = {0, 0, NULL};
    Image reference = {0, 0, NULL};
    CmpRect rects[CLI_MAX_REGIONS * 2 + 1];
    int count = 0;
    int status = 0;
    if (!exr_read(a->image, &image, &diag) || !exr_read(a->reference, &reference, &diag) ||
        !cmp_check_sizes(&image, &reference, a->image, a->reference, &diag) ||
        (a->error_map && !atomic_check_writable(a->error_map, &diag)) ||
        !compare_rects(a, &image, rects, &count, &diag) ||
        (a->error_map && !emap_write(a->error_map, &image, &reference, a->error_max, &diag))) {
        status = report(&diag);
    } else {
        render_meta_check_comparison(a->image, a->reference, &diag);
        if (a->json) {
            CmpWavelengths wavelengths;
            render_meta_read_wavelengths(a->image, &wavelengths);
            cmp_write_json(stdout, a->image, a->reference, &image, &reference, rects, count,
                           &wavelengths);
        } else {
            cmp_write_table(stdout, a->image, a->reference, &image, &reference, rects, count);
        }
        /* After the table: a reader of the terminal sees them last. */
        fflush(stdout);
        print_warnings(&diag);
    }
    image_free(&image);
    image_free(&reference);
    return status;
}

/* ---- the merge command ----------------------------------------------------------------------- */

static int run_merge(int argc, char **argv)
{
    for (int i = 1; i < argc; i++) {
        if (strcmp(argv[i], "-h") == 0 || strcmp(argv[i], "--help") == 0) {
            print_help("merge");
            return 0;
        }
    }
    if (argc < 3) {
        return fail_option("merge needs OUT.exr and at least one IN.exr");
    }
    const char *out_path = argv[1];
    int count = argc - 2;
    Diag diag;
    diag_init(&diag);
    double total = 0.0;
    if (!render_meta_merge_files(out_path, (const char *const *)argv + 2, count, &total, &diag)) {
        return report(&diag);
    }
    /* The merged file's attributes say what its weights count: samples, or ppm's passes. */
    fprintf(stderr, "tristim: merged %d images (%.17g %s in all) -> %s\n", count, total,
            render_meta_counts_passes(out_path) ? "passes" : "spp", out_path);
    return 0;
}

int main(int argc, char **argv)
{
    if (argc < 2) {
        fputs(USAGE, stderr);
        return EXIT_INPUT;
    }
    if (strcmp(argv[1], "-h") == 0 || strcmp(argv[1], "--help") == 0) {
        print_help(NULL);
        return 0;
    }
    if (strcmp(argv[1], "help") == 0) {
        if (argc > 3) {
            return fail_option("help: one command at most, got '%s'", argv[3]);
        }
        return print_help(argc == 3 ? argv[2] : NULL)
                   ? 0
                   : fail_option("help: unknown command '%s' (commands: render, compare, merge)",
                                 argv[2]);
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
