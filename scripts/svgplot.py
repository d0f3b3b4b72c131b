"""Log-log line plots as SVG with Python 3's standard library (no gnuplot, no network).

    from svgplot import loglog
    loglog("out.svg", "title", "time (s)", "RMSE", [("rgb", xs, ys), ...],
           hlines=[("reference error", 0.001)], notes=["a warning under the plot"],
           captions=["a plain line under the plot"])

Each series is (label, xs, ys); points with x <= 0 or y <= 0 are dropped (log axes). `hlines`
are dashed horizontal lines (label, y) or (label, y, colour), black by default. `notes` are
lines of text under the plot in red (warnings), `captions` in black after them. The
axes span the data (and the lines) rounded out to powers of ten or their 2x and 5x steps. For
scripts only: the build and the renderer never use it.
"""
import math
import os
from xml.sax.saxutils import escape

# Colour-blind-safe palette (Okabe and Ito), then greys.
COLOURS = ["#0072B2", "#D55E00", "#009E73", "#CC79A7", "#E69F00", "#56B4E9", "#000000",
           "#F0E442", "#777777", "#AAAAAA"]


def _ticks(lo, hi):
    """Decades between lo and hi, with 2 and 5 steps when the span is under three decades."""
    out = []
    steps = (1, 2, 5) if math.log10(hi / lo) < 3 else (1,)
    e = math.floor(math.log10(lo))
    while 10.0 ** e <= hi * 1.0001:
        for s in steps:
            v = s * 10.0 ** e
            if lo * 0.9999 <= v <= hi * 1.0001:
                out.append(v)
        e += 1
    return out


def _round_out(lo, hi):
    def down(v):
        e = math.floor(math.log10(v))
        for s in (5, 2, 1):
            if s * 10.0 ** e <= v:
                return s * 10.0 ** e
        return 10.0 ** e

    def up(v):
        e = math.floor(math.log10(v))
        for s in (1, 2, 5, 10):
            if s * 10.0 ** e >= v:
                return s * 10.0 ** e
        return 10.0 ** (e + 1)

    return down(lo), up(hi)


def _label(v):
    return ("%g" % v) if 1e-4 <= v < 1e5 else ("%.0e" % v)


def _wrap(text, width=105):
    lines, line = [], ""
    for word in text.split():
        if line and len(line) + 1 + len(word) > width:
            lines.append(line)
            line = word
        else:
            line = word if not line else line + " " + word
    return lines + ([line] if line else [])


def loglog(path, title, xlabel, ylabel, series, hlines=(), notes=(), captions=(), width=720,
           height=480):
    lines = [(w, "#B00000") for n in notes for w in _wrap(n)] + \
        [(w, "black") for n in captions for w in _wrap(n)]
    hlines = [(h[0], h[1], h[2] if len(h) > 2 else "black") for h in hlines]
    pts = [(x, y) for _, xs, ys in series for x, y in zip(xs, ys) if x > 0 and y > 0]
    if not pts:
        raise ValueError("%s: nothing to plot" % path)
    ys_all = [p[1] for p in pts] + [y for _, y, _ in hlines if y > 0]
    x0, x1 = _round_out(min(p[0] for p in pts), max(p[0] for p in pts))
    y0, y1 = _round_out(min(ys_all), max(ys_all))
    left, right, top = 70, 200, 34
    bottom = 46 + 14 * len(lines)
    pw, ph = width - left - right, height - top - bottom

    def px(x):
        return left + pw * math.log(x / x0) / math.log(x1 / x0)

    def py(y):
        return top + ph * (1.0 - math.log(y / y0) / math.log(y1 / y0))

    out = ['<svg xmlns="http://www.w3.org/2000/svg" width="%d" height="%d" '
           'font-family="DejaVu Sans, sans-serif" font-size="11">' % (width, height),
           '<rect width="100%" height="100%" fill="white"/>',
           '<text x="%d" y="20" font-size="13" font-weight="bold">%s</text>'
           % (left, escape(title))]
    for v in _ticks(x0, x1):
        out.append('<line x1="%.1f" y1="%d" x2="%.1f" y2="%d" stroke="#ddd"/>'
                   % (px(v), top, px(v), top + ph))
        out.append('<text x="%.1f" y="%d" text-anchor="middle">%s</text>'
                   % (px(v), top + ph + 14, _label(v)))
    for v in _ticks(y0, y1):
        out.append('<line x1="%d" y1="%.1f" x2="%d" y2="%.1f" stroke="#ddd"/>'
                   % (left, py(v), left + pw, py(v)))
        out.append('<text x="%d" y="%.1f" text-anchor="end">%s</text>'
                   % (left - 4, py(v) + 4, _label(v)))
    out.append('<rect x="%d" y="%d" width="%d" height="%d" fill="none" stroke="black"/>'
               % (left, top, pw, ph))
    out.append('<text x="%.1f" y="%d" text-anchor="middle">%s</text>'
               % (left + pw / 2, top + ph + 30, escape(xlabel)))
    out.append('<text transform="translate(16,%.1f) rotate(-90)" text-anchor="middle">%s</text>'
               % (top + ph / 2, escape(ylabel)))
    legend_y = top + 10
    for i, (label, xs, ys) in enumerate(series):
        colour = COLOURS[i % len(COLOURS)]
        line = " ".join("%.1f,%.1f" % (px(x), py(y)) for x, y in zip(xs, ys) if x > 0 and y > 0)
        if line:
            out.append('<polyline points="%s" fill="none" stroke="%s" stroke-width="1.8"/>'
                       % (line, colour))
        out.append('<line x1="%d" y1="%d" x2="%d" y2="%d" stroke="%s" stroke-width="2"/>'
                   % (left + pw + 12, legend_y, left + pw + 36, legend_y, colour))
        out.append('<text x="%d" y="%d">%s</text>' % (left + pw + 40, legend_y + 4,
                                                      escape(label)))
        legend_y += 16
    for label, y, colour in hlines:
        if y > 0:
            out.append('<line x1="%d" y1="%.1f" x2="%d" y2="%.1f" stroke="%s" '
                       'stroke-dasharray="5,4"/>' % (left, py(y), left + pw, py(y), colour))
            out.append('<line x1="%d" y1="%d" x2="%d" y2="%d" stroke="%s" '
                       'stroke-dasharray="5,4"/>'
                       % (left + pw + 12, legend_y, left + pw + 36, legend_y, colour))
            out.append('<text x="%d" y="%d">%s</text>' % (left + pw + 40, legend_y + 4,
                                                          escape(label)))
            legend_y += 16
    for i, (line, colour) in enumerate(lines):
        out.append('<text x="%d" y="%d" fill="%s">%s</text>'
                   % (left, top + ph + 46 + 14 * i, colour, escape(line)))
    out.append("</svg>")
    with open(path + ".tmp", "w") as f:
        f.write("\n".join(out) + "\n")

    os.replace(path + ".tmp", path)
