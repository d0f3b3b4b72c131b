/* optics: Fresnel reflectance of smooth interfaces and of a single thin film, in double precision.
 *
 * Contract: pure functions of their arguments. Nothing allocates, nothing keeps state, so every
 * function is thread-safe and reentrant. Programmer errors (arguments outside the domains below,
 * NaN included) are caught by ASSERT; outside debug/test builds they give unspecified results.
 *
 * Conventions (those of S. J. Byrnes's `tmm` Python package, arXiv:1603.02720, against which
 * tests/data/thinfilm_golden.csv checks this module; refractiveindex.info's k has the same sign):
 *   - A complex index is n + i k with k >= 0 meaning absorption (fields ~ exp(i(kz - wt))).
 *   - Light arrives from a lossless ambient medium of real index eta_i (or n0) > 0, at angle theta
 *     to the normal given by cos_i = cos(theta) in [0, 1] (1 = normal, 0 = grazing). Callers
 *     that compute cos_i from float dot products clamp it into [0, 1] first.
 *   - Every result is a reflectance or transmittance: a power fraction in [0, 1], never an
 *     amplitude. "s" is TE (E perpendicular to the plane of incidence), "p" is TM; the
 *     unpolarised value is (s + p) / 2.
 *   - Inside a medium the normal wave-vector component is taken on the forward branch: the one
 *     that decays away from the interface (evanescent or lossy) or, when it does not decay,
 *     carries power away from it.
 *   - Indices (real parts, k and |n + ik|) must lie in (0, 1e100] (k in [0, 1e100]); squares of
 *     larger values would overflow. Lengths are in nm.
 *   - Identical media (same real index, no absorption) have no interface: reflectance 0 at every
 *     angle, including grazing. Any real interface reflects everything at grazing (cos_i = 0).
 */
#ifndef SRC_OPTICS_H
#define SRC_OPTICS_H

/* ---- dielectric / dielectric ---------------------------------------------------------------- */

/* Unpolarised reflectance (Rs + Rp) / 2 of the interface from real index eta_i into real index
 * eta_t (both > 0), at incidence cosine cos_i in [0, 1]. Total internal reflection (including the
 * critical angle itself) returns exactly 1. When cos_t is not NULL it receives the cosine of the
 * refracted ray in [0, 1] (0 under total internal reflection). */
double optics_fresnel_dielectric(double cos_i, double eta_i, double eta_t, double *cos_t);

/* Per-polarisation reflectances Rs = |rs|^2 and Rp = |rp|^2 of the same interface (rs, rp are
 * written, must not be NULL). Under total internal reflection both are exactly 1. */
void optics_fresnel_dielectric_sp(double cos_i, double eta_i, double eta_t, double *rs,
                                  double *rp);

/* Per-polarisation transmittances of the same interface, computed from the transmission
 * amplitudes t (not as 1 - R): T = (eta_t cos_t) / (eta_i cos_i) |t|^2, so Rs + Ts = 1 and
 * Rp + Tp = 1 up to rounding. 0 under total internal reflection and at cos_i = 0 (between
 * identical media 1 at every angle). ts and tp are written and must not be NULL. */
void optics_transmit_dielectric_sp(double cos_i, double eta_i, double eta_t, double *ts,
                                   double *tp);

/* ---- dielectric / absorbing ----------------------------------------------------------------- */

/* Unpolarised reflectance of the interface from a dielectric of real index eta_i > 0 into a
 * semi-infinite medium of complex index eta + i k (eta > 0, k >= 0; k = 0 is a dielectric and
 * then gives the same values as optics_fresnel_dielectric, total internal reflection included),
 * at incidence cosine cos_i in [0, 1]. Exact: no Schlick approximation. */
double optics_fresnel_conductor(double cos_i, double eta_i, double eta, double k);

/* Per-polarisation reflectances of the same interface (rs, rp written, not NULL). */
void optics_fresnel_conductor_sp(double cos_i, double eta_i, double eta, double k, double *rs,
                                 double *rp);

/* ---- thin film ------------------------------------------------------------------------------ */

/* Unpolarised reflectance of a coherent, lossless dielectric film of real index n1 > 0 and
 * thickness thickness_nm >= 0 on a semi-infinite substrate of complex index n2 + i k2
 * (n2 > 0, k2 >= 0; k2 = 0 is a dielectric substrate), seen from an ambient of real index
 * n0 > 0 at incidence cosine cos_i in [0, 1], for vacuum wavelength lambda_nm > 0. Rs and Rp
 * come from the Airy sum r = (r01 + r12 e^{2i delta}) / (1 + r01 r12 e^{2i delta}),
 * delta = 2 pi n1 d cos(theta_1) / lambda, and are averaged. n1 < n0 is allowed: beyond the
 * film's critical angle the film is evanescent (frustrated total internal reflection).
 * Thickness 0 (and n1 = n0) gives exactly optics_fresnel_conductor(cos_i, n0, n2, k2). Any
 * finite thickness works (the value stays in [0, 1]; micrometre films oscillate fast in
 * lambda, as they should, and a renderer that wants an incoherent average must take it). */
double optics_thin_film(double cos_i, double n0, double n1, double thickness_nm, double n2,
                        double k2, double lambda_nm);

/* Per-polarisation reflectances of the same film stack (rs, rp written, not NULL). */
void optics_thin_film_sp(double cos_i, double n0, double n1, double thickness_nm, double n2,
                         double k2, double lambda_nm, double *rs, double *rp);

/* optics_thin_film_sp without the final clamp to [0, 1]: values may leave [0, 1] by rounding
 * only (a few 1e-16). For tests that bound that error; renderers use optics_thin_film_sp. */
void optics_thin_film_sp_unclamped(double cos_i, double n0, double n1, double thickness_nm,
                                   double n2, double k2, double lambda_nm, double *rs,
                                   double *rp);

#endif
