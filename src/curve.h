/* curve: spectral curves, functions of wavelength (nm).
 *
 * A `Curve` is constant, piecewise linear through samples (held constant outside them),
 * Sellmeier or Cauchy. It is plain data and may be copied. Piecewise sample arrays and the
 * optional grid table are borrowed: they belong to whoever built the curve (usually the Scene's
 * arena) and must outlive every copy.
 *
 * Every function is reentrant and thread-safe on a const curve. Only the two integrals allocate
 * (a temporary knot array, freed before they return). Wavelengths are in nm; the dispersion
 * formulas convert to micrometres internally.
 */
#ifndef SRC_CURVE_H
#define SRC_CURVE_H

#include "common.h"

/* The lane grid: whole nanometres SPEC_GRID_LO .. SPEC_GRID_LO + SPEC_GRID_COUNT - 1, the span of
 * the CIE tables. A curve whose knots all sit on whole nanometres is linear between grid points,
 * so its values on the grid represent it exactly (curve_tabulate) and a lane evaluates it with
 * one lerp. The colour-matching tables and the lane bundles use the same grid (hence the lane
 * module's SPEC_ prefix). */
#define SPEC_GRID_LO 360
#define SPEC_GRID_COUNT 471

typedef enum CurveKind {
    CURVE_CONSTANT,   /* value */
    CURVE_PIECEWISE,  /* linear through (lambda[i], values[i]), constant outside */
    CURVE_SELLMEIER,  /* n^2 = 1 + sum B_i l^2 / (l^2 - C_i), l in um, C_i in um^2 */
    CURVE_CAUCHY,     /* n = A + B / l^2, l in um */
    CURVE_KIND_COUNT
} CurveKind;

/* Scene-file names of the kinds ("constant", "samples", "sellmeier", "cauchy"). */
extern const char *const curve_kind_names[CURVE_KIND_COUNT];

#define CURVE_SELLMEIER_TERMS 3

typedef struct Curve {
    CurveKind kind;
    float value;                 /* CURVE_CONSTANT */
    int count;                   /* CURVE_PIECEWISE: number of samples (>= 1) */
    const float *lambda;         /* nm, strictly increasing; borrowed */
    const float *values;         /* borrowed */
    bool uniform;                /* samples evenly spaced: O(1) evaluation */
    float inv_step;              /* 1 / spacing when uniform */
    double sellmeier_b[CURVE_SELLMEIER_TERMS];
    double sellmeier_c[CURVE_SELLMEIER_TERMS];   /* um^2 */
    double cauchy_a, cauchy_b;   /* b in um^2 */
    float scale;                 /* every evaluation is multiplied by this (1 unless set) */
    const float *grid;           /* optional, borrowed: SPEC_GRID_COUNT values on the lane grid,
                                    scale applied (see curve_tabulate); NULL = evaluate */
    bool has_channels;           /* rgb/xyz modes: channel lanes read channel[] instead of
                                    evaluating (see spec_from_curve) */
    float channel[3];            /* scale applied */
} Curve;

/* Constant curve. */
Curve curve_constant(float value);

/* Piecewise-linear curve over borrowed arrays; lambda must be strictly increasing, count >= 1.
 * Detects uniform spacing for O(1) evaluation. */
Curve curve_piecewise(const float *lambda, const float *values, int count);

/* Value at `lambda_nm` (scale applied). */
float curve_eval(const Curve *curve, float lambda_nm);

/* Fill `grid` (SPEC_GRID_COUNT floats) with the curve on the lane grid, scale applied, when that
 * represents it exactly (a constant, or piecewise with every knot on a whole nanometre); false
 * otherwise. The caller then points curve->grid at it for fast lane evaluation. */
bool curve_tabulate(const Curve *curve, float *grid);

/* Smallest and largest value over [lo, hi] nm (exact for constant and piecewise curves; for the
 * analytic dispersion formulas, sampled every 1 nm plus the ends). */
void curve_range(const Curve *curve, float lo, float hi, float *min_value, float *max_value);

/* Exact integral of curve * weight over [lo, hi] when both are piecewise linear (or constant),
 * computed on the union of their knots; other kinds are integrated with 0.1 nm Simpson steps.
 * Out of memory for the knots, it falls back to the Simpson steps, and returns NaN when even
 * those cannot be allocated. */
double curve_integrate_product(const Curve *curve, const Curve *weight, float lo, float hi);

/* The same for a product of three curves (exact for three piecewise-linear ones). */
double curve_integrate_product3(const Curve *a, const Curve *b, const Curve *c, float lo,
                                float hi);

#endif
