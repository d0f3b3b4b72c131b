/* The options table: defaults, sources, messages, --help, and the limits of every option
 * through both sources — a scene file's render: block and the command line accept exactly the
 * same values (checked end to end through `tristim render --dry-run`). */
#include <criterion/criterion.h>
#include <stdio.h>
#include <string.h>

#include "diag.h"
#include "options.h"
#include "testutil.h"

static OptionOrigin flag_origin(void)
{
    OptionOrigin origin = {OPTION_FROM_FLAG, {NULL, 0, 0}};
    return origin;
}

static bool parse_one(OptionSet *set, OptionId id, const char *text, OptionError *error)
{
    const char *parts[1] = {text};
    OptionOrigin origin = flag_origin();
    return options_parse(set, options_field(id), parts, 1, &origin, error);
}

Test(options, table_rows_are_in_id_order_and_every_source_finds_them)
{
    const char *keys[OPTION_COUNT];
    int key_count = options_keys(keys);
    cr_assert_eq(key_count, OPTION_COUNT - 1, "every option but the resolution has a key");
    int flag_count = 0;
    for (int c = 0; c < OPTION_COMMAND_COUNT; c++) {
        const char *flags[OPTION_FLAG_NAMES];
        flag_count += options_flags((OptionCommand)c, flags);
    }
    cr_assert_eq(flag_count, OPTION_ROW_COUNT + 4, "a flag each, and -o and three -h");
    for (int id = 0; id < OPTION_ROW_COUNT; id++) {
        const OptionField *field = options_field((OptionId)id);
        OptionCommand command = options_section_command(field->section);
        cr_assert_eq(field->id, id);
        cr_assert_eq(options_find_flag(command, field->flag), field);
        if (field->alias) {
            cr_assert_eq(options_find_flag(command, field->alias), field);
        }
        if (options_key(field)) {
            cr_assert_eq(options_find_key(options_key(field)), field);
        }
        bool setting = id < OPTION_COUNT;
        cr_assert_eq(field->scene_path != NULL, setting, "%s", field->flag);
        cr_assert(command == OPTION_COMMAND_RENDER || !setting, "%s", field->flag);
        cr_assert_eq(field->metavar == NULL, field->type == OPTION_SWITCH, "%s", field->flag);
        cr_assert(field->help && field->help[0]);
    }
    cr_assert_null(options_find_key("resolution"), "a scene gives it as camera.resolution");
    cr_assert_null(options_find_key("threads"), "a flag only");
    cr_assert_null(options_find_flag(OPTION_COMMAND_COMPARE, "--spp"), "render's, not compare's");
    cr_assert_eq(options_find_flag(OPTION_COMMAND_COMPARE, "-h")->id, OPT_COMPARE_HELP);
}

Test(options, command_defaults_and_values)
{
    CommandOptions c;
    options_command_defaults(&c);
    cr_assert_null(c.output);
    cr_assert(c.exposure == 0.0f);
    cr_assert_eq(c.tonemap, TONEMAP_CLAMP);
    cr_assert_eq(c.threads, 0, "0: one per core");
    cr_assert(c.checkpoint_every_s == 60.0 && c.curve_every_s == 1.0);
    cr_assert(!c.dry_run && !c.help && c.regions.count == 0);
    OptionError error;
    cr_assert(options_parse_command(&c, options_field(OPT_OUTPUT), "a.exr", &error));
    cr_assert_str_eq(c.output, "a.exr");
    cr_assert(options_parse_command(&c, options_field(OPT_DRY_RUN), NULL, &error));
    cr_assert(c.dry_run);
    cr_assert(!options_parse_command(&c, options_field(OPT_THREADS), "0", &error));
    cr_assert_str_eq(error.text, "an integer >= 1");
    cr_assert(!options_parse_command(&c, options_field(OPT_THREADS), "5000", &error));
    cr_assert_str_eq(error.text, "an integer in [1, 4096]");
    cr_assert(!options_parse_command(&c, options_field(OPT_EXPOSURE), "65", &error));
    cr_assert_str_eq(error.text, "a number in [-64, 64]");
    cr_assert(!options_parse_command(&c, options_field(OPT_TONEMAP), "filmic", &error));
    cr_assert_str_eq(error.text, "unknown tone mapping 'filmic' (expected one of: clamp, "
                     "reinhard)");
    for (int i = 0; i < OPTION_LIST_MAX; i++) {
        cr_assert(options_parse_command(&c, options_field(OPT_REGION), "r=0,0,1,1", &error));
    }
    cr_assert_eq(c.regions.count, OPTION_LIST_MAX);
    cr_assert(!options_parse_command(&c, options_field(OPT_REGION), "r=0,0,1,1", &error));
    cr_assert_str_eq(error.text, "at most 64 regions");
}

Test(options, defaults_are_the_documented_ones)
{
    RenderOptions o;
    options_defaults(&o);
    cr_assert_eq(o.integrator, INTEGRATOR_PT);
    cr_assert_eq(o.wavelengths.kind, WL_TRISTIMULUS);
    cr_assert_eq(o.wavelengths.n, 1);
    cr_assert_eq(o.sequence, WL_SEQ_SAMPLER);
    cr_assert_eq(o.sampler, SAMPLER_SOBOL);
    cr_assert(o.range_lo == 380.0f && o.range_hi == 780.0f);
    cr_assert_eq(o.spp, 64);
    cr_assert(o.time_s == 0.0);
    cr_assert_eq(o.max_depth, 16);
    cr_assert_eq(o.seed, 1u);
    cr_assert_eq(o.passes, 100);
    cr_assert_eq(o.photons, 200000);
    cr_assert(o.alpha == 0.7f);
    cr_assert(o.radius == 0.0f);
    cr_assert_eq(o.radius_schedule, RADIUS_PROGRESSIVE);
    for (int id = 0; id < OPTION_COUNT; id++) {
        cr_assert_eq(o.origin[id].source, OPTION_FROM_DEFAULT);
    }
}

Test(options, a_time_limit_alone_removes_the_default_counts)
{
    OptionSet set;
    memset(&set, 0, sizeof(set));
    OptionError error;
    cr_assert(parse_one(&set, OPT_TIME, "30", &error));
    RenderOptions o;
    options_resolve(&set, &o);
    cr_assert(o.time_s == 30.0);
    cr_assert_eq(o.spp, 0);
    cr_assert_eq(o.passes, 0);
    cr_assert_eq(o.origin[OPT_TIME].source, OPTION_FROM_FLAG);
    /* A count given by the other source stays: the scene's spp, the command line's time. */
    OptionSet scene;
    memset(&scene, 0, sizeof(scene));
    cr_assert(parse_one(&scene, OPT_SPP, "12", &error));
    options_overlay(&scene, &set);
    options_resolve(&scene, &o);
    cr_assert_eq(o.spp, 12);
    cr_assert(o.time_s == 30.0);
    cr_assert_eq(o.passes, 0);
}

Test(options, later_sources_override_earlier_ones)
{
    OptionSet scene, cli;
    memset(&scene, 0, sizeof(scene));
    memset(&cli, 0, sizeof(cli));
    OptionError error;
    OptionOrigin at_scene = {OPTION_FROM_SCENE, {"s.yaml", 4, 9}};
    const char *parts[1] = {"7"};
    cr_assert(options_parse(&scene, options_field(OPT_SEED), parts, 1, &at_scene, &error));
    cr_assert(parse_one(&scene, OPT_WAVELENGTHS, "spectral:16", &error));
    cr_assert(parse_one(&cli, OPT_SEED, "9", &error));
    options_overlay(&scene, &cli);
    RenderOptions o;
    options_resolve(&scene, &o);
    cr_assert_eq(o.seed, 9u);
    cr_assert_eq(o.origin[OPT_SEED].source, OPTION_FROM_FLAG);
    cr_assert_eq(o.wavelengths.kind, WL_SPECTRAL);
    cr_assert_eq(o.wavelengths.n, 16);
}

Test(options, errors_name_their_source)
{
    RenderOptions o;
    options_defaults(&o);
    o.width = 8;   /* the resolution has no default: it is the camera's */
    o.height = 6;
    o.spp = 0;
    Diag diag;
    diag_init(&diag);
    cr_assert(!options_check(&o, &diag));
    cr_assert(strstr(diag.error, "error: render.spp: 0 without a time limit") != NULL, "%s",
              diag.error);
    o.origin[OPT_SPP].source = OPTION_FROM_FLAG;
    diag_init(&diag);
    cr_assert(!options_check(&o, &diag));
    cr_assert(strstr(diag.error, "error: --spp: 0 without a time limit") != NULL, "%s",
              diag.error);
    o.origin[OPT_SPP].source = OPTION_FROM_SCENE;
    o.origin[OPT_SPP].loc = (SrcLoc){"scene.yaml", 12, 8};
    diag_init(&diag);
    cr_assert(!options_check(&o, &diag));
    cr_assert_str_eq(diag.error, "scene.yaml:12:8: error: render.spp: 0 without a time limit: "
                     "a render needs a positive sample count or time limit");
    /* An embedding program's out-of-range assignment is caught by the same limits. */
    options_defaults(&o);
    o.width = 8;
    o.height = 6;
    o.photons = 0;
    o.integrator = INTEGRATOR_PPM;
    diag_init(&diag);
    cr_assert(!options_check(&o, &diag));
    cr_assert(strstr(diag.error, "render.photons: expected an integer in [1, 268435456], got 0")
              != NULL, "%s", diag.error);
    options_defaults(&o);
    o.width = 8;
    o.height = 6;
    o.alpha = 1.0f;
    diag_init(&diag);
    cr_assert(!options_check(&o, &diag));
    cr_assert(strstr(diag.error, "render.alpha: expected a number in (0, 1), got 1") != NULL,
              "%s", diag.error);
}

Test(options, parse_errors_say_what_was_expected)
{
    OptionSet set;
    memset(&set, 0, sizeof(set));
    OptionError error;
    cr_assert(!parse_one(&set, OPT_SPP, "2.5", &error));
    cr_assert(error.is_expectation);
    cr_assert_str_eq(error.text, "an integer >= 0");
    cr_assert(!parse_one(&set, OPT_PHOTONS, "1e9", &error));
    cr_assert_str_eq(error.text, "an integer in [1, 268435456]");
    cr_assert(!parse_one(&set, OPT_TIME, "inf", &error));
    cr_assert_str_eq(error.text, "a finite number");
    cr_assert(!parse_one(&set, OPT_RANGE, "500:400", &error));
    cr_assert(!error.is_expectation);
    cr_assert_str_eq(error.text, "expected lo < hi, got [500, 400]");
    cr_assert(!parse_one(&set, OPT_INTEGRATOR, "ptt", &error));
    cr_assert_str_eq(error.text, "unknown integrator 'ptt' (did you mean 'pt'?)");
    cr_assert(!parse_one(&set, OPT_RESOLUTION, "64x0", &error));
    cr_assert(!parse_one(&set, OPT_RESOLUTION, "16384x16384", &error));
    cr_assert_str_eq(error.text, "16384 x 16384 = 268435456 pixels exceeds the limit of "
                     "134217728 (2^27)");
    for (int id = 0; id < OPTION_COUNT; id++) {
        cr_assert(!set.given[id], "a failed parse gives nothing");
    }
    cr_assert(parse_one(&set, OPT_RESOLUTION, "64x48", &error));
    cr_assert(set.given[OPT_RESOLUTION] && set.values.width == 64 && set.values.height == 48);
}

Test(options, help_lists_every_flag_with_its_text)
{
    char help[OPTION_COMMAND_COUNT][16384];
    for (int c = 0; c < OPTION_COMMAND_COUNT; c++) {
        size_t need = options_format_help((OptionCommand)c, help[c], sizeof(help[c]));
        cr_assert_lt(need, sizeof(help[c]));
        cr_assert_eq(strlen(help[c]), need);
    }
    for (int id = 0; id < OPTION_ROW_COUNT; id++) {
        const OptionField *field = options_field((OptionId)id);
        const char *text = help[options_section_command(field->section)];
        char head[96];
        snprintf(head, sizeof(head), "  %s%s%s%s%s", field->alias ? field->alias : "",
                 field->alias ? ", " : "", field->flag, field->metavar ? " " : "",
                 field->metavar ? field->metavar : "");
        const char *at = strstr(text, head);
        cr_assert(at != NULL, "%s missing from:\n%s", head, text);
        char next = at[strlen(head)];
        cr_assert(next == ' ' || next == '\n', "%s: then '%c'", head, next);
        /* Its section heading once, however the table orders the section's rows. */
        const char *section = option_section_names[field->section];
        const char *first = strstr(text, section);
        cr_assert(first != NULL && strstr(first + 1, section) == NULL,
                  "section '%s' not exactly once in:\n%s", section, text);
    }
    cr_assert(strstr(help[OPTION_COMMAND_RENDER], "tristimulus-mis:K") != NULL);
    cr_assert(strstr(help[OPTION_COMMAND_COMPARE], "--spp") == NULL);
    char small[32];
    size_t need = strlen(help[OPTION_COMMAND_RENDER]);
    cr_assert_eq(options_format_help(OPTION_COMMAND_RENDER, small, sizeof(small)), need,
                 "the length is the full one");
    cr_assert_eq(strlen(small), sizeof(small) - 1);
}

/* ---- the limits of every option, through the scene file and the command line ---------------- */

typedef struct LimitCase {
    const char *yaml;       /* the render: block's contents (or a camera: resolution) */
    const char *flags;      /* the same values on the command line */
    bool accepted;
} LimitCase;

static const LimitCase LIMITS[] = {
    {"integrator: pt", "--integrator pt", true},
    {"integrator: ppm", "--integrator ppm", true},
    {"integrator: bdpt", "--integrator bdpt", false},
    {"wavelengths: tristimulus:170", "--wavelengths tristimulus:170", true},
    {"wavelengths: tristimulus:171", "--wavelengths tristimulus:171", false},
    {"wavelengths: spectral:512", "--wavelengths spectral:512", true},
    {"wavelengths: spectral:513", "--wavelengths spectral:513", false},
    {"wavelengths: hero:0", "--wavelengths hero:0", false},
    {"wavelengths: xyz", "--wavelengths xyz", true},
    {"wavelengths: lab", "--wavelengths lab", false},
    {"wavelength_sequence: random", "--wavelength-sequence random", true},
    {"wavelength_sequence: sobol", "--wavelength-sequence sobol", false},
    {"wavelength_sequence: sampler", "--wavelength-sequence sampler", true},
    {"sampler: random", "--sampler random", true},
    {"sampler: sobol", "--sampler sobol", true},
    {"sampler: halton", "--sampler halton", false},
    {"range: [360, 830]", "--range 360:830", true},
    {"range: [359, 830]", "--range 359:830", false},
    {"range: [500, 500]", "--range 500:500", false},
    {"range: [0, 500]", "--range 0:500", false},
    {"spp: 0", "--spp 0", false},
    {"{spp: 0, time: 1}", "--spp 0 --time 1", true},
    {"spp: 1", "--spp 1", true},
    {"spp: 1e3", "--spp 1e3", true},
    {"spp: 1073741824", "--spp 1073741824", true},
    {"spp: 1073741825", "--spp 1073741825", false},
    {"spp: -1", "--spp -1", false},
    {"spp: 2.5", "--spp 2.5", false},
    {"time: 0", "--time 0", false},
    {"time: 1e-3", "--time 1e-3", true},
    {"time: 3.4e38", "--time 3.4e38", true},
    {"time: 1e39", "--time 1e39", false},
    {"time: .inf", "--time .inf", false},
    {"max_depth: 0", "--max-depth 0", false},
    {"max_depth: 1", "--max-depth 1", true},
    {"max_depth: 1048576", "--max-depth 1048576", true},
    {"max_depth: 1048577", "--max-depth 1048577", false},
    {"seed: 0", "--seed 0", true},
    {"seed: 18446744073709551615", "--seed 18446744073709551615", true},
    {"seed: 18446744073709551616", "--seed 18446744073709551616", false},
    {"seed: -1", "--seed -1", false},
    {"RES [1, 1]", "--resolution 1x1", true},
    {"RES [32768, 1]", "--resolution 32768x1", true},
    {"RES [32769, 1]", "--resolution 32769x1", false},
    {"RES [16384, 8192]", "--resolution 16384x8192", true},
    {"RES [16384, 16384]", "--resolution 16384x16384", false},
    {"RES [0, 4]", "--resolution 0x4", false},
    {"{integrator: ppm, passes: 0}", "--integrator ppm --passes 0", false},
    {"{integrator: ppm, passes: 0, time: 2}", "--integrator ppm --passes 0 --time 2", true},
    {"{integrator: ppm, passes: 1073741824}", "--integrator ppm --passes 1073741824", true},
    {"{integrator: ppm, passes: 1073741825}", "--integrator ppm --passes 1073741825", false},
    {"photons: 0", "--photons 0", false},
    {"photons: 1", "--photons 1", true},
    {"photons: 268435456", "--photons 268435456", true},
    {"photons: 268435457", "--photons 268435457", false},
    {"alpha: 0", "--alpha 0", false},
    {"alpha: 1e-30", "--alpha 1e-30", true},
    {"alpha: 0.999", "--alpha 0.999", true},
    {"alpha: 1", "--alpha 1", false},
    {"radius: 0", "--radius 0", false},
    {"radius: 1e-30", "--radius 1e-30", true},
    {"radius: 3.4e38", "--radius 3.4e38", true},
    {"radius: -1", "--radius -1", false},
    {"radius_schedule: global", "--radius-schedule global", true},
    {"radius_schedule: progressive", "--radius-schedule progressive", true},
    {"radius_schedule: fast", "--radius-schedule fast", false},
    {"ppm_direct: sample", "--ppm-direct sample", true},
    {"ppm_direct: photons", "--ppm-direct photons", true},
    {"ppm_direct: nee", "--ppm-direct nee", false},
    {"ppm_caustics: connect", "--ppm-caustics connect", true},
    {"ppm_caustics: gather", "--ppm-caustics gather", true},
    {"ppm_caustics: splat", "--ppm-caustics splat", false},
};

static const char *const BASE_CAMERA =
    "camera: {location: [0, 0, -4], look_at: [0, 0, 0], angle: 40, resolution: %s}\n";
static const char *const BASE_REST =
    "background: {emission: E, scale: 1}\n"
    "materials: {grey: {type: diffuse, reflectance: 0.5}}\n"
    "objects: [{type: sphere, center: [0, 0, 0], radius: 1, material: grey}]\n";

static int dry_run(const char *scene, const char *flags, char *output, size_t len)
{
    char command[4096];
    snprintf(command, sizeof(command), "TRISTIM_DATA_DIR=cmf %s render %s --dry-run --threads 1 "
             "-o build/tests/tmp/options_never.exr %s", tu_cli(), scene, flags);
    return tu_run(command, output, len);
}

Test(options, scene_file_and_command_line_accept_the_same_values, .timeout = 240)
{
    char base[512], scene[512], output[8192];
    tu_tmp_path(base, sizeof(base), "options_base.yaml");
    tu_tmp_path(scene, sizeof(scene), "options_case.yaml");
    char text[4096];
    snprintf(text, sizeof(text), BASE_CAMERA, "[8, 6]");
    strcat(text, BASE_REST);
    cr_assert(tu_write_file(base, text));
    for (size_t i = 0; i < ARRAY_LEN(LIMITS); i++) {
        const LimitCase *c = &LIMITS[i];
        if (strncmp(c->yaml, "RES ", 4) == 0) {
            snprintf(text, sizeof(text), BASE_CAMERA, c->yaml + 4);
            strcat(text, BASE_REST);
        } else {
            snprintf(text, sizeof(text), BASE_CAMERA, "[8, 6]");
            strcat(text, BASE_REST);
            strcat(text, "render: ");
            strcat(text, c->yaml[0] == '{' ? "" : "{");
            strcat(text, c->yaml);
            strcat(text, c->yaml[0] == '{' ? "\n" : "}\n");
        }
        cr_assert(tu_write_file(scene, text));
        /* The option a rejection must name: the last flag of the case. */
        const char *last = c->flags;
        for (const char *p = strstr(c->flags, " --"); p; p = strstr(p + 1, " --")) {
            last = p + 1;
        }
        char flag[64];
        snprintf(flag, sizeof(flag), "%.*s", (int)strcspn(last, " "), last);
        const OptionField *field = options_find_flag(OPTION_COMMAND_RENDER, flag);
        cr_assert_not_null(field, "%s", flag);
        char expected[600];
        int from_scene = dry_run(scene, "", output, sizeof(output));
        cr_expect_eq(from_scene, c->accepted ? 0 : 2, "scene '%s' exited %d: %s", c->yaml,
                     from_scene, output);
        snprintf(expected, sizeof(expected), "%s:", scene);
        cr_expect(c->accepted || (strstr(output, expected) && strstr(output, field->scene_path)),
                  "'%s': expected a message at %s naming %s: %s", c->yaml, scene,
                  field->scene_path, output);
        int from_flags = dry_run(base, c->flags, output, sizeof(output));
        cr_expect_eq(from_flags, c->accepted ? 0 : 2, "'%s' exited %d: %s", c->flags,
                     from_flags, output);
        snprintf(expected, sizeof(expected), "error: %s: ", flag);
        cr_expect(c->accepted || strstr(output, expected), "'%s': expected '%s' in: %s",
                  c->flags, expected, output);
    }
}

Test(options, dry_run_prints_each_value_and_its_origin, .timeout = 30)
{
    char scene[512], output[8192];
    tu_tmp_path(scene, sizeof(scene), "options_origin.yaml");
    char text[4096];
    snprintf(text, sizeof(text), BASE_CAMERA, "[8, 6]");
    strcat(text, BASE_REST);
    strcat(text, "render:\n  seed: 5\n");
    cr_assert(tu_write_file(scene, text));
    cr_assert_eq(dry_run(scene, "--spp 3", output, sizeof(output)), 0, "%s", output);
    char line[1024];
    snprintf(line, sizeof(line), "render.seed                  5                %s:6:9", scene);
    cr_assert(strstr(output, line) != NULL, "%s", output);
    cr_assert(strstr(output, "render.spp                   3                --spp") != NULL,
              "%s", output);
    cr_assert(strstr(output, "render.max_depth             16               default") != NULL,
              "%s", output);
    cr_assert(!tu_file_exists("build/tests/tmp/options_never.exr"), "a dry run writes nothing");
}
