#!/usr/bin/env python3
"""Write the meshes of the paper's scenes 1 and 3 into scenes/models/.

    python3 scripts/make_meshes.py [OUTDIR]        (default: scenes/models next to this script)

Python 3 standard library only; the output is deterministic (same bytes on every run).

polyhedron.ply  A round-brilliant gem for the dispersion scene (scene 1): 57 flat facets,
                table up (+y), girdle in the plane y = 0, centred on the y axis.
                    crown    33 facets: 1 table (octagon), 8 stars, 8 bezels (kites),
                             16 upper-girdle triangles
                    girdle   a knife edge: the regular 16-gon of circumradius 0.5 in y = 0
                             (diameter 1.0 across its corners, 0.981 across its flats)
                    pavilion 24 facets: 8 mains (kites) and 16 lower-girdle triangles,
                             meeting in a culet point
                Proportions: Tolkowsky's ideal cut for the crown (table 56 % of the diameter
                across the table's corners, crown angle 34.5 deg, star facets 50 %) and lower-
                girdle facets of 75 %, but a shallow pavilion of 32 deg instead of 40.75 deg.
                The ideal pavilion is made to return light: with SF11 (critical angle about
                34 deg) ~93 % of the light that enters is totally reflected back up through the
                crown and only ~7 % reaches the floor. At 32 deg the light entering the table
                meets the pavilion mains just inside the critical angle and leaves them close to
                grazing, strongly dispersed (450 vs 650 nm about 2.6 deg apart), and ~85 % of
                what enters goes down: the floor gets an 8-pointed star of coloured patches
                (one per pavilion main) and rainbow streaks from the crown facets further out.
                Crown height 0.22 * tan(34.5 deg) = 0.1512, pavilion depth 0.5 * tan(32 deg) =
                0.3124: y runs from -0.3124 (culet) to +0.1512 (table), total height 0.4636.
                The kites are planar by construction (each lies in the plane through its axis
                that holds the tangent of the girdle there), so every facet is flat.
torus.ply       A ring for the thin-film scene (scene 3): major radius 1, minor radius 0.3,
                axis +y, centred on the origin, 128 x 64 segments (flat triangles).

Both are closed (each edge shared by exactly two triangles, used once in each direction),
wound counter-clockwise seen from outside (the normal (v1 - v0) x (v2 - v0) points out), and
free of degenerate triangles. The script reads every file back and checks this, failing with a
non-zero exit status otherwise. Format: binary little-endian PLY, float x y z and
list uchar int vertex_indices.
"""

import math
import os
import struct
import sys

# --- the gem ---------------------------------------------------------------------------------

GIRDLE_RADIUS = 0.5          # circumradius of the girdle 16-gon
TABLE_RADIUS = 0.28          # circumradius of the table octagon (table = 56 % of the diameter)
CROWN_ANGLE = 34.5           # degrees, the bezel facets against the girdle plane
PAVILION_ANGLE = 32.0        # degrees, the pavilion mains against the girdle plane (see above)
STAR_FRACTION = 0.5          # star tip: this far from the table edge towards the girdle
LOWER_GIRDLE_FRACTION = 0.75  # lower-girdle tip: this far from the girdle towards the culet

# --- the ring --------------------------------------------------------------------------------

TORUS_MAJOR = 1.0
TORUS_MINOR = 0.3
TORUS_SEGMENTS_MAJOR = 128   # around the +y axis
TORUS_SEGMENTS_MINOR = 64    # around the tube


def sub(a, b):
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


def dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def norm(a):
    return math.sqrt(dot(a, a))


def polar(radius, angle, y):
    """A point at `radius` from the y axis at azimuth `angle` (radians), height y.
    Azimuth grows from +x towards -z, so that seen from above (+y) it turns counter-clockwise."""
    return (radius * math.cos(angle), y, -radius * math.sin(angle))


def make_gem():
    """Vertices and outward counter-clockwise triangles of the round brilliant, plus the list
    of facets (each a list of triangle indices) for the planarity and facet-count checks."""
    crown_height = (GIRDLE_RADIUS - TABLE_RADIUS) * math.tan(math.radians(CROWN_ANGLE))
    pavilion_depth = GIRDLE_RADIUS * math.tan(math.radians(PAVILION_ANGLE))
    tan_c = math.tan(math.radians(CROWN_ANGLE))
    tan_p = math.tan(math.radians(PAVILION_ANGLE))
    step = 2.0 * math.pi / 8.0
    half = step / 2.0

    verts = []

    def add(p):
        verts.append(p)
        return len(verts) - 1

    # Table corners T[i] at azimuth i*45 deg: the tops of the bezels.
    T = [add(polar(TABLE_RADIUS, i * step, crown_height)) for i in range(8)]
    # Star tips S[i] at azimuth i*45 + 22.5 deg, in the planes of bezels i and i+1. Bezel i is the
    # plane through girdle corner G[i] and T[i] that holds the girdle tangent at G[i]:
    # y = (R - x') tan(crown angle), x' the coordinate along azimuth i*45 deg.
    table_apothem = TABLE_RADIUS * math.cos(half)
    star_r = table_apothem + STAR_FRACTION * (GIRDLE_RADIUS - table_apothem)
    star_y = (GIRDLE_RADIUS - star_r * math.cos(half)) * tan_c
    S = [add(polar(star_r, i * step + half, star_y)) for i in range(8)]
    # The girdle 16-gon: G[i] at azimuth i*45 deg (under the bezels and the mains), H[i] between.
    G = [add(polar(GIRDLE_RADIUS, i * step, 0.0)) for i in range(8)]
    H = [add(polar(GIRDLE_RADIUS, i * step + half, 0.0)) for i in range(8)]
    # Lower-girdle tips L[i] at azimuth i*45 + 22.5 deg, in the planes of mains i and i+1:
    # y = (x' - R) tan(pavilion angle).
    low_r = (1.0 - LOWER_GIRDLE_FRACTION) * GIRDLE_RADIUS
    low_y = (low_r * math.cos(half) - GIRDLE_RADIUS) * tan_p
    L = [add(polar(low_r, i * step + half, low_y)) for i in range(8)]
    C = add((0.0, -pavilion_depth, 0.0))

    tris = []
    facets = []

    def facet(*triangles):
        first = len(tris)
        tris.extend(triangles)
        facets.append(list(range(first, len(tris))))

    n = lambda i: (i + 1) % 8
    p = lambda i: (i - 1) % 8
    # Every triangle is listed counter-clockwise as seen from outside the gem (azimuth, and so
    # the index i, increases counter-clockwise seen from above); main() checks this.
    facet(*[(T[0], T[k], T[k + 1]) for k in range(1, 7)])          # table
    for i in range(8):
        facet((T[i], S[i], T[n(i)]))                               # star
        facet((T[i], S[p(i)], G[i]), (T[i], G[i], S[i]))           # bezel (kite)
        facet((S[i], G[i], H[i]))                                  # upper girdle
        facet((S[i], H[i], G[n(i)]))                               # upper girdle
        facet((G[i], L[p(i)], C), (G[i], C, L[i]))                 # pavilion main (kite)
        facet((G[i], L[i], H[i]))                                  # lower girdle
        facet((H[i], L[i], G[n(i)]))                               # lower girdle
    dims = {"crown_height": crown_height, "pavilion_depth": pavilion_depth,
            "star": (star_r, star_y), "lower_girdle": (low_r, low_y)}
    return verts, tris, facets, dims


def make_torus():
    verts = []
    nu, nv = TORUS_SEGMENTS_MAJOR, TORUS_SEGMENTS_MINOR
    for i in range(nu):
        u = 2.0 * math.pi * i / nu
        for j in range(nv):
            v = 2.0 * math.pi * j / nv
            ring = TORUS_MAJOR + TORUS_MINOR * math.cos(v)
            verts.append(polar(ring, u, TORUS_MINOR * math.sin(v)))
    idx = lambda i, j: (i % nu) * nv + (j % nv)
    tris = []
    for i in range(nu):
        for j in range(nv):
            a, b, c, d = idx(i, j), idx(i + 1, j), idx(i + 1, j + 1), idx(i, j + 1)
            # u grows counter-clockwise seen from above and v from the outer equator upwards,
            # so (du, dv) is counter-clockwise seen from outside the tube.
            tris.append((a, b, c))
            tris.append((a, c, d))
    return verts, tris


# --- PLY -------------------------------------------------------------------------------------

def write_ply(path, verts, tris, comments):
    header = ["ply", "format binary_little_endian 1.0"]
    header += ["comment " + c for c in comments]
    header += ["element vertex %d" % len(verts), "property float x", "property float y",
               "property float z", "element face %d" % len(tris),
               "property list uchar int vertex_indices", "end_header"]
    data = bytearray(("\n".join(header) + "\n").encode("ascii"))
    for v in verts:
        data += struct.pack("<3f", *v)
    for t in tris:
        data += struct.pack("<B3i", 3, *t)
    with open(path, "wb") as f:
        f.write(data)


def read_ply(path):
    """Reads back exactly the layout write_ply produces (vertices as float32)."""
    with open(path, "rb") as f:
        data = f.read()
    end = data.index(b"end_header\n") + len(b"end_header\n")
    header = data[:end].decode("ascii").split("\n")
    if header[0] != "ply" or header[1] != "format binary_little_endian 1.0":
        raise Check("%s: not a binary little-endian PLY" % path)
    nv = nf = None
    for line in header:
        w = line.split()
        if w[:2] == ["element", "vertex"]:
            nv = int(w[2])
        elif w[:2] == ["element", "face"]:
            nf = int(w[2])
    verts = [struct.unpack_from("<3f", data, end + 12 * k) for k in range(nv)]
    off = end + 12 * nv
    tris = []
    for k in range(nf):
        count, a, b, c = struct.unpack_from("<B3i", data, off + 13 * k)
        if count != 3:
            raise Check("%s: face %d has %d corners" % (path, k, count))
        tris.append((a, b, c))
    if off + 13 * nf != len(data):
        raise Check("%s: %d trailing bytes" % (path, len(data) - off - 13 * nf))
    return verts, tris


# --- checks ----------------------------------------------------------------------------------

class Check(Exception):
    pass


def check_closed_and_oriented(name, verts, tris):
    """Every edge in exactly two triangles, once in each direction (so the winding is
    consistent); every vertex used; no repeated corner; no degenerate triangle."""
    directed = {}
    used = set()
    scale = max(max(abs(c) for c in v) for v in verts)
    min_area = 1e-7 * scale * scale
    for k, (a, b, c) in enumerate(tris):
        for i in (a, b, c):
            if not 0 <= i < len(verts):
                raise Check("%s: triangle %d has index %d out of range" % (name, k, i))
        if len({a, b, c}) != 3:
            raise Check("%s: triangle %d repeats a corner: %s" % (name, k, (a, b, c)))
        area = 0.5 * norm(cross(sub(verts[b], verts[a]), sub(verts[c], verts[a])))
        if not area > min_area:
            raise Check("%s: triangle %d is degenerate (area %g)" % (name, k, area))
        for e in ((a, b), (b, c), (c, a)):
            if e in directed:
                raise Check("%s: directed edge %s used by triangles %d and %d (inconsistent "
                            "winding or a non-manifold edge)" % (name, e, directed[e], k))
            directed[e] = k
        used.update((a, b, c))
    for (a, b), k in directed.items():
        if (b, a) not in directed:
            raise Check("%s: edge %s of triangle %d is a border (mesh not closed)"
                        % (name, (a, b), k))
    if len(used) != len(verts):
        raise Check("%s: %d unused vertices" % (name, len(verts) - len(used)))
    # Closed: V - E + F = 2 - 2g; report the genus.
    edges = len(directed) // 2
    return (2 - (len(verts) - edges + len(tris))) // 2


def volume_and_centroid(verts, tris):
    vol = 0.0
    cen = [0.0, 0.0, 0.0]
    for a, b, c in tris:
        pa, pb, pc = verts[a], verts[b], verts[c]
        v6 = dot(pa, cross(pb, pc))
        vol += v6
        for i in range(3):
            cen[i] += v6 * (pa[i] + pb[i] + pc[i])
    return vol / 6.0, tuple(x / (4.0 * vol) for x in cen)


def normal(verts, t):
    a, b, c = (verts[i] for i in t)
    n = cross(sub(b, a), sub(c, a))
    return tuple(x / norm(n) for x in n)


def face_centroid(verts, t):
    return tuple(sum(verts[i][k] for i in t) / 3.0 for k in range(3))


def bbox(verts):
    return ([min(v[k] for v in verts) for k in range(3)],
            [max(v[k] for v in verts) for k in range(3)])


def check_gem(name, verts, tris, facets):
    genus = check_closed_and_oriented(name, verts, tris)
    if genus != 0:
        raise Check("%s: genus %d, expected a sphere-like solid" % (name, genus))
    vol, cen = volume_and_centroid(verts, tris)
    if not vol > 0:
        raise Check("%s: signed volume %g is not positive (wound inward)" % (name, vol))
    for k, t in enumerate(tris):
        if dot(normal(verts, t), sub(face_centroid(verts, t), cen)) <= 0:
            raise Check("%s: triangle %d faces the centroid (wound inward)" % (name, k))
    # Flat facets: all triangles of a facet share one plane; different facets differ.
    planes = []
    for f in facets:
        n0 = normal(verts, tris[f[0]])
        d0 = dot(n0, verts[tris[f[0]][0]])
        for k in f:
            for i in tris[k]:
                if abs(dot(n0, verts[i]) - d0) > 1e-6:
                    raise Check("%s: facet of triangles %s is not flat (vertex %d off by %g)"
                                % (name, f, i, dot(n0, verts[i]) - d0))
        planes.append((n0, d0))
    for i in range(len(planes)):
        for j in range(i):
            if dot(planes[i][0], planes[j][0]) > 1 - 1e-9:
                raise Check("%s: facets %d and %d are coplanar" % (name, i, j))
    # Convex: every vertex on or inside every facet plane.
    for k, (n0, d0) in enumerate(planes):
        worst = max(dot(n0, v) - d0 for v in verts)
        if worst > 1e-6:
            raise Check("%s: facet %d is not on the convex hull (a vertex %g outside)"
                        % (name, k, worst))
    return vol, cen


def check_torus(name, verts, tris):
    genus = check_closed_and_oriented(name, verts, tris)
    if genus != 1:
        raise Check("%s: genus %d, expected 1" % (name, genus))
    vol, _ = volume_and_centroid(verts, tris)
    if not vol > 0:
        raise Check("%s: signed volume %g is not positive (wound inward)" % (name, vol))
    for k, t in enumerate(tris):
        c = face_centroid(verts, t)
        rxz = math.hypot(c[0], c[2])
        tube = (TORUS_MAJOR * c[0] / rxz, 0.0, TORUS_MAJOR * c[2] / rxz)
        if dot(normal(verts, t), sub(c, tube)) <= 0:
            raise Check("%s: triangle %d faces the tube centre (wound inward)" % (name, k))
    exact = 2.0 * math.pi ** 2 * TORUS_MAJOR * TORUS_MINOR ** 2
    return vol, exact


def fmt(v):
    return "[" + ", ".join("%.4f" % x for x in v) + "]"


def main(argv):
    here = os.path.dirname(os.path.abspath(__file__))
    outdir = argv[1] if len(argv) > 1 else os.path.join(here, "..", "scenes", "models")
    outdir = os.path.normpath(outdir)
    os.makedirs(outdir, exist_ok=True)

    # Each file is written under a temporary name, read back and checked, and only then put
    # in place, so a failed check leaves no bad mesh behind.
    gem_path = os.path.join(outdir, "polyhedron.ply")
    torus_path = os.path.join(outdir, "torus.ply")
    gem_tmp, torus_tmp = gem_path + ".tmp", torus_path + ".tmp"
    verts, tris, facets, dims = make_gem()
    write_ply(gem_tmp, verts, tris, [
        "tristim scripts/make_meshes.py: round-brilliant gem, %d flat facets" % len(facets),
        "girdle 16-gon circumradius %g in y = 0; table up (+y) at y = %.4f; culet at y = %.4f"
        % (GIRDLE_RADIUS, dims["crown_height"], -dims["pavilion_depth"]),
        "table %g%%, crown %g deg, pavilion %g deg, star %g%%, lower girdle %g%%"
        % (200 * TABLE_RADIUS, CROWN_ANGLE, PAVILION_ANGLE, 100 * STAR_FRACTION,
           100 * LOWER_GIRDLE_FRACTION)])
    tv, tt = make_torus()
    write_ply(torus_tmp, tv, tt, [
        "tristim scripts/make_meshes.py: torus, major radius %g, minor radius %g, axis +y, "
        "%d x %d segments" % (TORUS_MAJOR, TORUS_MINOR, TORUS_SEGMENTS_MAJOR,
                              TORUS_SEGMENTS_MINOR)])

    try:
        verts, tris = read_ply(gem_tmp)
        vol, cen = check_gem(gem_path, verts, tris, facets)
        lo, hi = bbox(verts)
        print("%s: %d vertices, %d triangles, %d flat facets (convex, closed, outward)"
              % (gem_path, len(verts), len(tris), len(facets)))
        print("  bbox %s .. %s; volume %.5f; centroid %s" % (fmt(lo), fmt(hi), vol, fmt(cen)))
        print("  girdle diameter %.4f across corners, %.4f across flats; crown height %.4f, "
              "pavilion depth %.4f, total height %.4f"
              % (2 * GIRDLE_RADIUS, 2 * GIRDLE_RADIUS * math.cos(math.pi / 16),
                 dims["crown_height"], dims["pavilion_depth"],
                 dims["crown_height"] + dims["pavilion_depth"]))
        print("  table octagon circumradius %.4f (56%% of the diameter); star tips r %.4f "
              "y %.4f; lower-girdle tips r %.4f y %.4f"
              % (TABLE_RADIUS, dims["star"][0], dims["star"][1], dims["lower_girdle"][0],
                 dims["lower_girdle"][1]))
        verts, tris = read_ply(torus_tmp)
        vol, exact = check_torus(torus_path, verts, tris)
        lo, hi = bbox(verts)
        print("%s: %d vertices, %d triangles (genus 1, closed, outward)"
              % (torus_path, len(verts), len(tris)))
        print("  bbox %s .. %s; volume %.5f (smooth torus %.5f)" % (fmt(lo), fmt(hi), vol, exact))
    except Check as e:
        for tmp in (gem_tmp, torus_tmp):
            os.remove(tmp)
        print("make_meshes.py: error: %s" % e, file=sys.stderr)
        return 1
    os.replace(gem_tmp, gem_path)
    os.replace(torus_tmp, torus_path)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
