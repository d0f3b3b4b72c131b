#include "optics.h"

#include <complex.h>
#include <math.h>
#include <stdbool.h>

#include "common.h"

/* M_PI is not in C99 (nor in _POSIX_C_SOURCE without XSI). */
#define OPTICS_PI 3.14159265358979323846

/* Upper bound on indices and on thickness / wavelength (see optics.h). */
#define OPTICS_MAX_VALUE 1e100

static inline bool is_index(double n)
{
    return n > 0.0 && n <= OPTICS_MAX_VALUE;
}

static inline bool is_extinction(double k)
{
    return k >= 0.0 && k <= OPTICS_MAX_VALUE;
}

static inline bool is_cosine(double c)
{
    return c >= 0.0 && c <= 1.0;
}

static inline double clamp01(double x)
{
    return fmin(fmax(x, 0.0), 1.0);
}

/* re + i im without multiplying by I: an imaginary part of +0 stays +0, which keeps csqrt of a
 * negative real on the +i side (the decaying branch). */
static inline double complex cplx(double re, double im)
{
    double complex z = re;
    return z + im * (double complex)I;
}

/* re + i im with both parts exactly as given, a signed zero included (a complex number is laid
 * out as two doubles, C99 6.2.5). */
static inline double complex from_parts(double re, double im)
{
    double complex z;
    ((double *)&z)[0] = re;
    ((double *)&z)[1] = im;
    return z;
}

/* i z, exactly. */
static inline double complex times_i(double complex z)
{
    return cplx(-cimag(z), creal(z));
}

/* Normal wave-vector component in units of the vacuum wavenumber, q = N cos(theta), for the
 * complex index N = n + ik when the ambient (real index n0) is crossed at cosine cos0. Snell's
 * invariant n0 sin(theta0) gives q^2 = N^2 - n0^2 sin^2(theta0), formed here as
 * (n - n0)(n + n0) - k^2 + (n0 cos0)^2 so that nothing cancels near grazing incidence and
 * N = n0 yields exactly q = n0 cos0. The imaginary part of the radicand, 2nk, is >= 0 (never
 * -0), so the principal root lies in the closed first quadrant: Im q >= 0 (the wave decays
 * into the medium, evanescent or lossy) and Re q >= 0 (it carries power away), which is tmm's
 * forward-branch rule. */
static double complex normal_component(double n, double k, double n0, double cos0)
{
    double a = n0 * cos0;
    double re = (n - n0) * (n + n0) - k * k + a * a;
    return csqrt(cplx(re, 2.0 * n * k));
}

/* (n + ik)^2. */
static double complex permittivity(double n, double k)
{
    return cplx((n - k) * (n + k), 2.0 * n * k);
}

/* Reflectance |r|^2 of r = (y0 b - c) / (y0 b + c): an ambient of real tilted admittance y0 > 0
 * in front of a structure whose input admittance is c / b (b = 1, c = y2 for a bare interface).
 * Admittances are y = q (s) or y = q / N^2 (p), which reproduces tmm's amplitude conventions
 * r_s = (n_i cos_i - n_f cos_f) / (...), r_p = (n_f cos_i - n_i cos_f) / (...).
 * Invariant: a passive structure has Re(conj(b) c) >= 0, hence |y0 b - c| <= |y0 b + c|; the
 * ratio can leave [0, 1] only by rounding (a few ulps, even when |r| = 1 exactly as under total
 * internal reflection). Magnitudes come from cabs (hypot), so large indices do not overflow. */
static double reflectance(double y0, double complex b, double complex c)
{
    double num = cabs(y0 * b - c);
    double den = cabs(y0 * b + c);
    ASSERT(den > 0.0);
    double m = num / den;
    return m * m;
}

/* Bare interface from the real ambient n0 into n2 + i k2. */
static void interface_sp(double cos_i, double n0, double n2, double k2, double *rs, double *rp)
{
    if (k2 == 0.0 && n2 == n0) {
        /* No interface: nothing reflects, not even at grazing incidence. */
        *rs = 0.0;
        *rp = 0.0;
        return;
    }
    if (cos_i == 0.0) {
        *rs = 1.0;
        *rp = 1.0;
        return;
    }
    double complex q2 = normal_component(n2, k2, n0, cos_i);
    *rs = reflectance(n0 * cos_i, 1.0, q2);
    *rp = reflectance(cos_i / n0, 1.0, q2 / permittivity(n2, k2));
}

/* ---- dielectric / dielectric ---------------------------------------------------------------- */

/* Transmitted normal component q_t = eta_t cos_t (>= 0); false under total internal reflection,
 * the critical angle included. Same cancellation-free radicand as normal_component. */
static bool refract(double cos_i, double eta_i, double eta_t, double *q_t)
{
    double q_i = eta_i * cos_i;
    double q_t2 = (eta_t - eta_i) * (eta_t + eta_i) + q_i * q_i;
    if (q_t2 <= 0.0) {
        *q_t = 0.0;
        return false;
    }
    *q_t = sqrt(q_t2);
    return true;
}

/* Amplitudes rs, rp (tmm's signs) of a real interface, and cos_t; returns false under total
 * internal reflection. Precondition: eta_i != eta_t. */
static bool dielectric_amplitudes(double cos_i, double eta_i, double eta_t, double *as,
                                  double *ap, double *cos_t)
{
    double q_t;
    if (!refract(cos_i, eta_i, eta_t, &q_t)) {
        *as = 1.0;
        *ap = 1.0;
        *cos_t = 0.0;
        return false;
    }
    double q_i = eta_i * cos_i;
    double ct = fmin(q_t / eta_t, 1.0);
    *as = (q_i - q_t) / (q_i + q_t);
    *ap = (eta_t * cos_i - eta_i * ct) / (eta_t * cos_i + eta_i * ct);
    *cos_t = ct;
    return true;
}

static void check_dielectric(double cos_i, double eta_i, double eta_t)
{
    ASSERT(is_cosine(cos_i));
    ASSERT(is_index(eta_i));
    ASSERT(is_index(eta_t));
    (void)cos_i;
    (void)eta_i;
    (void)eta_t;
}

void optics_fresnel_dielectric_sp(double cos_i, double eta_i, double eta_t, double *rs,
                                  double *rp)
{
    check_dielectric(cos_i, eta_i, eta_t);
    ASSERT(rs != NULL && rp != NULL);
    if (eta_i == eta_t) {
        *rs = 0.0;
        *rp = 0.0;
        return;
    }
    double as, ap, cos_t;
    if (!dielectric_amplitudes(cos_i, eta_i, eta_t, &as, &ap, &cos_t)) {
        *rs = 1.0;
        *rp = 1.0;
        return;
    }
    *rs = fmin(as * as, 1.0);
    *rp = fmin(ap * ap, 1.0);
}

double optics_fresnel_dielectric(double cos_i, double eta_i, double eta_t, double *cos_t)
{
    check_dielectric(cos_i, eta_i, eta_t);
    double ct = cos_i;
    double r = 0.0;
    if (eta_i != eta_t) {
        double as, ap;
        if (dielectric_amplitudes(cos_i, eta_i, eta_t, &as, &ap, &ct)) {
            r = fmin(0.5 * (as * as + ap * ap), 1.0);
        } else {
            r = 1.0;
        }
    }
    if (cos_t != NULL) {
        *cos_t = ct;
    }
    return r;
}

void optics_transmit_dielectric_sp(double cos_i, double eta_i, double eta_t, double *ts,
                                   double *tp)
{
    check_dielectric(cos_i, eta_i, eta_t);
    ASSERT(ts != NULL && tp != NULL);
    if (eta_i == eta_t) {
        *ts = 1.0;
        *tp = 1.0;
        return;
    }
    double q_t;
    double q_i = eta_i * cos_i;
    if (q_i == 0.0 || !refract(cos_i, eta_i, eta_t, &q_t)) {
        *ts = 0.0;
        *tp = 0.0;
        return;
    }
    double ct = fmin(q_t / eta_t, 1.0);
    /* Amplitudes t_s = 2 n_i cos_i / (n_i cos_i + n_t cos_t), t_p = 2 n_i cos_i /
     * (n_t cos_i + n_i cos_t); power goes as the normal component of the Poynting vector. */
    double t_s = 2.0 * q_i / (q_i + q_t);
    double t_p = 2.0 * q_i / (eta_t * cos_i + eta_i * ct);
    *ts = fmin(q_t / q_i * t_s * t_s, 1.0);
    *tp = fmin(eta_t * ct / q_i * t_p * t_p, 1.0);
}

/* ---- dielectric / absorbing ----------------------------------------------------------------- */

void optics_fresnel_conductor_sp(double cos_i, double eta_i, double eta, double k, double *rs,
                                 double *rp)
{
    ASSERT(is_cosine(cos_i));
    ASSERT(is_index(eta_i));
    ASSERT(is_index(eta));
    ASSERT(is_extinction(k));
    ASSERT(rs != NULL && rp != NULL);
    interface_sp(cos_i, eta_i, eta, k, rs, rp);
    *rs = clamp01(*rs);
    *rp = clamp01(*rp);
}

double optics_fresnel_conductor(double cos_i, double eta_i, double eta, double k)
{
    double rs, rp;
    optics_fresnel_conductor_sp(cos_i, eta_i, eta, k, &rs, &rp);
    return 0.5 * (rs + rp);
}

/* ---- thin film ------------------------------------------------------------------------------ */

/* sin(x) / x, 1 at 0, given sin_x = csin(x). */
static double complex sinc(double complex x, double complex sin_x)
{
    /* |x|: hypot(a, 0) is fabs(a) exactly (C99 F.9.4.3), so a real phase skips the hypot. */
    double size = cimag(x) == 0.0 ? fabs(creal(x)) : cabs(x);
    if (size < 1e-3) {
        /* Taylor series; the first omitted term, x^6 / 5040, is below 2e-22. */
        double complex x2 = x * x;
        return 1.0 - x2 / 6.0 * (1.0 - x2 / 20.0);
    }
    return sin_x / x;
}

/* What both polarisations take from the film's phase thickness delta: its cos, sin and
 * sin(x) / x while |Im delta| <= 1, else (`thick`: an evanescent film) E = exp(2i delta).
 * Computed once per wavelength: the complex functions are most of a film's cost. */
typedef struct FilmPhase {
    bool thick;
    double complex cos_d, sin_d, sinc_d;
    double complex e;
} FilmPhase;

static FilmPhase film_phase(double complex delta)
{
    FilmPhase ph;
    ph.thick = !(cimag(delta) <= 1.0);
    if (!ph.thick) {
        if (cimag(delta) == 0.0 && creal(delta) != 0.0) {
            /* A propagating film's phase is real: ccos and csin of x + 0i are cos x - 0i sin x
             * and sin x + 0i cos x, the same values (signed zeros included) without the
             * hyperbolic half of their work. */
            double x = creal(delta);
            double cos_x = cos(x);
            double sin_x = sin(x);
            ph.cos_d = from_parts(cos_x, -0.0 * sin_x);
            ph.sin_d = from_parts(sin_x, 0.0 * cos_x);
        } else {
            ph.cos_d = ccos(delta);
            ph.sin_d = csin(delta);
        }
        ph.sinc_d = sinc(delta, ph.sin_d);
        ph.e = 0.0;
    } else {
        ph.cos_d = ph.sin_d = ph.sinc_d = 0.0;
        ph.e = cexp(times_i(2.0 * delta));
    }
    return ph;
}

/* Reflectance of ambient (y0) / film (y1, phase thickness delta = k0d q1) / substrate (y2) for
 * one polarisation; g is 1 for s and eps1 = n1^2 for p, so that y1 = q1 / g.
 *
 * This evaluates the Airy sum r = (r01 + r12 E) / (1 + r01 r12 E), E = exp(2i delta), with
 * r_ij = (y_i - y_j) / (y_i + y_j), in an algebraically identical form. Multiplying numerator and
 * denominator by (y0 + y1)(y1 + y2) exp(-i delta) / (2 y1) gives r = (y0 b - c) / (y0 b + c) with
 *     b = cos(delta) - i y2 sin(delta) / y1,   c = y2 cos(delta) - i y1 sin(delta),
 * the characteristic-matrix form (c / b is the admittance the film and substrate present).
 * Written so, the sum has no 0/0 at the film's critical angle (y1 -> 0, where r01 -> 1,
 * r12 -> -1 and E -> 1): sin(delta) / y1 = g k0d sinc(delta) stays finite; and |r| <= 1 holds
 * structurally near grazing (see reflectance), where the plain sum divides two nearly equal
 * quantities. cos and sin are bounded while |Im delta| <= 1, which covers every propagating film
 * (delta real, any thickness). A thicker evanescent film (Im delta > 1) uses the same b and c
 * multiplied by y1 (1 + E) / cos(delta): b = y1 (1 + E) + y2 (1 - E), c = y1 (y2 (1 + E) +
 * y1 (1 - E)), where |E| < e^-2 and E underflows harmlessly to 0 for micrometre films. */
static double film_reflectance(double y0, double complex y1, double complex y2,
                               const FilmPhase *ph, double k0d, double g)
{
    double complex b, c;
    if (!ph->thick) {
        b = ph->cos_d - times_i(y2 * (g * k0d * ph->sinc_d));
        c = y2 * ph->cos_d - times_i(y1 * ph->sin_d);
    } else {
        double complex e = ph->e;
        b = y1 * (1.0 + e) + y2 * (1.0 - e);
        c = y1 * (y2 * (1.0 + e) + y1 * (1.0 - e));
    }
    return reflectance(y0, b, c);
}

void optics_thin_film_sp_unclamped(double cos_i, double n0, double n1, double thickness_nm,
                                   double n2, double k2, double lambda_nm, double *rs,
                                   double *rp)
{
    ASSERT(is_cosine(cos_i));
    ASSERT(is_index(n0));
    ASSERT(is_index(n1));
    ASSERT(is_index(n2));
    ASSERT(is_extinction(k2));
    ASSERT(lambda_nm > 0.0 && lambda_nm <= OPTICS_MAX_VALUE);
    ASSERT(thickness_nm >= 0.0 && thickness_nm / lambda_nm <= OPTICS_MAX_VALUE);
    ASSERT(rs != NULL && rp != NULL);
    if (thickness_nm == 0.0 || n1 == n0) {
        /* No film, or one index-matched to the ambient: it only shifts the phase of r. */
        interface_sp(cos_i, n0, n2, k2, rs, rp);
        return;
    }
    if (cos_i == 0.0) {
        /* y0 = 0 gives r = -1 whatever lies behind the (real, n1 != n0) front interface. */
        *rs = 1.0;
        *rp = 1.0;
        return;
    }
    double k0d = 2.0 * OPTICS_PI * (thickness_nm / lambda_nm);
    double complex q1 = normal_component(n1, 0.0, n0, cos_i);
    double complex q2 = normal_component(n2, k2, n0, cos_i);
    FilmPhase phase = film_phase(k0d * q1);
    double eps1 = n1 * n1;
    *rs = film_reflectance(n0 * cos_i, q1, q2, &phase, k0d, 1.0);
    *rp = film_reflectance(cos_i / n0, q1 / eps1, q2 / permittivity(n2, k2), &phase, k0d, eps1);
}

void optics_thin_film_sp(double cos_i, double n0, double n1, double thickness_nm, double n2,
                         double k2, double lambda_nm, double *rs, double *rp)
{
    optics_thin_film_sp_unclamped(cos_i, n0, n1, thickness_nm, n2, k2, lambda_nm, rs, rp);
    *rs = clamp01(*rs);
    *rp = clamp01(*rp);
}

double optics_thin_film(double cos_i, double n0, double n1, double thickness_nm, double n2,
                        double k2, double lambda_nm)
{
    double rs, rp;
    optics_thin_film_sp(cos_i, n0, n1, thickness_nm, n2, k2, lambda_nm, &rs, &rp);
    return 0.5 * (rs + rp);
}
