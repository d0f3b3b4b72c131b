/* The per-pixel recurrences of progressive photon mapping (see ppm_radius.h). */
#include "ppm_radius.h"

#include <math.h>

void ppm_progressive_update(PpmProgress *state, const double phi[3], double m, double alpha)
{
    if (!(m > 0.0)) {
        return;
    }
    double n_new = state->n + alpha * m;
    double ratio = n_new / (state->n + m);
    state->radius *= sqrt(ratio);
    for (int c = 0; c < 3; c++) {
        state->tau[c] = (state->tau[c] + phi[c]) * ratio;
    }
    state->n = n_new;
}

double ppm_global_radius(double r1, int64_t pass, double alpha)
{
    return r1 * pow((double)pass + 1.0, (alpha - 1.0) / 2.0);
}
