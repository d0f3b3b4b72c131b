#!/usr/bin/env python3
"""Regenerate the spectral tables in cmf/ from colour-science (PyPI: colour-science).

    pip install colour-science==0.4.7
    python3 scripts/make_cmf.py            # writes cmf/*.csv

The build never runs this: the generated CSV files are committed. Each file starts with '#'
lines naming the source dataset, the wavelength step and the normalisation, then a header row,
then one row per wavelength (nm first).
"""
import os
import sys
import warnings

warnings.filterwarnings("ignore")  # colour warns about optional SciPy/Matplotlib
import colour  # noqa: E402

OUT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "cmf")
VERSION = colour.__version__


def fmt(x):
    return "%.9g" % float(x)


def write(name, comments, header, rows):
    path = os.path.join(OUT, name)
    with open(path, "w") as f:
        for c in comments:
            f.write("# %s\n" % c)
        f.write(",".join(header) + "\n")
        for r in rows:
            f.write(",".join(fmt(v) for v in r) + "\n")
    print("wrote", os.path.relpath(path), "(%d rows)" % len(rows))


def main():
    os.makedirs(OUT, exist_ok=True)
    cmfs = colour.MSDS_CMFS["CIE 1931 2 Degree Standard Observer"]
    lam = cmfs.wavelengths
    write("cie1931_2deg_1nm.csv",
          ["source: CIE 1931 2 degree standard observer colour-matching functions "
           "(colour-science %s, MSDS_CMFS['CIE 1931 2 Degree Standard Observer'], from CVRL / CIE 15)"
           % VERSION,
           "step: 1 nm, %g-%g nm; normalisation: as published (ybar peak 1 at 555 nm); "
           "float noise below 0 (1e-21) clamped to 0"
           % (lam[0], lam[-1])],
          ["lambda_nm", "xbar", "ybar", "zbar"],
          # colour's 1 nm table carries float noise such as zbar(650) = -1.9e-21 where CIE 15
          # has 0; a CMF is a pdf for the renderer, so clamp to >= 0 (changes nothing else).
          [(l, *[max(0.0, v) for v in cmfs[l]]) for l in lam])

    illuminants = [
        ("D65", "D65", "illuminant_d65.csv", "CIE standard illuminant D65 (daylight, 6504 K)"),
        ("A", "A", "illuminant_a.csv", "CIE standard illuminant A (tungsten, 2856 K)"),
        ("F12", "FL12", "illuminant_f12.csv",
         "CIE illuminant F12 (FL12, narrow-band tri-phosphor fluorescent, 3000 K)"),
        ("E", "E", "illuminant_e.csv", "CIE equal-energy illuminant E"),
    ]
    for name, key, fname, desc in illuminants:
        sd = colour.SDS_ILLUMINANTS[key]
        w = sd.wavelengths
        write(fname,
              ["source: %s (colour-science %s, SDS_ILLUMINANTS['%s'], from CIE 15:2004)"
               % (desc, VERSION, key),
               "step: %g nm, %g-%g nm; normalisation: relative, 100 at 560 nm "
               "(tristim rescales built-in illuminants to luminance Y = 1)"
               % (w[1] - w[0], w[0], w[-1])],
              ["lambda_nm", "relative_power"],
              [(l, sd[l]) for l in w])

    checkers = [
        ("ColorChecker N Ohta", "colorchecker_ohta.csv",
         "ColorChecker Classic, N. Ohta's measurements (1997)"),
        ("BabelColor Average", "colorchecker_babelcolor.csv",
         "ColorChecker Classic, BabelColor (D. Pascale) 2012 average of charts"),
    ]
    for key, fname, desc in checkers:
        patches = colour.SDS_COLOURCHECKERS[key]
        names = list(patches.keys())
        w = patches[names[0]].wavelengths
        # 'white 9.5 (.05 D)' -> 'white_9_5': the density note is not part of the name.
        cols = [n.split("(")[0].strip().lower().replace(" ", "_").replace(".", "_")
                for n in names]
        write(fname,
              ["source: %s, 24 patches in chart order (colour-science %s, "
               "SDS_COLOURCHECKERS['%s'])" % (desc, VERSION, key),
               "step: %g nm, %g-%g nm; normalisation: spectral reflectance in [0, 1]"
               % (w[1] - w[0], w[0], w[-1])],
              ["lambda_nm"] + cols,
              [(l, *[patches[n][l] for n in names]) for l in w])
    return 0


if __name__ == "__main__":
    sys.exit(main())
