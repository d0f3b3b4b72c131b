#include "wl_auto.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

WlCosts wl_auto_costs(double lane_ns)
{
#define PER_UNIT(name, price_ns, level_price_ns) price_ns,
#define PER_LEVEL(name, price_ns, level_price_ns) level_price_ns,
    WlCosts costs = {{PATH_COUNTERS(PER_UNIT)}, {PATH_COUNTERS(PER_LEVEL)}};
#undef PER_UNIT
#undef PER_LEVEL
    if (lane_ns > 0.0) {
        costs.per_unit.lanes = lane_ns;
    }
    return costs;
}

WlWork wl_auto_work(const PathCounters *counts, int64_t primitives)
{
    WlWork w = {*counts, log2(1.0 + (double)(primitives > 0 ? primitives : 0))};
    return w;
}

double wl_auto_cost(const WlCosts *costs, const WlWork *work)
{
    double cost = 0.0;
#define ADD_COST(name, price_ns, level_price_ns)                                              \
    cost += (costs->per_unit.name + costs->per_level.name * work->bvh_levels) *               \
            (double)work->counts.name;
    PATH_COUNTERS(ADD_COST)
#undef ADD_COST
    return cost;
}

int wl_auto_candidates(WavelengthMode *modes)
{
    static const WavelengthMode CANDIDATES[] = {
        {WL_TRISTIMULUS, 1}, {WL_TRISTIMULUS, 5}, {WL_TRISTIMULUS_MIS, 1},
        {WL_TRISTIMULUS_MIS, 5}, {WL_HERO, 3}, {WL_HERO, 15}, {WL_SPECTRAL, 16},
    };
    int n = (int)ARRAY_LEN(CANDIDATES);
    ASSERT(n <= WL_AUTO_MAX_CANDIDATES);
    for (int i = 0; i < n; i++) {
        modes[i] = CANDIDATES[i];
    }
    return n;
}

WlAutoRule wl_auto_rule(bool ppm, bool splits_lanes)
{
    return ppm && splits_lanes ? WL_AUTO_RULE_PPM_SPLITS : WL_AUTO_RULE_NONE;
}

int wl_auto_candidates_under(WlAutoRule rule, WavelengthMode *modes)
{
    WavelengthMode all[WL_AUTO_MAX_CANDIDATES];
    int count = wl_auto_candidates(all);
    int kept = 0;
    for (int i = 0; i < count; i++) {
        bool admitted = false;
        switch (rule) {
        case WL_AUTO_RULE_NONE:
            admitted = true;
            break;
        case WL_AUTO_RULE_PPM_SPLITS:
            admitted = wl_mode_lane_count(&all[i]) >= WL_AUTO_MANY_LANES;
            break;
        case WL_AUTO_RULE_COUNT:
            ASSERT(!"bad auto rule");
            break;
        }
        if (admitted) {
            modes[kept++] = all[i];
        }
    }
    ASSERT(kept >= 1);
    return kept;
}

const char *wl_auto_rule_text(WlAutoRule rule)
{
    switch (rule) {
    case WL_AUTO_RULE_NONE:
        return "";
    case WL_AUTO_RULE_PPM_SPLITS:
        return "scene rule: ppm in a scene whose materials split lanes (a dispersive "
               "dielectric): only the many-lane candidates, whose photon records at a split "
               "give smaller initial radii and less bias, which a variance pilot cannot see";
    case WL_AUTO_RULE_COUNT:
        break;
    }
    ASSERT(!"bad auto rule");
    return "";
}

double wl_auto_pair_variance(const float *a, const float *b, size_t values, int samples)
{
    double sum = 0.0;
    for (size_t i = 0; i < values; i++) {
        double d = (double)a[i] - (double)b[i];
        sum += d * d;
    }
    return values > 0 ? (double)samples * sum / (2.0 * (double)values) : 0.0;
}

/* Whether candidate i beats candidate j: smaller variance * cost, then cheaper. */
static bool is_better(const WlAutoCandidate *i, const WlAutoCandidate *j)
{
    double pi = i->variance * i->cost_ns;
    double pj = j->variance * j->cost_ns;
    if (pi != pj) {
        return pi < pj;
    }
    return i->cost_ns < j->cost_ns;
}

void wl_auto_choose(WlAutoReport *report)
{
    ASSERT(report->count >= 1);
    int round = report->candidates[0].round;
    for (int i = 1; i < report->count; i++) {
        round = report->candidates[i].round > round ? report->candidates[i].round : round;
    }
    int best = -1;
    for (int i = 0; i < report->count; i++) {
        if (report->candidates[i].round == round &&
            (best < 0 || is_better(&report->candidates[i], &report->candidates[best]))) {
            best = i;
        }
    }
    report->chosen = best;
    const WlAutoCandidate *b = &report->candidates[best];
    double best_product = b->variance * b->cost_ns;
    for (int i = 0; i < report->count; i++) {
        WlAutoCandidate *c = &report->candidates[i];
        if (c->round != round) {
            continue;
        }
        double product = c->variance * c->cost_ns;
        /* A zero-variance best (an exact mode on a constant image) leaves the others at 0
         * unless they are exact too; then cost alone ranks them. */
        if (best_product > 0.0) {
            c->efficiency = best_product / product;
        } else if (product > 0.0) {
            c->efficiency = 0.0;
        } else {
            c->efficiency = b->cost_ns / c->cost_ns;
        }
    }
}

const WavelengthMode *wl_auto_chosen(const WlAutoReport *report)
{
    return &report->candidates[report->chosen].mode;
}

void wl_auto_format_line(const WlAutoReport *report, char *out, size_t cap)
{
    char name[64];
    wl_mode_format(wl_auto_chosen(report), name, sizeof(name));
    size_t used = 0;
    int n = snprintf(out, cap, "%s (auto; efficiency", name);
    used = n > 0 ? (size_t)n : 0;
    for (int i = 0; i < report->count && used < cap; i++) {
        wl_mode_format(&report->candidates[i].mode, name, sizeof(name));
        n = snprintf(out + used, cap - used, "%s %s %.2f", i == 0 ? "" : ",", name,
                     report->candidates[i].efficiency);
        used += n > 0 ? (size_t)n : 0;
    }
    if (used < cap) {
        snprintf(out + used, cap - used, ")");
    }
}

void wl_auto_format_table(const WlAutoReport *report, char *out, size_t cap)
{
    size_t used = 0;
    int n = 0;
    if (report->rule != WL_AUTO_RULE_NONE) {
        n = snprintf(out, cap, "wavelengths auto: %s\n", wl_auto_rule_text(report->rule));
        used = n > 0 ? (size_t)n : 0;
    }
    if (used < cap) {
        n = snprintf(out + used, cap - used,
                     "wavelengths auto: pilot of 2 x %d %s per candidate at %dx%d",
                     report->pilot_samples[0], "samples (passes)", report->pilot_width[0],
                     report->pilot_height[0]);
        used += n > 0 ? (size_t)n : 0;
    }
    if (report->rounds > 1 && used < cap) {
        n = snprintf(out + used, cap - used, ", then for those marked 2: 2 x %d at %dx%d%s",
                     report->pilot_samples[1], report->pilot_width[1], report->pilot_height[1],
                     report->pilot_step[1] > 1 ? " pixels of the frame" : "");
        used += n > 0 ? (size_t)n : 0;
        if (report->pilot_step[1] > 1 && used < cap) {
            n = snprintf(out + used, cap - used, " (a lattice of step %d)",
                         report->pilot_step[1]);
            used += n > 0 ? (size_t)n : 0;
        }
    }
    if (used < cap) {
        n = snprintf(out + used, cap - used,
                     "; %.1f%% of the render's counted cost (%.4g s), %.3f s CPU\n"
                     "  %-18s %5s %14s %12s %11s\n",
                     100.0 * report->pilot_share, report->pilot_counted_seconds,
                     report->pilot_cpu_seconds, "mode", "round",
                     "variance/sample", "cost/sample", "efficiency");
        used += n > 0 ? (size_t)n : 0;
    }
    for (int i = 0; i < report->count && used < cap; i++) {
        const WlAutoCandidate *c = &report->candidates[i];
        char name[64];
        wl_mode_format(&c->mode, name, sizeof(name));
        n = snprintf(out + used, cap - used, "%s %-18s %5d %14.4g %9.0f ns %11.3f\n",
                     i == report->chosen ? "*" : " ", name, c->round, c->variance, c->cost_ns,
                     c->efficiency);
        used += n > 0 ? (size_t)n : 0;
    }
}

void wl_auto_format_work(const WlCosts *costs, const WlWork *work, double cpu_seconds,
                         char *out, size_t cap)
{
    size_t used = 0;
    str_appendf(out, cap, &used, "counted work:");
#define FORMAT_TERM(name, price_ns, level_price_ns)                                           \
    if (costs->per_unit.name != 0.0 || costs->per_level.name != 0.0) {                        \
        str_appendf(out, cap, &used, " %s %llu x %.4g ns,", #name,                            \
                    (unsigned long long)work->counts.name,                                    \
                    costs->per_unit.name + costs->per_level.name * work->bvh_levels);          \
    }
    PATH_COUNTERS(FORMAT_TERM)
#undef FORMAT_TERM
    str_appendf(out, cap, &used, " paths %llu (BVH levels %.3f); modelled %.6g s, measured CPU "
                "%.6g s\n", (unsigned long long)work->counts.paths, work->bvh_levels,
                1e-9 * wl_auto_cost(costs, work), cpu_seconds);
}
