#!/usr/bin/env python3
"""Does the floor of a dispersion render show a rainbow? (the check on the paper's scene 1,
scenes/dispersion.yaml, in docs/experiments.md)

    python3 scripts/rainbow_check.py IMAGE.exr [--scene scenes/dispersion.yaml] [--region floor]
        [--bright 0.1] [--chroma 40] [--min-share 0.05] [--sectors 5] [--sector-share 0.005]
        [--json OUT.json]

Among the bright pixels of the region, the share whose CIELAB chroma is at least --chroma, and
the number of 60-degree hue sectors (h_ab in [0, 60), [60, 120), ...) in which such chromatic
pixels make up at least --sector-share of the bright pixels (near-white pixels have a hue too,
but it is noise: they count in no sector). Passes (exit 0) when the share is >= --min-share and at
least --sectors sectors are occupied; exit 1 otherwise, 2 on bad input.

Normalisation, chosen so that nothing is brighter than white (a photograph exposed for the
highlights, which makes chroma smaller, not larger): the white is D65 (Xn, Yn, Zn) = Yw (0.95047,
1, 1.08883) with Yw the 99th percentile of Y over the region, so that percentile has L* = 100.
"Bright" means Y >= --bright * Yw (0.1: L* >= 37.8). Pixels brighter than Yw have L* > 100 and
are kept. The region is the scene's `regions:` rectangle scaled to the image's size the way
`tristim compare` scales it. The image should be well converged: colour noise adds chroma.
Standard library only (scripts/exr.py reads the EXR).
"""
import argparse
import json
import math
import os
import re
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from exr import read_xyz  # noqa: E402

D65_WHITE = (0.95047, 1.0, 1.08883)


def scene_region(scene, name):
    """(x0, y0, x1, y1) of `name` under `regions:` and the camera's (width, height)."""
    with open(scene) as f:
        text = f.read()
    res = re.search(r"^\s*resolution:\s*\[\s*(\d+)\s*,\s*(\d+)\s*\]", text, re.M)
    block = re.search(r"^regions:\s*\n((?:[ \t]+.*\n|\s*\n)*)", text, re.M)
    if not res or not block:
        raise ValueError("%s: no camera resolution or no regions: block" % scene)
    m = re.search(r"^\s+%s:\s*\[([^\]]*)\]" % re.escape(name), block.group(1), re.M)
    if not m:
        raise ValueError("%s: no region '%s'" % (scene, name))
    rect = [int(v) for v in m.group(1).split(",")]
    return rect, (int(res.group(1)), int(res.group(2)))


def scale_rect(rect, src, dst):
    """compare.c's cmp_scale_rect: round each edge, keep at least one pixel."""
    x0 = int(math.floor(rect[0] * dst[0] / src[0] + 0.5))
    y0 = int(math.floor(rect[1] * dst[1] / src[1] + 0.5))
    x1 = max(x0 + 1, int(math.floor(rect[2] * dst[0] / src[0] + 0.5)))
    y1 = max(y0 + 1, int(math.floor(rect[3] * dst[1] / src[1] + 0.5)))
    return [min(x0, dst[0] - 1), min(y0, dst[1] - 1), min(x1, dst[0]), min(y1, dst[1])]


def lab(x, y, z, white):
    def f(t):
        return t ** (1.0 / 3.0) if t > (6.0 / 29.0) ** 3 else t / (3 * (6.0 / 29.0) ** 2) + 4.0 / 29
    fx, fy, fz = f(x / white[0]), f(y / white[1]), f(z / white[2])
    return 116 * fy - 16, 500 * (fx - fy), 200 * (fy - fz)


def measure(path, scene, region, bright, chroma_min, sector_share):
    width, height, xyz = read_xyz(path)
    rect, size = scene_region(scene, region)
    x0, y0, x1, y1 = scale_rect(rect, size, (width, height))
    pixels = [(xyz[3 * (y * width + x)], xyz[3 * (y * width + x) + 1],
               xyz[3 * (y * width + x) + 2]) for y in range(y0, y1) for x in range(x0, x1)]
    ys = sorted(p[1] for p in pixels)
    yw = ys[min(len(ys) - 1, int(0.99 * len(ys)))]
    if not yw > 0:
        raise ValueError("%s: the region's 99th percentile of Y is %g" % (path, yw))
    white = tuple(yw * c for c in D65_WHITE)
    chosen = [p for p in pixels if p[1] >= bright * yw]
    sectors = [0] * 6
    chromatic = 0
    for p in chosen:
        L, a, b = lab(max(p[0], 0.0), max(p[1], 0.0), max(p[2], 0.0), white)
        c = math.hypot(a, b)
        if c >= chroma_min:
            chromatic += 1
            hue = math.degrees(math.atan2(b, a)) % 360.0
            sectors[min(5, int(hue // 60))] += 1
    n = len(chosen)
    occupied = sum(1 for s in sectors if n and s >= sector_share * n)
    return {"image": path, "region": region, "rect": [x0, y0, x1, y1], "white_Y": yw,
            "pixels": len(pixels), "bright": n, "chromatic": chromatic,
            "chromatic_share": chromatic / n if n else 0.0,
            "sector_shares": [s / n if n else 0.0 for s in sectors], "sectors": occupied}


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("image")
    ap.add_argument("--scene", default=os.path.join(os.path.dirname(__file__), "..", "scenes",
                                                    "dispersion.yaml"))
    ap.add_argument("--region", default="floor")
    ap.add_argument("--bright", type=float, default=0.1)
    ap.add_argument("--chroma", type=float, default=40.0)
    ap.add_argument("--min-share", type=float, default=0.05)
    ap.add_argument("--sectors", type=int, default=5)
    ap.add_argument("--sector-share", type=float, default=0.005)
    ap.add_argument("--json", help="also write the result as JSON here")
    a = ap.parse_args()
    try:
        r = measure(a.image, a.scene, a.region, a.bright, a.chroma, a.sector_share)
    except (OSError, ValueError, KeyError) as e:
        sys.stderr.write("rainbow_check.py: %s\n" % e)
        return 2
    r["pass"] = r["chromatic_share"] >= a.min_share and r["sectors"] >= a.sectors
    r["criterion"] = ("share of bright pixels (Y >= %g x p99) with C*ab >= %g at least %g, "
                      "and at least %d of six 60-degree hue sectors where they are >= %g of the "
                      "bright pixels"
                      % (a.bright, a.chroma, a.min_share, a.sectors, a.sector_share))
    print("%s: region %s %s, %d bright pixels of %d (Y >= %.4g); C*ab >= %g: %.1f %%; "
          "hue sectors 0-60-...-360: %s -> %d occupied: %s"
          % (a.image, a.region, r["rect"], r["bright"], r["pixels"], a.bright * r["white_Y"],
             a.chroma, 100 * r["chromatic_share"],
             " ".join("%.1f%%" % (100 * s) for s in r["sector_shares"]), r["sectors"],
             "PASS" if r["pass"] else "FAIL"))
    if a.json:
        with open(a.json + ".tmp", "w") as f:
            json.dump(r, f, indent=1)
        os.replace(a.json + ".tmp", a.json)
    return 0 if r["pass"] else 1


if __name__ == "__main__":
    sys.exit(main())
