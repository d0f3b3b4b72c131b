#!/usr/bin/env python3
"""Acceptance measurement for --wavelengths auto (issue 13): per scene, the CPU time each fixed
candidate mode and `auto` (pilot included) need to reach a target RMSE against a long
reference.

For every mode, renders at several sample counts on one thread, timed by the process's user
CPU time (not the wall clock: the machine is shared), with the RMSE from `tristim compare
--json`; the time to the target is interpolated log-log between the two renders that bracket
it; the target is the lowest RMSE a fixed mode reaches at 64 spp. Prints a Markdown table.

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


def time_to(points, target):
    """CPU time at which the RMSE curve first reaches `target`: log-log interpolation between
    the two bracketing renders (extrapolation along the last two when none reaches it)."""
    for (t0, e0), (t1, e1) in zip(points, points[1:]):
        if e1 <= target < e0 or (e0 <= target and t0 == points[0][0]):
            if e0 <= target:
                return t0
            f = (math.log(target) - math.log(e0)) / (math.log(e1) - math.log(e0))
            return math.exp(math.log(t0) + f * (math.log(t1) - math.log(t0)))
    (t0, e0), (t1, e1) = points[-2], points[-1]
    if not e1 < e0:
        return float("inf")
    slope = (math.log(t1) - math.log(t0)) / (math.log(e1) - math.log(e0))
    return math.exp(math.log(t1) + slope * (math.log(target) - math.log(e1)))


def table_row(name, curves, chosen):
    middle = SPPS.index(64)
    target = min(curves[m][middle][1] for m in CANDIDATES)
    times = {m: time_to(curves[m], target) for m in curves}
    best = min(CANDIDATES, key=lambda m: times[m])
    return "| %s | %s | %.3f | %s | %.3f | %.2f | %.4g |" % (
        name, best, times[best], chosen, times["auto"], times["auto"] / times[best], target)


def from_log(path):
    """Rows from the stderr of an earlier run (one line per scene and mode)."""
    scenes = {}
    for line in open(path):
        parts = line.split()
        if len(parts) < 3:
            continue
        name, mode = parts[0], parts[1].rstrip(":")
        points = [tuple(float(v.rstrip("s")) for v in p.split("s:")) for p in parts[2:]]
        scenes.setdefault(name, {})[mode] = points
    for name, curves in scenes.items():
        if "auto" in curves and all(m in curves for m in CANDIDATES):
            print(table_row(name, curves, "?"))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("scenes", nargs="*")
    ap.add_argument("--from-log", help="recompute the table from an earlier run's stderr")
    ap.add_argument("--res", default="48x36")
    ap.add_argument("--ref-spp", type=int, default=8192)
    ap.add_argument("--tristim", default="bin/tristim")
    args = ap.parse_args()
    if args.from_log:
        from_log(args.from_log)
        return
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
        print(table_row(name, curves, chosen))
        sys.stdout.flush()


if __name__ == "__main__":
    main()
