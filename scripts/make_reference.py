#!/usr/bin/env python3
"""Render a reference image for a scene in checkpointed ranges of one sequence, and merge them.

    python3 scripts/make_reference.py SCENE.yaml REF.exr [--integrator pt|ppm]
        [--spp 4096 | --passes 1000] [--tasks 8] [--mode MODE] [--resolution WxH]
        [--seed S] [--photons N] [--checkpoint-every SEC] [--slurm [--sbatch-args ARGS]]
        [--tristim bin/tristim] [--dry-run] [-- more render options]

The reference is samples (pt) or passes (ppm, with the global radius schedule, whose passes are
independent) [0, N) of the one sequence of the seed, cut into --tasks ranges [i N / K, (i + 1)
N / K). Each range is rendered by `tristim render --first-sample A --spp n` (`--first-pass A
--passes n`) with a checkpoint, into REF.exr.parts/part_i.exr; `tristim merge` of the finished
ranges is REF.exr, to 1 ulp the image of one uninterrupted N-sample render. The wavelength
mode is the scene's (its render.wavelengths, else tristim's default), as for `tristim render`
and scripts/slurm/submit.sh, unless --mode is given: pass --mode spectral:400 (or another
unbiased mode) for a reference whose scene renders in rgb or xyz. --dry-run prints the plan
and each range's command and renders nothing.

Locally the ranges are rendered one after another and REF.exr is rewritten (atomically) after
each. Stop it at any time (Ctrl-C, SIGTERM, even SIGKILL): the range in progress keeps its
checkpoint, and the next run resumes it exactly where it was. With --slurm the ranges become a
Slurm array job (scripts/slurm/submit.sh: one range per task, requeue-safe) and the merge a
job that depends on it; the parts directory is the same, so a local run can finish what a
cluster started, and the other way round. Needs only Python 3's standard library and tristim.
"""
import argparse
import json
import os
import signal
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))


def ranges(total, tasks):
    """[first, end) of each task: the same arithmetic as scripts/slurm/range.sbatch."""
    return [(i * total // tasks, (i + 1) * total // tasks) for i in range(tasks)]


def range_command(a, options, parts, i, first, end):
    """The render of range i, [first, end), into parts/part_i.exr with its checkpoint."""
    if a.integrator == "ppm":
        rng = ["--first-pass", str(first), "--passes", str(end - first)]
    else:
        rng = ["--first-sample", str(first), "--spp", str(end - first)]
    return [a.tristim, "render", a.scene, "--integrator", a.integrator] + rng + options + \
        ["--quiet", "-o", os.path.join(parts, "part_%d.exr" % i),
         "--checkpoint", os.path.join(parts, "part_%d.state" % i),
         "--checkpoint-every", str(a.checkpoint_every)]


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("scene")
    ap.add_argument("output")
    ap.add_argument("--integrator", choices=("pt", "ppm"), default="pt")
    ap.add_argument("--spp", type=int, default=4096, help="pt: samples per pixel (default 4096)")
    ap.add_argument("--passes", type=int, default=1000, help="ppm: passes (default 1000)")
    ap.add_argument("--tasks", type=int, default=8, help="ranges (default 8)")
    ap.add_argument("--mode", help="wavelength mode (default: the scene's, as tristim render)")
    ap.add_argument("--resolution", help="WxH (default: the scene's)")
    ap.add_argument("--seed", help="the sequence's seed (default: the scene's)")
    ap.add_argument("--photons", help="ppm: photons per pass (default: the scene's)")
    ap.add_argument("--checkpoint-every", type=float, default=60.0,
                    help="seconds of rendering between checkpoints (default 60)")
    ap.add_argument("--slurm", action="store_true", help="submit an array job and a merge job")
    ap.add_argument("--sbatch-args", default="", help="for --slurm: sbatch options, e.g. "
                    "'-p batch -c 8 -t 4:00:00'")
    ap.add_argument("--tristim", default=os.path.join(HERE, "..", "bin", "tristim"))
    ap.add_argument("--dry-run", action="store_true",
                    help="print the plan and the range commands; render and write nothing")
    ap.add_argument("extra", nargs="*", help="more render options (after --)")
    a = ap.parse_args()
    total = a.passes if a.integrator == "ppm" else a.spp
    if total < 1 or a.tasks < 1 or a.tasks > total:
        ap.error("need 1 <= --tasks <= the total of samples (passes)")

    options = ["--wavelengths", a.mode] if a.mode else []
    if a.integrator == "ppm":
        options += ["--radius-schedule", "global"]
    for flag, value in (("--resolution", a.resolution), ("--seed", a.seed),
                        ("--photons", a.photons if a.integrator == "ppm" else None)):
        if value:
            options += [flag, value]
    options += a.extra

    parts = a.output + ".parts"
    plan = {"scene": os.path.abspath(a.scene), "integrator": a.integrator, "total": total,
            "tasks": a.tasks, "options": options}
    # submit.sh adds the global radius schedule for ppm itself.
    submit = [os.path.join(HERE, "slurm", "submit.sh"), a.scene, a.output, str(total),
              str(a.tasks), a.integrator] + [o for o in options
                                             if o not in ("--radius-schedule", "global")]
    submit_env = {"TRISTIM": os.path.abspath(a.tristim),
                  "CHECKPOINT_EVERY": str(a.checkpoint_every), "SBATCH_ARGS": a.sbatch_args}
    if a.dry_run:
        print("plan: %s" % json.dumps(plan))
        if a.slurm:
            print(" ".join(["%s=%s" % kv for kv in sorted(submit_env.items())] + submit))
            return 0
        for i, (first, end) in enumerate(ranges(total, a.tasks)):
            print(" ".join(range_command(a, options, parts, i, first, end)))
        print(" ".join([a.tristim, "merge", a.output] +
                       [os.path.join(parts, "part_%d.exr" % i) for i in range(a.tasks)]))
        return 0
    os.makedirs(parts, exist_ok=True)
    plan_path = os.path.join(parts, "plan.json")
    if os.path.exists(plan_path):
        with open(plan_path) as f:
            old = json.load(f)
        if old != plan:
            sys.stderr.write("make_reference.py: %s was made for another plan:\n  %s\n"
                             "use another output (or remove the directory)\n"
                             % (parts, json.dumps(old)))
            return 2
    else:
        with open(plan_path + ".tmp", "w") as f:
            json.dump(plan, f)
        os.replace(plan_path + ".tmp", plan_path)

    if a.slurm:
        ids = subprocess.run(submit, env=dict(os.environ, **submit_env), check=True,
                             stdout=subprocess.PIPE, text=True).stdout.split()
        print("submitted: array job %s (%d ranges), merge job %s -> %s"
              % (ids[0], a.tasks, ids[1], a.output))
        print("watch with: squeue -j %s,%s; logs in %s" % (ids[0], ids[1], parts))
        return 0

    # Ctrl-C or SIGTERM only marks the run as stopping: tristim gets the terminal's Ctrl-C too
    # (or the forwarded SIGTERM), writes its image and checkpoint at once and exits 130/143.
    stop = []
    child = []

    def on_signal(signum, frame):
        stop.append(signum)
        for p in child:
            if p.poll() is None:
                p.send_signal(signal.SIGTERM)

    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, on_signal)

    def finished():
        return [i for i in range(a.tasks) if os.path.exists(os.path.join(parts,
                                                                         "part_%d.done" % i))]

    def merge(done):
        if done:
            cmd = [a.tristim, "merge", a.output] + [os.path.join(parts, "part_%d.exr" % i)
                                                    for i in done]
            subprocess.run(cmd, check=True)

    for i, (first, end) in enumerate(ranges(total, a.tasks)):
        state = os.path.join(parts, "part_%d.state" % i)
        if os.path.exists(os.path.join(parts, "part_%d.done" % i)):
            continue
        cmd = range_command(a, options, parts, i, first, end)
        resuming = os.path.exists(state)
        if resuming:
            cmd += ["--resume", state]
        print("range %d of %d: [%d, %d)%s" % (i + 1, a.tasks, first, end,
                                               " (resuming its checkpoint)" if resuming else ""),
              flush=True)
        proc = subprocess.Popen(cmd)
        child[:] = [proc]
        rc = proc.wait()
        if rc in (128 + signal.SIGINT, 128 + signal.SIGTERM) or stop:
            print("stopped: %s holds range %d's last whole pass; run again to resume" % (state,
                                                                                       i + 1))
            return 130
        # 3: the range's image is written, only a checkpoint save failed on the way.
        if rc not in (0, 3):
            return rc
        open(os.path.join(parts, "part_%d.done" % i), "w").close()
        os.remove(state)
        merge(finished())
    done = finished()
    merge(done)
    print("reference %s: [0, %d) %s in %d ranges" % (a.output, total,
                                                      "passes" if a.integrator == "ppm"
                                                      else "spp", len(done)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
