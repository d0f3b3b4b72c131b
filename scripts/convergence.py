#!/usr/bin/env python3
"""Error against time for several wavelength modes on one scene (the paper's figs. 5, 8, 11).

    python3 scripts/convergence.py SCENE.yaml REF.exr --time 60 \
        [--modes rgb,xyz,spectral:400,tristimulus:1,tristimulus:5,tristimulus-mis:1,hero:15] \
        [--resolution WxH] [--out DIR] [--every SEC] [--targets 0.05,0.02,0.01]

Each mode renders for the same wall time with `--reference REF.exr --curve`, which records the
RMSE of eq. 12 (whole image and every region of the scene) as the render runs, excluding the
time spent measuring. Writes into DIR (default out/convergence):
  curve_<mode>.csv   the raw curves (seconds,samples,rmse,rmse_<region>...)
  convergence.png    RMSE against time, log-log, one curve per mode (gnuplot)
  time_to_rmse.csv   for each mode: seconds to reach each target RMSE (empty: not reached),
                     and the RMSE and samples at the end (equal time)
Needs Python 3's standard library, the tristim binary and gnuplot (Debian: gnuplot-nox).
"""
import argparse
import csv
import math
import os
import shutil
import subprocess
import sys

DEFAULT_MODES = "rgb,xyz,spectral:400,tristimulus:1,tristimulus:5,tristimulus-mis:1,hero:15"


def read_curve(path):
    with open(path) as f:
        rows = list(csv.reader(f))
    header, body = rows[0], [[float(x) for x in r] for r in rows[1:] if r]
    return header, body


def time_to(body, target):
    """First time the RMSE reaches `target`, interpolated linearly in log-log."""
    prev = None
    for t, _, e, *rest in body:
        if e <= target:
            if prev is None or prev[1] <= target or t <= 0 or prev[0] <= 0:
                return t
            lt0, le0, lt1, le1 = math.log(prev[0]), math.log(prev[1]), math.log(t), math.log(e)
            f = (math.log(target) - le0) / (le1 - le0)
            return math.exp(lt0 + f * (lt1 - lt0))
        prev = (t, e)
    return None


def safe(mode):
    return mode.replace(":", "_")


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("scene")
    ap.add_argument("reference")
    ap.add_argument("--modes", default=DEFAULT_MODES)
    ap.add_argument("--time", type=float, default=60.0, help="seconds per mode (default 60)")
    ap.add_argument("--resolution", help="WxH (must match the reference)")
    ap.add_argument("--out", default=os.path.join("out", "convergence"))
    ap.add_argument("--every", type=float, default=0.0,
                    help="seconds between curve rows (default: time / 60)")
    ap.add_argument("--targets", default="0.05,0.02,0.01")
    ap.add_argument("--tristim", default=os.path.join(os.path.dirname(__file__), "..", "bin",
                                                      "tristim"))
    a = ap.parse_args()
    os.makedirs(a.out, exist_ok=True)
    modes = [m for m in a.modes.split(",") if m]
    targets = [float(x) for x in a.targets.split(",") if x]
    every = a.every if a.every > 0 else a.time / 60.0
    curves = {}
    for mode in modes:
        curve = os.path.join(a.out, "curve_%s.csv" % safe(mode))
        cmd = [a.tristim, "render", a.scene, "--wavelengths", mode, "--time", str(a.time),
               "--spp", "0", "--reference", a.reference, "--curve", curve,
               "--curve-every", str(every), "-o", os.path.join(a.out, "%s.exr" % safe(mode)),
               "--quiet"]
        if a.resolution:
            cmd += ["--resolution", a.resolution]
        print("%s: %d s" % (mode, a.time), flush=True)
        subprocess.run(cmd, check=True)
        curves[mode] = read_curve(curve)

    table = os.path.join(a.out, "time_to_rmse.csv")
    with open(table, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["mode"] + ["seconds_to_rmse_%g" % t for t in targets] +
                   ["rmse_at_end", "seconds_at_end", "samples_at_end"])
        for mode in modes:
            body = curves[mode][1]
            reach = [time_to(body, t) for t in targets]
            w.writerow([mode] + ["" if r is None else "%.3f" % r for r in reach] +
                       ["%.6g" % body[-1][2], "%.3f" % body[-1][0], "%d" % body[-1][1]])
    print("wrote", table)

    if not shutil.which("gnuplot"):
        print("gnuplot not found (Debian: apt-get install gnuplot-nox): no plot drawn")
        return 0
    png = os.path.join(a.out, "convergence.png")
    plots = ", ".join("'%s' using 1:3 with lines linewidth 2 title '%s'" %
                      (os.path.join(a.out, "curve_%s.csv" % safe(m)), m) for m in modes)
    script = "\n".join([
        "set terminal pngcairo size 800,560 font 'DejaVu Sans,10'",
        "set output '%s'" % png,
        "set datafile separator ','",
        "set key autotitle columnhead",
        "set logscale xy",
        "set grid",
        "set xlabel 'rendering time (s)'",
        "set ylabel 'RMSE (paper eq. 12)'",
        "set title '%s' noenhanced" % os.path.basename(a.scene),
        "set key outside right noenhanced",
        "plot " + plots,
    ])
    subprocess.run(["gnuplot"], input=script.encode(), check=True)
    print("wrote", png)
    return 0


if __name__ == "__main__":
    sys.exit(main())
