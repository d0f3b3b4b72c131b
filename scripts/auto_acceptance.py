#!/usr/bin/env python3
"""Acceptance measurement for --wavelengths auto (issue 13): per scene, the CPU time each fixed
candidate mode and `auto` (pilot included) need to reach a target RMSE against a long
reference.

For every mode, renders at several sample counts on one thread, timed by the process's user
CPU time (not the wall clock: the machine is shared), with the RMSE from `tristim compare
--json`; fits rmse = a * t^b per mode and solves for the time to the target, which is the
RMSE the best fixed mode reaches at the middle sample count. Prints a Markdown table.

    python3 scripts/auto_acceptance.py [--res 48x36] [--ref-spp 8192] SCENE.yaml ...
"""
import argparse
import json
import math
import os
import resource
import subprocess
import sys
import tempfile

CANDIDATES = ["tristimulus:1", "tristimulus:5", "tristimulus-mis:1", "tristimulus-mis:5",
              "hero:3", "hero:15", "spectral:16"]
SPPS = [16, 32, 64, 128, 256]


def render(tristim, scene, mode, spp, res, seed, out):
    """Render and return (user CPU seconds of the child, its summary line)."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN).ru_utime
    p = subprocess.run([tristim, "render", scene, "--wavelengths", mode, "--spp", str(spp),
                        "--resolution", res, "--seed", str(seed), "--threads", "1", "--quiet",
                        "-o", out], capture_output=True, text=True, check=True)
    after = resource.getrusage(resource.RUSAGE_CHILDREN).ru_utime
    return after - before, p.stderr.strip()


def rmse(tristim, image, reference):
    p = subprocess.run([tristim, "compare", image, reference, "--json"], capture_output=True,
                       text=True, check=True)
    report = json.loads(p.stdout)
    return report["regions"][0]["rmse"], report.get("wavelengths", {}).get("chosen")


def fit(points):
    """Least squares of log rmse = log a + b log t."""
    xs = [math.log(t) for t, _ in points]
    ys = [math.log(e) for _, e in points]
    n = len(xs)
    mx = sum(xs) / n
    my = sum(ys) / n
    sxx = sum((x - mx) ** 2 for x in xs)
    b = sum((x - mx) * (y - my) for x, y in zip(xs, ys)) / sxx
    return my - b * mx, b


def time_to(a, b, target):
    return math.exp((math.log(target) - a) / b) if b < 0 else float("inf")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("scenes", nargs="+")
    ap.add_argument("--res", default="48x36")
    ap.add_argument("--ref-spp", type=int, default=8192)
    ap.add_argument("--tristim", default="bin/tristim")
    args = ap.parse_args()
    tmp = tempfile.mkdtemp(prefix="auto_acceptance_")
    print("| scene | best fixed mode | its time (s) | auto's choice | auto's time (s) | "
          "auto / best | target RMSE |")
    print("|---|---|---|---|---|---|---|")
    for scene in args.scenes:
        name = os.path.splitext(os.path.basename(scene))[0]
        res = args.res
        ref = os.path.join(tmp, name + "_ref.exr")
        render(args.tristim, scene, "hero:15", args.ref_spp, res, 999, ref)
        curves = {}
        chosen = None
        for mode in CANDIDATES + ["auto"]:
            points = []
            for spp in SPPS:
                out = os.path.join(tmp, "%s_%s_%d.exr" % (name, mode.replace(":", "_"), spp))
                cpu, _ = render(args.tristim, scene, mode, spp, res, 1, out)
                e, c = rmse(args.tristim, out, ref)
                chosen = c or chosen
                points.append((max(cpu, 1e-3), e))
            curves[mode] = points
            print("  %s %s: %s" % (name, mode, " ".join("%.3fs:%.4g" % p for p in points)),
                  file=sys.stderr)
        middle = SPPS.index(64)
        target = min(curves[m][middle][1] for m in CANDIDATES)
        times = {m: time_to(*fit(curves[m]), target) for m in curves}
        best = min(CANDIDATES, key=lambda m: times[m])
        print("| %s | %s | %.3f | %s | %.3f | %.2f | %.4g |" % (
            name, best, times[best], chosen, times["auto"], times["auto"] / times[best], target))
        sys.stdout.flush()


if __name__ == "__main__":
    main()
