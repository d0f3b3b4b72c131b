/* cli: the `tristim` command — argument parsing, wiring of the library, progress output and
 * exit codes (0 success, 2 bad input: scene or option, 1 failure while running, 3 a render
 * whose image was written but a checkpoint save failed, 128 + the signal for a stopped one). The
 * only file that may call exit() and the only one with a mutable global: the SIGINT/SIGTERM
 * flag. Every flag of every command is a row of the options table (options.h), which also
 * writes the flags' part of --help. */

#include <signal.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "atomicfile.h"
#include "compare.h"
#include "datadir.h"
#include "diag.h"
#include "error_curve.h"
#include "image.h"
#include "options.h"
#include "progress.h"
#include "render.h"
#include "render_meta.h"
#include "render_state.h"
#include "scene.h"
#include "wl_auto.h"

#define EXIT_INPUT 2
#define EXIT_RUNTIME 1
#define EXIT_CHECKPOINT 3        /* the image is written, a checkpoint save failed */

/* Set by the SIGINT and SIGTERM handler to the signal's number, read by the render between
 * chunks of work: an interrupted render abandons the pass in flight, still writes the image and
 * checkpoint of its last whole pass, then exits with 128 + the number, as a shell reports a
 * process killed by it, so scripts and schedulers can tell it from a finished one. It is a
 * global because a signal handler can reach nothing else, and storing it is all the handler
 * does besides resetting both signals (signal() is async-signal-safe): a volatile sig_atomic_t
 * store is the one thing C lets a handler do safely (no I/O, no allocation, no locks). A second
 * signal, either of the two, kills the process at once. */
static volatile sig_atomic_t interrupted = 0;

static void on_stop_signal(int sig)
{
    interrupted = sig;
    signal(SIGINT, SIG_DFL);
    signal(SIGTERM, SIG_DFL);
}

static const char USAGE[] =
    "usage: tristim render SCENE.yaml [options]\n"
    "       tristim compare IMAGE.exr REFERENCE.exr [options]\n"
    "       tristim merge OUT.exr IN.exr [IN.exr ...]\n"
    "       tristim help [COMMAND] | --help | --version\n";

/* Each command's --help, in parts: ISO C99 compilers need only support 4095-character
 * literals. A NULL part stands for the command's flags, which the options table writes
 * (options_format_help). docs/usage.md is generated from these texts (make usage). */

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
    "  --version                version, rendering version and library versions\n"
    "\n"
    "Environment\n"
    "  TRISTIM_DATA_DIR         directory of the spectral tables (default: found beside the\n"
    "                           program, installed or in the source tree)\n"
    "\n"
    "Exit status: 0 success, 2 bad input (a scene, image or option; nothing is written), 1\n"
    "failure while running (I/O, memory), 3 a render whose image was written but whose\n"
    "checkpoint could not always be saved; 130 or 143 for a render stopped by SIGINT or\n"
    "SIGTERM (the image of its last whole pass is written). Each command's help says which\n"
    "inputs it checks.\n"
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
    "\n",
    NULL,
    "\n"
    "Stopping: Ctrl-C or SIGTERM abandons the pass in flight within about a second, whatever\n"
    "its size, writes the image (and the checkpoint) of the last whole pass and exits with\n"
    "130 or 143 (128 + the signal), so a script can tell a stopped render from a finished\n"
    "one; stopped before its first whole pass, it writes no image and says so. To go back\n"
    "to that pass, a render keeps a copy of its state after each pass: 24 bytes a pixel\n"
    "for pt, 64 for ppm (768 MB at 4000x3000), as large as its checkpoint file. A second\n"
    "signal ends the process at once, writing nothing more.\n"
    "\n"
    "Checkpoints: a save that fails (a full disk, the directory gone, no permission) is a\n"
    "warning naming the cause; the file keeps its last good save, rendering goes on, the\n"
    "next save is tried on schedule, and the summary line counts the failed saves.\n"
    "\n"
    "Exit status: 0 success, 2 bad scene or option (nothing is written), 1 failure while\n"
    "running, 3 the image was written but a checkpoint save failed (a stopped render\n"
    "still exits 130 or 143).\n"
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
    "\n",
    NULL,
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
    "\n",
    NULL,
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
    const char *const *parts;
    size_t count;
} CommandHelp;

static const CommandHelp HELPS[OPTION_COMMAND_COUNT] = {
    [OPTION_COMMAND_RENDER] = {HELP_RENDER, ARRAY_LEN(HELP_RENDER)},
    [OPTION_COMMAND_COMPARE] = {HELP_COMPARE, ARRAY_LEN(HELP_COMPARE)},
    [OPTION_COMMAND_MERGE] = {HELP_MERGE, ARRAY_LEN(HELP_MERGE)},
};

/* Print the help of `command` (NULL: the overview) on stdout. False for an unknown command. */
static bool print_help(const char *command)
{
    CommandHelp help = {HELP_OVERVIEW, ARRAY_LEN(HELP_OVERVIEW)};
    int found = command ? -1 : OPTION_COMMAND_COUNT;
    for (int c = 0; c < OPTION_COMMAND_COUNT && command; c++) {
        found = strcmp(option_command_names[c], command) == 0 ? c : found;
    }
    if (found < 0) {
        return false;
    }
    help = found < OPTION_COMMAND_COUNT ? HELPS[found] : help;
    for (size_t i = 0; i < help.count; i++) {
        if (help.parts[i]) {
            fputs(help.parts[i], stdout);
            continue;
        }
        char options_help[16384];
        size_t need = options_format_help((OptionCommand)found, options_help,
                                          sizeof(options_help));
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

/* A command's arguments: its positional ones (render's scene; compare's image and reference),
 * its own options and the render options given (over the scene's). */
typedef struct CliArgs {
    const char *positional[2];
    int positional_count;
    CommandOptions command;
    OptionSet render;
} CliArgs;

/* One row of the options table with its value (NULL for a switch): 0, or the exit status for a
 * bad value. */
static int parse_flag(CliArgs *a, const OptionField *field, const char *value)
{
    OptionError error;
    bool ok;
    if (field->id < OPTION_COUNT) {
        OptionOrigin origin = {OPTION_FROM_FLAG, {NULL, 0, 0}};
        const char *parts[1] = {value};
        ok = options_parse(&a->render, field, parts, 1, &origin, &error);
    } else {
        ok = options_parse_command(&a->command, field, value, &error);
    }
    if (ok) {
        return 0;
    }
    if (error.is_expectation) {
        return fail_option("%s: expected %s, got '%s'", field->flag, error.text, value);
    }
    return fail_option("%s: %s", field->flag, error.text);
}

/* Parse `tristim COMMAND ...` (argv[0] is the command): its flags, rows of the options table,
 * and at most `positional` other arguments. Returns 0, -1 after --help, or an exit status. */
static int parse_args(int argc, char **argv, OptionCommand command, int positional, CliArgs *a)
{
    memset(a, 0, sizeof(*a));
    options_command_defaults(&a->command);
    const char *name = option_command_names[command];
    for (int i = 1; i < argc; i++) {
        const char *arg = argv[i];
        if (arg[0] != '-' || strcmp(arg, "-") == 0) {
            if (a->positional_count == positional) {
                return fail_option("%s: unexpected argument '%s'", name, arg);
            }
            a->positional[a->positional_count++] = arg;
            continue;
        }
        const OptionField *field = options_find_flag(command, arg);
        if (!field) {
            const char *names[OPTION_FLAG_NAMES];
            const char *hint = diag_closest(arg, names, options_flags(command, names));
            return fail_option("%s: unknown option '%s'%s%s%s", name, arg,
                               hint ? " (did you mean '" : "", hint ? hint : "",
                               hint ? "'?)" : "");
        }
        const char *value = NULL;
        if (field->type != OPTION_SWITCH) {
            if (i + 1 == argc) {
                return fail_option("option %s needs a value", arg);
            }
            value = argv[++i];
        }
        int status = parse_flag(a, field, value);
        if (status != 0) {
            return status;
        }
        if (a->command.help) {
            print_help(name);
            return -1;
        }
    }
    return 0;
}

/* Parse `tristim render ...`: parse_args, then the arguments that go together. */
static int parse_render_args(int argc, char **argv, CliArgs *a)
{
    int status = parse_args(argc, argv, OPTION_COMMAND_RENDER, 1, a);
    if (status != 0) {
        return status;
    }
    if (a->positional_count == 0) {
        return fail_option("no scene file given");
    }
    if ((a->command.curve != NULL) != (a->command.reference != NULL)) {
        return fail_option("--curve and --reference go together");
    }
    return 0;
}

/* ---- progress ------------------------------------------------------------------------------ */

/* The live progress line on stderr (a terminal, without --quiet). */
static void on_progress(const RenderProgress *p, void *user)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    char text[512];
    progress_redraw(user, p, (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec, text, sizeof(text));
    fputs(text, stderr);
    fflush(stderr);
}

/* A warning of the running render (a failed checkpoint save), on its own line below any
 * progress line, which the next pass redraws. */
static void on_warning(const char *text, void *user)
{
    ProgressLine *line = user;
    if (line->last_length > 0) {
        fputc('\n', stderr);
        line->last_length = 0;
    }
    fprintf(stderr, "tristim: warning: %s\n", text);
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

/* Everything a render command holds (zeroed first); released by render_command_free. */
typedef struct RenderCommand {
    const CliArgs *cli;
    const char *scene_path;
    char output[4096];
    char data_dir[4096];
    Scene *scene;
    RenderContext *ctx;
    RenderOptions options;
    RenderHooks hooks;
    ErrorCurve *curve;
    ProgressLine progress;
    Image image;
    RenderStats stats;
    RenderState resume;         /* --resume's state (empty without it) */
} RenderCommand;

static void render_command_free(RenderCommand *cmd)
{
    render_state_free(&cmd->resume);
    error_curve_destroy(cmd->curve);
    image_free(&cmd->image);
    render_context_destroy(cmd->ctx);
    scene_destroy(cmd->scene);
}

/* Load the scene, resolve the options, open the context, the error curve and the checkpoint to
 * resume: every input error is found before any time is spent rendering or any file is
 * written (the options themselves are checked by render_image, or here for --dry-run). */
static bool render_command_prepare(RenderCommand *cmd, Diag *diag)
{
    const CliArgs *cli = cmd->cli;
    const CommandOptions *c = &cli->command;
    if (c->output) {
        snprintf(cmd->output, sizeof(cmd->output), "%s", c->output);
    } else {
        default_output(cmd->scene_path, cmd->output, sizeof(cmd->output));
    }
    if (!datadir_find(cmd->data_dir, sizeof(cmd->data_dir), diag) ||
        !(cmd->scene = scene_load(cmd->scene_path, cmd->data_dir, diag))) {
        return false;
    }
    print_warnings(diag);
    diag_init(diag);
    render_options_resolve(&cmd->options, cmd->scene, &cli->render);
    if (!(cmd->ctx = render_context_create(cmd->data_dir, c->threads, diag)) ||
        (c->dry_run && !render_validate(cmd->ctx, cmd->scene, &cmd->options, diag)) ||
        !atomic_check_writable(cmd->output, diag) ||
        (c->png && !atomic_check_writable(c->png, diag))) {
        return false;
    }
    if (c->curve) {
        cmd->curve = error_curve_create(c->curve, c->reference, cmd->scene, cmd->options.width,
                                        cmd->options.height, diag);
        if (!cmd->curve) {
            return false;
        }
        error_curve_hooks(cmd->curve, c->curve_every_s, &cmd->hooks);
    }
    if (c->checkpoint || c->resume) {
        cmd->hooks.build_hash = render_state_program_hash();
    }
    if (c->checkpoint) {
        if (!atomic_check_writable(c->checkpoint, diag)) {
            return false;
        }
        cmd->hooks.checkpoint_path = c->checkpoint;
        cmd->hooks.checkpoint_every_s = c->checkpoint_every_s;
    }
    if (c->resume) {
        if (!render_state_load(&cmd->resume, c->resume, &cmd->options, cmd->scene->source_hash,
                               cmd->hooks.build_hash, diag)) {
            return false;
        }
        cmd->hooks.resume = &cmd->resume;
    }
    return true;
}

static bool render_command_run(RenderCommand *cmd, Diag *diag)
{
    cmd->progress = (ProgressLine){-1.0, 0};
    if (!cmd->cli->command.quiet && isatty(STDERR_FILENO)) {
        cmd->hooks.progress = on_progress;
        cmd->hooks.progress_user = &cmd->progress;
    }
    cmd->hooks.stop = &interrupted;
    cmd->hooks.warning = on_warning;
    cmd->hooks.warning_user = &cmd->progress;
    signal(SIGINT, on_stop_signal);
    signal(SIGTERM, on_stop_signal);
    bool rendered = render_image(cmd->ctx, cmd->scene, &cmd->options, &cmd->hooks, &cmd->image,
                                 &cmd->stats, diag);
    signal(SIGINT, SIG_DFL);
    signal(SIGTERM, SIG_DFL);
    if (cmd->progress.last_length > 0) {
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
    const char *png = cmd->cli->command.png;
    char summary[1024];
    progress_format_summary(&cmd->options, &cmd->stats, summary, sizeof(summary));
    fprintf(stderr, "tristim: %s: %s -> %s%s%s\n", cmd->scene_path, summary, cmd->output,
            png ? ", " : "", png ? png : "");
    if (cmd->stats.counters.nonfinite > 0) {
        fprintf(stderr, "tristim: warning: %llu samples with NaN or Inf values were dropped\n",
                (unsigned long long)cmd->stats.counters.nonfinite);
    }
}

/* --explain-wavelengths: auto's table on stdout (or why there is none), then the render's
 * counted work priced by auto's cost model. */
static void explain_wavelengths(const RenderCommand *cmd)
{
    const WlAutoReport *report = &cmd->stats.wavelengths_auto;
    char text[4096];
    if (report->count == 0) {
        options_format_value(&cmd->options, OPT_WAVELENGTHS, text, sizeof(text));
        printf("wavelengths %s: a fixed mode, nothing was chosen (--wavelengths auto "
               "chooses)\n", text);
    } else {
        wl_auto_format_table(report, text, sizeof(text));
        fputs(text, stdout);
    }
    WlCosts costs = wl_auto_costs(cmd->options.auto_lane_cost);
    WlWork work = wl_auto_work(&cmd->stats.counters, cmd->stats.primitives);
    wl_auto_format_work(&costs, &work, cmd->stats.cpu_seconds, text, sizeof(text));
    fputs(text, stdout);
}

/* --dry-run: every option's value and origin, one per line, on stdout. */
static void print_resolved(const RenderCommand *cmd)
{
    char listing[16384];
    options_format_resolved(&cmd->options, listing, sizeof(listing));
    printf("%s: %s, nothing rendered (--dry-run)\n%s", cmd->scene_path, cmd->output, listing);
}

static int run_render(const CliArgs *cli)
{
    Diag diag;
    diag_init(&diag);
    RenderCommand cmd;
    memset(&cmd, 0, sizeof(cmd));
    cmd.cli = cli;
    cmd.scene_path = cli->positional[0];
    const CommandOptions *c = &cli->command;
    int status = 0;
    RenderMeta meta;
    if (!render_command_prepare(&cmd, &diag) ||
        (!c->dry_run && !render_command_run(&cmd, &diag))) {
        status = report(&diag);
    } else if (c->dry_run) {
        print_resolved(&cmd);
    } else if (cmd.stats.stopped && cmd.stats.passes == 0) {
        fprintf(stderr, "tristim: %s: stopped by %s before the first whole %s: no image "
                "written\n", cmd.scene_path, interrupted == SIGINT ? "SIGINT" : "SIGTERM",
                cmd.options.integrator == INTEGRATOR_PPM ? "pass" : "sample per pixel");
        status = 128 + (int)interrupted;
    } else {
        render_meta_init(&meta, cmd.scene, &cmd.options, &cmd.stats);
        if (!exr_write(cmd.output, &cmd.image, &meta.meta, &diag) ||
            (c->png && !png_write_preview(c->png, &cmd.image, c->exposure, c->tonemap, &diag))) {
            status = report(&diag);
        } else {
            render_command_summary(&cmd);
            if (c->explain_wavelengths) {
                explain_wavelengths(&cmd);
            }
            if (cmd.stats.stopped && interrupted) {
                status = 128 + (int)interrupted;
            } else if (cmd.stats.checkpoint_failures > 0) {
                status = EXIT_CHECKPOINT;
            }
        }
    }
    render_command_free(&cmd);
    return status;
}

/* ---- the compare command ------------------------------------------------------------------- */

/* `tristim compare ...`: parse_args, then the rectangles of --region into `regions`. */
static int parse_compare_args(int argc, char **argv, CliArgs *cli, CmpRect *regions)
{
    int status = parse_args(argc, argv, OPTION_COMMAND_COMPARE, 2, cli);
    if (status != 0) {
        return status;
    }
    if (cli->positional_count < 2) {
        return fail_option("compare needs IMAGE.exr and REFERENCE.exr");
    }
    for (int r = 0; r < cli->command.regions.count; r++) {
        char why[256];
        if (!cmp_parse_rect(cli->command.regions.items[r], &regions[r], why, sizeof(why))) {
            return fail_option("--region: %s", why);
        }
    }
    return 0;
}

/* The whole image, the --region rectangles, then the scene's regions; all checked. */
static bool compare_rects(const CommandOptions *c, const CmpRect *regions, const Image *image,
                          CmpRect *rects, int *count, Diag *diag)
{
    *count = 0;
    rects[(*count)++] = cmp_full_rect(image->width, image->height);
    for (int r = 0; r < c->regions.count; r++) {
        rects[(*count)++] = regions[r];
    }
    if (c->regions_from) {
        char data_dir[4096];
        Scene *scene = NULL;
        if (!datadir_find(data_dir, sizeof(data_dir), diag) ||
            !(scene = scene_load(c->regions_from, data_dir, diag))) {
            return false;
        }
        *count += cmp_scene_regions(scene, image->width, image->height, rects + *count,
                                    OPTION_LIST_MAX);
        scene_destroy(scene);
    }
    for (int r = 0; r < *count; r++) {
        if (!cmp_check_rect(&rects[r], image->width, image->height, diag)) {
            return false;
        }
    }
    return true;
}

static int run_compare(const CliArgs *cli, const CmpRect *regions)
{
    const char *image_path = cli->positional[0];
    const char *reference_path = cli->positional[1];
    const CommandOptions *c = &cli->command;
    Diag diag;
    diag_init(&diag);
    Image image = {0, 0, NULL};
    Image reference = {0, 0, NULL};
    CmpRect rects[OPTION_LIST_MAX * 2 + 1];
    int count = 0;
    int status = 0;
    if (!exr_read(image_path, &image, &diag) || !exr_read(reference_path, &reference, &diag) ||
        !cmp_check_sizes(&image, &reference, image_path, reference_path, &diag) ||
        (c->error_map && !atomic_check_writable(c->error_map, &diag)) ||
        !compare_rects(c, regions, &image, rects, &count, &diag) ||
        (c->error_map && !emap_write(c->error_map, &image, &reference, c->error_max, &diag))) {
        status = report(&diag);
    } else {
        render_meta_check_comparison(image_path, reference_path, &diag);
        if (c->json) {
            CmpWavelengths wavelengths;
            render_meta_read_wavelengths(image_path, &wavelengths);
            cmp_write_json(stdout, image_path, reference_path, &image, &reference, rects, count,
                           &wavelengths);
        } else {
            cmp_write_table(stdout, image_path, reference_path, &image, &reference, rects,
                            count);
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
        if (options_find_flag(OPTION_COMMAND_MERGE, argv[i])) {   /* its one flag: --help */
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
        printf("tristim %s, rendering version %d (Embree 3, OpenEXR 3 C API, FLANN, libyaml, "
               "libpng, Assimp)\n",
               TRISTIM_VERSION, TRISTIM_RENDERING_VERSION);
        return 0;
    }
    if (strcmp(argv[1], "render") == 0) {
        CliArgs cli;
        int status = parse_render_args(argc - 1, argv + 1, &cli);
        if (status != 0) {
            return status < 0 ? 0 : status;
        }
        return run_render(&cli);
    }
    if (strcmp(argv[1], "compare") == 0) {
        CliArgs cli;
        CmpRect regions[OPTION_LIST_MAX];
        int status = parse_compare_args(argc - 1, argv + 1, &cli, regions);
        if (status != 0) {
            return status < 0 ? 0 : status;
        }
        return run_compare(&cli, regions);
    }
    if (strcmp(argv[1], "merge") == 0) {
        return run_merge(argc - 1, argv + 1);
    }
    fprintf(stderr, "tristim: error: unknown command '%s'\n%s", argv[1], USAGE);
    return EXIT_INPUT;
}
