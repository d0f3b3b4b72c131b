"""Read the X, Y and Z channels of a tristim OpenEXR image with Python 3's standard library.

    from exr import read_xyz
    width, height, xyz = read_xyz("out/image.exr")   # xyz[3 * (y * width + x) + c], floats
    attrs = read_attributes("out/image.exr")        # {"tristim.spp": "64", ...}: the strings

Reads what tristim writes (src/image_exr.c): a scanline image with FLOAT X, Y, Z channels (and
HALF R, G, B, skipped), compressed with NONE, ZIPS or ZIP. Anything else raises ValueError
with what was found. For scripts only: the build and the renderer never use it.
"""
import struct
import zlib

_COMPRESSION_LINES = {0: 1, 2: 1, 3: 16}   # NONE, ZIPS, ZIP: scanlines per chunk
_TYPE_SIZE = {0: 4, 1: 2, 2: 4}            # UINT, HALF, FLOAT


def _header(data):
    if data[:4] != b"\x76\x2f\x31\x01":
        raise ValueError("not an OpenEXR file")
    if struct.unpack_from("<I", data, 4)[0] & 0x1e00:
        raise ValueError("tiled, deep or multi-part EXR: only scanline images are read")
    pos, attrs = 8, {}
    while data[pos] != 0:
        name_end = data.index(b"\0", pos)
        type_end = data.index(b"\0", name_end + 1)
        name = data[pos:name_end].decode()
        kind = data[name_end + 1:type_end].decode()
        size = struct.unpack_from("<i", data, type_end + 1)[0]
        attrs[name] = (kind, data[type_end + 5:type_end + 5 + size])
        pos = type_end + 5 + size
    return attrs, pos + 1


def _channels(raw):
    out, pos = [], 0
    while raw[pos] != 0:
        end = raw.index(b"\0", pos)
        pixel_type = struct.unpack_from("<i", raw, end + 1)[0]
        out.append((raw[pos:end].decode(), pixel_type))
        pos = end + 1 + 16
    return out


def _unzip(block, expected):
    """EXR ZIP: zlib, then the byte predictor, then de-interleaving of the two halves."""
    t = bytearray(zlib.decompress(block))
    if len(t) != expected:
        raise ValueError("a chunk decompresses to %d bytes, expected %d" % (len(t), expected))
    for i in range(1, len(t)):
        t[i] = (t[i - 1] + t[i] - 128) & 0xff
    half = (len(t) + 1) // 2
    out = bytearray(len(t))
    out[0::2] = t[:half]
    out[1::2] = t[half:]
    return bytes(out)


def read_attributes(path):
    """The header's string attributes (tristim.* among them), name -> text."""
    with open(path, "rb") as f:
        data = f.read(1 << 16)
    attrs, _ = _header(data)
    return {name: value.decode() for name, (kind, value) in attrs.items() if kind == "string"}


def read_xyz(path):
    """(width, height, list of 3 * width * height floats: X, Y, Z per pixel, rows top down)."""
    with open(path, "rb") as f:
        data = f.read()
    attrs, pos = _header(data)
    compression = attrs["compression"][1][0]
    if compression not in _COMPRESSION_LINES:
        raise ValueError("%s: compression %d; tristim writes ZIP" % (path, compression))
    x0, y0, x1, y1 = struct.unpack("<4i", attrs["dataWindow"][1])
    width, height = x1 - x0 + 1, y1 - y0 + 1
    channels = _channels(attrs["channels"][1])
    names = [c[0] for c in channels]
    for c in "XYZ":
        if c not in names or channels[names.index(c)][1] != 2:
            raise ValueError("%s: no FLOAT channel %s" % (path, c))
    lines = _COMPRESSION_LINES[compression]
    chunks = (height + lines - 1) // lines
    offsets = struct.unpack_from("<%dQ" % chunks, data, pos)
    xyz = [0.0] * (3 * width * height)
    line_bytes = sum(_TYPE_SIZE[t] for _, t in channels) * width
    for offset in offsets:
        y, size = struct.unpack_from("<ii", data, offset)
        y -= y0
        count = min(lines, height - y)
        block = data[offset + 8:offset + 8 + size]
        expected = line_bytes * count
        if size < expected:
            block = _unzip(block, expected)
        for row in range(count):
            base = row * line_bytes
            for name, pixel_type in channels:
                n = _TYPE_SIZE[pixel_type] * width
                if name in "XYZ" and len(name) == 1:
                    c = "XYZ".index(name)
                    values = struct.unpack_from("<%df" % width, block, base)
                    start = 3 * (y + row) * width + c
                    xyz[start:start + 3 * width:3] = values
                base += n
    return width, height, xyz
