#!/usr/bin/env python3
"""The steps of `make experiments` (scripts/experiments/Makefile): the paper's figures 5, 8, 9
and 11 and a time-to-error table, from make.

    experiments.py key SCENE TRISTIM WORD...        print the reference key (12 hex digits)
    experiments.py half SCENE OUT.exr --integrator pt|ppm --mode M --total N --index 0|1
                        [--resolution WxH] [--photons P] [--tristim BIN] [--threads T]
    experiments.py referr SCENE HALF0.exr HALF1.exr OUT.json [--tristim BIN]
    experiments.py report --scale S --out DIR --scene NAME=RUNDIR:REFDIR... --time SEC
                        [--tristim BIN]
    experiments.py png IMAGE.exr OUT.png [--exposure EV]

key: a hash of the tristim binary, the scene file, every mesh file it names and the words (the
reference's options). A reference lives in a directory named by it, so it is reused while the
scene, its meshes, the binary and the options are unchanged, and made anew otherwise.

half: samples (pt) or passes (ppm, global radius schedule) [i N/2, (i + 1) N/2) of the
reference's one sequence, with a checkpoint: an interrupted half resumes where it stopped. The
two halves are independent estimates, their `tristim merge` is the N-sample reference (to
1 ulp), and their difference is its error estimate (referr).

referr: the RMSE of eq. 12 between the halves, whole image and each region, over 2: the
expected RMSE of the merged reference against the converged image, from its noise. (In ppm the
halves also differ in radius bias, the first half's radii being larger, so this over-estimates
the noise; the reference's own radius bias is not measured.)

report: from every method's error curve (tristim render --curve), draws the figures as SVG
(scripts/svgplot.py), the error maps of fig. 9 with `tristim compare --error-map` on one colour
scale, and writes table.md / table.csv (time to given RMSEs per method, speed-up over
Spectral) and report.md. A figure whose smallest plotted error is under 5 times its
reference's error estimate says so on the figure and in the report.
png: an sRGB preview of an EXR (XYZ to linear sRGB by paper eq. 5, times 2^EV, clamped, the
sRGB curve), for pictures of finished references.
Python 3's standard library only; never used by the build or the tests.
"""
import argparse
import csv
import hashlib
import json
import math
import os
import re
import struct
import subprocess
import sys
import zlib

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
from exr import read_xyz  # noqa: E402
from svgplot import loglog  # noqa: E402

# The methods in plotting order: the paper's five, then tristim's own.
PAPER = ["rgb", "xyz", "spectral:400", "tristimulus:1", "tristimulus:5"]
LABELS = {"rgb": "RGB", "xyz": "XYZ", "spectral:400": "Spectral (spectral:400)",
          "tristimulus:1": "Proposed(1) (tristimulus:1)",
          "tristimulus:5": "Proposed(5) (tristimulus:5)"}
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


# ---- key -------------------------------------------------------------------------------------

def scene_files(scene):
    """The scene file and every `file:` it names that exists (meshes, CSV spectra)."""
    files = [scene]
    with open(scene) as f:
        text = f.read()
    for name in re.findall(r"\bfile:\s*([^,}\s]+)", text):
        path = name if os.path.isabs(name) else os.path.join(os.path.dirname(scene), name)
        if os.path.exists(path):
            files.append(path)
    return files


def cmd_key(a):
    h = hashlib.sha256()
    for path in [a.tristim] + scene_files(a.scene):
        with open(path, "rb") as f:
            h.update(hashlib.sha256(f.read()).digest())
    h.update(" ".join(a.words).encode())
    print(h.hexdigest()[:12])
    return 0


# ---- half ------------------------------------------------------------------------------------

def cmd_half(a):
    first, count = a.index * a.total // 2, (a.index + 1) * a.total // 2 - a.index * a.total // 2
    state = a.output + ".state"
    # Rendered beside the output and renamed when complete: a stopped render writes its image
    # so far, which must not pass for the finished half.
    partial = a.output + ".partial.exr"
    cmd = [a.tristim, "render", a.scene, "--integrator", a.integrator, "--wavelengths", a.mode,
           "--threads", str(a.threads), "--checkpoint", state, "-o", partial, "--quiet"]
    if a.integrator == "ppm":
        cmd += ["--radius-schedule", "global", "--first-pass", str(first), "--passes",
                str(count)]
        if a.photons:
            cmd += ["--photons", str(a.photons)]
    else:
        cmd += ["--first-sample", str(first), "--spp", str(count)]
    if a.resolution:
        cmd += ["--resolution", a.resolution]
    if os.path.exists(state):
        cmd += ["--resume", state]
    rc = subprocess.call(cmd)
    if rc == 0:
        os.replace(partial, a.output)
        if os.path.exists(state):
            os.remove(state)
    return rc


# ---- referr ----------------------------------------------------------------------------------

def compare_json(tristim, image, reference, scene):
    out = subprocess.run([tristim, "compare", image, reference, "--regions-from", scene,
                          "--json"], check=True, stdout=subprocess.PIPE).stdout
    return json.loads(out)


def cmd_referr(a):
    r = compare_json(a.tristim, a.half0, a.half1, a.scene)
    est = {("rmse" if reg["name"] == "all" else "rmse_" + reg["name"]): reg["rmse"] / 2.0
           for reg in r["regions"]}
    with open(a.output + ".tmp", "w") as f:
        json.dump({"halves": [a.half0, a.half1], "estimate": est}, f, indent=1)
    os.replace(a.output + ".tmp", a.output)
    return 0


# ---- report ----------------------------------------------------------------------------------

def read_curve(path):
    with open(path) as f:
        rows = list(csv.reader(f))
    header = rows[0]
    body = [[float(x) for x in r] for r in rows[1:] if r]
    return {name: [r[i] for r in body] for i, name in enumerate(header)}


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


def scene_report(a, name, run_dir, ref_dir, md, table_rows):
    with open(os.path.join(ref_dir, "referr.json")) as f:
        referr = json.load(f)["estimate"]
    with open(os.path.join(run_dir, "methods.txt")) as f:
        modes = f.read().split()
    curves = {m: read_curve(os.path.join(run_dir, safe(m) + ".csv")) for m in modes}
    md.append("### %s (`scenes/%s.yaml`)\n" % (FIGURES[name][0][2].split(",")[0], name))
    with open(os.path.join(run_dir, "command.txt")) as f:
        md.append("Each method: `%s`\n" % f.read().strip())
    with open(os.path.join(ref_dir, "plan.txt")) as f:
        md.append("Reference: %s\n" % f.read().strip())
    warnings = []
    for fig, column, what in FIGURES[name]:
        series, smallest = [], float("inf")
        for m in modes:
            c = curves[m]
            if column not in c:
                raise SystemExit("experiments.py: %s has no column %s" % (m, column))
            series.append((label(m), c["seconds"], c[column]))
            smallest = min([smallest] + [e for e in c[column] if e > 0])
        est = referr.get(column, 0.0)
        notes = []
        if est > smallest / RULE:
            notes.append("reference error estimate %.3g > 1/%g of the smallest plotted error "
                         "%.3g: errors below ~%.2g are not measured" % (est, RULE, smallest,
                                                                       RULE * est))
            warnings.append("%s: %s" % (fig, notes[-1]))
        loglog(os.path.join(a.out, fig + ".svg"), "%s: %s" % (fig, what), "rendering time (s)",
               "RMSE (paper eq. 12)", series,
               hlines=[("reference error (halves)", est)], notes=notes)
        md.append("![%s](%s.svg)\n" % (fig, fig))
        md.append("%s: smallest plotted error %.4g, reference error estimate %.3g (%s).\n"
                  % (fig, smallest, est, "ratio %.1f" % (smallest / est) if est > 0 else "—"))
    # Time to target RMSEs (whole image) and speed-up over Spectral.
    finals = {m: curves[m]["rmse"][-1] for m in modes}
    targets = nice_targets(list(finals.values()))
    spectral = "spectral:400"
    header = ("| method | " + " | ".join("t(RMSE %.2g)" % t for t in targets) +
              " | RMSE at %g s | samples at end | speed-up over Spectral at RMSE %.2g |"
              % (curves[modes[0]]["seconds"][-1], targets[0]))
    md.append(header)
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
        table_rows.append([name, m] + ["" if r is None else "%.4g" % r for r in reach] +
                          ["%.6g" % finals[m], "%d" % c["samples"][-1], speed,
                           ";".join("%.2g" % t for t in targets)])
    md.append("")
    if name == ERROR_MAP_SCENE:
        scale = 3.0 * max(finals.values())
        md.append("fig9: error maps at equal time (%g s), one colour scale 0–%.3g "
                  "(3 × the largest final RMSE):\n" % (curves[modes[0]]["seconds"][-1], scale))
        cells = []
        for m in modes:
            png = "fig9_%s.png" % safe(m)
            subprocess.run([a.tristim, "compare", os.path.join(run_dir, safe(m) + ".exr"),
                            os.path.join(ref_dir, "ref.exr"), "--error-map",
                            os.path.join(a.out, png), "--error-max", "%.6g" % scale],
                           check=True, stdout=subprocess.DEVNULL)
            cells.append((label(m), png))
        md.append("| " + " | ".join(c[0] for c in cells) + " |")
        md.append("|" + "---|" * len(cells))
        md.append("| " + " | ".join("![%s](%s)" % c for c in cells) + " |\n")
    rainbow = os.path.join(ref_dir, "rainbow.json")
    if os.path.exists(rainbow):
        with open(rainbow) as f:
            r = json.load(f)
        md.append("Rainbow check on the reference (`scripts/rainbow_check.py`): %d bright floor "
                  "pixels, %.1f %% with C*ab >= 40, hue sectors (0-60-...-360°) %s: %d "
                  "occupied: **%s**.\n"
                  % (r["bright"], 100 * r["chromatic_share"],
                     " ".join("%.1f%%" % (100 * s) for s in r["sector_shares"]), r["sectors"],
                     "PASS" if r["pass"] else "FAIL"))
    return warnings


def cmd_report(a):
    os.makedirs(a.out, exist_ok=True)
    md = ["# Experiments, scale `%s`\n" % a.scale,
          "Written by `make experiments SCALE=%s` (`scripts/experiments.py report`). Every "
          "method renders for the same wall time (%g s) on one thread; the curves are the "
          "RMSE of paper eq. 12 against the scene's reference as the render runs (time spent "
          "measuring excluded). The dashed line is the reference's own error estimated from "
          "its two independent halves.\n" % (a.scale, a.time)]
    rows, warnings = [], []
    for spec in a.scene:
        name, dirs = spec.split("=", 1)
        run_dir, ref_dir = dirs.split(":", 1)
        warnings += scene_report(a, name, run_dir, ref_dir, md, rows)
    md.append("## The 1/5 rule\n")
    if warnings:
        md += ["- " + w for w in warnings]
    else:
        md.append("Every reference's error estimate is at most 1/5 of the smallest error "
                  "plotted against it.")
    md.append("")
    with open(os.path.join(a.out, "report.md.tmp"), "w") as f:
        f.write("\n".join(md) + "\n")
    os.replace(os.path.join(a.out, "report.md.tmp"), os.path.join(a.out, "report.md"))
    with open(os.path.join(a.out, "table.csv.tmp"), "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["scene", "method", "seconds_to_target_1", "seconds_to_target_2",
                    "seconds_to_target_3", "rmse_at_end", "samples_at_end",
                    "speedup_over_spectral_at_target_1", "targets"])
        w.writerows(rows)
    os.replace(os.path.join(a.out, "table.csv.tmp"), os.path.join(a.out, "table.csv"))
    print("wrote %s/report.md, table.csv and the figures" % a.out)
    return 0


# ---- png -------------------------------------------------------------------------------------

SRGB_FROM_XYZ = ((3.2404542, -1.5371385, -0.4985314), (-0.9692660, 1.8760108, 0.0415560),
                 (0.0556434, -0.2040259, 1.0572252))


def cmd_png(a):
    width, height, xyz = read_xyz(a.image)
    gain = 2.0 ** a.exposure
    rows = bytearray()
    for y in range(height):
        rows.append(0)
        for x in range(width):
            p = xyz[3 * (y * width + x):3 * (y * width + x) + 3]
            for m in SRGB_FROM_XYZ:
                v = min(max(gain * (m[0] * p[0] + m[1] * p[1] + m[2] * p[2]), 0.0), 1.0)
                v = 12.92 * v if v <= 0.0031308 else 1.055 * v ** (1 / 2.4) - 0.055
                rows.append(int(v * 255 + 0.5))

    def chunk(kind, data):
        body = kind + data
        return struct.pack(">I", len(data)) + body + struct.pack(">I", zlib.crc32(body))

    header = struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0)
    png = (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", header)
           + chunk(b"IDAT", zlib.compress(bytes(rows), 9)) + chunk(b"IEND", b""))
    with open(a.output + ".tmp", "wb") as f:
        f.write(png)
    os.replace(a.output + ".tmp", a.output)
    return 0


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    k = sub.add_parser("key")
    k.add_argument("scene")
    k.add_argument("tristim")
    k.add_argument("words", nargs="*")
    h = sub.add_parser("half")
    h.add_argument("scene")
    h.add_argument("output")
    h.add_argument("--integrator", choices=("pt", "ppm"), required=True)
    h.add_argument("--mode", required=True)
    h.add_argument("--total", type=int, required=True)
    h.add_argument("--index", type=int, choices=(0, 1), required=True)
    h.add_argument("--resolution")
    h.add_argument("--photons", type=int)
    h.add_argument("--threads", type=int, default=1)
    h.add_argument("--tristim", default=os.path.join(HERE, "..", "bin", "tristim"))
    r = sub.add_parser("referr")
    r.add_argument("scene")
    r.add_argument("half0")
    r.add_argument("half1")
    r.add_argument("output")
    r.add_argument("--tristim", default=os.path.join(HERE, "..", "bin", "tristim"))
    p = sub.add_parser("report")
    p.add_argument("--scale", required=True)
    p.add_argument("--out", required=True)
    p.add_argument("--scene", action="append", required=True)
    p.add_argument("--time", type=float, required=True)
    p.add_argument("--tristim", default=os.path.join(HERE, "..", "bin", "tristim"))
    g = sub.add_parser("png")
    g.add_argument("image")
    g.add_argument("output")
    g.add_argument("--exposure", type=float, default=0.0)
    a = ap.parse_args()
    return {"key": cmd_key, "half": cmd_half, "referr": cmd_referr, "report": cmd_report,
            "png": cmd_png}[a.cmd](a)


if __name__ == "__main__":
    sys.exit(main())
