#!/usr/bin/env python3
"""Regenerate tests/data/thinfilm_golden.csv, single-film reflectances from tmm (PyPI: tmm).

    pip install tmm==0.2.0 numpy
    python3 scripts/make_optics.py            # first: cmf/si_green2008.csv is read here
    python3 scripts/make_thinfilm_golden.py   # writes tests/data/thinfilm_golden.csv

The build never runs this: the CSV is committed, and tests/test_optics.c compares
optics_thin_film_sp against every row. Each row records the exact inputs used (printed as the
shortest decimal that reads back as the same double), so the C test needs no dispersion formula
and no interpolation.

Stack: ambient n0 (real) / film n1 (real, lossless), thickness_nm / semi-infinite substrate
n2 + i k2 (k2 >= 0 absorbing, tmm's convention), angle theta_deg in the ambient, vacuum
wavelength lambda_nm. R = (Rs + Rp) / 2 (tmm.unpolarized_RT), Rs and Rp from tmm.coh_tmm.
"""
import importlib.metadata
import math
import os
import sys
import warnings

import numpy as np
import tmm

ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..")
OUT = os.path.join(ROOT, "tests", "data", "thinfilm_golden.csv")
SI_TABLE = os.path.join(ROOT, "cmf", "si_green2008.csv")

THICKNESSES = [0.0, 1.0, 10.0, 100.0, 300.0, 1000.0, 10000.0, 20000.0]
ANGLES = [0.0, 10.0, 30.0, 45.0, 60.0, 75.0, 85.0, 89.0, 89.9]

# Fused silica, I. H. Malitson, J. Opt. Soc. Am. 55, 1205-1208 (1965):
# n^2 - 1 = sum B l^2 / (l^2 - C^2), l and C in um.
MALITSON_B = (0.6961663, 0.4079426, 0.8974794)
MALITSON_C = (0.0684043, 0.1162414, 9.896161)

# Check rows: air / 300 nm SiO2 (Malitson) / Si (Green 2008, table rows at these wavelengths),
# computed with tmm 0.2.0 and confirmed to every printed digit by a separate implementation of
# the Airy sum; tmm must reproduce them before any row is written. (lambda, theta, R, Rs, Rp)
REFERENCE_ROWS = [
    (450.0, 0.0, 0.417173, 0.417173, 0.417173),
    (450.0, 60.0, 0.188389, 0.144081, 0.232698),
    (550.0, 0.0, 0.129296, 0.129296, 0.129296),
    (550.0, 60.0, 0.274635, 0.384942, 0.164328),
    (650.0, 0.0, 0.156974, 0.156974, 0.156974),
    (650.0, 60.0, 0.339962, 0.568496, 0.111429),
]


def malitson(lam_nm):
    l2 = (lam_nm * 1e-3) ** 2
    return math.sqrt(1.0 + sum(b * l2 / (l2 - c * c) for b, c in zip(MALITSON_B, MALITSON_C)))


def load_silicon():
    lam, n, k = [], [], []
    with open(SI_TABLE) as f:
        header = None
        for line in f:
            line = line.strip()
            if not line or line.startswith("#"):
                continue
            if header is None:
                header = line.split(",")
                assert header == ["lambda_nm", "n", "k"], header
                continue
            a, b, c = (float(v) for v in line.split(","))
            lam.append(a)
            n.append(b)
            k.append(c)
    return np.array(lam), np.array(n), np.array(k)


SI_LAM, SI_N, SI_K = load_silicon()


def silicon(lam_nm):
    """Green 2008, linearly interpolated between the 10 nm table rows."""
    assert SI_LAM[0] <= lam_nm <= SI_LAM[-1], lam_nm
    return float(np.interp(lam_nm, SI_LAM, SI_N)), float(np.interp(lam_nm, SI_LAM, SI_K))


def run_tmm(lam, theta, d, n0, n1, n2, k2):
    n_list = [n0, n1, complex(n2, k2)]
    d_list = [np.inf, d, np.inf]
    th = np.deg2rad(theta)
    r = tmm.unpolarized_RT(n_list, d_list, th, lam)["R"]
    rs = tmm.coh_tmm("s", n_list, d_list, th, lam)["R"]
    rp = tmm.coh_tmm("p", n_list, d_list, th, lam)["R"]
    for v in (r, rs, rp):
        assert math.isfinite(v) and -1e-12 <= v <= 1 + 1e-12, (lam, theta, d, n0, n1, n2, k2, v)
    assert abs(r - 0.5 * (rs + rp)) < 1e-14
    return float(r), float(rs), float(rp)


def check_reference():
    """tmm must reproduce the check rows (R, Rs, Rp to 1e-6)."""
    for lam, theta, r_ref, rs_ref, rp_ref in REFERENCE_ROWS:
        n_si, k_si = silicon(lam)
        r, rs, rp = run_tmm(lam, theta, 300.0, 1.0, malitson(lam), n_si, k_si)
        for got, want in ((r, r_ref), (rs, rs_ref), (rp, rp_ref)):
            assert abs(got - want) <= 1e-6, (lam, theta, got, want)


def critical(n_from, n_to, theta):
    """True within 1e-9 of a critical angle, where tmm divides by a vanishing cos."""
    return abs(n_from * math.sin(math.radians(theta)) - n_to) < 1e-9


def cases():
    """(label, lambda, theta, thickness, n0, n1, n2, k2) for every row."""
    # Physical: air / fused silica (Malitson) / crystalline silicon (Green 2008), full grid.
    for lam in (380.0, 450.0, 550.0, 650.0, 780.0):
        n_si, k_si = silicon(lam)
        for d in THICKNESSES:
            for theta in ANGLES:
                yield "SiO2/Si", lam, theta, d, 1.0, malitson(lam), n_si, k_si
    # Also off the 10 nm silicon grid (interpolated) and off the round angles.
    for lam in (412.5, 487.0, 533.3, 601.7, 719.9):
        n_si, k_si = silicon(lam)
        for d in (57.0, 300.0, 1234.5):
            for theta in (0.0, 37.0, 70.0):
                yield "SiO2/Si", lam, theta, d, 1.0, malitson(lam), n_si, k_si
    # Synthetic: MgF2-like film on glass, dielectric substrate (k2 = 0).
    for lam in (400.0, 550.0, 700.0):
        for d in THICKNESSES:
            for theta in (0.0, 45.0, 85.0, 89.9):
                yield "film on glass", lam, theta, d, 1.0, 1.38, 1.52, 0.0
    # Synthetic: film index below the ambient's (air gap between glass and glass or silicon);
    # beyond 41.8 deg the gap is evanescent: frustrated total internal reflection.
    for n2, k2 in ((1.5, 0.0), (4.0, 0.05)):
        for lam in (450.0, 633.0):
            for d in (0.0, 10.0, 100.0, 300.0, 1000.0, 10000.0, 20000.0):
                for theta in (0.0, 30.0, 41.0, 45.0, 60.0, 75.0, 89.0):
                    yield "low-index gap", lam, theta, d, 1.5, 1.0, n2, k2
    # Synthetic: metal-like substrates (small n, large k) under a dielectric film.
    for n2, k2 in ((0.5, 3.0), (0.13, 10.0), (1.0, 100.0)):
        for lam in (500.0, 700.0):
            for d in (0.0, 1.0, 100.0, 10000.0):
                for theta in (0.0, 60.0, 85.0, 89.9):
                    yield "metal", lam, theta, d, 1.0, 1.46, n2, k2


def main():
    warnings.filterwarnings("ignore")
    check_reference()
    rows = []
    for label, lam, theta, d, n0, n1, n2, k2 in cases():
        assert not critical(n0, n1, theta) and not critical(n0, n2, theta), (label, theta)
        r, rs, rp = run_tmm(lam, theta, d, n0, n1, n2, k2)
        rows.append((lam, theta, d, n0, n1, n2, k2, r, rs, rp))
    assert len(rows) >= 300, len(rows)
    os.makedirs(os.path.dirname(OUT), exist_ok=True)
    with open(OUT, "w") as f:
        f.write("# source: tmm %s (S. J. Byrnes, coherent transfer matrix), tmm.unpolarized_RT "
                "for R and tmm.coh_tmm('s'/'p') for Rs, Rp; written by "
                "scripts/make_thinfilm_golden.py\n" % importlib.metadata.version("tmm"))
        f.write("# stack: ambient n0 / film n1 (lossless), thickness_nm / substrate n2 + i k2 "
                "(k2 >= 0 absorbing); theta_deg in the ambient; lambda_nm in vacuum; "
                "R = (Rs + Rp) / 2\n")
        f.write("# cases: air / SiO2 (Malitson 1965) / Si (Green 2008, cmf/si_green2008.csv "
                "linearly interpolated); film on glass (k2 = 0); low-index gap n1 < n0 "
                "(evanescent beyond 41.8 deg); metal-like substrates\n")
        f.write("# inputs are the exact doubles used, printed as the shortest decimals that "
                "round-trip; R, Rs, Rp to 12 significant digits\n")
        f.write("# note: tmm caps a film's single-pass attenuation at exp(-35) (opacity warning); "
                "that changes R by < 1e-29 here\n")
        f.write("lambda_nm,theta_deg,thickness_nm,n0,n1,n2,k2,R,Rs,Rp\n")
        for lam, theta, d, n0, n1, n2, k2, r, rs, rp in rows:
            inputs = ",".join(repr(float(v)) for v in (lam, theta, d, n0, n1, n2, k2))
            f.write("%s,%.12g,%.12g,%.12g\n" % (inputs, r, rs, rp))
    print("wrote", os.path.relpath(OUT), "(%d rows)" % len(rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())
