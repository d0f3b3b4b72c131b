"""`experiments.py report`: the figures, tables and report.md of `make experiments`.

    experiments.py report --scale S --out DIR --time SEC --scene NAME=RUNDIR:REFDIR...
        [--stall NAME:MODE=STALL.json...] [--refbias NAME=REFBIAS.json] [--calib DIR]
        [--guard 0.9] [--tristim BIN]

From every method's error curve (RUNDIR/MODE.csv, tristim render --curve) and run record
(RUNDIR/MODE.run.json: wall and CPU seconds, load averages), each reference's error estimate
(REFDIR/referr.json; for ppm its radius bias, REFBIAS.json), the stall levels of the biased
modes (STALL.json) and the calibrations (DIR/SCENE-MODE.json): the figures as SVG
(svgplot.py), fig. 9's error maps with `tristim compare --error-map` on one colour scale, and
report.md with, per scene,
  - the idle guard: each method's samples per CPU-second and per wall-second of rendering
    against its mode's calibration; below `--guard` (0.9) of it the method is contaminated, on
    its figure and in the table;
  - the figures, each with its 1/5 rule: the reference's error (noise from the halves, and for
    ppm the radius bias) against the smallest error plotted, stated on the figure;
  - time to given RMSEs and the speed-up over Spectral (table.md rows, table.csv);
  - the stall levels: each biased mode's bias against the reference, +- its standard error,
    drawn as a line in the mode's colour;
  - the cost ratio: the price of a ray against shading one wavelength, from the counted-cost
    model and fitted to the calibrations' CPU times, and whether the model's costs predict the
    observed order of Spectral, Proposed(1) and Proposed(5).
Python 3's standard library only.
"""
import argparse
import csv
import json
import math
import os
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import experiment_stats as stats  # noqa: E402
from svgplot import COLOURS, loglog  # noqa: E402

# The methods in plotting order: the paper's five, then tristim's own.
PAPER = ["rgb", "xyz", "spectral:400", "tristimulus:1", "tristimulus:5"]
LABELS = {"rgb": "RGB", "xyz": "XYZ", "spectral:400": "Spectral (spectral:400)",
          "tristimulus:1": "Proposed(1) (tristimulus:1)",
          "tristimulus:5": "Proposed(5) (tristimulus:5)",
          "auto": "auto (tristim's choice of mode)"}
# The three the paper's cost argument orders.
COST_MODES = ["spectral:400", "tristimulus:1", "tristimulus:5"]
# What each paper scene is and which figures it gives: (figure, curve column, what).
FIGURES = {
    "dispersion": [("fig5a", "rmse", "scene 1 (dispersion), whole image"),
                   ("fig5b", "rmse_polyhedron", "scene 1 (dispersion), polyhedron region"),
                   ("fig5c", "rmse_floor", "scene 1 (dispersion), floor region")],
    "cornell": [("fig8", "rmse", "scene 2 (diffuse box), whole image")],
    "thinfilm": [("fig11", "rmse", "scene 3 (thin films under F12), whole image")],
}
ERROR_MAP_SCENE = "cornell"    # fig. 9: scene 2's error maps at equal time
RULE = 5.0                     # a reference's error must be <= 1/RULE of the smallest plotted


def safe(mode):
    return mode.replace(":", "_")


def label(mode):
    return LABELS.get(mode, mode)


def read_json(path):
    with open(path) as f:
        return json.load(f)


read_curve = stats.read_curve


def time_to(ts, es, target):
    """First time the error reaches `target`, interpolated linearly in log-log; None if never."""
    prev = None
    for t, e in zip(ts, es):
        if e <= target:
            if prev is None or t <= 0 or prev[0] <= 0 or prev[1] <= target:
                return t
            f = (math.log(target) - math.log(prev[1])) / (math.log(e) - math.log(prev[1]))
            return math.exp(math.log(prev[0]) + f * (math.log(t) - math.log(prev[0])))
        prev = (t, e)
    return None


def nice_targets(final_errors):
    """Three RMSE targets: about 4x, 2x and 1.25x the best final error, rounded to 2 digits."""
    best = min(final_errors)
    return [float("%.2g" % (best * k)) for k in (4.0, 2.0, 1.25)]


def fmt_s(t):
    return "—" if t is None else ("%.3g s" % t)


def fmt_est(value, se, bound):
    if value is None:
        return "—"
    return ("≤ %.3g" % value) if bound else ("%.3g ± %.2g" % (value, se))


def fmt_load(load):
    return "%.2f" % load[0] if load else "—"


class Scene:
    """Everything the report reads for one scene."""

    def __init__(self, a, name, run_dir, ref_dir):
        self.name, self.run_dir, self.ref_dir = name, run_dir, ref_dir
        self.referr = read_json(os.path.join(ref_dir, "referr.json"))["estimate"]
        with open(os.path.join(run_dir, "methods.txt")) as f:
            self.modes = f.read().split()
        self.curves = {m: read_curve(os.path.join(run_dir, safe(m) + ".csv")) for m in self.modes}
        self.runs = {}
        for m in self.modes:
            path = os.path.join(run_dir, safe(m) + ".run.json")
            self.runs[m] = read_json(path) if os.path.exists(path) else None
        self.calib, self.calib_curves = {}, {}
        for m in self.modes:
            path = os.path.join(a.calib, "%s-%s.json" % (name, safe(m))) if a.calib else ""
            self.calib[m] = read_json(path) if path and os.path.exists(path) else None
            curve = path[:-len(".json")] + ".csv" if path else ""
            self.calib_curves[m] = (read_curve(curve) if self.calib[m] is not None and
                                    os.path.exists(curve) else None)
        self.stalls = {}
        for spec in a.stall or []:
            key, path = spec.split("=", 1)
            scene, mode = key.split(":", 1)
            if scene == name:
                self.stalls[mode.replace("_", ":")] = read_json(path)
        self.refbias = None
        for spec in a.refbias or []:
            scene, path = spec.split("=", 1)
            if scene == name:
                self.refbias = read_json(path)

    def ref_error(self, column):
        """(total, noise, radius bias or None, its standard error, bias is a bound): the
        reference's error, the radius bias that of the r^2 model."""
        noise = self.referr.get(column, 0.0)
        b = self.refbias["radius_bias"]["p2"].get(column) if self.refbias else None
        if not b:
            return noise, noise, None, None, False
        return math.hypot(noise, b["bias"]), noise, b["bias"], b["bias_se"], b["bound"]

    def guard(self, m, threshold):
        """(samples/CPU-s, samples/wall-s, the calibration's two, ratio, contaminated). Each
        rate against the calibration's of the same kind: per CPU-second of the process, and per
        wall-second of rendering (the curve's clock); the ratio is the smaller of the two."""
        rate_cpu, rate_wall, cal_cpu, cal_wall, ratio = stats.guard_rates(
            self.curves[m], self.runs[m], self.calib[m], self.calib_curves[m])
        return (rate_cpu, rate_wall, cal_cpu, cal_wall, ratio,
                ratio is not None and ratio < threshold)


def guard_section(sc, a, md):
    md.append("Idle guard: each method's samples (passes) per CPU-second of its run and per "
              "wall-second of rendering against its mode's idle calibration (the same render, "
              "alone, for a fixed time); below %d %% of it the run is **contaminated**.\n"
              % round(100 * a.guard))
    md.append("| method | load at start | load at end | samples/CPU-s | samples/wall-s | "
              "calibration samples/CPU-s | calibration samples/wall-s (load at its start) | "
              "ratio | verdict |")
    md.append("|---|---|---|---|---|---|---|---|---|")
    contaminated = {}
    for m in sc.modes:
        rate_cpu, rate_wall, rate_cal, cal_wall, ratio, bad = sc.guard(m, a.guard)
        run, cal = sc.runs[m], sc.calib[m]
        if bad:
            contaminated[m] = ratio
        verdict = "—" if ratio is None else ("**contaminated**" if bad else "ok")
        if cal and not cal["idle"]:
            verdict += " (calibration under load %.2f)" % cal["load_before"][0]
        if run and run.get("earlier"):
            verdict += " (made again: first at %s)" % ", ".join(
                "%.0f %%" % (100 * e["guard_ratio"]) for e in run["earlier"])
        md.append("| %s | %s | %s | %s | %s | %s | %s | %s | %s |"
                  % (label(m), fmt_load(run and run["load_before"]),
                     fmt_load(run and run["load_after"]),
                     "—" if rate_cpu is None else "%.4g" % rate_cpu,
                     "—" if rate_wall is None else "%.4g" % rate_wall,
                     "—" if rate_cal is None else "%.4g" % rate_cal,
                     "—" if not cal_wall else "%.4g (%s)" % (cal_wall,
                                                            fmt_load(cal["load_before"])),
                     "—" if ratio is None else "%.0f %%" % (100 * ratio), verdict))
    md.append("")
    return contaminated


def figure(sc, a, md, fig, col, what, contaminated):
    series, smallest = [], float("inf")
    for m in sc.modes:
        c = sc.curves[m]
        if col not in c:
            raise SystemExit("experiments.py report: %s has no column %s" % (m, col))
        series.append((label(m), c["seconds"], c[col]))
        smallest = min([smallest] + [e for e in c[col] if e > 0])
    total, noise, rbias, rse, rbound = sc.ref_error(col)
    hlines = [("reference error (halves)", noise, "black")]
    if rbias is not None:
        hlines.append(("reference radius bias%s" % (" (bound)" if rbound else ""), rbias,
                       "#777777"))
    for m, st in sc.stalls.items():
        s = st["stall"].get(col)
        if s and m in sc.modes:
            colour = COLOURS[sc.modes.index(m) % len(COLOURS)]
            hlines.append(("%s stall %s" % (label(m).split(" ")[0],
                                             fmt_est(s["bias"], s["bias_se"], s["bound"])),
                           s["bias"], colour))
    holds = total <= smallest / RULE
    rule = ("1/5 rule %s: reference error %.3g%s against the smallest plotted error %.3g "
            "(ratio %s)" % ("holds" if holds else "FAILS", total,
                            " (noise %.3g, radius bias %s)" % (noise, fmt_est(rbias, rse, rbound))
                            if rbias is not None else "", smallest,
                            "%.1f" % (smallest / total) if total > 0 else "—"))
    if not holds:
        rule += ": errors below ~%.2g are not measured" % (RULE * total)
    notes = [] if holds else [rule]
    captions = [rule] if holds else []
    for m, ratio in contaminated.items():
        notes.append("contaminated: %s ran at %.0f %% of its idle calibration" % (label(m),
                                                                                 100 * ratio))
    loglog(os.path.join(a.out, fig + ".svg"), "%s: %s" % (fig, what), "rendering time (s)",
           "RMSE (paper eq. 12)", series, hlines=hlines, notes=notes, captions=captions)
    md.append("![%s](%s.svg)\n" % (fig, fig))
    md.append("%s: %s.\n" % (fig, rule))
    return None if holds else "%s: %s" % (fig, rule)


def time_table(sc, md, table_rows):
    curves, modes = sc.curves, sc.modes
    finals = {m: curves[m]["rmse"][-1] for m in modes}
    targets = nice_targets(list(finals.values()))
    spectral = "spectral:400"
    md.append("| method | " + " | ".join("t(RMSE %.2g)" % t for t in targets) +
              " | RMSE at %g s | samples at end | speed-up over Spectral at RMSE %.2g |"
              % (curves[modes[0]]["seconds"][-1], targets[0]))
    md.append("|" + "---|" * (len(targets) + 4))
    t_spec = time_to(curves[spectral]["seconds"], curves[spectral]["rmse"], targets[0]) \
        if spectral in curves else None
    for m in modes:
        c = curves[m]
        reach = [time_to(c["seconds"], c["rmse"], t) for t in targets]
        if reach[0] is None:
            speed = "—"
        elif t_spec is not None:
            speed = "%.2f×" % (t_spec / reach[0])
        else:
            speed = "> %.2f× (Spectral did not reach it)" % (c["seconds"][-1] / reach[0])
        md.append("| %s | %s | %.4g | %d | %s |" % (label(m), " | ".join(fmt_s(r) for r in reach),
                                                  finals[m], c["samples"][-1], speed))
        table_rows.append([sc.name, m] + ["" if r is None else "%.4g" % r for r in reach] +
                          ["%.6g" % finals[m], "%d" % c["samples"][-1], speed,
                           ";".join("%.2g" % t for t in targets)])
    md.append("")
    return finals


def stall_section(sc, md):
    if not sc.stalls and not sc.refbias:
        return
    cols = [col for _, col, _ in FIGURES[sc.name]]
    md.append("Stall levels: the bias of each biased mode against the reference, from two "
              "independent long renders of it (other seeds) and the reference's halves (the "
              "mean of products of independent differences: no noise term survives), ± its "
              "standard error; `≤`: the estimate is under twice its standard error, an upper "
              "bound is given.\n")
    md.append("| mode | long renders (each) | × the method's samples at the end | " +
              " | ".join("bias, %s" % c for c in cols) + " |")
    md.append("|" + "---|" * (3 + len(cols)))
    for m, st in sc.stalls.items():
        n = st["samples"][0]
        end = sc.curves[m]["samples"][-1] if m in sc.curves else None
        md.append("| %s | %d | %s | %s |" % (
            label(m), n, "%.1f" % (2.0 * n / end) if end else "—",
            " | ".join(fmt_est(st["stall"][c]["bias"], st["stall"][c]["bias_se"],
                               st["stall"][c]["bound"]) if c in st["stall"] else "—"
                       for c in cols)))
    if sc.refbias:
        rb = sc.refbias
        for p in ("p2", "p1"):
            md.append("| the reference's radius bias (model r^%s) | %d passes at %g× the radius, "
                      "against %d | — | %s |"
                      % (p[1], rb["second_passes"], rb["radius_factor"], rb["passes"],
                         " | ".join(fmt_est(rb["radius_bias"][p][c]["bias"],
                                            rb["radius_bias"][p][c]["bias_se"],
                                            rb["radius_bias"][p][c]["bound"])
                                    if c in rb["radius_bias"][p] else "—" for c in cols)))
    md.append("")


def order(values):
    return " < ".join(label(m).split(" ")[0] for m in sorted(values, key=values.get))


def cost_section(sc, md):
    works = {m: sc.calib[m]["work"] for m in sc.modes if sc.calib.get(m) and
             sc.calib[m].get("work")}
    if not all(m in works for m in COST_MODES):
        return None
    per = {}
    for m in COST_MODES:
        w = works[m]
        n = w["paths"]
        t = w["terms"]
        lane_ns = sum(t[k][0] * t[k][1] for k in stats.LANE_TERMS if k in t) / n
        ray_ns = t["rays"][0] * t["rays"][1] / n
        per[m] = {"rays": t["rays"][0] / n, "lanes": t["lanes"][0] / n, "ray_ns": ray_ns,
                  "lane_ns": lane_ns, "other_ns": w["modelled_s"] * 1e9 / n - ray_ns - lane_ns,
                  "model_ns": w["modelled_s"] * 1e9 / n, "cpu_ns": w["cpu_s"] * 1e9 / n}
    ray_price, shade, ratio = stats.model_ratio(works["spectral:400"])
    # auto's counted work holds its pilot's renders in other modes besides its own.
    works = {m: w for m, w in works.items() if m != "auto"}
    fit = stats.cost_fit(list(works.values()))
    md.append("Cost ratio: one ray (intersection and hit set-up) against shading one "
              "wavelength at a hit, from the calibrations' counted work (`--explain-wavelengths`) "
              "priced by `--wavelengths auto`'s cost model, and fitted to their CPU times (a "
              "ray and a lane price, least squares over the %d modes, relative residuals).\n"
              % len(works))
    md.append("| mode | rays/path | lanes/path | model ns/path (rays + lanes + rest) | "
              "measured CPU ns/path | model/measured |")
    md.append("|---|---|---|---|---|---|")
    for m in COST_MODES:
        p = per[m]
        md.append("| %s | %.3g | %.4g | %.4g (%.3g + %.3g + %.2g) | %.4g | %.2f |"
                  % (label(m), p["rays"], p["lanes"], p["model_ns"], p["ray_ns"], p["lane_ns"],
                     max(p["other_ns"], 0.0), p["cpu_ns"], p["model_ns"] / p["cpu_ns"]))
    md.append("")
    md.append("The model prices a ray at %.3g ns here and shading one wavelength at %.3g ns "
              "(lane-proportional cost per lane, in Spectral's render): **a ray costs %.3g "
              "wavelengths' shading**%s.\n"
              % (ray_price, shade, ratio,
                 "; fitted to the CPU times, a ray %.3g ns and a lane %.3g ns: %.3g" % fit
                 if fit else ""))
    # Variance per sample from the runs; the predicted order by variance x model cost.
    v = {}
    for m in COST_MODES:
        c = sc.curves[m]
        total = sc.ref_error("rmse")[0]
        # Per sample per pixel; the costs are per path: a factor (the pixels) common to every
        # mode, which changes neither the order nor the break-even ratio.
        v[m] = max(c["rmse"][-1] ** 2 - total ** 2, 0.0) * c["samples"][-1]
    predicted = {m: math.sqrt(v[m] * per[m]["model_ns"]) for m in COST_MODES}
    observed = {m: sc.curves[m]["rmse"][-1] for m in COST_MODES}
    agree = sorted(predicted, key=predicted.get) == sorted(observed, key=observed.get)
    md.append("Predicted order (least error first) from each mode's variance per sample (its "
              "run: (RMSE² − reference error²) × samples) times its modelled cost: %s; "
              "observed at equal time (RMSE at the end): %s: **%s**."
              % (order(predicted), order(observed), "the model predicts it" if agree
                 else "the model does not predict it"))
    s, p1 = per["spectral:400"], per["tristimulus:1"]
    denom = shade * (v["spectral:400"] * s["rays"] - v["tristimulus:1"] * p1["rays"])
    numer = (v["tristimulus:1"] * (p1["lane_ns"] + p1["other_ns"]) -
             v["spectral:400"] * (s["lane_ns"] + s["other_ns"]))
    if denom < 0 and numer < 0:
        md.append(" Under this model Spectral beats Proposed(1) once a ray costs more than "
                  "**%.3g** wavelengths' shading (here %.3g)." % (numer / denom, ratio))
    elif denom < 0:
        md.append(" Under this model Spectral beats Proposed(1) at any ray cost.")
    else:
        md.append(" Under this model Spectral does not beat Proposed(1) at any ray cost (its "
                  "variance per ray is not lower).")
    md.append("\n")
    return {"ray_ns": ray_price, "wavelength_ns": shade, "ratio": ratio,
            "fit": list(fit) if fit else None, "predicted": order(predicted),
            "observed": order(observed), "agree": agree}


def error_maps(sc, a, md, finals):
    modes = sc.modes
    scale = 3.0 * max(finals.values())
    md.append("fig9: error maps at equal time (%g s), one colour scale 0–%.3g "
              "(3 × the largest final RMSE):\n" % (sc.curves[modes[0]]["seconds"][-1], scale))
    cells = []
    for m in modes:
        png = "fig9_%s.png" % safe(m)
        subprocess.run([a.tristim, "compare", os.path.join(sc.run_dir, safe(m) + ".exr"),
                        os.path.join(sc.ref_dir, "ref.exr"), "--error-map",
                        os.path.join(a.out, png), "--error-max", "%.6g" % scale],
                       check=True, stdout=subprocess.DEVNULL)
        cells.append((label(m), png))
    md.append("| " + " | ".join(c[0] for c in cells) + " |")
    md.append("|" + "---|" * len(cells))
    md.append("| " + " | ".join("![%s](%s)" % c for c in cells) + " |\n")


def rainbow(sc, md):
    path = os.path.join(sc.ref_dir, "rainbow.json")
    if not os.path.exists(path):
        return
    r = read_json(path)
    md.append("Rainbow check on the reference (`scripts/rainbow_check.py`): %d bright floor "
              "pixels, %.1f %% with C*ab >= 40, hue sectors (0-60-...-360°) %s: %d "
              "occupied: **%s**.\n"
              % (r["bright"], 100 * r["chromatic_share"],
                 " ".join("%.1f%%" % (100 * s) for s in r["sector_shares"]), r["sectors"],
                 "PASS" if r["pass"] else "FAIL"))


def scene_report(a, sc, md, table_rows, summary):
    md.append("### %s (`scenes/%s.yaml`)\n" % (FIGURES[sc.name][0][2].split(",")[0], sc.name))
    with open(os.path.join(sc.run_dir, "command.txt")) as f:
        md.append("Each method: `%s`\n" % f.read().strip())
    with open(os.path.join(sc.ref_dir, "plan.txt")) as f:
        plan = f.read().strip()
    costs = [os.path.join(sc.ref_dir, "half%d.run.json" % i) for i in (0, 1)]
    if all(os.path.exists(p) for p in costs):
        runs = [read_json(p) for p in costs]
        plan += " The halves took %s CPU-s%s." % (
            " and ".join("%.0f" % r["cpu_s"] for r in runs),
            " (the last stretch: resumed)" if any(r["resumed"] for r in runs) else "")
    md.append("Reference: %s\n" % plan)
    contaminated = guard_section(sc, a, md)
    failures = [f for f in (figure(sc, a, md, fig, col, what, contaminated)
                            for fig, col, what in FIGURES[sc.name]) if f]
    finals = time_table(sc, md, table_rows)
    stall_section(sc, md)
    cost = cost_section(sc, md)
    if sc.name == ERROR_MAP_SCENE:
        error_maps(sc, a, md, finals)
    rainbow(sc, md)
    summary[sc.name] = {"rule_failures": failures,
                        "contaminated": {m: r for m, r in contaminated.items()},
                        "made_again": {m: [e["guard_ratio"] for e in sc.runs[m]["earlier"]]
                                       for m in sc.modes
                                       if sc.runs[m] and sc.runs[m].get("earlier")},
                        "cost": cost,
                        "stall": {m: st["stall"] for m, st in sc.stalls.items()},
                        "refbias": sc.refbias and sc.refbias["radius_bias"]}
    return failures, contaminated


def main(argv):
    ap = argparse.ArgumentParser(prog="experiments.py report")
    ap.add_argument("--scale", required=True)
    ap.add_argument("--out", required=True)
    ap.add_argument("--scene", action="append", required=True)
    ap.add_argument("--stall", action="append")
    ap.add_argument("--refbias", action="append")
    ap.add_argument("--calib")
    ap.add_argument("--guard", type=float, default=0.9)
    ap.add_argument("--time", type=float, required=True)
    ap.add_argument("--tristim", default=os.path.join(HERE, "..", "bin", "tristim"))
    a = ap.parse_args(argv)
    os.makedirs(a.out, exist_ok=True)
    md = ["# Experiments, scale `%s`\n" % a.scale,
          "Written by `make experiments SCALE=%s` (`scripts/experiments.py report`). Every "
          "method renders for the same wall time (%g s) on one thread; the curves are the "
          "RMSE of paper eq. 12 against the scene's reference as the render runs (time spent "
          "measuring excluded). The black dashed line is the reference's own error estimated "
          "from its two independent halves (grey: a ppm reference's radius bias); a dashed "
          "line in a method's colour is its stall level (its bias against the reference).\n"
          % (a.scale, a.time)]
    rows, failures, contaminated, summary = [], [], [], {}
    for spec in a.scene:
        name, dirs = spec.split("=", 1)
        run_dir, ref_dir = dirs.split(":", 1)
        f, c = scene_report(a, Scene(a, name, run_dir, ref_dir), md, rows, summary)
        failures += f
        contaminated += ["%s: %s at %.0f %% of its calibration" % (name, label(m), 100 * r)
                         for m, r in c.items()]
    md.append("## The 1/5 rule\n")
    md += ["- " + w for w in failures] if failures else [
        "Every reference's error is at most 1/5 of the smallest error plotted against it."]
    md.append("\n## The idle guard\n")
    md += ["- " + w for w in contaminated] if contaminated else [
        "Every method ran at %d %% or more of its idle calibration." % round(100 * a.guard)]
    again = ["%s: %s (first at %s)" % (name, label(m), ", ".join("%.0f %%" % (100 * r)
                                                                   for r in ratios))
             for name, sc_summary in summary.items()
             for m, ratios in sc_summary["made_again"].items()]
    if again:
        md.append("\nMade again with a fresh calibration after a run below %d %% of its "
                  "calibration: %s." % (round(100 * a.guard), "; ".join(again)))
    md.append("")
    with open(os.path.join(a.out, "report.md.tmp"), "w") as f:
        f.write("\n".join(md) + "\n")
    os.replace(os.path.join(a.out, "report.md.tmp"), os.path.join(a.out, "report.md"))
    with open(os.path.join(a.out, "summary.json.tmp"), "w") as f:
        json.dump(summary, f, indent=1)
    os.replace(os.path.join(a.out, "summary.json.tmp"), os.path.join(a.out, "summary.json"))
    with open(os.path.join(a.out, "table.csv.tmp"), "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["scene", "method", "seconds_to_target_1", "seconds_to_target_2",
                    "seconds_to_target_3", "rmse_at_end", "samples_at_end",
                    "speedup_over_spectral_at_target_1", "targets"])
        w.writerows(rows)
    os.replace(os.path.join(a.out, "table.csv.tmp"), os.path.join(a.out, "table.csv"))
    print("wrote %s/report.md, summary.json, table.csv and the figures" % a.out)
    return 0
