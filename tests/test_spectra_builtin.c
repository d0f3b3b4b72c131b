#include <criterion/criterion.h>
#include <math.h>
#include <string.h>

#include "arena.h"
#include "curve.h"
#include "diag.h"
#include "spectra_builtin.h"
#include "testutil.h"

Test(spectra_builtin, find_is_an_exact_name_match)
{
    for (int i = 0; i < spectra_builtin_count; i++) {
        cr_assert_eq(spectra_builtin_find(spectra_builtins[i].name), &spectra_builtins[i],
                     "%s is not unique", spectra_builtins[i].name);
    }
    cr_assert_null(spectra_builtin_find("D66"));
    cr_assert_null(spectra_builtin_find("d65"));
    cr_assert_null(spectra_builtin_find(""));
}

Test(spectra_builtin, every_entry_loads_from_the_data_directory)
{
    Arena arena;
    arena_init(&arena);
    for (int i = 0; i < spectra_builtin_count; i++) {
        const BuiltinSpectrum *b = &spectra_builtins[i];
        Diag diag;
        diag_init(&diag);
        Curve curve;
        cr_assert(spectra_builtin_load(b, tu_data_dir(), NULL, &arena, &curve, &diag), "%s: %s",
                  b->name, diag.error);
        cr_assert_eq(curve.kind, b->form == BUILTIN_SELLMEIER ? CURVE_SELLMEIER : CURVE_PIECEWISE,
                     "%s", b->name);
        cr_assert_float_eq(curve.scale, 1.0f, 0.0f, "%s", b->name);
        for (float l = 380.0f; l <= 780.0f; l += 5.0f) {
            float v = curve_eval(&curve, l);
            cr_assert(isfinite(v) && v >= 0.0f, "%s at %g nm: %g", b->name, (double)l, (double)v);
        }
        cr_assert(strlen(b->description) > 10, "%s", b->name);
    }
    arena_free(&arena);
}

Test(spectra_builtin, tables_and_sellmeier_coefficients_as_published)
{
    Arena arena;
    arena_init(&arena);
    Diag diag;
    diag_init(&diag);
    Curve c;
    /* Illuminants as tabulated: E, D65 and A are 100 at 560 nm; render setup normalises. */
    const char *at_100[3] = {"E", "D65", "A"};
    for (int i = 0; i < 3; i++) {
        cr_assert(spectra_builtin_load(spectra_builtin_find(at_100[i]), tu_data_dir(), NULL,
                                       &arena, &c, &diag), "%s", diag.error);
        cr_assert_float_eq(curve_eval(&c, 560.0f), 100.0f, 0.0f, "%s", at_100[i]);
        cr_assert(spectra_builtin_find(at_100[i])->illuminant);
    }
    /* SCHOTT N-BK7, the catalogue's Sellmeier formula (SCHOTT optical glass data sheet;
     * refractiveindex.info, specs/SCHOTT-optical): n(550 nm) = 1.518522, n(400) = 1.530849. */
    cr_assert(spectra_builtin_load(spectra_builtin_find("BK7"), tu_data_dir(), NULL, &arena, &c,
                                   &diag), "%s", diag.error);
    cr_assert_float_eq(curve_eval(&c, 550.0f), 1.518522f, 2e-6f);
    cr_assert_float_eq(curve_eval(&c, 400.0f), 1.530849f, 2e-6f);
    cr_assert(!spectra_builtin_find("BK7")->illuminant);
    /* Green 2008 silicon, the table's first row: n = 1.665, k = 3.665 at 250 nm. */
    cr_assert(spectra_builtin_load(spectra_builtin_find("Si_n"), tu_data_dir(), NULL, &arena, &c,
                                   &diag), "%s", diag.error);
    cr_assert_float_eq(curve_eval(&c, 250.0f), 1.665f, 0.0f);
    cr_assert(spectra_builtin_load(spectra_builtin_find("Si_k"), tu_data_dir(), NULL, &arena, &c,
                                   &diag), "%s", diag.error);
    cr_assert_float_eq(curve_eval(&c, 250.0f), 3.665f, 0.0f);
    arena_free(&arena);
}

Test(spectra_builtin, missing_file_is_an_input_error_at_the_naming_node)
{
    Arena arena;
    arena_init(&arena);
    Diag diag;
    diag_init(&diag);
    SrcLoc loc = {"scene.yaml", 7, 12};
    Curve c;
    cr_assert(!spectra_builtin_load(spectra_builtin_find("F12"), "/nonexistent/tristim", &loc,
                                    &arena, &c, &diag));
    cr_assert_eq(diag.kind, DIAG_INPUT);
    cr_assert(strstr(diag.error, "scene.yaml:7:12: error: cannot read '") == diag.error, "%s",
              diag.error);
    cr_assert(strstr(diag.error, "illuminant_f12.csv") != NULL, "%s", diag.error);
    arena_free(&arena);
}
