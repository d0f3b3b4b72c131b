#!/usr/bin/env python3
"""Acceptance measurement for --wavelengths auto: per scene, the CPU time each fixed
candidate mode and `auto` (pilot included) need to reach a target RMSE against a long
reference.

For every mode, renders at several sample counts (pt: samples per pixel; ppm: passes of a fixed
number of photons) on one thread with --seeds seeds, timed by the process's user CPU time (not
the wall clock: the machine is shared; the mean over seeds of the least of --repeat runs), with
the RMSE from `tristim compare --json` (the root of the mean over seeds of its square: scenes
with fireflies make one seed's error a lottery); the time to the target is
interpolated log-log between the two renders that bracket it; the target is the lowest RMSE a
fixed mode reaches at the middle count (64). The reference is a long render of the same
integrator (ppm: its progressive radius converges; pt: unbiased), cached under
build/auto_acceptance/ by scene, integrator, resolution, mode, length, photons and the
binary's rendering version (`tristim --version`), so a change of images renders it anew. For auto it
also reports the pilot's CPU share: the pilot's CPU seconds (--explain-wavelengths) over the
whole run's user CPU, at each count. The same curves over counted cost (each render's
modelled time from --explain-wavelengths, plus auto's pilot's) give the ratio a second time,
free of the host's timing noise, which on renders of a fraction of a second is as large as the
differences between modes. Prints a Markdown table.

    python3 scripts/auto_acceptance.py [--res 48x36] [--integrator pt|ppm] [--ref-n 8192]
                                       [--photons 20000] [--ref-mode hero:15] SCENE.yaml ...
"""
import argparse
import json
import math
import os
import re
import resource
import subprocess
import sys
import tempfile

CANDIDATES = ["tristimulus:1", "tristimulus:5", "tristimulus-mis:1", "tristimulus-mis:5",
              "hero:3", "hero:15", "spectral:16"]
COUNTS = [16, 32, 64, 128, 256]
CACHE = "build/auto_acceptance"


def render(args, scene, mode, n, seed, out, repeat=1):
    """Render `repeat` times (the same image); return (the least user CPU seconds of the child,
    the pilot's CPU seconds in that run or None, the run's counted cost in seconds: the render's
    modelled time plus auto's pilot's, from --explain-wavelengths, the same in every repeat)."""
    count = ["--passes", str(n), "--photons", str(args.photons)] if args.integrator == "ppm" \
        else ["--spp", str(n)]
    command = [args.tristim, "render", scene, "--integrator", args.integrator,
               "--wavelengths", mode, "--resolution", args.res, "--seed", str(seed),
               "--threads", "1", "--quiet", "-o", out] + count + args.extra
    command.append("--explain-wavelengths")
    runs = []
    for _ in range(repeat):
        before = resource.getrusage(resource.RUSAGE_CHILDREN).ru_utime
        p = subprocess.run(command, capture_output=True, text=True, check=True)
        after = resource.getrusage(resource.RUSAGE_CHILDREN).ru_utime
        pilot = re.search(r"counted cost \(([0-9.e+-]+) s\), ([0-9.]+) s CPU", p.stdout)
        modelled = re.search(r"modelled ([0-9.e+-]+) s", p.stdout)
        counted = float(modelled.group(1)) + (float(pilot.group(1)) if pilot else 0.0)
        runs.append((after - before, float(pilot.group(2)) if pilot else None, counted))
    return min(runs, key=lambda r: r[0])


def rmse(tristim, image, reference):
    p = subprocess.run([tristim, "compare", image, reference, "--json"], capture_output=True,
                       text=True, check=True)
    report = json.loads(p.stdout)
    # null: a non-finite error (an overflowing pixel); it counts as never reaching the target.
    e = report["regions"][0]["rmse"]
    return (float("inf") if e is None else e), report.get("wavelengths", {}).get("chosen")


def time_to(points, target):
    """CPU time at which the RMSE curve first reaches `target`: log-log interpolation between
    the two bracketing renders (extrapolation along the last two when none reaches it)."""
    points = [p for p in points if math.isfinite(p[1])]
    if len(points) < 2:
        return float("inf")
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


HEADER = ("| scene | integrator, resolution | best fixed mode | its time (s) | auto's choice "
          "(per count, seed 1) | auto's time (s) | auto / best | auto / best, counted cost "
          "| target RMSE | pilot CPU share |\n"
          "|---|---|---|---|---|---|---|---|---|---|")


def ratio_to_best(curves, target):
    """(the fixed mode reaching `target` first on these curves, its time, auto / it)."""
    times = {m: time_to(curves[m], target) for m in curves}
    best = min((m for m in CANDIDATES if m in curves), key=lambda m: times[m])
    return best, times[best], times["auto"], times["auto"] / times[best]


def table_row(name, setting, curves, chosen, shares, counted=None):
    """The row over the fixed modes rendered (every candidate unless --modes left some out). The
    time is CPU time; `counted` (the same curves over counted cost, which no clock moves) gives
    the ratio again where the host's timing noise is as large as the differences."""
    fixed = [m for m in CANDIDATES if m in curves]
    middle = COUNTS.index(64)
    target = min(curves[m][middle][1] for m in fixed)
    best, best_time, auto_time, ratio = ratio_to_best(curves, target)
    by_count = "?"
    if counted:
        counted_best, _, _, counted_ratio = ratio_to_best(counted, target)
        by_count = "%.2f (%s)" % (counted_ratio, counted_best)
    share = "%.1f-%.1f %%" % (100 * min(shares), 100 * max(shares)) if shares else "?"
    return "| %s | %s | %s | %.3f | %s | %.3f | %.2f | %s | %.4g | %s |" % (
        name, setting, best, best_time, chosen, auto_time, ratio, by_count, target, share)


def from_log(path):
    """Rows from the stderr of an earlier run (one line per scene and mode)."""
    scenes = {}
    by_cost = {}
    for line in open(path):
        parts = line.split()
        is_counted = len(parts) > 3 and parts[2] == "counted:"
        if is_counted:
            parts = parts[:1] + [parts[1].rstrip(",")] + parts[3:]
        if len(parts) < 3 or "s:" not in parts[2]:
            continue
        name, mode = parts[0], parts[1].rstrip(":")
        points = [tuple(float(v.rstrip("s")) for v in p.split("s:")) for p in parts[2:]]
        (by_cost if is_counted else scenes).setdefault(name, {})[mode] = points
    print(HEADER)
    for name, curves in scenes.items():
        if "auto" in curves and any(m in curves for m in CANDIDATES):
            counted = by_cost.get(name)
            print(table_row(name, "?", curves, "?", [],
                            counted if counted and counted.keys() == curves.keys() else None))


def rendering_version(tristim):
    """The rendering version `tristim --version` prints ("0" for a binary without one)."""
    out = subprocess.run([tristim, "--version"], capture_output=True, text=True).stdout
    m = re.search(r"rendering version (\d+)", out)
    return m.group(1) if m else "0"


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("scenes", nargs="*")
    ap.add_argument("--from-log", help="recompute the table from an earlier run's stderr")
    ap.add_argument("--res", default="48x36")
    ap.add_argument("--integrator", default="pt", choices=["pt", "ppm"])
    ap.add_argument("--ref-n", type=int, default=8192,
                    help="the reference's samples per pixel (pt) or passes (ppm)")
    ap.add_argument("--ref-mode", default="hero:15")
    ap.add_argument("--photons", type=int, default=20000, help="ppm: photons per pass")
    ap.add_argument("--seeds", type=int, default=4, help="seeds per point (1, 2, ...)")
    ap.add_argument("--repeat", type=int, default=1,
                    help="renders per point; the least CPU time counts (timing noise)")
    ap.add_argument("--modes", default=",".join(CANDIDATES + ["auto"]),
                    help="comma-separated modes to render; a row needs auto, and its best "
                    "fixed mode and target are over the candidates rendered")
    ap.add_argument("--tristim", default="bin/tristim")
    ap.add_argument("extra", nargs=argparse.REMAINDER,
                    help="after --: further render options for every render")
    args = ap.parse_args()
    args.extra = [a for a in args.extra if a != "--"]
    if args.from_log:
        from_log(args.from_log)
        return
    tmp = tempfile.mkdtemp(prefix="auto_acceptance_")
    os.makedirs(CACHE, exist_ok=True)
    print(HEADER)
    for scene in args.scenes:
        name = os.path.splitext(os.path.basename(scene))[0]
        setting = "%s, %s" % (args.integrator, args.res)
        key = "%s-%s-%s-%s-%d" % (name, args.integrator, args.res, args.ref_mode.replace(":", "_"),
                                  args.ref_n)
        if args.integrator == "ppm":
            key += "-%d" % args.photons
        if args.extra:
            key += "-" + re.sub(r"[^A-Za-z0-9_.]+", "_", "".join(args.extra))
        key += "-v" + rendering_version(args.tristim)
        ref = os.path.join(CACHE, key + ".exr")
        if not os.path.exists(ref):
            render(args, scene, args.ref_mode, args.ref_n, 999, ref + ".tmp.exr")
            os.rename(ref + ".tmp.exr", ref)
        curves = {}
        counted = {}
        choices = []
        shares = []
        for mode in args.modes.split(","):
            points = []
            counted_points = []
            for n in COUNTS:
                out = os.path.join(tmp, "%s_%s_%d.exr" % (name, mode.replace(":", "_"), n))
                cpus = []
                costs = []
                squares = []
                for seed in range(1, args.seeds + 1):
                    cpu, pilot, cost = render(args, scene, mode, n, seed, out,
                                              repeat=args.repeat)
                    costs.append(cost)
                    e, c = rmse(args.tristim, out, ref)
                    if c and seed == 1:
                        choices.append(c)
                    if pilot is not None:
                        shares.append(pilot / cpu)
                    cpus.append(cpu)
                    squares.append(e * e)
                points.append((max(sum(cpus) / len(cpus), 1e-3),
                               math.sqrt(sum(squares) / len(squares))))
                counted_points.append((sum(costs) / len(costs), points[-1][1]))
            curves[mode] = points
            counted[mode] = counted_points
            print("  %s %s: %s" % (name, mode, " ".join("%.3fs:%.4g" % p for p in points)),
                  file=sys.stderr)
            print("  %s %s, counted: %s" % (name, mode, " ".join("%.4gs:%.4g" % p
                                                                for p in counted_points)),
                  file=sys.stderr)
        print("  %s auto chose (seed 1) %s; pilot CPU shares %s" % (
            name, " ".join(choices), " ".join("%.3f" % s for s in shares)), file=sys.stderr)
        if "auto" in curves and any(m in curves for m in CANDIDATES):
            print(table_row(name, setting, curves, "/".join(choices), shares, counted))
        sys.stdout.flush()


if __name__ == "__main__":
    main()
