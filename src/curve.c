#include "curve.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

const char *const curve_kind_names[CURVE_KIND_COUNT] = {
    [CURVE_CONSTANT] = "constant",
    [CURVE_PIECEWISE] = "samples",
    [CURVE_SELLMEIER] = "sellmeier",
    [CURVE_CAUCHY] = "cauchy",
};

Curve curve_constant(float value)
{
    Curve c;
    memset(&c, 0, sizeof(c));
    c.kind = CURVE_CONSTANT;
    c.value = value;
    c.scale = 1.0f;
    return c;
}

Curve curve_piecewise(const float *lambda, const float *values, int count)
{
    ASSERT(count >= 1);
    Curve c;
    memset(&c, 0, sizeof(c));
    c.kind = CURVE_PIECEWISE;
    c.lambda = lambda;
    c.values = values;
    c.count = count;
    c.scale = 1.0f;
    if (count >= 2) {
        /* Uniform when every knot sits within 1e-4 of a step (tables at 1, 5, 10 nm). */
        double step = ((double)lambda[count - 1] - (double)lambda[0]) / (count - 1);
        bool uniform = step > 0.0;
        for (int i = 0; i < count && uniform; i++) {
            double expected = (double)lambda[0] + step * i;
            uniform = fabs((double)lambda[i] - expected) <= 1e-4 * step;
        }
        c.uniform = uniform;
        c.inv_step = uniform ? (float)(1.0 / step) : 0.0f;
    }
    return c;
}

static float eval_piecewise(const Curve *c, float lambda)
{
    int n = c->count;
    if (n == 1 || !(lambda > c->lambda[0])) {
        return c->values[0];
    }
    if (lambda >= c->lambda[n - 1]) {
        return c->values[n - 1];
    }
    int i;
    if (c->uniform) {
        i = (int)((lambda - c->lambda[0]) * c->inv_step);
        i = imin(imax(i, 0), n - 2);
        /* Rounding of the float step can put lambda just outside segment i. */
        if (lambda < c->lambda[i] && i > 0) {
            i--;
        } else if (lambda > c->lambda[i + 1] && i < n - 2) {
            i++;
        }
    } else {
        int lo = 0;
        int hi = n - 1;
        while (hi - lo > 1) {
            int mid = (lo + hi) / 2;
            if (c->lambda[mid] <= lambda) {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        i = lo;
    }
    float x0 = c->lambda[i];
    float x1 = c->lambda[i + 1];
    float t = (lambda - x0) / (x1 - x0);
    return c->values[i] + (c->values[i + 1] - c->values[i]) * t;
}

static double eval_sellmeier(const Curve *c, double lambda_nm)
{
    double l2 = (lambda_nm * 1e-3) * (lambda_nm * 1e-3);
    double n2 = 1.0;
    for (int i = 0; i < CURVE_SELLMEIER_TERMS; i++) {
        n2 += c->sellmeier_b[i] * l2 / (l2 - c->sellmeier_c[i]);
    }
    return n2 > 0.0 ? sqrt(n2) : 0.0;
}

static double eval_cauchy(const Curve *c, double lambda_nm)
{
    double l = lambda_nm * 1e-3;
    return c->cauchy_a + c->cauchy_b / (l * l);
}

float curve_eval(const Curve *curve, float lambda_nm)
{
    switch (curve->kind) {
    case CURVE_CONSTANT:
        return curve->value * curve->scale;
    case CURVE_PIECEWISE:
        return eval_piecewise(curve, lambda_nm) * curve->scale;
    case CURVE_SELLMEIER:
        return (float)eval_sellmeier(curve, lambda_nm) * curve->scale;
    case CURVE_CAUCHY:
        return (float)eval_cauchy(curve, lambda_nm) * curve->scale;
    case CURVE_KIND_COUNT:
        break;
    }
    ASSERT(!"bad curve kind");
    return 0.0f;
}

bool curve_tabulate(const Curve *curve, float *grid)
{
    if (curve->kind == CURVE_PIECEWISE) {
        for (int i = 0; i < curve->count; i++) {
            if (curve->lambda[i] != roundf(curve->lambda[i])) {
                return false;
            }
        }
    } else if (curve->kind != CURVE_CONSTANT) {
        return false;
    }
    for (int i = 0; i < SPEC_GRID_COUNT; i++) {
        grid[i] = curve_eval(curve, (float)(SPEC_GRID_LO + i));
    }
    return true;
}

void curve_range(const Curve *curve, float lo, float hi, float *min_value, float *max_value)
{
    float a = curve_eval(curve, lo);
    float b = curve_eval(curve, hi);
    float mn = fminf(a, b);
    float mx = fmaxf(a, b);
    if (curve->kind == CURVE_PIECEWISE) {
        /* Extremes of a piecewise-linear function sit at knots or at the interval ends. */
        for (int i = 0; i < curve->count; i++) {
            if (curve->lambda[i] > lo && curve->lambda[i] < hi) {
                float v = curve->values[i] * curve->scale;
                mn = fminf(mn, v);
                mx = fmaxf(mx, v);
            }
        }
    } else if (curve->kind != CURVE_CONSTANT) {
        for (float l = ceilf(lo); l < hi; l += 1.0f) {
            float v = curve_eval(curve, l);
            mn = fminf(mn, v);
            mx = fmaxf(mx, v);
        }
    }
    *min_value = mn;
    *max_value = mx;
}

/* Append the knots of a piecewise curve that lie strictly inside (lo, hi). */
static int append_knots(const Curve *c, float lo, float hi, double *out, int n)
{
    if (c->kind == CURVE_PIECEWISE) {
        for (int i = 0; i < c->count; i++) {
            if (c->lambda[i] > lo && c->lambda[i] < hi) {
                out[n++] = c->lambda[i];
            }
        }
    }
    return n;
}

static int compare_doubles(const void *a, const void *b)
{
    double x = *(const double *)a;
    double y = *(const double *)b;
    return (x > y) - (x < y);
}

static bool is_linear_between_knots(const Curve *c)
{
    return c->kind == CURVE_CONSTANT || c->kind == CURVE_PIECEWISE;
}

/* Integral over [lo, hi] of the product of `count` (1 to 3) curves. When all are constant or
 * piecewise linear, the product is a polynomial of degree <= 3 between consecutive knots of the
 * union, where Simpson's rule is exact; otherwise composite Simpson with 0.1 nm steps (the
 * analytic dispersion formulas are smooth). */
static double integrate_factors(const Curve *const *factors, int count, float lo, float hi)
{
    ASSERT(count >= 1 && count <= 3);
    if (!(hi > lo)) {
        return 0.0;
    }
    bool exact = true;
    int cap = 2;
    for (int f = 0; f < count; f++) {
        exact = exact && is_linear_between_knots(factors[f]);
        cap += factors[f]->kind == CURVE_PIECEWISE ? factors[f]->count : 0;
    }
    double *knots = exact ? malloc(sizeof(double) * (size_t)cap) : NULL;
    int n = 0;
    if (knots) {
        knots[n++] = lo;
        knots[n++] = hi;
        for (int f = 0; f < count; f++) {
            n = append_knots(factors[f], lo, hi, knots, n);
        }
        qsort(knots, (size_t)n, sizeof(double), compare_doubles);
    } else {
        /* Uniform 0.1 nm steps stand in for knots. */
        static const double step = 0.1;
        int steps = (int)ceil(((double)hi - (double)lo) / step);
        knots = malloc(sizeof(double) * ((size_t)steps + 1));
        if (!knots) {
            return NAN;   /* out of memory: callers see a non-finite result */
        }
        for (int i = 0; i <= steps; i++) {
            knots[n++] = i == steps ? (double)hi
                                    : (double)lo + ((double)hi - (double)lo) * i / steps;
        }
    }
    double sum = 0.0;
    for (int i = 0; i + 1 < n; i++) {
        double x0 = knots[i];
        double x1 = knots[i + 1];
        if (!(x1 > x0)) {
            continue;   /* a knot shared by several curves */
        }
        double xs[3] = {x0, 0.5 * (x0 + x1), x1};
        double v[3];
        for (int k = 0; k < 3; k++) {
            v[k] = 1.0;
            for (int f = 0; f < count; f++) {
                v[k] *= (double)curve_eval(factors[f], (float)xs[k]);
            }
        }
        sum += (x1 - x0) / 6.0 * (v[0] + 4.0 * v[1] + v[2]);
    }
    free(knots);
    return sum;
}

double curve_integrate_product(const Curve *curve, const Curve *weight, float lo, float hi)
{
    const Curve *factors[2] = {curve, weight};
    return integrate_factors(factors, 2, lo, hi);
}

double curve_integrate_product3(const Curve *a, const Curve *b, const Curve *c, float lo,
                                float hi)
{
    const Curve *factors[3] = {a, b, c};
    return integrate_factors(factors, 3, lo, hi);
}
