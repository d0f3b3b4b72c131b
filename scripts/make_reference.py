#!/usr/bin/env python3
"""Render a reference image for a scene, in resumable pieces.

    python3 scripts/make_reference.py SCENE.yaml REF.exr [--spp 4096] [--chunk 64]
        [--mode spectral:400] [--resolution WxH] [--tristim bin/tristim]

The reference is the sample-weighted mean of chunks rendered with seeds 1, 2, 3, ... (each an
independent unbiased estimate), merged by `tristim merge`. Chunks live in REF.exr.parts/; the
merged REF.exr is rewritten (atomically) after every chunk. Stop it at any time (Ctrl-C): the
chunk being rendered is written with the samples it has, and the next run resumes with the next
seed, so no sample is lost. Run it again with a larger --spp to extend a reference.
Needs only Python 3's standard library and the tristim binary.
"""
import argparse
import os
import re
import signal
import subprocess
import sys

SUMMARY = re.compile(r", (\d+) spp")


def chunk_spp(path_log):
    """Samples per pixel of a finished chunk, from its summary line (kept beside it)."""
    try:
        with open(path_log) as f:
            m = SUMMARY.search(f.read())
        return int(m.group(1)) if m else 0
    except OSError:
        return 0


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("scene")
    ap.add_argument("output")
    ap.add_argument("--spp", type=int, default=4096, help="total samples per pixel (default 4096)")
    ap.add_argument("--chunk", type=int, default=64, help="samples per pixel per chunk (default 64)")
    ap.add_argument("--mode", default="spectral:400", help="wavelength mode (default spectral:400)")
    ap.add_argument("--resolution", help="WxH (default: the scene's)")
    ap.add_argument("--tristim", default=os.path.join(os.path.dirname(__file__), "..", "bin",
                                                      "tristim"))
    a = ap.parse_args()
    parts = a.output + ".parts"
    os.makedirs(parts, exist_ok=True)

    def chunks():
        found = []
        for name in sorted(os.listdir(parts)):
            m = re.fullmatch(r"seed_(\d+)\.exr", name)
            if m:
                spp = chunk_spp(os.path.join(parts, name[:-4] + ".log"))
                if spp > 0:
                    found.append((int(m.group(1)), os.path.join(parts, name), spp))
        return found

    def merge(found):
        cmd = [a.tristim, "merge", a.output] + [p for _, p, _ in found]
        subprocess.run(cmd, check=True)

    # Ctrl-C (or SIGTERM) only marks the run as stopping: tristim gets the terminal's Ctrl-C too,
    # finishes its pass and writes the chunk; without it (a background job) the chunk completes.
    # Either way the samples are kept and the next run resumes with the next seed.
    stop = []
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda signum, frame: stop.append(signum))

    while True:
        found = chunks()
        done = sum(s for _, _, s in found)
        if done >= a.spp:
            print("reference %s: %d spp in %d chunks" % (a.output, done, len(found)))
            if found and not os.path.exists(a.output):
                merge(found)
            return 0
        seed = max([s for s, _, _ in found], default=0) + 1
        spp = min(a.chunk, a.spp - done)
        exr = os.path.join(parts, "seed_%d.exr" % seed)
        log = os.path.join(parts, "seed_%d.log" % seed)
        cmd = [a.tristim, "render", a.scene, "--wavelengths", a.mode, "--spp", str(spp),
               "--seed", str(seed), "-o", exr, "--quiet"]
        if a.resolution:
            cmd += ["--resolution", a.resolution]
        print("chunk seed %d: %d spp (%d of %d done)" % (seed, spp, done, a.spp), flush=True)
        with open(log + ".tmp", "w") as out:
            proc = subprocess.Popen(cmd, stderr=out)
            proc.wait()
        if proc.returncode != 0:
            sys.stderr.write(open(log + ".tmp").read())
            return proc.returncode
        os.replace(log + ".tmp", log)
        merge(chunks())
        if stop:
            print("interrupted: %d spp kept; run again to resume" % sum(s for _, _, s in chunks()))
            return 130


if __name__ == "__main__":
    sys.exit(main())
