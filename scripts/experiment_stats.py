"""The estimates behind `make experiments`' report that need pixels, not only RMSEs (Python 3's
standard library; for scripts only, never the build or the tests).

    stall(scene_regions, a, b, h0, h1)      the squared bias of a method from two independent
                                            renders of it, against the reference's two halves
    radius_bias(regions, h0, h1, s0, s1, passes, second, factor, alpha, p)
                                            ppm: the global-schedule reference's own radius bias
    parse_work(line), cost_fit(runs)        the counted work of `--explain-wavelengths` and the
                                            per-scene cost of a ray against a lane
    read_curve(path), guard_rates(...)      an error curve's columns; the idle guard's rates of
                                            a method's run against its calibration's

**Products of independent differences.** For four independent images A, B (renders of the
method, different seeds) and H0, H1 (the reference's halves), each an unbiased estimate of its
own expectation plus noise, E[(A - H0)(B - H1)] = (E A - E H0)(E B - E H1) exactly: no noise
term survives, so the mean over a region's pixels and X, Y, Z of that product estimates the
squared bias of the method against the reference, the level its RMSE curve stalls at once its
noise is gone (eq. 12 squared, without the noise). The symmetric product (A - H1)(B - H0) is
averaged in. Its standard error is the spread of the product's means over 4 x 4-pixel tiles
divided by sqrt(tiles): tiles rather than pixels because ppm's noise is correlated over a
gather radius; it also counts the bias's own variation over the image, so it is on the large
side. A squared estimate below twice its standard error gives only an upper bound.

**The ppm reference's radius bias.** The reference's passes use the global radius schedule,
r_i = r_1 (i + 1)^((alpha - 1) / 2) for pass i; its bias is taken to be c(pass range) B(x) with
c the mean of (r_i / r_1)^p over the range's passes and B a fixed image (p = 2: the bias of a
density estimate of radius r is of order r^2 where the density is smooth). A second,
independent reference of passes [0, M) (another seed; its halves S0 = [0, M/2), S1 =
[M/2, M)) whose first radius is k r_1 has c multiplied by k^p, and gives noise-free products
E[(S0 - H0)(S1 - H1)] = (c_S0 - c_H0)(c_S1 - c_H1) mean(B^2) (and the symmetric one), hence
mean(B^2), hence the merged reference's bias c([0, N)) sqrt(mean(B^2)). A wider second
reference (k = 2) makes the c differences large, so a short one measures B well; a second
reference of the same radius can only differ through its fewer passes, whose c differs from
the reference's by little, and its noise then swamps the estimate. The model is an assumption
(near caustic edges the bias is closer to order r, p = 1, which the report gives beside it).
"""
import csv
import math
import re

from exr import read_xyz

TILE = 4


def _load(paths):
    images = [read_xyz(p) for p in paths]
    w, h = images[0][0], images[0][1]
    for p, (wi, hi, _) in zip(paths, images):
        if (wi, hi) != (w, h):
            raise ValueError("%s is %dx%d, expected %dx%d" % (p, wi, hi, w, h))
    return w, h, [im[2] for im in images]


def _tile_means(w, rect, values):
    """Mean of `values` (per pixel) over each TILE x TILE tile of rect, weighted by pixels."""
    x0, y0, x1, y1 = rect
    tiles = {}
    for y in range(y0, y1):
        for x in range(x0, x1):
            key = ((x - x0) // TILE, (y - y0) // TILE)
            s, n = tiles.get(key, (0.0, 0))
            tiles[key] = (s + values[y * w + x], n + 1)
    return list(tiles.values())


def _mean_and_se(tiles):
    """The pixel-weighted mean over tiles and its standard error from the tiles' spread."""
    total = sum(n for _, n in tiles)
    mean = sum(s for s, _ in tiles) / total
    k = len(tiles)
    if k < 2:
        return mean, float("inf")
    # Ratio estimator's variance: tiles of unequal size (at the rectangle's edges).
    nbar = total / k
    var = sum((s - mean * n) ** 2 for s, n in tiles) / (k - 1) / (k * nbar * nbar)
    return mean, math.sqrt(var)


def cross_products(paths, pairs, regions):
    """For images `paths` and `pairs` = [(i, j, k, l), ...]: per region (name -> rect), the
    mean over pixels and X, Y, Z of the average over pairs of (P_i - P_j)(P_k - P_l), with its
    standard error from 4x4 tiles: {name: (mean, se)}."""
    w, h, imgs = _load(paths)
    per_pixel = [0.0] * (w * h)
    for i, j, k, l in pairs:
        a, b, c, d = imgs[i], imgs[j], imgs[k], imgs[l]
        for p in range(w * h):
            q = 3 * p
            per_pixel[p] += ((a[q] - b[q]) * (c[q] - d[q]) + (a[q + 1] - b[q + 1]) *
                             (c[q + 1] - d[q + 1]) + (a[q + 2] - b[q + 2]) *
                             (c[q + 2] - d[q + 2])) / (3.0 * len(pairs))
    return {name: _mean_and_se(_tile_means(w, rect, per_pixel)) for name, rect in
            regions.items()}


def root(mean, se):
    """(value, standard error, is_bound) of sqrt of a squared estimate `mean` +- `se`: the
    root and its propagated error, or, when mean < 2 se, the upper bound sqrt(max(mean, 0) +
    2 se) with is_bound set."""
    if mean >= 2.0 * se and mean > 0.0:
        r = math.sqrt(mean)
        return r, se / (2.0 * r), False
    return math.sqrt(max(mean, 0.0) + 2.0 * se), None, True


def stall(regions, a, b, h0, h1):
    """Squared bias per region of the method rendered as a and b against halves h0, h1."""
    return cross_products([a, b, h0, h1], [(0, 2, 1, 3), (0, 3, 1, 2)], regions)


def schedule_weight(first, end, alpha, p):
    """Mean of (r_i / r_1)^p over passes [first, end) of the global schedule."""
    e = p * (alpha - 1.0) / 2.0
    return sum((i + 1.0) ** e for i in range(first, end)) / (end - first)


def radius_bias(regions, h0, h1, s0, s1, passes, second, factor, alpha, p):
    """{region: (bias, se, is_bound)} of the N = `passes`-pass reference (halves h0, h1) from the
    `second`-pass one of first radius `factor` times the reference's (halves s0, s1), under the
    bias model of exponent p (module docstring)."""
    c = lambda a, b: schedule_weight(a, b, alpha, p)  # noqa: E731
    ch0, ch1 = c(0, passes // 2), c(passes // 2, passes)
    wide = factor ** p
    cs0, cs1 = wide * c(0, second // 2), wide * c(second // 2, second)
    coef = ((cs0 - ch0) * (cs1 - ch1) + (cs0 - ch1) * (cs1 - ch0)) / 2.0
    raw = cross_products([s0, s1, h0, h1], [(0, 2, 1, 3), (0, 3, 1, 2)], regions)
    scale = c(0, passes)
    out = {}
    for name, (m, se) in raw.items():
        b2, b2se = m / coef, se / abs(coef)
        v, vse, bound = root(b2, b2se)
        out[name] = (scale * v, None if vse is None else scale * vse, bound)
    return out


# ---- counted work (tristim render --explain-wavelengths) --------------------------------------

WORK_LINE = re.compile(r"^counted work:(.*); modelled ([0-9.eE+-]+) s, measured CPU "
                       r"([0-9.eE+-]+) s$", re.M)
TERM = re.compile(r"(\w+) (\d+) x ([0-9.eE+-]+) ns")


def parse_work(text):
    """{'terms': {counter: (count, price_ns)}, 'paths': n, 'levels': L, 'modelled_s', 'cpu_s'}
    from the `counted work:` line of --explain-wavelengths, or None."""
    m = WORK_LINE.search(text)
    if not m:
        return None
    body = m.group(1)
    paths = re.search(r"paths (\d+) \(BVH levels ([0-9.]+)\)", body)
    return {"terms": {t.group(1): (int(t.group(2)), float(t.group(3)))
                      for t in TERM.finditer(body)},
            "paths": int(paths.group(1)) if paths else 0,
            "levels": float(paths.group(2)) if paths else 0.0,
            "modelled_s": float(m.group(2)), "cpu_s": float(m.group(3))}


# Lane-proportional counters: the cost of shading wavelengths (the rest is rays and photons).
LANE_TERMS = ("lanes", "lanes_drawn", "thin_film_lanes", "conductor_lanes")


def model_ratio(work):
    """The cost model's price of one ray against the cost of shading one lane in this render:
    (ray price, lane-proportional cost per lane shaded, their ratio)."""
    t = work["terms"]
    ray = t["rays"][1]
    lanes = t["lanes"][0]
    shade = sum(t[k][0] * t[k][1] for k in LANE_TERMS if k in t) / lanes if lanes else 0.0
    return ray, shade, (ray / shade if shade > 0 else float("inf"))


def cost_fit(works):
    """Least squares over a scene's calibration runs (relative residuals: each run weighs alike)
    of measured CPU ns = a rays + b lanes + (photon records stored and returned, at the model's
    prices): (a, b, a / b), the timed price of a ray and of a lane shaded, b holding everything
    proportional to lanes (draws, thin-film and conductor Fresnel) as the model's ratio does."""
    rows = []
    for w in works:
        t = w["terms"]
        known = sum(c * p for k, (c, p) in t.items() if k not in ("rays",) + LANE_TERMS)
        z = w["cpu_s"] * 1e9 - known
        if z > 0:
            rows.append((t["rays"][0] / z, t["lanes"][0] / z, 1.0))
    sxx = sum(r * r for r, _, _ in rows)
    sxy = sum(r * l for r, l, _ in rows)
    syy = sum(l * l for _, l, _ in rows)
    sxz = sum(r * z for r, _, z in rows)
    syz = sum(l * z for _, l, z in rows)
    det = sxx * syy - sxy * sxy
    if len(rows) < 2 or det <= 1e-12 * sxx * syy:
        return None
    a = (sxz * syy - syz * sxy) / det
    b = (syz * sxx - sxz * sxy) / det
    return a, b, (a / b if b > 0 else float("inf"))


def read_curve(path):
    """The columns of an error curve (`tristim render --curve`), by header name."""
    with open(path) as f:
        rows = list(csv.reader(f))
    header = rows[0]
    body = [[float(x) for x in r] for r in rows[1:] if r]
    return {name: [r[i] for r in body] for i, name in enumerate(header)}


def curve_rate(curve):
    """Samples (passes) per wall-second of rendering at the curve's last row, or None."""
    if not curve["seconds"] or not curve["seconds"][-1] > 0:
        return None
    return curve["samples"][-1] / curve["seconds"][-1]


def guard_rates(curve, run, cal, cal_curve):
    """The idle guard of a method: (samples/CPU-s of its run, samples/wall-s of its rendering,
    its calibration's two, the smaller of the two ratios of run to calibration or None). `curve`
    is the run's error curve, `run` its run.json, `cal` its calibration's JSON, `cal_curve` the
    calibration's own curve (each may be None but the first)."""
    samples = curve["samples"][-1]
    rate_cpu = samples / run["cpu_s"] if run and run["cpu_s"] > 0 else None
    rate_wall = curve_rate(curve)
    cal_cpu = cal["rate_cpu"] if cal else None
    cal_wall = curve_rate(cal_curve) if cal_curve else None
    ratios = [r / k for r, k in ((rate_cpu, cal_cpu), (rate_wall, cal_wall))
              if r is not None and k]
    return rate_cpu, rate_wall, cal_cpu, cal_wall, (min(ratios) if ratios else None)
