/* options: every render setting, declared once — one RenderOptions struct and one table of
 * fields (YAML key under `render:`, command-line flag, type, limits, allowed names, default,
 * help line) that the scene loader, the command line, the defaults, validation and the option
 * part of `--help` all iterate over.
 *
 * Contract: RenderOptions is plain data owned by the caller. An OptionSet is a partial set of
 * values (what one source gave: the scene's render: block, or the command line) with the origin
 * of each; options_resolve turns the defaults plus a set into complete RenderOptions. Every
 * value is parsed from text by one function per type, so a scene file and the command line
 * accept exactly the same values with the same limits; errors name their source (the scene
 * node's file:line:col, or the flag). The table is constant and the module keeps no state:
 * everything here is thread-safe. Adding an option is an OptionId, a RenderOptions member and
 * one row in options.c's table, plus the code that uses the value: the scene key, the flag, the
 * limits, the default, the messages and --help follow from the row.
 */
#ifndef SRC_OPTIONS_H
#define SRC_OPTIONS_H

#include <signal.h>
#include <stddef.h>

#include "common.h"
#include "spectrum.h"

struct Diag;
struct Image;

typedef enum IntegratorKind {
    INTEGRATOR_PT,     /* path tracing with NEE + MIS */
    INTEGRATOR_PPM,    /* progressive photon mapping (Hachisuka, Ogaki and Jensen 2008) */
    INTEGRATOR_KIND_COUNT
} IntegratorKind;

extern const char *const integrator_names[INTEGRATOR_KIND_COUNT];

/* How the photon-mapping gather radius shrinks. */
typedef enum RadiusSchedule {
    RADIUS_PROGRESSIVE,  /* per pixel: R <- R sqrt((N + alpha M) / (N + M)) (Hachisuka 2008) */
    RADIUS_GLOBAL,       /* one radius per pass, r_i = r_1 i^((alpha - 1) / 2), every pass an
                            independent estimate (Knaus and Zwicker 2011): mergeable passes */
    RADIUS_SCHEDULE_COUNT
} RadiusSchedule;

extern const char *const radius_schedule_names[RADIUS_SCHEDULE_COUNT];

/* Where photon mapping's direct light at the hit points comes from. */
typedef enum PpmDirect {
    PPM_DIRECT_SAMPLE,   /* light sampling at each hit point; photons count from their second
                            vertex on (as SPPM in pbrt-v4): no radius blur of direct light */
    PPM_DIRECT_PHOTONS,  /* every photon, the first vertex included (Hachisuka et al. 2008) */
    PPM_DIRECT_COUNT
} PpmDirect;

extern const char *const ppm_direct_names[PPM_DIRECT_COUNT];

/* Which set of a photon-mapping pass is indexed (ppm.c): the hit points, which photons look up
 * as they are traced (no photon records), or the photon records, which each hit point looks up
 * after the photon pass. auto: the hit points when a pass traces at least 64 photons a pixel
 * (PPM_HIT_INDEX_PHOTONS), the photon records otherwise (ppm.c's index_hit_points). The images
 * agree up to rounding. */
typedef enum PpmIndex {
    PPM_INDEX_AUTO,
    PPM_INDEX_HIT_POINTS,
    PPM_INDEX_PHOTONS,
    PPM_INDEX_COUNT
} PpmIndex;

extern const char *const ppm_index_names[PPM_INDEX_COUNT];

/* How photon mapping searches either index (ppm_gather.c's photon lookup, ppm_deposit.c's hit
 * grid): the hash grids, or FLANN's exact kd-trees (photon_lookup.h's PlookKind). Both give the
 * same answers in the same order: the images are bit-identical. */
typedef enum PpmLookup {
    PPM_LOOKUP_GRID,
    PPM_LOOKUP_FLANN,
    PPM_LOOKUP_COUNT
} PpmLookup;

extern const char *const ppm_lookup_names[PPM_LOOKUP_COUNT];

/* Image size limits, shared by camera.resolution and --resolution. */
#define OPTIONS_MAX_SIDE 32768
#define OPTIONS_MAX_PIXELS ((int64_t)1 << 27)

/* One per table row, in table order. */
typedef enum OptionId {
    OPT_INTEGRATOR,
    OPT_WAVELENGTHS,
    OPT_WAVELENGTH_SEQUENCE,
    OPT_RANGE,
    OPT_SPP,
    OPT_FIRST_SAMPLE,
    OPT_TIME,
    OPT_MAX_DEPTH,
    OPT_SEED,
    OPT_SAMPLER,
    OPT_RESOLUTION,
    OPT_PASSES,
    OPT_FIRST_PASS,
    OPT_PHOTONS,
    OPT_ALPHA,
    OPT_RADIUS,
    OPT_RADIUS_ADAPT,
    OPT_RADIUS_SCHEDULE,
    OPT_PPM_DIRECT,
    OPT_PPM_INDEX,
    OPT_PPM_LOOKUP,
    OPT_AUTO_LANE_COST,
    OPTION_COUNT
} OptionId;

/* Where a value came from, for error messages. */
typedef enum OptionSource {
    OPTION_FROM_DEFAULT,   /* the table's default (or an embedding program's assignment) */
    OPTION_FROM_SCENE,     /* a scene file node: `loc` */
    OPTION_FROM_FLAG,      /* the command line: the field's flag */
    OPTION_SOURCE_COUNT
} OptionSource;

typedef struct OptionOrigin {
    OptionSource source;
    SrcLoc loc;                 /* OPTION_FROM_SCENE: the value's node */
} OptionOrigin;

/* Snapshot passed to the progress callback after every pass. */
typedef struct RenderProgress {
    int passes_done;            /* samples per pixel (pt) or passes (ppm) so far */
    int passes_total;           /* 0 when only a time limit bounds the render */
    double elapsed_s;
    double time_limit_s;        /* 0 when none */
    double samples_per_s;       /* camera samples (eye paths) per second so far */
    double photons_per_s;       /* photons emitted per second (ppm; 0 for pt) */
} RenderProgress;

typedef void (*RenderProgressFn)(const RenderProgress *progress, void *user);

/* The current estimate, handed to the estimate callback (RenderOptions.checkpoint) between
 * passes to measure the error against a reference while rendering. Not the checkpoint *file*
 * (--checkpoint, RenderOptions.state_path), which holds the render's state for a resume. */
typedef struct RenderCheckpoint {
    int passes;                 /* samples per pixel (pt) or passes (ppm) so far */
    double seconds;             /* rendering time so far; time spent in checkpoints excluded */
    const struct Image *image;  /* mean XYZ per pixel so far (valid during the call only) */
    bool last;                  /* the render ends after this call */
} RenderCheckpoint;

typedef void (*RenderCheckpointFn)(const RenderCheckpoint *checkpoint, void *user);

struct RenderState;

/* What the estimate callback's owner keeps in a checkpoint file (the error curve's rows so
 * far), so a resumed render goes on writing the same output: save appends sections to `state`
 * (render_state.h), load reads them back (false with a Diag input error when they are missing
 * or do not fit). */
typedef void (*RenderStateSaveFn)(struct RenderState *state, void *user);
typedef bool (*RenderStateLoadFn)(const struct RenderState *state, void *user,
                                  struct Diag *diag);

typedef struct RenderOptions {
    /* ---- values of the table's fields ---- */
    IntegratorKind integrator;
    WavelengthMode wavelengths;
    WavelengthSequence sequence;  /* where each bundle's uniforms come from */
    float range_lo, range_hi;   /* nm */
    int spp;                    /* samples per pixel; 0 = no sample limit (needs time_s) */
    int first_sample;           /* pt: render samples [first_sample, first_sample + spp) of each
                                   pixel's sequence */
    double time_s;              /* seconds; 0 = no time limit */
    int max_depth;              /* surface interactions per path, >= 1 */
    uint64_t seed;
    SamplerKind sampler;        /* where a path's numbers come from (sampler.h) */
    int width, height;          /* output resolution */
    /* ppm */
    int passes;                 /* passes; 0 = no pass limit (needs time_s) */
    int first_pass;             /* render passes [first_pass, first_pass + passes) (global
                                   radius schedule only) */
    int64_t photons;            /* photons emitted per pass, >= 1 */
    float alpha;                /* radius reduction, (0, 1) */
    float radius;               /* initial gather radius in scene units; 0 = derived */
    float radius_adapt;         /* derived radius: a pixel's first gather holds at most this
                                   many times the median pixel's photons (ppm.c); 0 = the
                                   footprint radius everywhere */
    RadiusSchedule radius_schedule;
    PpmDirect ppm_direct;
    PpmIndex ppm_index;
    PpmLookup ppm_lookup;
    double auto_lane_cost;      /* wavelengths auto: ns per lane shaded; 0 = the measured
                                   constant WL_AUTO_COST_LANE_NS (wl_auto.h) */
    OptionOrigin origin[OPTION_COUNT];  /* where each value came from (error messages only) */

    /* ---- set by the program, not by a scene or a flag ---- */
    int pixel_step;             /* pt, > 1: only the pixels (s/2 + s i, s/2 + s j) of the width x
                                   height frame, s = pixel_step, into an image of as many (the
                                   pilot of wavelengths auto: real pixels at a render's sample
                                   count, at a fraction of its cost); 0 or 1: every pixel */
    RenderProgressFn progress;  /* may be NULL */
    void *progress_user;
    RenderCheckpointFn checkpoint;  /* the estimate callback (error curves), may be NULL: called
                                       after the first pass, then once at least
                                       checkpoint_every_s seconds of rendering have passed since
                                       the last call, and after the last pass */
    void *checkpoint_user;
    double checkpoint_every_s;
    RenderStateSaveFn checkpoint_save;  /* may be NULL: the estimate callback's own state in */
    RenderStateLoadFn checkpoint_load;  /* a checkpoint file (both get checkpoint_user) */
    const volatile sig_atomic_t *stop;  /* non-zero: stop. Without a state (state_path or
                                           resume) the current pass finishes; with one it is
                                           abandoned at once and the state of the last whole
                                           pass kept (a pass may take minutes) */

    /* ---- the checkpoint file: the render's whole state, to resume it (render_state.h) ---- */
    const char *state_path;     /* NULL, or where to save the state (atomically): after the
                                   first pass, every state_every_s seconds of rendering, and at
                                   the end (the last pass, a time limit or a stop) */
    double state_every_s;
    const struct RenderState *resume;  /* NULL, or a state loaded by render_state_load: the
                                          render continues from it (borrowed) */
    uint64_t scene_hash;        /* the scene file's source_hash (render_options_resolve) */
    uint64_t build_hash;        /* identifies the program (main: a hash of its executable; 0 =
                                   unknown): a checkpoint resumes only in the build that wrote
                                   it, since another build may round differently */
} RenderOptions;

/* What one source gave: values (in `values`) for the fields marked in `given`. */
typedef struct OptionSet {
    bool given[OPTION_COUNT];
    RenderOptions values;
} OptionSet;

/* How a field's value is written and stored. */
typedef enum OptionType {
    OPTION_INT,          /* int; limits [min, max] */
    OPTION_INT64,        /* int64_t; limits [min, max] */
    OPTION_SEED,         /* uint64_t, any value in [0, 2^64 - 1] */
    OPTION_NUMBER,       /* float or double (see is_double); limits with open/closed ends */
    OPTION_CHOICE,       /* an enum stored as int: one of `names` */
    OPTION_WAVELENGTHS,  /* WavelengthMode, as wl_mode_parse reads it */
    OPTION_RANGE,        /* two floats lo < hi, each within the number limits: YAML [lo, hi],
                            command line A:B */
    OPTION_RESOLUTION,   /* two ints width, height within OPTIONS_MAX_SIDE/PIXELS: command line
                            WxH (a scene gives it as camera.resolution) */
    OPTION_TYPE_COUNT
} OptionType;

typedef struct OptionField {
    OptionId id;
    const char *scene_path;     /* where a scene gives it: "render.spp" (key spp of the render:
                                   block), "camera.resolution" (no render: key) */
    const char *flag;           /* command-line flag, "--spp" */
    const char *metavar;        /* the value in --help: "N", "SEC" */
    OptionType type;
    size_t offset;              /* of the value in RenderOptions */
    bool is_double;             /* OPTION_NUMBER stored as double (else float) */
    double min, max;            /* numeric limits (for a range: of each end) */
    bool min_open, max_open;    /* exclusive ends */
    const char *what;           /* what a value is, in messages: "integrator" */
    const char *const *names;   /* OPTION_CHOICE: the allowed names, by enum value */
    int name_count;
    const char *default_text;   /* parsed like user input by options_defaults; NULL: none */
    const char *section;        /* --help section heading */
    const char *help;           /* --help text; may hold '\n' for continuation lines */
} OptionField;

/* The table, OPTION_COUNT rows in OptionId order. */
const OptionField *options_field(OptionId id);

/* The field's key under render: in a scene file (its scene_path after "render."), or NULL when
 * a scene gives it elsewhere. */
const char *options_key(const OptionField *field);

/* The field with this YAML key or this flag, or NULL. */
const OptionField *options_find_key(const char *key);
const OptionField *options_find_flag(const char *flag);

/* Fill `out` (OPTION_COUNT entries at least) with every YAML key (every flag), in table order,
 * for key checks and "did you mean" hints; returns how many. */
int options_keys(const char **out);
int options_flags(const char **out);

/* A parse failure: which part of the value was bad (-1: the value as a whole, 0 or 1: that end
 * of a two-part value) and what was wrong. An expectation leaves the "got ..." to the source,
 * which quotes the found text in its own way. */
typedef struct OptionError {
    int part;
    bool is_expectation;        /* text is what was expected: "expected <text>, got <found>";
                                   otherwise text is the whole message */
    char text[256];
} OptionError;

/* Parse one field's value from text into set->values and mark it given with `origin`.
 * `parts` holds `count` texts: one for every type (a range as "A:B", a resolution as "WxH"),
 * or two for a range given as a sequence of two numbers. Numbers follow the scene format's
 * rules (whole-string strtod, finite, magnitude <= FLT_MAX; integers may be written 1e3). */
bool options_parse(OptionSet *set, const OptionField *field, const char *const *parts,
                   int count, const OptionOrigin *origin, OptionError *error);

/* What a value of `field` (or one end of it, part 0 or 1) must be, as in "expected <this>":
 * "an integer >= 0", "a number in (0, 1)". For sources that reject a text before parsing it
 * (a quoted number in YAML). */
void options_expected(const OptionField *field, int part, char *out, size_t cap);

/* Copy into `dst` every field `src` gives (src wins). */
void options_overlay(OptionSet *dst, const OptionSet *src);

/* The table's defaults, every origin OPTION_FROM_DEFAULT. Callbacks and stop are NULL. */
void options_defaults(RenderOptions *options);

/* Defaults, then the fields `set` gives. A time limit given without a sample (pass) count
 * means no sample (pass) limit rather than the default count. Width and height keep the
 * defaults' 0 unless the set gives a resolution (the caller takes the camera's). */
void options_resolve(const OptionSet *set, RenderOptions *options);

/* Check every field against its limits, and that the render has a sample (pass) or time
 * limit. Errors are located at the offending value's origin. */
bool options_check(const RenderOptions *options, struct Diag *diag);

/* Record an input error about field `id`, located at its origin: "file:line:col: error:
 * render.spp: text" for a scene value, "error: --spp: text" for a flag. Returns false. */
bool options_error(struct Diag *diag, const RenderOptions *options, OptionId id,
                   const char *fmt, ...) __attribute__((format(printf, 4, 5)));

/* The option part of --help: one section per heading, flags aligned, into `out` (always
 * NUL-terminated). Returns the length the full text needs (excluding the NUL). */
size_t options_format_help(char *out, size_t cap);

/* Format field `id`'s value from `options` as a user would write it ("tristimulus:1",
 * "380:780", "0.7"). */
void options_format_value(const RenderOptions *options, OptionId id, char *out, size_t cap);

/* The same with every number exact (floats with 9 significant digits, doubles with 17), so
 * two texts are equal exactly when the values are: what checkpoints and merges compare. */
void options_format_exact(const RenderOptions *options, OptionId id, char *out, size_t cap);

/* Whether field `id` is one of the integrator's (`pt` has no pass or photon fields, `ppm` no
 * sample fields): the others do not affect its image. */
bool options_applies(IntegratorKind integrator, OptionId id);

#endif
