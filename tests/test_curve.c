#include <criterion/criterion.h>
#include <math.h>

#include "curve.h"

Test(curve, piecewise_curves)
{
    static const float uniform_l[4] = {400, 410, 420, 430};
    static const float uniform_v[4] = {0.1f, 0.3f, 0.2f, 0.6f};
    static const float ragged_l[3] = {400.5f, 403.0f, 500.0f};
    static const float ragged_v[3] = {1.0f, 2.0f, 0.0f};
    Curve u = curve_piecewise(uniform_l, uniform_v, 4);
    Curve r = curve_piecewise(ragged_l, ragged_v, 3);
    cr_assert(u.uniform);
    cr_assert(!r.uniform);
    /* Exact at knots, linear between, held constant outside. */
    for (int i = 0; i < 4; i++) {
        cr_assert_float_eq(curve_eval(&u, uniform_l[i]), uniform_v[i], 1e-7f);
    }
    cr_assert_float_eq(curve_eval(&u, 405.0f), 0.2f, 1e-6f);
    cr_assert_float_eq(curve_eval(&u, 427.5f), 0.5f, 1e-6f);
    cr_assert_float_eq(curve_eval(&u, 300.0f), 0.1f, 0.0f);
    cr_assert_float_eq(curve_eval(&u, 900.0f), 0.6f, 0.0f);
    cr_assert_float_eq(curve_eval(&r, 401.75f), 1.5f, 1e-6f);
    cr_assert_float_eq(curve_eval(&r, 451.5f), 1.0f, 1e-6f);
    float mn, mx;
    curve_range(&r, 380.0f, 780.0f, &mn, &mx);
    cr_assert_float_eq(mn, 0.0f, 0.0f);
    cr_assert_float_eq(mx, 2.0f, 0.0f);
    curve_range(&u, 405.0f, 415.0f, &mn, &mx);
    cr_assert_float_eq(mn, 0.2f, 1e-6f);
    cr_assert_float_eq(mx, 0.3f, 1e-6f);
    Curve single = curve_piecewise(ragged_l, ragged_v, 1);
    cr_assert_float_eq(curve_eval(&single, 700.0f), 1.0f, 0.0f);
}

Test(curve, exact_product_integral)
{
    /* (a + b l) (c + d l) over [0, 10] with knots only at the ends of one curve. */
    static const float l1[2] = {0.0f, 10.0f};
    static const float v1[2] = {1.0f, 3.0f};     /* 1 + 0.2 l */
    static const float l2[3] = {2.0f, 4.0f, 8.0f};
    static const float v2[3] = {5.0f, 1.0f, 1.0f};
    Curve a = curve_piecewise(l1, v1, 2);
    Curve b = curve_piecewise(l2, v2, 3);
    /* b: 5 on [0,2], 5 - 2(l-2) on [2,4], 1 on [4,10]. Integrate by hand:
     * [0,2]: 5 int (1 + .2l) = 5 (2 + .4) = 12
     * [2,4]: int (1 + .2l)(9 - 2l) = int 9 - .2l - .4l^2 = [9l - .1l^2 - .4l^3/3]_2^4
     *        = (36 - 1.6 - 25.6/3) - (18 - .4 - 3.2/3) = 16.8 - 22.4/3
     * [4,10]: int (1 + .2l) = 6 + .1 (100 - 16) = 14.4 */
    double expected = 12.0 + (16.8 - 22.4 / 3.0) + 14.4;
    /* Lane values are floats (0.2 is inexact): 1e-6 relative. */
    cr_assert_float_eq(curve_integrate_product(&a, &b, 0.0f, 10.0f), expected, 1e-6 * expected);
    Curve one = curve_constant(1.0f);
    cr_assert_float_eq(curve_integrate_product(&a, &one, 0.0f, 10.0f), 20.0, 1e-12);
    cr_assert_float_eq(curve_integrate_product(&a, &one, 5.0f, 5.0f), 0.0, 0.0);
}

Test(curve, analytic_dispersion_curves)
{
    /* SCHOTT N-BK7, the catalogue's Sellmeier formula (SCHOTT optical glass data sheet;
     * refractiveindex.info, specs/SCHOTT-optical): n(550 nm) = 1.518522, n(400) = 1.530849. */
    Curve bk7 = curve_constant(0.0f);
    bk7.kind = CURVE_SELLMEIER;
    const double b[3] = {1.03961212, 0.231792344, 1.01046945};
    const double c[3] = {0.00600069867, 0.0200179144, 103.560653};
    for (int i = 0; i < 3; i++) {
        bk7.sellmeier_b[i] = b[i];
        bk7.sellmeier_c[i] = c[i];
    }
    cr_assert_float_eq(curve_eval(&bk7, 550.0f), 1.518522f, 2e-6f);
    cr_assert_float_eq(curve_eval(&bk7, 400.0f), 1.530849f, 2e-6f);
    Curve cauchy = curve_constant(0.0f);
    cauchy.kind = CURVE_CAUCHY;
    cauchy.cauchy_a = 1.5046;
    cauchy.cauchy_b = 0.00420;
    cr_assert_float_eq(curve_eval(&cauchy, 500.0f), 1.5046f + 0.0042f / 0.25f, 1e-6f);
}

Test(curve, tabulate_only_what_the_grid_represents)
{
    static const float whole_l[4] = {350, 400, 405, 900};
    static const float whole_v[4] = {0.2f, 0.9f, 0.1f, 0.5f};
    static const float ragged_l[2] = {400.5f, 600.0f};
    static const float ragged_v[2] = {0.1f, 0.7f};
    float grid[SPEC_GRID_COUNT];
    /* Knots on whole nanometres (some outside the grid): the grid holds the curve, scale
     * applied, at every grid wavelength. */
    Curve whole = curve_piecewise(whole_l, whole_v, 4);
    whole.scale = 3.0f;
    cr_assert(curve_tabulate(&whole, grid));
    for (int i = 0; i < SPEC_GRID_COUNT; i++) {
        cr_assert_eq(grid[i], curve_eval(&whole, (float)(SPEC_GRID_LO + i)), "grid %d", i);
    }
    Curve constant = curve_constant(0.25f);
    constant.scale = 2.0f;
    cr_assert(curve_tabulate(&constant, grid));
    cr_assert_eq(grid[SPEC_GRID_COUNT - 1], 0.5f);
    /* A knot between grid points, or an analytic formula, is not linear between grid points. */
    Curve ragged = curve_piecewise(ragged_l, ragged_v, 2);
    cr_assert(!curve_tabulate(&ragged, grid + 0));
    Curve sellmeier = curve_constant(0.0f);
    sellmeier.kind = CURVE_SELLMEIER;
    cr_assert(!curve_tabulate(&sellmeier, grid + 0));
}
