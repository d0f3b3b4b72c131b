/* ppm_radius: the per-pixel recurrences of progressive photon mapping, one pass at a time.
 *
 * Contract: pure functions of their arguments, no state, no allocation; thread-safe. Lengths
 * are world units, fluxes XYZ. ppm.c applies them once per pixel and pass; they live apart so
 * that a test can run them for 10^9 passes, which no render in a test can afford.
 *
 * Progressive schedule (Hachisuka, Ogaki and Jensen 2008, eqs. 6-9), after a pass in which a
 * pixel's hit points saw m photons (their mean) carrying flux phi within radius R:
 *     ratio = (N + alpha m) / (N + m),  N <- N + alpha m,  R <- R sqrt(ratio),
 *     tau <- (tau + phi) ratio.
 * If every pass's m and phi are those of a uniform photon density (m = rho pi R^2,
 * phi = m phi_p), tau / (pi R^2 passes) stays rho phi_p exactly: the flux estimate does not
 * drift however many passes run. A pass with m = 0 changes nothing (ratio would be 0 / 0 while
 * N = 0).
 *
 * Global schedule (Knaus and Zwicker 2011): pass i (counted from 1) uses the one radius
 * r_i = r_1 i^((alpha - 1) / 2) for every pixel.
 */
#ifndef SRC_PPM_RADIUS_H
#define SRC_PPM_RADIUS_H

#include <stdint.h>

/* One pixel's progressive state: N, R and tau (XYZ). */
typedef struct PpmProgress {
    double n;            /* accumulated photon count N */
    double radius;       /* gather radius R */
    double tau[3];       /* accumulated flux, XYZ */
} PpmProgress;

/* The progressive update above for one pass with mean photon count m >= 0 and flux phi, alpha in
 * (0, 1]. m = 0 leaves *state unchanged. */
void ppm_progressive_update(PpmProgress *state, const double phi[3], double m, double alpha);

/* The global schedule's radius of pass `pass` (0-based, so pass 0 is r_1): r1 (pass + 1)^((alpha
 * - 1) / 2). */
double ppm_global_radius(double r1, int64_t pass, double alpha);

#endif
