/* wl_pilot: the pilot of `--wavelengths auto` — it renders every candidate mode of wl_auto.h
 * small, twice, measures each one's variance and counted cost per sample, then renders the
 * best few again (successive halving; pt: a lattice of real pixels at the render's sample
 * count), and makes wl_auto's choice from what it measured. The candidates are those the
 * scene rule admits (wl_auto_rule: in ppm, a scene whose materials split lanes gets only the
 * many-lane ones).
 *
 * Contract: the pilot renders on a RenderSetup (render_setup.h) made for a spectral mode, as
 * every candidate is one, with valid options for the render it chooses for (their own mode is
 * ignored); it reads no clock to size itself, so its choice is the same for any thread count.
 * Its counted cost is at most about 6 % of the render's (wl_pilot.c, PILOT_SHARE; 10 % for a
 * short pt render below 160 x 120, PILOT_SMALL_SHARE; with only a time limit, of a 64-sample
 * render). Its images are its own, drawn with seeds derived from the
 * options' seed and discarded: the render draws its own samples. Not thread-safe (it renders
 * on the setup's pool); no state of its own.
 */
#ifndef SRC_WL_PILOT_H
#define SRC_WL_PILOT_H

#include "common.h"
#include "options.h"
#include "render_stats.h"
#include "wl_auto.h"

struct Diag;
struct RenderSetup;
struct Scene;

/* Fill `report` with each candidate's variance, counted cost and efficiency, the rounds run,
 * the pilot's share of the render's counted cost and its time, and the choice. False with a
 * Diag error when a pilot render fails (memory). */
bool wl_pilot_choose(const struct RenderSetup *setup, const struct Scene *scene,
                     const RenderOptions *options, WlAutoReport *report, struct Diag *diag);

/* The counted work of a render (its stats' counters and its scene's primitives), as the cost
 * model prices it (wl_auto_cost): the one mapping from RenderStats to WlWork, for the pilot and
 * for whoever checks or fits the model. */
WlWork wl_pilot_counted_work(const RenderStats *stats);

#endif
