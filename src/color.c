#include "color.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>

#include "diag.h"
#include "spectra_builtin.h"
#include "table.h"

/* Paper eq. 5: linear sRGB from CIE XYZ (D65 white). */
static const double XYZ_TO_SRGB[3][3] = {
    {3.2404542, -1.5371385, -0.4985314},
    {-0.9692660, 1.8760108, 0.0415560},
    {0.0556434, -0.2040259, 1.0572252},
};


void color_xyz_to_linear_srgb(const double xyz[3], double rgb[3])
{
    for (int i = 0; i < 3; i++) {
        rgb[i] = XYZ_TO_SRGB[i][0] * xyz[0] + XYZ_TO_SRGB[i][1] * xyz[1] +
                 XYZ_TO_SRGB[i][2] * xyz[2];
    }
}

/* The exact inverse of eq. 5's matrix (by cofactors), so rgb -> xyz -> rgb round-trips to
 * rounding; the published 7-digit inverse tables are only approximately inverse. */
void color_linear_srgb_to_xyz(const double rgb[3], double xyz[3])
{
    const double (*m)[3] = XYZ_TO_SRGB;
    double inv[3][3];
    for (int i = 0; i < 3; i++) {
        for (int j = 0; j < 3; j++) {
            /* Cofactor of m[j][i] (transposed), cyclic indices avoid sign bookkeeping. */
            int r1 = (j + 1) % 3, r2 = (j + 2) % 3, c1 = (i + 1) % 3, c2 = (i + 2) % 3;
            inv[i][j] = m[r1][c1] * m[r2][c2] - m[r1][c2] * m[r2][c1];
        }
    }
    double det = m[0][0] * inv[0][0] + m[0][1] * inv[1][0] + m[0][2] * inv[2][0];
    for (int i = 0; i < 3; i++) {
        xyz[i] = (inv[i][0] * rgb[0] + inv[i][1] * rgb[1] + inv[i][2] * rgb[2]) / det;
    }
}

/* ---- CMF tables ------------------------------------------------------------------------------ */

Color *color_create(const char *data_dir, Diag *diag)
{
    Color *color = calloc(1, sizeof(*color));
    if (!color) {
        diag_runtime(diag, NULL, "out of memory");
        return NULL;
    }
    for (int j = 0; j < SPEC_GRID_COUNT; j++) {
        color->grid_lambda[j] = (float)(SPEC_GRID_LO + j);
    }
    char path[4096];
    snprintf(path, sizeof(path), "%s/%s", data_dir, COLOR_CMF_FILE);
    Table table;
    if (!table_load(path, NULL, &color->arena, &table, diag)) {
        color_destroy(color);
        return NULL;
    }
    static const char *const columns[3] = {"xbar", "ybar", "zbar"};
    for (int c = 0; c < 3; c++) {
        int column = table_find_column(&table, columns[c]);
        SrcLoc at = srcloc_file(table.path);
        if (column < 0) {
            diag_input(diag, &at, "no column '%s'", columns[c]);
            color_destroy(color);
            return NULL;
        }
        if (table.rows < 2) {
            diag_input(diag, &at, "a colour-matching table needs at least two rows");
            color_destroy(color);
            return NULL;
        }
        float *lambda = NULL;
        float *values = NULL;
        if (!table_extract(&table, column, &color->arena, &lambda, &values, diag)) {
            color_destroy(color);
            return NULL;
        }
        for (int r = 0; r < table.rows; r++) {
            if (values[r] < 0.0f) {
                SrcLoc row = {table.path, 0, 0};
                diag_input(diag, &row, "%s is negative (%g) at %g nm", columns[c],
                           (double)values[r], (double)lambda[r]);
                color_destroy(color);
                return NULL;
            }
        }
        color->cmf[c] = curve_piecewise(lambda, values, table.rows);
        if (lambda[0] > (float)SPEC_GRID_LO ||
            lambda[table.rows - 1] < (float)(SPEC_GRID_LO + SPEC_GRID_COUNT - 1) ||
            !curve_tabulate(&color->cmf[c], color->cmf_grid[c])) {
            diag_input(diag, &at, "the colour-matching table must cover %d-%d nm with rows on "
                       "whole nanometres", SPEC_GRID_LO, SPEC_GRID_LO + SPEC_GRID_COUNT - 1);
            color_destroy(color);
            return NULL;
        }
        color->cmf[c].grid = color->cmf_grid[c];
        if (!lindist_init(&color->cmf_dist[c], lambda, values, table.rows, diag)) {
            color_destroy(color);
            return NULL;
        }
        color->table_lo = lambda[0];
        color->table_hi = lambda[table.rows - 1];
    }
    const BuiltinSpectrum *d65 = spectra_builtin_find("D65");
    if (!spectra_builtin_load(d65, data_dir, NULL, &color->arena, &color->d65, diag)) {
        color_destroy(color);
        return NULL;
    }
    return color;
}

void color_destroy(Color *color)
{
    if (!color) {
        return;
    }
    for (int c = 0; c < 3; c++) {
        lindist_free(&color->cmf_dist[c]);
    }
    arena_free(&color->arena);
    free(color);
}

double color_cmf_integral(const Color *color, int c, float lo, float hi)
{
    Curve one = curve_constant(1.0f);
    return curve_integrate_product(&color->cmf[c], &one, lo, hi);
}

float color_cmf(const Color *color, int c, float lambda_nm)
{
    if (lambda_nm < color->table_lo || lambda_nm > color->table_hi) {
        return 0.0f;
    }
    return curve_eval(&color->cmf[c], lambda_nm);
}

void color_spectrum_to_xyz(const Color *color, const Curve *spectrum, float lo, float hi,
                           double xyz[3])
{
    double k = color_cmf_integral(color, COLOR_Y, lo, hi);
    for (int c = 0; c < 3; c++) {
        xyz[c] = curve_integrate_product(spectrum, &color->cmf[c], lo, hi) / k;
    }
}

double color_luminance(const Color *color, const Curve *spectrum, float lo, float hi)
{
    double k = color_cmf_integral(color, COLOR_Y, lo, hi);
    return curve_integrate_product(spectrum, &color->cmf[COLOR_Y], lo, hi) / k;
}

void color_curve_channels(const Color *color, const Curve *curve, ColorQuantity quantity,
                          ColorSpace space, float lo, float hi, float channels[3])
{
    double xyz[3];
    switch (quantity) {
    case COLOR_EMISSION:
        /* A radiance's tristimulus values (eqs. 2-4), then eq. 5 for sRGB. */
        color_spectrum_to_xyz(color, curve, lo, hi, xyz);
        if (space == COLOR_SPACE_LINEAR_SRGB) {
            double rgb[3];
            color_xyz_to_linear_srgb(xyz, rgb);
            for (int c = 0; c < 3; c++) {
                channels[c] = (float)rgb[c];
            }
        } else {
            for (int c = 0; c < 3; c++) {
                channels[c] = (float)xyz[c];
            }
        }
        return;
    case COLOR_REFLECTANCE: {
        /* XYZ of the reflectance under D65 over XYZ of a perfect white under D65, per channel
         * (after eq. 5 for sRGB), so a perfect white is exactly (1, 1, 1); clamped to [0, 1]
         * because an out-of-gamut colour would otherwise reflect negative or amplified light. */
        Curve one = curve_constant(1.0f);
        double white[3];
        for (int c = 0; c < 3; c++) {
            xyz[c] = curve_integrate_product3(curve, &color->d65, &color->cmf[c], lo, hi);
            white[c] = curve_integrate_product3(&one, &color->d65, &color->cmf[c], lo, hi);
        }
        if (space == COLOR_SPACE_LINEAR_SRGB) {
            double a[3], b[3];
            color_xyz_to_linear_srgb(xyz, a);
            color_xyz_to_linear_srgb(white, b);
            for (int c = 0; c < 3; c++) {
                xyz[c] = a[c];
                white[c] = b[c];
            }
        }
        for (int c = 0; c < 3; c++) {
            double v = white[c] != 0.0 ? xyz[c] / white[c] : 0.0;
            channels[c] = (float)fmin(fmax(v, 0.0), 1.0);
        }
        return;
    }
    case COLOR_QUANTITY_COUNT:
        break;
    }
    ASSERT(!"bad colour quantity");
}
