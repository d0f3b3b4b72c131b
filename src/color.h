/* color: colour-matching functions, tristimulus integrals and colour-space conversion.
 *
 * Contract: a Color holds the CIE 1931 2-degree CMFs loaded from `<data_dir>/cie1931_2deg_1nm.csv`
 * (piecewise linear between the 1 nm table entries, 360-830 nm), the sampling tables built
 * from them and the D65 table (from the built-in spectra). It owns its memory (color_destroy
 * frees it) and is read-only, hence thread-safe, after color_create.
 *
 * Conventions: k = int_lo^hi ybar dl (paper eq. 2-4); XYZ of a radiance L is (1/k) int f_xi L;
 * linear sRGB = M XYZ with M from paper eq. 5 (D65 white).
 */
#ifndef SRC_COLOR_H
#define SRC_COLOR_H

#include "arena.h"
#include "common.h"
#include "curve.h"
#include "sampling.h"

struct Diag;

/* Component indices. */
enum { COLOR_X = 0, COLOR_Y = 1, COLOR_Z = 2 };

#define COLOR_CMF_FILE "cie1931_2deg_1nm.csv"

typedef struct Color {
    Arena arena;
    Curve cmf[3];                /* xbar, ybar, zbar */
    LinearDist cmf_dist[3];      /* pdfs proportional to each CMF over the whole table */
    float cmf_grid[3][SPEC_GRID_COUNT];   /* the CMFs on the lane grid (exact: 1 nm table) */
    float grid_lambda[SPEC_GRID_COUNT];   /* the lane grid's wavelengths, nm */
    Curve d65;                   /* raw D65 table: the illuminant reflectances are seen under
                                    when converted to channel values (COLOR_REFLECTANCE) */
    float table_lo, table_hi;    /* nm covered by the CMF table */
} Color;

/* Load the CMFs and D65 from data_dir. NULL with a Diag error when a table is missing or
 * malformed (the CMFs must cover the lane grid, 360-830 nm, with knots on whole nanometres). */
Color *color_create(const char *data_dir, struct Diag *diag);
void color_destroy(Color *color);

/* Exact integral of CMF component c over [lo, hi] (the piecewise-linear model). */
double color_cmf_integral(const Color *color, int c, float lo, float hi);

/* CMF component c at lambda (0 outside the table). */
float color_cmf(const Color *color, int c, float lambda_nm);

/* XYZ of radiance `spectrum` over [lo, hi]: (1/k) int f_xi S, exact for piecewise curves. */
void color_spectrum_to_xyz(const Color *color, const Curve *spectrum, float lo, float hi,
                           double xyz[3]);

/* Luminance Y (eq. 3) of `spectrum` over [lo, hi]. */
double color_luminance(const Color *color, const Curve *spectrum, float lo, float hi);

/* The colour space of three channel values. */
typedef enum ColorSpace {
    COLOR_SPACE_LINEAR_SRGB,   /* linear sRGB: M XYZ (paper eq. 5) */
    COLOR_SPACE_XYZ,           /* CIE XYZ */
    COLOR_SPACE_COUNT
} ColorSpace;

/* What a curve turned into channel values measures, which decides how it is converted. */
typedef enum ColorQuantity {
    COLOR_EMISSION,      /* radiance: its XYZ (1/k) int f S, then M XYZ for sRGB (paper eq. 5) */
    COLOR_REFLECTANCE,   /* reflectance: XYZ of R under D65 divided per channel by that of a
                            perfect white, so R = 1 stays (1, 1, 1); clamped to [0, 1] */
    COLOR_QUANTITY_COUNT
} ColorQuantity;

/* Channel values in `space` of `curve`, a `quantity`, over [lo, hi] nm (scale applied). */
void color_curve_channels(const Color *color, const Curve *curve, ColorQuantity quantity,
                          ColorSpace space, float lo, float hi, float channels[3]);

/* Paper eq. 5 and its inverse. */
void color_xyz_to_linear_srgb(const double xyz[3], double rgb[3]);
void color_linear_srgb_to_xyz(const double rgb[3], double xyz[3]);

#endif
