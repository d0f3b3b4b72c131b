#!/usr/bin/env python3
"""The steps of `make experiments` (scripts/experiments/Makefile): the paper's figures 5, 8, 9
and 11, a time-to-error table, the stall levels of the biased modes, the cost ratio and the idle
guard, from make.

    experiments.py key SCENE TRISTIM WORD...    print the key of a stored render (12 hex digits)
    experiments.py part SCENE OUT.exr --integrator pt|ppm --mode M
                        (--total N --index 0|1 | --count C) [--seed S] [--resolution WxH]
                        [--photons P] [--radius R] [--parts DIR --tasks K] [--tristim BIN]
                        [--threads T]
    experiments.py referr SCENE HALF0.exr HALF1.exr OUT.json [--tristim BIN]
    experiments.py stall SCENE REF_DIR A.exr B.exr OUT.json [--tristim BIN]
    experiments.py refbias SCENE REF_DIR SECOND0.exr SECOND1.exr OUT.json --passes N --second M
        --radius-factor K
                        [--alpha A] [--tristim BIN]
    experiments.py calibrate OUT.json [--max-load L] [--wait SEC] -- TRISTIM render ...
    experiments.py run OUT.json [--calibration CAL.json --guard G --retries R --wait SEC]
                        -- TRISTIM render ...
    experiments.py report ...                   (scripts/experiments_report.py)
    experiments.py png IMAGE.exr OUT.png [--exposure EV]

key: a hash of what determines the image — the scene file's bytes, every file its loader reads
(scene_inputs: the meshes and spectrum files it names, the data files of the built-in spectra
it uses, the colour-matching functions), the words (the render's settings) and the binary's
rendering version (`tristim --version`; src/common.h: it changes only when some image changes,
kept honest by scripts/check_identical.sh) — not the binary's bytes, so a rebuild that leaves
the images unchanged keeps the stored renders. A binary that prints no rendering version is
keyed by its bytes.

part: with --total N --index i, samples (pt) or passes (ppm, global radius schedule) [i N/2,
(i + 1) N/2) of one sequence: a reference's half. The two halves are independent, their
`tristim merge` is the N-sample reference (to 1 ulp), their difference its error estimate
(referr). With --count C: samples or passes [0, C) with the scene's own radius schedule (a
method's long render, for its stall level). Either way checkpointed: an interrupted part
resumes where it stopped. --parts DIR: where a Slurm array (scripts/slurm/submit.sh) or
scripts/make_reference.py rendered the whole reference as ranges (DIR/part_K.exr, finished ones
marked part_K.done); when the ranges that make up this half are finished, the half is their
merge and nothing is rendered.

referr: the RMSE of eq. 12 between the halves, whole image and each region, over 2: the
expected RMSE of the merged reference against its own expectation, from its noise. (In ppm the
halves also differ in radius bias, which makes it larger, not smaller.)

stall: the squared bias of a method (two independent long renders A, B of it) against the
reference (its halves), per region, with its standard error (experiment_stats.py): the level its
error curve stalls at.

refbias: ppm: the reference's own radius bias, from a second, shorter reference of another seed
and K times the first radius (experiment_stats.py).

calibrate: wait until the 1-minute load average is at most L (up to SEC seconds), then run the
command (a method's render for a fixed time, with --explain-wavelengths) and record its samples
per CPU-second, the load averages before and after, and its counted work: the idle rate a
method's run is checked against, and the counts of the cost ratio.

run: run a method's render and record its wall and CPU seconds and the load averages before and
after (the idle guard's data). With --calibration CAL.json: when the run's rate is below
--guard of the calibration's (the report's idle guard), the calibration and then the run are
made again, up to --retries times (default 1; 0: never), waiting up to --wait seconds for the
calibration's load; the record keeps the earlier attempts ("earlier": each with its ratio and
calibration), and the report names a method that needed one.

png: an sRGB preview of an EXR (XYZ to linear sRGB by paper eq. 5, times 2^EV, clamped, the
sRGB curve), for pictures of finished references.
Python 3's standard library only; never used by the build or the tests.
"""
import argparse
import glob
import hashlib
import json
import os
import re
import resource
import struct
import subprocess
import sys
import time
import zlib

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import experiment_stats as stats  # noqa: E402
from exr import read_attributes, read_xyz  # noqa: E402

KEY_FORMAT = "tristim experiments key 2"
CMF_FILE = "cie1931_2deg_1nm.csv"          # src/color.h COLOR_CMF_FILE, always read
BUILTIN_TABLE = os.path.join(HERE, "..", "src", "spectra_builtin.c")


def write_json(path, value):
    with open(path + ".tmp", "w") as f:
        json.dump(value, f, indent=1)
    os.replace(path + ".tmp", path)


# ---- key -------------------------------------------------------------------------------------

def data_dir(tristim):
    """The data directory the binary reads, found as src/datadir.h finds it."""
    env = os.environ.get("TRISTIM_DATA_DIR")
    if env:
        return env
    exe = os.path.dirname(os.path.realpath(tristim))
    for rel in ("../share/tristim/cmf", "../cmf", "../../cmf", "../../../cmf"):
        d = os.path.normpath(os.path.join(exe, rel))
        if os.path.exists(os.path.join(d, CMF_FILE)):
            return d
    return "cmf"


def builtin_spectra():
    """{name: data file} of the built-in spectra, from src/spectra_builtin.c's table; None when
    the source is not there."""
    if not os.path.exists(BUILTIN_TABLE):
        return None
    with open(BUILTIN_TABLE) as f:
        return dict(re.findall(r'\{"(\w+)",\s*BUILTIN_\w+,\s*"([^"]+)"', f.read()))


def uncommented(text):
    """The scene's YAML without comments (a # at a line's start or after a blank)."""
    return "\n".join(re.sub(r"(^|\s)#.*$", "", line) for line in text.split("\n"))


def scene_inputs(scene, data):
    """Every file the scene loader reads for `scene`, in a fixed order: the scene, each `file:`
    it names (meshes: beside the scene; spectrum files: beside the scene, else in the data
    directory, as src/scene_yaml.c resolves them), the data file of each built-in spectrum it
    names (all of the data directory's CSV files when the built-in table cannot be read), and
    the colour-matching functions. A named file that is in neither place is an error."""
    with open(scene) as f:
        text = uncommented(f.read())
    files = [scene]
    base = os.path.dirname(scene)
    for quoted, plain in re.findall(r"\bfile:\s*(?:[\"']([^\"']*)[\"']|([^,}\]\s]+))", text):
        name = quoted or plain
        here = name if os.path.isabs(name) else os.path.join(base, name)
        there = os.path.join(data, name)
        if os.path.exists(here):
            files.append(here)
        elif not os.path.isabs(name) and os.path.exists(there):
            files.append(there)
        else:
            raise SystemExit("experiments.py key: %s names '%s', found neither at %s nor at %s"
                             % (scene, name, here, there))
    builtins = builtin_spectra()
    if builtins is None:
        files += sorted(glob.glob(os.path.join(data, "*.csv")))
    else:
        words = set(re.findall(r"[A-Za-z_][\w]*", text))
        files += [os.path.join(data, f) for f in
                  sorted({builtins[n] for n in builtins if n in words})]
    files.append(os.path.join(data, CMF_FILE))
    return list(dict.fromkeys(files))


def rendering_version(tristim):
    out = subprocess.run([tristim, "--version"], check=True, stdout=subprocess.PIPE,
                         text=True).stdout
    m = re.search(r"rendering version (\d+)", out)
    return m.group(1) if m else None


def cmd_key(a):
    h = hashlib.sha256(KEY_FORMAT.encode() + b"\0")
    version = rendering_version(a.tristim)
    if version is None:
        sys.stderr.write("experiments.py key: %s prints no rendering version: keyed by its "
                         "bytes\n" % a.tristim)
        with open(a.tristim, "rb") as f:
            h.update(b"binary " + hashlib.sha256(f.read()).digest())
    else:
        h.update(("rendering version %s\0" % version).encode())
    for path in scene_inputs(a.scene, data_dir(a.tristim)):
        with open(path, "rb") as f:
            h.update(hashlib.sha256(f.read()).digest())
    h.update(" ".join(a.words).encode())
    print(h.hexdigest()[:12])
    return 0


# ---- part ------------------------------------------------------------------------------------

def merge_from_parts(a, first, count):
    """Make a.output from the finished ranges of a.parts (a.tasks ranges of [0, a.total)) that
    make up [first, first + count); False when there is no such directory."""
    if not a.parts or not os.path.isdir(a.parts):
        return False
    if not a.tasks or a.total is None:
        raise SystemExit("experiments.py part: --parts needs --tasks and --total")
    edges = [i * a.total // a.tasks for i in range(a.tasks + 1)]
    picked = [i for i in range(a.tasks) if first <= edges[i] < first + count]
    if not picked or edges[picked[0]] != first or edges[picked[-1] + 1] != first + count:
        raise SystemExit("experiments.py part: %s's %d ranges of [0, %d) do not make up [%d, "
                         "%d)" % (a.parts, a.tasks, a.total, first, first + count))
    missing = [i for i in picked
               if not os.path.exists(os.path.join(a.parts, "part_%d.done" % i))]
    if missing:
        raise SystemExit("experiments.py part: %s: ranges %s are not finished (is the Slurm "
                         "array still running? squeue; or remove the directory to render "
                         "here)" % (a.parts, " ".join(map(str, missing))))
    subprocess.run([a.tristim, "merge", a.output] +
                   [os.path.join(a.parts, "part_%d.exr" % i) for i in picked], check=True)
    return True


def cmd_part(a):
    if a.count is not None:
        first, count = 0, a.count
    elif a.total is not None and a.index is not None:
        first = a.index * a.total // 2
        count = (a.index + 1) * a.total // 2 - first
    else:
        raise SystemExit("experiments.py part: give --count, or --total and --index")
    if merge_from_parts(a, first, count):
        return 0
    state = a.output + ".state"
    # Rendered beside the output and renamed when complete: a stopped render writes its image
    # so far, which must not pass for the finished part.
    partial = a.output + ".partial.exr"
    cmd = [a.tristim, "render", a.scene, "--integrator", a.integrator, "--wavelengths", a.mode,
           "--threads", str(a.threads), "--checkpoint", state, "-o", partial, "--quiet"]
    if a.seed is not None:
        cmd += ["--seed", str(a.seed)]
    if a.radius is not None:
        cmd += ["--radius", repr(a.radius)]
    if a.integrator == "ppm":
        if a.count is None:
            cmd += ["--radius-schedule", "global"]
        cmd += ["--first-pass", str(first), "--passes", str(count)]
        if a.photons:
            cmd += ["--photons", str(a.photons)]
    else:
        cmd += ["--first-sample", str(first), "--spp", str(count)]
    if a.resolution:
        cmd += ["--resolution", a.resolution]
    resumed = os.path.exists(state)
    if resumed:
        cmd += ["--resume", state]
    rc, wall, cpu, load0, load1, _ = timed(cmd)
    if rc == 0:
        # What this part cost (the last stretch only, when it resumed a checkpoint).
        write_json(os.path.splitext(a.output)[0] + ".run.json",
                   {"command": cmd, "wall_s": wall, "cpu_s": cpu, "resumed": resumed,
                    "load_before": load0, "load_after": load1})
        os.replace(partial, a.output)
        if os.path.exists(state):
            os.remove(state)
    return rc


# ---- referr, stall, refbias ------------------------------------------------------------------

def compare_json(tristim, image, reference, scene):
    # Its warnings (other options, other seeds) are what these comparisons expect.
    out = subprocess.run([tristim, "compare", image, reference, "--regions-from", scene,
                          "--json"], check=True, stdout=subprocess.PIPE,
                         stderr=subprocess.DEVNULL).stdout
    return json.loads(out)


def samples_of(image):
    """Samples per pixel (pt) or passes (ppm) of a tristim EXR (its tristim.* attributes)."""
    attrs = read_attributes(image)
    return int(attrs.get("tristim.spp") or attrs["tristim.passes"])


def column(name):
    """The curve's column of a region (tristim render --curve)."""
    return "rmse" if name == "all" else "rmse_" + name


def cmd_referr(a):
    r = compare_json(a.tristim, a.half0, a.half1, a.scene)
    est = {column(reg["name"]): reg["rmse"] / 2.0 for reg in r["regions"]}
    write_json(a.output, {"halves": [a.half0, a.half1], "estimate": est})
    return 0


def regions_of(tristim, image, scene):
    """{curve column: rect} of the scene's regions at the image's size (compare's scaling)."""
    return {column(r["name"]): r["rect"] for r in compare_json(tristim, image, image,
                                                               scene)["regions"]}


def cmd_stall(a):
    h0, h1 = (os.path.join(a.ref_dir, "half%d.exr" % i) for i in (0, 1))
    regions = regions_of(a.tristim, a.a, a.scene)
    est = stats.stall(regions, a.a, a.b, h0, h1)
    out = {}
    for name, (b2, se) in est.items():
        v, vse, bound = stats.root(b2, se)
        out[name] = {"bias2": b2, "bias2_se": se, "bias": v, "bias_se": vse, "bound": bound}
    write_json(a.output, {"renders": [a.a, a.b], "reference": a.ref_dir,
                          "samples": [samples_of(p) for p in (a.a, a.b)], "stall": out})
    return 0


def cmd_refbias(a):
    h0, h1 = (os.path.join(a.ref_dir, "half%d.exr" % i) for i in (0, 1))
    regions = regions_of(a.tristim, h0, a.scene)
    out = {}
    for p in (2, 1):
        est = stats.radius_bias(regions, h0, h1, a.second0, a.second1, a.passes, a.second,
                                a.radius_factor, a.alpha, p)
        out["p%d" % p] = {name: {"bias": v, "bias_se": se, "bound": bound}
                          for name, (v, se, bound) in est.items()}
    write_json(a.output, {"passes": a.passes, "second_passes": a.second,
                          "radius_factor": a.radius_factor, "alpha": a.alpha,
                          "second": [a.second0, a.second1], "radius_bias": out})
    return 0


# ---- calibrate, run --------------------------------------------------------------------------

def timed(command, stdout=None):
    """Run command; (status, wall s, CPU s of it, load averages before and after, its stdout)."""
    load0 = os.getloadavg()
    usage0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.monotonic()
    proc = subprocess.run(command, stdout=subprocess.PIPE, text=True)
    wall = time.monotonic() - t0
    usage1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (usage1.ru_utime - usage0.ru_utime) + (usage1.ru_stime - usage0.ru_stime)
    sys.stdout.write(proc.stdout)
    return proc.returncode, wall, cpu, list(load0), list(os.getloadavg()), proc.stdout


def output_of(command):
    return command[command.index("-o") + 1]


def calibrate(output, command, max_load, wait):
    """Wait for the load to fall to max_load (up to wait seconds), run command, write its
    calibration to output; the command's status."""
    t0 = time.monotonic()
    while os.getloadavg()[0] > max_load and time.monotonic() - t0 < wait:
        time.sleep(5)
    waited = time.monotonic() - t0
    rc, wall, cpu, load0, load1, out = timed(command)
    if rc != 0:
        return rc
    samples = samples_of(output_of(command))
    write_json(output, {"command": command, "samples": samples, "wall_s": wall,
                        "cpu_s": cpu, "rate_cpu": samples / cpu if cpu > 0 else None,
                        "load_before": load0, "load_after": load1, "waited_s": waited,
                        "max_load": max_load, "idle": load0[0] <= max_load,
                        "work": stats.parse_work(out)})
    return 0


def cmd_calibrate(a):
    return calibrate(a.output, a.command, a.max_load, a.wait)


def guard_ratio(run, command, calibration):
    """(the idle guard's ratio of a run, its run.json record and command, to its calibration,
    as the report computes it, or None if unknown; the calibration's record). `calibration`:
    that JSON's path, its curve beside it."""
    if not calibration or not os.path.exists(calibration):
        return None, None
    cal_curve = calibration[:-len(".json")] + ".csv"
    with open(calibration) as f:
        cal = json.load(f)
    curve = stats.read_curve(command[command.index("--curve") + 1])
    return stats.guard_rates(curve, run, cal,
                             stats.read_curve(cal_curve) if os.path.exists(cal_curve)
                             else None)[4], cal


def cmd_run(a):
    """Run the method; with --calibration, a run below --guard of it is taken as disturbed
    (the host's speed drifts on a shared machine): up to --retries times the calibration and
    then the run are made again, and the earlier attempts are kept in the record."""
    earlier = []
    while True:
        rc, wall, cpu, load0, load1, _ = timed(a.command)
        if rc != 0:
            return rc
        record = {"command": a.command, "wall_s": wall, "cpu_s": cpu,
                  "load_before": load0, "load_after": load1}
        ratio, cal = guard_ratio(record, a.command, a.calibration)
        if ratio is None or ratio >= a.guard or len(earlier) >= a.retries:
            break
        record["guard_ratio"] = ratio
        record["calibration"] = cal
        earlier.append(record)
        sys.stderr.write("experiments: %s ran at %.0f %% of its calibration (guard %.0f %%): "
                         "calibrating and running it again (%d of %d)\n"
                         % (output_of(a.command), 100 * ratio, 100 * a.guard, len(earlier),
                            a.retries))
        rc = calibrate(a.calibration, cal["command"], cal["max_load"], a.wait)
        if rc != 0:
            return rc
    if earlier:
        record["earlier"] = earlier
    write_json(a.output, record)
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
    default_tristim = os.path.join(HERE, "..", "bin", "tristim")
    k = sub.add_parser("key")
    k.add_argument("scene")
    k.add_argument("tristim")
    k.add_argument("words", nargs="*")
    h = sub.add_parser("part")
    h.add_argument("scene")
    h.add_argument("output")
    h.add_argument("--integrator", choices=("pt", "ppm"), required=True)
    h.add_argument("--mode", required=True)
    h.add_argument("--total", type=int)
    h.add_argument("--index", type=int, choices=(0, 1))
    h.add_argument("--count", type=int)
    h.add_argument("--seed", type=int)
    h.add_argument("--resolution")
    h.add_argument("--photons", type=int)
    h.add_argument("--radius", type=float)
    h.add_argument("--parts")
    h.add_argument("--tasks", type=int)
    h.add_argument("--threads", type=int, default=1)
    h.add_argument("--tristim", default=default_tristim)
    r = sub.add_parser("referr")
    for name in ("scene", "half0", "half1", "output"):
        r.add_argument(name)
    r.add_argument("--tristim", default=default_tristim)
    s = sub.add_parser("stall")
    for name in ("scene", "ref_dir", "a", "b", "output"):
        s.add_argument(name)
    s.add_argument("--tristim", default=default_tristim)
    b = sub.add_parser("refbias")
    for name in ("scene", "ref_dir", "second0", "second1", "output"):
        b.add_argument(name)
    b.add_argument("--passes", type=int, required=True)
    b.add_argument("--second", type=int, required=True)
    b.add_argument("--radius-factor", type=float, required=True)
    b.add_argument("--alpha", type=float, default=0.7)
    b.add_argument("--tristim", default=default_tristim)
    c = sub.add_parser("calibrate")
    c.add_argument("output")
    c.add_argument("--max-load", type=float, default=1.5)
    c.add_argument("--wait", type=float, default=120.0)
    u = sub.add_parser("run")
    u.add_argument("output")
    u.add_argument("--calibration")
    u.add_argument("--guard", type=float, default=0.9)
    u.add_argument("--retries", type=int, default=1)
    u.add_argument("--wait", type=float, default=120.0)
    sub.add_parser("report", add_help=False)
    g = sub.add_parser("png")
    g.add_argument("image")
    g.add_argument("output")
    g.add_argument("--exposure", type=float, default=0.0)
    if len(sys.argv) > 1 and sys.argv[1] == "report":
        import experiments_report
        return experiments_report.main(sys.argv[2:])
    argv = sys.argv[1:]
    command = []
    if argv[:1] in (["calibrate"], ["run"]):
        if "--" not in argv:
            ap.error("%s: the command to run goes after --" % argv[0])
        argv, command = argv[:argv.index("--")], argv[argv.index("--") + 1:]
    a = ap.parse_args(argv)
    a.command = command
    return {"key": cmd_key, "part": cmd_part, "referr": cmd_referr, "stall": cmd_stall,
            "refbias": cmd_refbias, "calibrate": cmd_calibrate, "run": cmd_run,
            "png": cmd_png}[a.cmd](a)


if __name__ == "__main__":
    sys.exit(main())
