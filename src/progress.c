#include "progress.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

void progress_format_duration(double s, char *out, size_t len)
{
    if (!(s >= 0.0) || s > 1e8) {
        snprintf(out, len, "--:--");
        return;
    }
    long t = (long)(s + 0.5);
    if (t >= 3600) {
        snprintf(out, len, "%ld:%02ld:%02ld", t / 3600, (t / 60) % 60, t % 60);
    } else {
        snprintf(out, len, "%ld:%02ld", t / 60, t % 60);
    }
}

void progress_format_rate(double rate, char *out, size_t len)
{
    if (rate >= 1e9) {
        snprintf(out, len, "%.2f G", rate * 1e-9);
    } else if (rate >= 1e6) {
        snprintf(out, len, "%.2f M", rate * 1e-6);
    } else if (rate >= 1e3) {
        snprintf(out, len, "%.1f k", rate * 1e-3);
    } else {
        snprintf(out, len, "%.0f ", rate);
    }
}

void progress_format(const RenderProgress *p, char *out, size_t cap)
{
    /* Fraction done by whichever limit is nearer. */
    double by_passes = p->passes_total > 0 ? (double)p->passes_done / p->passes_total : 0.0;
    double by_time = p->time_limit_s > 0.0 ? p->elapsed_s / p->time_limit_s : 0.0;
    double done = fmin(1.0, fmax(by_passes, by_time));
    double eta = done > 0.0 ? p->elapsed_s * (1.0 - done) / done : -1.0;
    char rate[48], eta_text[32], elapsed[32], passes[48];
    bool photons = p->photons_per_s > 0.0;
    progress_format_rate(photons ? p->photons_per_s : p->samples_per_s, rate, sizeof(rate));
    strncat(rate, photons ? "photons/s" : "samples/s", sizeof(rate) - strlen(rate) - 1);
    progress_format_duration(eta, eta_text, sizeof(eta_text));
    progress_format_duration(p->elapsed_s, elapsed, sizeof(elapsed));
    const char *unit = photons ? "passes" : "spp";
    if (p->passes_total > 0) {
        snprintf(passes, sizeof(passes), "%d/%d %s", p->passes_done, p->passes_total, unit);
    } else {
        snprintf(passes, sizeof(passes), "%d %s", p->passes_done, unit);
    }
    snprintf(out, cap, "  %5.1f%%  %s  %s  elapsed %s  ETA %s", 100.0 * done, passes, rate,
             elapsed, eta_text);
}

void progress_redraw(ProgressLine *line, const RenderProgress *progress, double now, char *out,
                     size_t cap)
{
    bool last = progress->passes_total > 0 && progress->passes_done >= progress->passes_total;
    if (cap > 0) {
        out[0] = '\0';
    }
    if (!last && now - line->last_draw < 0.1) {
        return;
    }
    line->last_draw = now;
    char text[192];
    progress_format(progress, text, sizeof(text));
    int len = (int)strlen(text);
    int blanks = line->last_length > len ? line->last_length - len : 0;
    snprintf(out, cap, "\r%s%*s", text, blanks, "");
    line->last_length = len;
}

static double per_second(double count, double seconds)
{
    return seconds > 0.0 ? count / seconds : 0.0;
}

void progress_format_summary(const RenderOptions *opt, const RenderStats *st, char *out,
                             size_t cap)
{
    char mode[512], sample_rate[32], ray_rate[32], photon_rate[32];
    if (st->wavelengths_auto.count > 0) {
        /* The chosen mode and every candidate's predicted efficiency. */
        wl_auto_format_line(&st->wavelengths_auto, mode, sizeof(mode));
    } else {
        options_format_value(opt, OPT_WAVELENGTHS, mode, sizeof(mode));
    }
    progress_format_rate(per_second((double)st->counters.paths, st->seconds), sample_rate,
                         sizeof(sample_rate));
    progress_format_rate(per_second((double)st->counters.rays, st->seconds), ray_rate,
                         sizeof(ray_rate));
    progress_format_rate(per_second((double)st->photons, st->seconds), photon_rate,
                         sizeof(photon_rate));
    const char *stopped = st->stopped ? " (interrupted)" : "";
    int n;
    if (opt->integrator == INTEGRATOR_PPM) {
        char records[64] = "";
        if (st->hit_index_passes < st->passes) {
            snprintf(records, sizeof(records), ", %zu B per photon record", st->bytes_per_photon);
        }
        n = snprintf(out, cap,
                     "%dx%d, ppm (%s radius, r0 %.3g), %s, %d passes of %lld photons%s in "
                     "%.2f s (%sphotons/s, %.3g records each, hit points indexed in %d of %d "
                     "passes, lookup %.0f%% of the time, %zu B per hit point%s, peak %.1f MB, ",
                     opt->width, opt->height, radius_schedule_names[opt->radius_schedule],
                     st->initial_radius, mode, st->passes, (long long)opt->photons, stopped,
                     st->seconds, photon_rate,
                     st->photons > 0
                         ? (double)st->counters.photons_stored / (double)st->photons : 0.0,
                     st->hit_index_passes, st->passes,
                     100.0 * per_second(st->lookup_seconds, st->seconds),
                     st->bytes_per_hit_point, records, (double)st->peak_bytes / 1048576.0);
    } else {
        n = snprintf(out, cap, "%dx%d, %s, %s, %d spp%s in %.2f s (%ssamples/s, %srays/s, ",
                     opt->width, opt->height, integrator_names[opt->integrator], mode,
                     st->passes, stopped, st->seconds, sample_rate, ray_rate);
    }
    if (n >= 0 && (size_t)n < cap) {
        n += snprintf(out + n, cap - (size_t)n, "%d lanes, %d threads)", st->lanes,
                      st->threads);
    }
    if (st->checkpoint_failures > 0 && n >= 0 && (size_t)n < cap) {
        snprintf(out + n, cap - (size_t)n, ", %d checkpoint save%s failed",
                 st->checkpoint_failures, st->checkpoint_failures == 1 ? "" : "s");
    }
}
