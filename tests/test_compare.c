/* Error measurement: eq. 12 and region statistics against hand computation, the compare and
 * merge commands, and the error curve written while rendering. */
#include <criterion/criterion.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "compare.h"
#include "diag.h"
#include "exr_util.h"
#include "image.h"
#include "testutil.h"

static char output[65536];

static int run_cli(const char *args)
{
    char command[4096];
    snprintf(command, sizeof(command), "TRISTIM_DATA_DIR=cmf %s %s", tu_cli(), args);
    return tu_run(command, output, sizeof(output));
}

/* A 4x3 image whose pixel (x, y) holds (base + x, base + y, base) in X, Y, Z. */
static void make_image(Image *image, float base)
{
    Diag diag;
    diag_init(&diag);
    cr_assert(image_init(image, 4, 3, &diag));
    for (int y = 0; y < 3; y++) {
        for (int x = 0; x < 4; x++) {
            float *p = image->xyz + 3 * (y * 4 + x);
            p[0] = base + (float)x;
            p[1] = base + (float)y;
            p[2] = base;
        }
    }
}

static void write_exr(const char *name, const Image *image, const char *spp, char *path,
                      size_t len)
{
    tu_tmp_path(path, len, name);
    ImageMeta meta = {0};
    if (spp) {
        image_meta_add(&meta, "tristim.spp", spp);
    }
    Diag diag;
    diag_init(&diag);
    cr_assert(exr_write(path, image, &meta, &diag), "%s", diag.error);
}

Test(compare, rmse_and_means_by_hand)
{
    Image a, ref;
    make_image(&a, 1.0f);
    make_image(&ref, 1.0f);
    /* Perturb two pixels: (1, 0) X by +0.3, (2, 2) Z by -0.6. */
    a.xyz[3 * 1 + 0] += 0.3f;
    a.xyz[3 * (2 * 4 + 2) + 2] -= 0.6f;
    CmpRect all = cmp_full_rect(4, 3);
    CmpStats st;
    cmp_stats(&a, &ref, &all, &st);
    /* eq. 12: sqrt((0.09 + 0.36) / (3 * 12)). */
    cr_assert_float_eq(st.rmse, sqrt(0.45 / 36.0), 1e-6);
    cr_assert_eq(st.pixels, 12);
    /* Reference means: X = 1 + 1.5, Y = 1 + 1, Z = 1; image X mean +0.3/12, Z mean -0.6/12. */
    cr_assert_float_eq(st.mean_ref[0], 2.5, 1e-6);
    cr_assert_float_eq(st.mean_ref[1], 2.0, 1e-6);
    cr_assert_float_eq(st.mean[0], 2.5 + 0.025, 1e-6);
    cr_assert_float_eq(st.mean[2], 1.0 - 0.05, 1e-6);
    cr_assert_float_eq(st.rel_error[0], 0.025 / 2.5, 1e-6);
    cr_assert_float_eq(st.rel_error[1], 0.0, 0.0);
    cr_assert_float_eq(st.rel_error[2], 0.05, 1e-6);
    /* A region holding only the first perturbed pixel: sqrt(0.09 / 3). */
    CmpRect r;
    char why[256];
    cr_assert(cmp_parse_rect("first=1,0,2,1", &r, why, sizeof(why)), "%s", why);
    cr_assert_str_eq(r.name, "first");
    cmp_stats(&a, &ref, &r, &st);
    cr_assert_float_eq(st.rmse, sqrt(0.03), 1e-6);
    cr_assert_float_eq(cmp_pixel_error(&a, &ref, 1), sqrt(0.03), 1e-6);
    /* Bad rectangles. */
    Diag diag;
    diag_init(&diag);
    cr_assert(cmp_parse_rect("out=2,1,5,3", &r, why, sizeof(why)));
    cr_assert(!cmp_check_rect(&r, 4, 3, &diag));
    cr_assert(strstr(diag.error, "outside the 4x3 image") != NULL, "%s", diag.error);
    cr_assert(!cmp_parse_rect("=1,2,3,4", &r, why, sizeof(why)));
    cr_assert(!cmp_parse_rect("a=1,2,3", &r, why, sizeof(why)));
    cr_assert(!cmp_parse_rect("a=1,2,3,x", &r, why, sizeof(why)));
    /* Scaling a scene region to another resolution. */
    CmpRect big = {"b", 100, 50, 300, 150};
    CmpRect small = cmp_scale_rect(&big, 640, 480, 64, 48);
    cr_assert(small.x0 == 10 && small.y0 == 5 && small.x1 == 30 && small.y1 == 15);
    image_free(&a);
    image_free(&ref);
}

Test(compare, merge_is_the_sample_weighted_mean)
{
    Image a, b, m;
    make_image(&a, 1.0f);
    make_image(&b, 5.0f);
    Image both[2] = {a, b};
    double w[2] = {1.0, 3.0};
    Diag diag;
    diag_init(&diag);
    cr_assert(cmp_merge(both, w, 2, &m, &diag));
    /* (1 * 1 + 3 * 5) / 4 = 4 at pixel 0's Z. */
    cr_assert_float_eq(m.xyz[2], 4.0f, 1e-6f);
    image_free(&m);
    /* Through the command line, with the weights from tristim.spp. */
    char pa[512], pb[512], pm[512], args[2048];
    write_exr("merge_a.exr", &a, "1", pa, sizeof(pa));
    write_exr("merge_b.exr", &b, "3", pb, sizeof(pb));
    tu_tmp_path(pm, sizeof(pm), "merge_out.exr");
    snprintf(args, sizeof(args), "merge %s %s %s", pm, pa, pb);
    cr_assert_eq(run_cli(args), 0, "%s", output);
    cr_assert(exr_read(pm, &m, &diag), "%s", diag.error);
    cr_assert_float_eq(m.xyz[2], 4.0f, 1e-6f);
    char spp[32];
    cr_assert(exr_read_string_attribute(pm, "tristim.spp", spp, sizeof(spp)));
    cr_assert_str_eq(spp, "4");
    image_free(&m);
    /* An EXR without a sample count cannot be weighted. */
    write_exr("merge_nospp.exr", &a, NULL, pb, sizeof(pb));
    snprintf(args, sizeof(args), "merge %s %s %s", pm, pa, pb);
    cr_assert_eq(run_cli(args), 2, "%s", output);
    cr_assert(strstr(output, "tristim.spp") != NULL, "%s", output);
    image_free(&a);
    image_free(&b);
}

/* The "rmse" value of the region called `name` in compare's JSON output (NAN when absent). */
static double json_rmse(const char *json, const char *name)
{
    char key[128];
    snprintf(key, sizeof(key), "\"name\": \"%s\"", name);
    const char *at = strstr(json, key);
    const char *value = at ? strstr(at, "\"rmse\": ") : NULL;
    return value ? strtod(value + 8, NULL) : (double)NAN;
}

Test(compare, command_prints_rmse_regions_and_json)
{
    Image a, ref;
    make_image(&a, 1.0f);
    make_image(&ref, 1.0f);
    a.xyz[3 * 1 + 0] += 0.3f;
    char pa[512], pr[512], map[512], args[2048];
    write_exr("cmp_a.exr", &a, NULL, pa, sizeof(pa));
    write_exr("cmp_ref.exr", &ref, NULL, pr, sizeof(pr));
    tu_tmp_path(map, sizeof(map), "cmp_map.png");
    remove(map);
    snprintf(args, sizeof(args), "compare %s %s --region first=1,0,2,1 --json --error-map %s",
             pa, pr, map);
    cr_assert_eq(run_cli(args), 0, "%s", output);
    /* sqrt(0.09 / 36) = 0.05 overall, sqrt(0.03) in the region. */
    cr_assert_float_eq(json_rmse(output, "all"), 0.05, 1e-6, "%s", output);
    cr_assert_float_eq(json_rmse(output, "first"), sqrt(0.03), 1e-6, "%s", output);
    cr_assert(tu_file_exists(map));
    snprintf(args, sizeof(args), "compare %s %s", pa, pr);
    cr_assert_eq(run_cli(args), 0, "%s", output);
    cr_assert(strstr(output, "all") != NULL && strstr(output, "0.05") != NULL, "%s", output);
    /* Images without tristim's attributes (another program's) are compared unchecked. */
    cr_assert(strstr(output, "warning") == NULL, "%s", output);
    image_free(&a);
    image_free(&ref);
}

/* compare's checks of the two renders' attributes: the normal comparisons (a short render
 * against a long reference in another mode and seed, two halves of one sequence) are silent,
 * each mistake is named, and the table and exit status stay the same. */
Test(compare, command_warns_about_incomparable_renders, .timeout = 120)
{
    static const struct {
        const char *name;
        const char *options;
    } renders[] = {
        {"w_img.exr", "--spp 4"},
        {"w_ref.exr", "--spp 64 --seed 2 --wavelengths hero:3"},
        {"w_depth.exr", "--spp 64 --seed 2 --max-depth 3 --range 400:700"},
        {"w_rgb.exr", "--spp 64 --seed 2 --wavelengths rgb"},
        {"w_same8.exr", "--spp 8"},
        {"w_next8.exr", "--spp 8 --first-sample 4"},
        {"w_ppm4.exr", "--integrator ppm --radius-schedule global --photons 500 --passes 4"},
        {"w_ppm2.exr", "--integrator ppm --radius-schedule global --photons 500 --passes 2 "
                       "--seed 2"},
        {"w_ppm_same.exr", "--integrator ppm --radius-schedule global --photons 500 --passes 6"},
    };
    char paths[ARRAY_LEN(renders)][512];
    char args[2048];
    for (size_t i = 0; i < ARRAY_LEN(renders); i++) {
        tu_tmp_path(paths[i], sizeof(paths[i]), renders[i].name);
        snprintf(args, sizeof(args), "render scenes/cornell.yaml --resolution 16x12 --quiet %s "
                 "-o %s", renders[i].options, paths[i]);
        cr_assert_eq(run_cli(args), 0, "%s: %s", args, output);
    }
    char furnace[512];
    tu_tmp_path(furnace, sizeof(furnace), "w_furnace.exr");
    snprintf(args, sizeof(args), "render scenes/furnace.yaml --resolution 16x12 --quiet --spp 64 "
             "--seed 2 -o %s", furnace);
    cr_assert_eq(run_cli(args), 0, "%s", output);
    enum { IMG, REF, DEPTH, RGB, SAME8, NEXT8, PPM4, PPM2, PPM_SAME };
    const struct {
        const char *image;
        const char *reference;
        const char *warning;    /* NULL: none */
    } cases[] = {
        /* Another mode, seed and count; a pt render against a ppm reference; the samples
         * after the image's in its own sequence: what comparing against a reference is for,
         * so only the differing options are named. */
        {paths[IMG], paths[REF], "rendered with other options than the reference"},
        {paths[IMG], paths[REF], "tristim.wavelengths tristimulus:1 against hero:3, "
                                 "tristim.spp 4 against 64, tristim.seed 1 against 2"},
        {paths[IMG], paths[PPM_SAME], "tristim.integrator pt against ppm"},
        {paths[IMG], paths[PPM_SAME], "tristim.spp 4 against none, tristim.passes none "
                                      "against 6"},
        {paths[IMG], paths[NEXT8], "tristim.spp 4 against 8, tristim.first 0 against 4"},
        /* One range twice (a rerun, another build): a reproducibility check, not an error. */
        {paths[IMG], paths[IMG], NULL},
        {paths[PPM4], paths[PPM4], NULL},
        {paths[DEPTH], paths[REF], "tristim.range_nm 400:700 against 380:780, "
                                   "tristim.max_depth 3 against 16"},
        {furnace, paths[REF], "tristim.scene furnace.yaml against cornell.yaml"},
        {paths[IMG], paths[RGB], "the reference is rendered in rgb"},
        {paths[RGB], paths[IMG], "the reference has fewer spp (4) than the image"},
        {paths[PPM4], paths[PPM2], "the reference has fewer passes (2) than the image"},
        /* 4 samples of 4 and 8 shared: 1 - 8 / 12 of the squared error, an RMSE 42% low. */
        {paths[IMG], paths[SAME8], "shares 4 samples with the reference"},
        {paths[IMG], paths[SAME8], "the RMSE is about 42% lower"},
        /* 4 passes of 4 and 6: 1 - 8 / 10, 55% low. */
        {paths[PPM4], paths[PPM_SAME], "shares 4 passes with the reference"},
        {paths[PPM4], paths[PPM_SAME], "the RMSE is about 55% lower"},
    };
    for (size_t i = 0; i < ARRAY_LEN(cases); i++) {
        snprintf(args, sizeof(args), "compare %s %s", cases[i].image, cases[i].reference);
        cr_assert_eq(run_cli(args), 0, "%s: %s", args, output);
        cr_expect(strstr(output, "rmse") != NULL, "%s: no table in: %s", args, output);
        if (!cases[i].warning) {
            cr_expect(strstr(output, "warning") == NULL, "%s: %s", args, output);
            continue;
        }
        cr_expect(strstr(output, cases[i].warning) != NULL, "%s: expected '%s' in: %s", args,
                  cases[i].warning, output);
        cr_expect(strstr(output, ": warning: ") != NULL, "%s: %s", args, output);
    }
    /* --json's stdout stays JSON; the warning goes to stderr. */
    snprintf(args, sizeof(args), "compare %s %s --json 2>/dev/null", paths[DEPTH], paths[REF]);
    cr_assert_eq(run_cli(args), 0, "%s", output);
    cr_assert(output[0] == '{' && strstr(output, "warning") == NULL, "%s", output);
}

Test(compare, command_errors_exit_2)
{
    Image a, wide;
    make_image(&a, 1.0f);
    Diag diag;
    diag_init(&diag);
    cr_assert(image_init(&wide, 5, 3, &diag));
    char pa[512], pw[512], text[512], map[512], args[2048];
    write_exr("cmp_err_a.exr", &a, NULL, pa, sizeof(pa));
    write_exr("cmp_err_wide.exr", &wide, NULL, pw, sizeof(pw));
    tu_tmp_path(text, sizeof(text), "cmp_not_exr.exr");
    cr_assert(tu_write_file(text, "this is not an EXR file\n"));
    tu_tmp_path(map, sizeof(map), "cmp_err_map.png");
    remove(map);
    struct {
        const char *args;
        const char *message;
    } cases[] = {
        {"compare A W", "is 4x3 but the reference"},
        {"compare A T", "not an OpenEXR file"},
        {"compare A A --region far=3,2,9,9", "region 'far' [3, 2, 9, 9] is empty or outside"},
        {"compare A A --region bad", "--region: expected NAME=x0,y0,x1,y1"},
        {"compare A", "compare needs IMAGE.exr and REFERENCE.exr"},
        {"compare A A --frob 1", "unknown option '--frob'"},
        {"compare A A --regions-from tests/data/bad_nan.yaml", "bad_nan.yaml:4:10: error"},
        {"compare A W --error-map M", "is 4x3 but the reference"},
    };
    for (size_t i = 0; i < ARRAY_LEN(cases); i++) {
        char expanded[2048] = "";
        for (const char *p = cases[i].args; *p; p++) {
            const char *sub = *p == 'A' && p[1] != 'r' ? pa
                              : *p == 'W'              ? pw
                              : *p == 'T'              ? text
                              : *p == 'M'              ? map
                                                       : NULL;
            if (sub && (p == cases[i].args || p[-1] == ' ')) {
                strcat(expanded, sub);
            } else {
                strncat(expanded, p, 1);
            }
        }
        snprintf(args, sizeof(args), "%s", expanded);
        cr_expect_eq(run_cli(args), 2, "'%s': %s", args, output);
        cr_expect(strstr(output, cases[i].message) != NULL, "'%s': expected '%s' in %s", args,
                  cases[i].message, output);
    }
    cr_assert(!tu_file_exists(map));
    /* An EXR without X, Y and Z (written with the raw API). */
    char prgb[512];
    tu_tmp_path(prgb, sizeof(prgb), "cmp_rgb_only.exr");
    static const char *const names[3] = {"R", "G", "B"};
    static const exr_pixel_type_t types[3] = {EXR_PIXEL_FLOAT, EXR_PIXEL_FLOAT, EXR_PIXEL_FLOAT};
    float data[3 * 4 * 3] = {0};
    eu_write_raw(prgb, 4, 3, 3, names, types, data);
    snprintf(args, sizeof(args), "compare %s %s", pa, prgb);
    cr_assert_eq(run_cli(args), 2, "%s", output);
    cr_assert(strstr(output, "missing channel 'X'") != NULL, "%s", output);
    image_free(&a);
    image_free(&wide);
}

/* Parse the curve CSV: header columns and rows of numbers. */
static int read_curve(const char *path, char *header, size_t header_len, double rows[][4],
                      int max_rows)
{
    FILE *f = fopen(path, "r");
    cr_assert_not_null(f, "%s", path);
    cr_assert(fgets(header, (int)header_len, f) != NULL);
    int n = 0;
    char line[512];
    while (n < max_rows && fgets(line, sizeof(line), f)) {
        int got = sscanf(line, "%lf,%lf,%lf,%lf", &rows[n][0], &rows[n][1], &rows[n][2],
                         &rows[n][3]);
        cr_assert_geq(got, 3, "bad row '%s'", line);
        n++;
    }
    fclose(f);
    return n;
}

Test(compare, curve_is_monotone_in_time_and_falls, .timeout = 300)
{
    char scene[512], ref[512], out[512], curve[512], args[4096];
    tu_tmp_path(scene, sizeof(scene), "curve_scene.yaml");
    cr_assert(tu_write_file(scene,
        "camera: {location: [0, 0, -4], look_at: [0, 0, 0], angle: 40, resolution: [24, 16]}\n"
        "background: {emission: D65, scale: 1}\n"
        "materials: {leaf: {type: diffuse, reflectance: {file: colorchecker_ohta.csv,"
        " column: foliage}}}\n"
        "objects: [{type: sphere, center: [0, 0, 0], radius: 1, material: leaf}]\n"
        "regions: {centre: [8, 4, 16, 12]}\n"));
    tu_tmp_path(ref, sizeof(ref), "curve_ref.exr");
    tu_tmp_path(out, sizeof(out), "curve_out.exr");
    tu_tmp_path(curve, sizeof(curve), "curve.csv");
    remove(curve);
    snprintf(args, sizeof(args), "render %s --spp 512 --wavelengths spectral:32 -o %s --quiet",
             scene, ref);
    cr_assert_eq(run_cli(args), 0, "%s", output);
    snprintf(args, sizeof(args),
             "render %s --spp 64 --reference %s --curve %s --curve-every 0 -o %s --quiet",
             scene, ref, curve, out);
    cr_assert_eq(run_cli(args), 0, "%s", output);
    char header[256];
    static double rows[128][4];
    int n = read_curve(curve, header, sizeof(header), rows, 128);
    cr_assert_str_eq(header, "seconds,samples,rmse,rmse_centre\n");
    /* --curve-every 0: a row after every pass. */
    cr_assert_eq(n, 64);
    double sx = 0, sy = 0, sxx = 0, sxy = 0;
    for (int i = 0; i < n; i++) {
        cr_assert_eq(rows[i][1], (double)(i + 1));
        if (i > 0) {
            cr_assert_geq(rows[i][0], rows[i - 1][0], "seconds must not decrease");
        }
        double lx = log(rows[i][1]);
        double ly = log(rows[i][2]);
        sx += lx;
        sy += ly;
        sxx += lx * lx;
        sxy += lx * ly;
    }
    /* Log-log slope of RMSE against samples: about -1/2 for a converging Monte Carlo render. */
    double slope = (n * sxy - sx * sy) / (n * sxx - sx * sx);
    printf("curve slope %.3f, rmse %.4f -> %.4f\n", slope, rows[0][2], rows[n - 1][2]);
    fflush(stdout);
    cr_assert_lt(slope, -0.3);
    cr_assert_lt(rows[n - 1][2], 0.5 * rows[0][2]);
    /* Photon mapping writes the same curve, one row per pass. */
    snprintf(args, sizeof(args),
             "render %s --integrator ppm --passes 12 --photons 3000 --reference %s --curve %s "
             "--curve-every 0 -o %s --quiet", scene, ref, curve, out);
    cr_assert_eq(run_cli(args), 0, "%s", output);
    n = read_curve(curve, header, sizeof(header), rows, 128);
    cr_assert_eq(n, 12);
    cr_assert_lt(rows[n - 1][2], rows[0][2], "ppm rmse %.4f -> %.4f", rows[0][2],
                 rows[n - 1][2]);
    /* A reference of another size is rejected before rendering. */
    snprintf(args, sizeof(args),
             "render %s --spp 4 --resolution 12x8 --reference %s --curve %s -o %s --quiet",
             scene, ref, curve, out);
    cr_assert_eq(run_cli(args), 2, "%s", output);
    cr_assert(strstr(output, "the reference") != NULL, "%s", output);
}
