/* The command line, end to end: bad options and bad scenes exit 2 with a clear message and
 * write nothing; a good render writes an EXR with X, Y, Z and a PNG. */
#include <criterion/criterion.h>
#include <dirent.h>
#include <stdio.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "diag.h"
#include "image.h"
#include "testutil.h"

static char output[65536];

/* Run `tristim ARGS`, return the exit status; output (stdout + stderr) lands in `output`. The
 * data directory is given through the environment as the relative "cmf", so messages that name
 * data files read the same as in the library tests, wherever the checkout lives. */
static int run_cli(const char *args)
{
    char command[4096];
    snprintf(command, sizeof(command), "TRISTIM_DATA_DIR=cmf %s %s", tu_cli(), args);
    return tu_run(command, output, sizeof(output));
}

static void tmp(char *out, size_t len, const char *name)
{
    tu_tmp_path(out, len, name);
    remove(out);
}

static const char *GOOD_SCENE =
    "camera: {location: [0, 0, -4], look_at: [0, 0, 0], angle: 40, resolution: [12, 8]}\n"
    "background: {emission: E, scale: 1}\n"
    "materials: {grey: {type: diffuse, reflectance: 0.5}}\n"
    "objects: [{type: sphere, center: [0, 0, 0], radius: 1, material: grey}]\n"
    "render: {spp: 2}\n";

/* Criterion runs tests in parallel processes: each test writes its own copy. */
static void write_good_scene(char *path, size_t len, const char *name)
{
    tu_tmp_path(path, len, name);
    cr_assert(tu_write_file(path, GOOD_SCENE));
}

Test(cli, help_and_version)
{
    /* The overview names every command; each command's help has its own options. */
    cr_assert_eq(run_cli("--help"), 0);
    cr_assert(strstr(output, "Commands") != NULL, "%s", output);
    static const char *const commands[] = {"render", "compare", "merge"};
    for (size_t i = 0; i < ARRAY_LEN(commands); i++) {
        char line[64];
        snprintf(line, sizeof(line), "\n  %s ", commands[i]);
        cr_assert(strstr(output, line) != NULL, "no '%s' line in:\n%s", commands[i], output);
    }
    cr_assert_eq(run_cli("render --help"), 0);
    cr_assert(strstr(output, "tristimulus:K") != NULL);
    cr_assert(strstr(output, "spectral:N") != NULL);
    cr_assert(strstr(output, "--wavelengths") != NULL);
    cr_assert(strstr(output, "Exit status") != NULL);
    static char render_help[sizeof(output)];
    snprintf(render_help, sizeof(render_help), "%s", output);
    cr_assert_eq(run_cli("help render"), 0);
    cr_assert_str_eq(output, render_help);
    cr_assert_eq(run_cli("compare --help"), 0);
    cr_assert(strstr(output, "--regions-from") != NULL, "%s", output);
    cr_assert(strstr(output, "--spp") == NULL, "render options in compare's help:\n%s", output);
    cr_assert_eq(run_cli("merge out.exr --help"), 0);
    cr_assert(strstr(output, "tristim.passes") != NULL, "%s", output);
    cr_assert_eq(run_cli("help bogus"), 2);
    cr_assert(strstr(output, "unknown command 'bogus'") != NULL, "%s", output);
    cr_assert_eq(run_cli("--version"), 0);
    cr_assert(strncmp(output, "tristim ", 8) == 0, "%s", output);
    char rendering[64];
    snprintf(rendering, sizeof(rendering), ", rendering version %d ", TRISTIM_RENDERING_VERSION);
    cr_assert(strstr(output, rendering) != NULL, "%s", output);
    cr_assert_eq(run_cli(""), 2);
    cr_assert(strstr(output, "usage:") != NULL);
}

/* The headings of a help text: each block's first line, unindented, after a blank line (or at
 * the start). A repeated one means a section was split in two. */
static void expect_unique_headings(const char *command, const char *text)
{
    const char *seen[128];
    size_t seen_len[128];
    int count = 0;
    bool block_start = true;
    for (const char *line = text; *line;) {
        const char *end = strchr(line, '\n');
        size_t len = end ? (size_t)(end - line) : strlen(line);
        if (block_start && len > 0 && line[0] != ' ') {
            for (int k = 0; k < count; k++) {
                cr_expect(!(seen_len[k] == len && strncmp(seen[k], line, len) == 0),
                          "'%s': heading '%.*s' appears twice", command, (int)len, line);
            }
            cr_assert_lt(count, 128);
            seen[count] = line;
            seen_len[count] = len;
            count++;
        }
        block_start = len == 0;
        line += len + (end != NULL);
    }
    cr_expect_geq(count, 2, "'%s': no headings in:\n%s", command, text);
}

Test(cli, help_headings_are_unique)
{
    static const char *const commands[] = {"--help", "render --help", "compare --help",
                                           "merge --help"};
    for (size_t i = 0; i < ARRAY_LEN(commands); i++) {
        cr_assert_eq(run_cli(commands[i]), 0, "'%s': %s", commands[i], output);
        expect_unique_headings(commands[i], output);
    }
}

/* docs/usage.md is generated from the help texts (make usage): regenerate it with this build
 * and require the committed page to be the same, so a help text changed without the page (or
 * the page edited by hand) fails here with the difference. */
Test(cli, usage_md_matches_help, .timeout = 60)
{
    char fresh[512], command[2048];
    tmp(fresh, sizeof(fresh), "usage.md");
    snprintf(command, sizeof(command), "sh docs/usage.sh %s > %s", tu_cli(), fresh);
    cr_assert_eq(tu_run(command, output, sizeof(output)), 0, "%s: %s", command, output);
    snprintf(command, sizeof(command), "diff -u docs/usage.md %s", fresh);
    int status = tu_run(command, output, sizeof(output));
    cr_assert_eq(status, 0, "docs/usage.md differs from the program's --help (run `make usage` "
                 "and commit docs/usage.md; edit the help in src/main.c or src/options.c, not "
                 "the page):\n%s", output);
}

Test(cli, good_render_writes_exr_and_png, .timeout = 60)
{
    char scene[512], exr[512], png[512];
    write_good_scene(scene, sizeof(scene), "cli_good.yaml");
    tmp(exr, sizeof(exr), "cli_good.exr");
    tmp(png, sizeof(png), "cli_good.png");
    char args[2048];
    snprintf(args, sizeof(args), "render %s -o %s --png %s --quiet", scene, exr, png);
    cr_assert_eq(run_cli(args), 0, "%s", output);
    /* The one-line summary names the outputs. */
    cr_assert(strstr(output, "2 spp") != NULL, "%s", output);
    cr_assert(strstr(output, exr) != NULL, "%s", output);
    Image image;
    Diag diag;
    diag_init(&diag);
    cr_assert(exr_read(exr, &image, &diag), "%s", diag.error);
    cr_assert_eq(image.width, 12);
    cr_assert_eq(image.height, 8);
    /* Top-left pixel sees the background: Y = 1. */
    cr_assert_float_eq(image.xyz[1], 1.0f, 1e-5f);
    image_free(&image);
    char value[256];
    cr_assert(exr_read_string_attribute(exr, "tristim.wavelengths", value, sizeof(value)));
    cr_assert_str_eq(value, "tristimulus:1");
    cr_assert(exr_read_string_attribute(exr, "tristim.spp", value, sizeof(value)));
    cr_assert_str_eq(value, "2");
    cr_assert(tu_file_exists(png));
}

Test(cli, ppm_render_writes_passes_and_photons, .timeout = 120)
{
    char scene[512], exr[512], args[2048];
    write_good_scene(scene, sizeof(scene), "cli_ppm.yaml");
    tmp(exr, sizeof(exr), "cli_ppm.exr");
    snprintf(args, sizeof(args),
             "render %s --integrator ppm --passes 3 --photons 2000 --radius-schedule global "
             "-o %s --quiet", scene, exr);
    cr_assert_eq(run_cli(args), 0, "%s", output);
    cr_assert(strstr(output, "3 passes of 2000 photons") != NULL, "%s", output);
    cr_assert(strstr(output, "B per hit point") != NULL, "%s", output);
    char value[64];
    cr_assert(exr_read_string_attribute(exr, "tristim.passes", value, sizeof(value)));
    cr_assert_str_eq(value, "3");
    cr_assert(exr_read_string_attribute(exr, "tristim.radius_schedule", value, sizeof(value)));
    cr_assert_str_eq(value, "global");
    Image image;
    Diag diag;
    diag_init(&diag);
    cr_assert(exr_read(exr, &image, &diag), "%s", diag.error);
    /* The corner sees the background directly: the eye pass adds it, Y = 1. */
    cr_assert_float_eq(image.xyz[1], 1.0f, 1e-5f);
    image_free(&image);
}

Test(cli, thread_count_never_changes_the_image, .timeout = 120)
{
    char exr1[512], exr2[512], args[2048];
    tmp(exr1, sizeof(exr1), "cli_t1.exr");
    tmp(exr2, sizeof(exr2), "cli_t2.exr");
    snprintf(args, sizeof(args),
             "render scenes/cornell.yaml --resolution 48x36 --spp 3 --threads 1 -o %s", exr1);
    cr_assert_eq(run_cli(args), 0, "%s", output);
    snprintf(args, sizeof(args),
             "render scenes/cornell.yaml --resolution 48x36 --spp 3 --threads 2 -o %s", exr2);
    cr_assert_eq(run_cli(args), 0, "%s", output);
    Image a, b;
    Diag diag;
    diag_init(&diag);
    cr_assert(exr_read(exr1, &a, &diag), "%s", diag.error);
    cr_assert(exr_read(exr2, &b, &diag), "%s", diag.error);
    cr_assert_eq(memcmp(a.xyz, b.xyz, sizeof(float) * 3 * 48 * 36), 0);
    image_free(&a);
    image_free(&b);
}

/* Each case: arguments after `render` (SCENE and OUT are substituted), the exit status, and a
 * fragment the message must contain. */
typedef struct BadCase {
    const char *args;
    int status;
    const char *message;
} BadCase;

static const BadCase BAD_OPTIONS[] = {
    {"SCENE -o OUT --spp abc", 2, "--spp: expected an integer >= 0, got 'abc'"},
    {"SCENE -o OUT --spp -1", 2, "--spp: expected"},
    {"SCENE -o OUT --time 0", 2, "--time: expected a number > 0, got '0'"},
    {"SCENE -o OUT --time nan", 2, "--time: expected"},
    {"SCENE -o OUT --threads 0", 2, "--threads: expected an integer >= 1, got '0'"},
    {"SCENE -o OUT --threads 5000", 2, "--threads: expected an integer in [1, 4096], got '5000'"},
    {"SCENE -o OUT --resolution 0x10", 2, "--resolution: expected WxH"},
    {"SCENE -o OUT --resolution 100000x100000", 2,
     "--resolution: image width 100000 exceeds the limit of 32768 pixels"},
    {"SCENE -o OUT --range 500:400", 2, "--range: expected lo < hi, got [500, 400]"},
    {"SCENE -o OUT --range 500", 2, "--range: expected A:B in nm, got '500'"},
    {"SCENE -o OUT --range 200:900", 2, "outside the colour-matching functions"},
    {"SCENE -o OUT --wavelengths bogus:3", 2, "unknown wavelength mode 'bogus:3'"},
    {"SCENE -o OUT --wavelengths tristimulus:0", 2, "expected a count in [1, 170]"},
    {"SCENE -o OUT --sp 3", 2, "unknown option '--sp' (did you mean '--spp'?)"},
    {"SCENE -o OUT --tonemap filmic", 2,
     "--tonemap: unknown tone mapping 'filmic' (expected one of: clamp, reinhard)"},
    {"SCENE -o OUT --exposure x", 2, "--exposure: expected"},
    {"SCENE -o OUT --seed -4", 2, "--seed: expected an integer >= 0"},
    {"SCENE -o OUT --spp 0", 2, "needs a positive sample count or time limit"},
    {"SCENE -o OUT --max-depth 0", 2, "--max-depth: expected an integer >= 1"},
    {"SCENE -o OUT --spp", 2, "option --spp needs a value"},
    {"SCENE SCENE -o OUT", 2, "unexpected argument"},
    {"-o OUT", 2, "no scene file given"},
    {"build/tests/tmp/no_such_scene.yaml -o OUT", 2,
     "build/tests/tmp/no_such_scene.yaml: error: cannot read scene"},
    {"SCENE -o build/tests/tmp/no_such_dir/out.exr", 2,
     "directory 'build/tests/tmp/no_such_dir' does not exist"},
    {"SCENE -o build/tests/tmp", 2, "is a directory"},
    {"SCENE -o OUT --png build/tests/tmp/no_such_dir/x.png", 2, "does not exist"},
    {"SCENE -o OUT --integrator bdpt", 2,
     "--integrator: unknown integrator 'bdpt' (expected one of: pt, ppm)"},
    {"SCENE -o OUT --integrator ppm --photons 0", 2, "--photons: expected an integer >= 1"},
    {"SCENE -o OUT --integrator ppm --photons 1e9", 2,
     "--photons: expected an integer in [1, 268435456], got '1e9'"},
    {"SCENE -o OUT --integrator ppm --alpha 1", 2, "--alpha: expected a number in (0, 1)"},
    {"SCENE -o OUT --integrator ppm --alpha -0.5", 2, "--alpha: expected a number in (0, 1)"},
    {"SCENE -o OUT --integrator ppm --radius 0", 2, "--radius: expected a number > 0, got '0'"},
    {"SCENE -o OUT --integrator ppm --radius-schedule fast", 2,
     "--radius-schedule: unknown radius schedule 'fast' (expected one of: progressive, global)"},
    {"SCENE -o OUT --integrator ppm --passes 0", 2, "needs a positive pass count or time limit"},
    {"SCENE -o OUT --wavelength-sequence sobol", 2,
     "--wavelength-sequence: unknown wavelength sequence 'sobol' (expected one of: random, qmc, sampler)"},
    {"SCENE -o OUT --curve c.csv", 2, "--curve and --reference go together"},
};

Test(cli, bad_options_exit_2_and_write_nothing, .timeout = 120)
{
    char scene[512], out[512];
    write_good_scene(scene, sizeof(scene), "cli_bad_options.yaml");
    tmp(out, sizeof(out), "cli_bad.exr");
    for (size_t i = 0; i < ARRAY_LEN(BAD_OPTIONS); i++) {
        char args[2048] = "render ";
        const char *src = BAD_OPTIONS[i].args;
        /* Substitute SCENE and OUT. */
        while (*src) {
            if (strncmp(src, "SCENE", 5) == 0) {
                strcat(args, scene);
                src += 5;
            } else if (strncmp(src, "OUT", 3) == 0) {
                strcat(args, out);
                src += 3;
            } else {
                strncat(args, src, 1);
                src++;
            }
        }
        int status = run_cli(args);
        cr_expect_eq(status, BAD_OPTIONS[i].status, "'%s' exited %d: %s", args, status, output);
        cr_expect(strstr(output, BAD_OPTIONS[i].message) != NULL, "'%s': expected '%s' in: %s",
                  args, BAD_OPTIONS[i].message, output);
        cr_expect(!tu_file_exists(out), "'%s' wrote %s", args, out);
    }
}

Test(cli, bad_scene_exits_2_with_location_and_writes_nothing, .timeout = 60)
{
    char scene[512], out[512], args[2048];
    tu_tmp_path(scene, sizeof(scene), "cli_bad_scene.yaml");
    cr_assert(tu_write_file(scene,
                            "camera: {location: [0, 0, -4], look_at: [0, 0, 0]}\n"
                            "materials: {grey: {type: diffuse, reflectance: 0.5}}\n"
                            "objects: [{type: sphere, center: [0, 0, 0], radius: -1,"
                            " material: grey}]\n"));
    tmp(out, sizeof(out), "cli_bad_scene.exr");
    snprintf(args, sizeof(args), "render %s -o %s", scene, out);
    cr_assert_eq(run_cli(args), 2, "%s", output);
    char expected[1024];
    snprintf(expected, sizeof(expected), "%s:3:", scene);
    cr_assert(strstr(output, expected) != NULL, "%s", output);
    cr_assert(strstr(output, "radius") != NULL, "%s", output);
    cr_assert(!tu_file_exists(out));
}

Test(cli, existing_output_survives_a_failed_run, .timeout = 60)
{
    char out[512], args[2048];
    tu_tmp_path(out, sizeof(out), "cli_keep.exr");
    cr_assert(tu_write_file(out, "previous contents"));
    snprintf(args, sizeof(args), "render build/tests/tmp/no_such_scene.yaml -o %s", out);
    cr_assert_eq(run_cli(args), 2);
    FILE *f = fopen(out, "r");
    char text[64] = "";
    cr_assert(fgets(text, sizeof(text), f) != NULL);
    fclose(f);
    cr_assert_str_eq(text, "previous contents");
}

/* Every malformed scene of tests/data, through the command line: exit 2, exactly the expected
 * message on stderr, no output file. */
Test(cli, every_bad_scene_exits_2_without_output, .timeout = 300)
{
    DIR *dir = opendir("tests/data");
    cr_assert_not_null(dir);
    char out[512];
    tmp(out, sizeof(out), "cli_bad_scene_loop.exr");
    int cases = 0;
    struct dirent *entry;
    while ((entry = readdir(dir)) != NULL) {
        const char *name = entry->d_name;
        size_t len = strlen(name);
        if (strncmp(name, "bad_", 4) != 0 || len < 6 || strcmp(name + len - 5, ".yaml") != 0) {
            continue;
        }
        char scene[512], expected_path[512], args[2048];
        snprintf(scene, sizeof(scene), "tests/data/%s", name);
        snprintf(expected_path, sizeof(expected_path), "tests/data/%.*s.expected",
                 (int)(len - 5), name);
        FILE *f = fopen(expected_path, "r");
        cr_assert_not_null(f, "%s", expected_path);
        char expected[2048] = "";
        cr_assert(fgets(expected, sizeof(expected), f) != NULL);
        fclose(f);
        expected[strcspn(expected, "\n")] = '\0';
        snprintf(args, sizeof(args), "render %s -o %s", scene, out);
        int status = run_cli(args);
        cr_expect_eq(status, 2, "%s exited %d: %s", scene, status, output);
        cr_expect(strstr(output, expected) != NULL, "%s: expected\n  %s\ngot\n  %s", scene,
                  expected, output);
        cr_expect(!tu_file_exists(out), "%s wrote output", scene);
        cases++;
    }
    closedir(dir);
    cr_assert_geq(cases, 30);
}

/* --explain-wavelengths on a fixed mode: no table, but the render's counted work, each priced
 * counter with its price, and the modelled and measured seconds (make experiments' cost
 * ratio). */
Test(cli, explain_fixed_mode_counts_work)
{
    char scene[512];
    char out[512];
    write_good_scene(scene, sizeof(scene), "cli_explain.yaml");
    tmp(out, sizeof(out), "cli_explain.exr");
    char args[2048];
    snprintf(args, sizeof(args),
             "render %s --wavelengths spectral:16 --spp 2 --threads 1 --quiet "
             "--explain-wavelengths -o %s", scene, out);
    cr_assert_eq(run_cli(args), 0, "%s", output);
    cr_assert(strstr(output, "a fixed mode, nothing was chosen") != NULL, "%s", output);
    /* 12 x 8 pixels, 2 samples each: 192 paths, each a camera ray at least. */
    cr_assert(strstr(output, "counted work: rays ") != NULL, "%s", output);
    cr_assert(strstr(output, " paths 192 ") != NULL, "%s", output);
    cr_assert(strstr(output, " lanes ") != NULL && strstr(output, "modelled ") != NULL &&
                  strstr(output, "measured CPU ") != NULL,
              "%s", output);
    remove(out);
}
