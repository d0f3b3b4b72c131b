/* options: every render setting and every flag of the tristim commands, declared once — one
 * table of fields (YAML key under `render:`, command-line flag, type, limits, allowed names,
 * default, help line) that the scene loader, the command line, the defaults, validation and the
 * option part of `--help` all iterate over. Its first OPTION_COUNT rows are the render settings
 * (RenderOptions); the rest are the commands' own (CommandOptions: render's outputs, preview,
 * checkpoint file, error curve and what it prints; compare's regions and error map; --help),
 * flags without a scene key.
 *
 * Contract: RenderOptions is plain data owned by the caller, and holds only the table's values
 * (what --dry-run prints and a checkpoint's identity hashes); a render's wiring (callbacks, the
 * stop flag, the checkpoint file) travels beside it in RenderHooks (render_hooks.h). An OptionSet
 * is a partial set of values (what one source gave: the scene's render: block, or the command line)
 * with the origin of each; options_resolve turns the defaults plus a set into complete
 * RenderOptions. Every value is parsed from text by one function per type, so a scene file and the
 * command line accept exactly the same values with the same limits; errors name their source (the
 * scene node's file:line:col, or the flag). The table is constant and the module keeps no state:
 * everything here is thread-safe. Adding an option is an OptionId, a RenderOptions (or
 * CommandOptions) member and one row in options.c's table, plus the code that uses the value: the
 * scene key, the flag, the limits, the default, the messages and --help follow from the row.
 */
#ifndef SRC_OPTIONS_H
#define SRC_OPTIONS_H

#include <stddef.h>

#include "common.h"
#include "spectrum.h"

struct Diag;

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
    PPM_DIRECT_SAMPLE,   /* sampled at each hit point as pt samples a vertex (a light sample
                            and a BSDF sample, MIS); photons count from their second vertex on
                            (as SPPM in pbrt-v4): no radius blur of direct light */
    PPM_DIRECT_PHOTONS,  /* every photon, the first vertex included (Hachisuka et al. 2008) */
    PPM_DIRECT_COUNT
} PpmDirect;

extern const char *const ppm_direct_names[PPM_DIRECT_COUNT];

/* How photon mapping estimates a caustic on a surface the camera sees directly (a photon that
 * reached a diffuse surface through specular surfaces only). */
typedef enum PpmCaustics {
    PPM_CAUSTICS_CONNECT,  /* the photon is connected to the camera (one shadow ray) and added
                              to the pixel its position projects into; the hit points seen
                              directly leave such photons out of their gathers */
    PPM_CAUSTICS_GATHER,   /* every hit point gathers every photon (Hachisuka et al. 2008) */
    PPM_CAUSTICS_COUNT
} PpmCaustics;

extern const char *const ppm_caustics_names[PPM_CAUSTICS_COUNT];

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

/* How the preview PNG maps linear sRGB to 8 bits (png_write_preview). */
typedef enum ToneMap {
    TONEMAP_CLAMP,     /* linear sRGB x 2^exposure, clipped to [0, 1] */
    TONEMAP_REINHARD,  /* Reinhard et al. 2002 photographic operator on luminance, key
                          0.18 x 2^exposure, brightest pixel to white */
    TONEMAP_COUNT
} ToneMap;

extern const char *const tonemap_names[TONEMAP_COUNT];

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
    OPT_PPM_CAUSTICS,
    OPT_PPM_INDEX,
    OPT_PPM_LOOKUP,
    OPT_AUTO_LANE_COST,
    OPTION_COUNT,                /* the render settings end here */
    /* the commands' own: CommandOptions */
    OPT_OUTPUT = OPTION_COUNT,
    OPT_PNG,
    OPT_EXPOSURE,
    OPT_TONEMAP,
    OPT_THREADS,
    OPT_DRY_RUN,
    OPT_CHECKPOINT,
    OPT_CHECKPOINT_EVERY,
    OPT_RESUME,
    OPT_REFERENCE,
    OPT_CURVE,
    OPT_CURVE_EVERY,
    OPT_QUIET,
    OPT_EXPLAIN_WAVELENGTHS,
    OPT_HELP,
    OPT_REGION,
    OPT_REGIONS_FROM,
    OPT_ERROR_MAP,
    OPT_ERROR_MAX,
    OPT_JSON,
    OPT_COMPARE_HELP,
    OPT_MERGE_HELP,
    OPTION_ROW_COUNT             /* every row */
} OptionId;

/* The tristim commands whose flags the table holds. */
typedef enum OptionCommand {
    OPTION_COMMAND_RENDER,       /* the render settings and the render command's own */
    OPTION_COMMAND_COMPARE,
    OPTION_COMMAND_MERGE,
    OPTION_COMMAND_COUNT
} OptionCommand;

extern const char *const option_command_names[OPTION_COMMAND_COUNT];   /* "render", ... */

/* The --help sections, each one command's, in the order they are printed. */
typedef enum OptionSection {
    OPTION_SECTION_OUTPUT,
    OPTION_SECTION_CHECKPOINTS,
    OPTION_SECTION_SAMPLING,
    OPTION_SECTION_PHOTONS,
    OPTION_SECTION_ERROR,
    OPTION_SECTION_OTHER,
    OPTION_SECTION_COMPARE,
    OPTION_SECTION_MERGE,
    OPTION_SECTION_COUNT
} OptionSection;

/* Each section's heading: "render: sampling (each overrides the scene's render: block)". */
extern const char *const option_section_names[OPTION_SECTION_COUNT];

/* The command a section's flags belong to. */
OptionCommand options_section_command(OptionSection section);

/* The texts of a flag given any number of times (compare's --region), in order. */
#define OPTION_LIST_MAX 64
typedef struct OptionTextList {
    const char *items[OPTION_LIST_MAX];
    int count;
} OptionTextList;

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

typedef struct RenderOptions {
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
    PpmCaustics ppm_caustics;
    PpmIndex ppm_index;
    PpmLookup ppm_lookup;
    double auto_lane_cost;      /* wavelengths auto: ns per lane shaded; 0 = the measured
                                   constant WL_AUTO_COST_LANE_NS (wl_auto.h) */
    OptionOrigin origin[OPTION_COUNT];  /* where each value came from (error messages only) */
} RenderOptions;

/* The commands' own options (rows OPTION_COUNT.. of the table): where render's image goes, the
 * preview, the checkpoint file, the error curve and what it prints; compare's regions and error
 * map; --help. Plain data; the texts are borrowed from the command line. */
typedef struct CommandOptions {
    const char *output;         /* the EXR; NULL: the scene file's name with .exr */
    const char *png;            /* the preview; NULL: none */
    float exposure;             /* the preview's, in stops */
    ToneMap tonemap;
    int threads;                /* worker threads; 0: one per core */
    bool dry_run;               /* check and print the options, render nothing */
    const char *checkpoint;     /* the checkpoint file to save, or NULL */
    double checkpoint_every_s;  /* seconds of rendering between saves */
    const char *resume;         /* the checkpoint file to continue, or NULL */
    const char *reference;      /* the image the error curve measures against, or NULL */
    const char *curve;          /* the error curve's CSV file, or NULL */
    double curve_every_s;       /* seconds of rendering between its rows */
    bool quiet;                 /* no progress line */
    bool explain_wavelengths;   /* print --wavelengths auto's table after the render */
    bool help;                  /* any command's --help */
    /* compare */
    OptionTextList regions;     /* --region NAME=x0,y0,x1,y1 texts (cmp_parse_rect reads them) */
    const char *regions_from;   /* a scene whose regions: are measured too, or NULL */
    const char *error_map;      /* the error map's PNG, or NULL */
    double error_max;           /* the map's scale; 0: the largest pixel error */
    bool json;
} CommandOptions;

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
    OPTION_TEXT,         /* const char *, any text (a path), borrowed from the source */
    OPTION_TEXT_LIST,    /* OptionTextList: each time the flag is given, its text is appended */
    OPTION_SWITCH,       /* bool, set by the flag alone: it takes no value */
    OPTION_TYPE_COUNT
} OptionType;

typedef struct OptionField {
    OptionId id;
    const char *scene_path;     /* where a scene gives it: "render.spp" (key spp of the render:
                                   block), "camera.resolution" (no render: key); NULL for the
                                   command's own */
    const char *flag;           /* command-line flag, "--spp" */
    const char *alias;          /* its short form, "-o", or NULL */
    const char *metavar;        /* the value in --help: "N", "SEC"; NULL for a switch */
    OptionType type;
    size_t offset;              /* of the value in RenderOptions, or for rows from OPTION_COUNT
                                   on in CommandOptions */
    bool is_double;             /* OPTION_NUMBER stored as double (else float) */
    double min, max;            /* numeric limits (for a range: of each end) */
    bool min_open, max_open;    /* exclusive ends */
    const char *what;           /* what a value is, in messages: "integrator" */
    const char *const *names;   /* OPTION_CHOICE: the allowed names, by enum value */
    int name_count;
    const char *default_text;   /* parsed like user input by options_defaults (and
                                   options_command_defaults); NULL: none */
    OptionSection section;      /* --help section */
    const char *help;           /* --help text; may hold '\n' for continuation lines */
} OptionField;

/* The table, OPTION_ROW_COUNT rows in OptionId order. */
const OptionField *options_field(OptionId id);

/* The field's key under render: in a scene file (its scene_path after "render."), or NULL when
 * a scene gives it elsewhere. */
const char *options_key(const OptionField *field);

/* The field with this YAML key, or `command`'s with this flag or alias, or NULL. */
const OptionField *options_find_key(const char *key);
const OptionField *options_find_flag(OptionCommand command, const char *flag);

/* Fill `out` with every YAML key (OPTION_COUNT entries at least), or every flag and alias of
 * `command` (OPTION_FLAG_NAMES entries at least), in table order, for key checks and "did you
 * mean" hints; returns how many. */
#define OPTION_FLAG_NAMES (2 * OPTION_ROW_COUNT)
int options_keys(const char **out);
int options_flags(OptionCommand command, const char **out);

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
 * (a quoted number in YAML). `field` is not a text or a switch, which take any text or none. */
void options_expected(const OptionField *field, int part, char *out, size_t cap);

/* Parse the value of one of the command's own fields (id >= OPTION_COUNT) into `command`: `text`
 * as options_parse reads it, or NULL for a switch, which it sets. */
bool options_parse_command(CommandOptions *command, const OptionField *field, const char *text,
                           OptionError *error);

/* Copy into `dst` every field `src` gives (src wins). */
void options_overlay(OptionSet *dst, const OptionSet *src);

/* The table's defaults, every origin OPTION_FROM_DEFAULT. */
void options_defaults(RenderOptions *options);

/* The defaults of the command's own fields (paths NULL, switches off). */
void options_command_defaults(CommandOptions *command);

/* Defaults, then the fields `set` gives. A time limit given without a sample (pass) count
 * means no sample (pass) limit rather than the default count. Width and height keep the
 * defaults' 0 unless the set gives a resolution (a scene's always does: camera.resolution). */
void options_resolve(const OptionSet *set, RenderOptions *options);

/* Check every field against its limits, and that the render has a sample (pass) or time
 * limit. Errors are located at the offending value's origin. */
bool options_check(const RenderOptions *options, struct Diag *diag);

/* Record an input error about field `id`, located at its origin: "file:line:col: error:
 * render.spp: text" for a scene value, "error: --spp: text" for a flag. Returns false. */
bool options_error(struct Diag *diag, const RenderOptions *options, OptionId id,
                   const char *fmt, ...) __attribute__((format(printf, 4, 5)));

/* The option part of `command`'s --help: its rows, one section per heading in OptionSection
 * order, flags aligned, into `out` (always NUL-terminated). Returns the length the full text
 * needs (excluding the NUL). */
size_t options_format_help(OptionCommand command, char *out, size_t cap);

/* Format field `id`'s value (id < OPTION_COUNT) from `options` as a user would write it
 * ("tristimulus:1", "380:780", "0.7"). */
void options_format_value(const RenderOptions *options, OptionId id, char *out, size_t cap);

/* --dry-run's listing: every setting's scene path, value and origin (the scene node's
 * file:line:col, the flag, or "default"), one indented line each, into `out` (always
 * NUL-terminated). */
void options_format_resolved(const RenderOptions *options, char *out, size_t cap);

/* The same with every number exact (floats with 9 significant digits, doubles with 17), so
 * two texts are equal exactly when the values are: what checkpoints and merges compare. */
void options_format_exact(const RenderOptions *options, OptionId id, char *out, size_t cap);

/* Whether field `id` is one of the integrator's (`pt` has no pass or photon fields, `ppm` no
 * sample fields): the others do not affect its image. */
bool options_applies(IntegratorKind integrator, OptionId id);

#endif
