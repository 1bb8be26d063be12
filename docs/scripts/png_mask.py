#!/usr/bin/env python3
"""png_mask.py IN.png OUT.exr: a one-channel (R) float EXR, uncompressed, that is 1 where the PNG's red channel is
above half and 0 elsewhere: `bounce diff --mask` reads its first channel. Made from the preview of an unlit mask
render (gltf_spheres.py --mask K), so the mask is exactly the pixels the renderer gives that object. Standard
library only (8-bit RGB/RGBA PNG, non-interlaced)."""
import struct, sys, zlib


def read_png(path):
    with open(path, "rb") as f:
        b = f.read()
    assert b[:8] == b"\x89PNG\r\n\x1a\n", "not a PNG"
    i, idat = 8, b""
    while i < len(b):
        n, t = struct.unpack(">I4s", b[i:i + 8])
        d = b[i + 8:i + 8 + n]
        if t == b"IHDR":
            w, h, depth, ctype, _, _, inter = struct.unpack(">IIBBBBB", d)
            assert depth == 8 and ctype in (2, 6) and inter == 0, "8-bit RGB(A) non-interlaced only"
        elif t == b"IDAT":
            idat += d
        i += 12 + n
    bpp = 3 if ctype == 2 else 4
    raw, stride, rows, prev = zlib.decompress(idat), w * bpp, [], bytearray(w * bpp)
    for y in range(h):
        ft, line = raw[y * (stride + 1)], bytearray(raw[y * (stride + 1) + 1:(y + 1) * (stride + 1)])
        for x in range(stride):
            a = line[x - bpp] if x >= bpp else 0
            c = prev[x - bpp] if x >= bpp else 0
            up = prev[x]
            if ft == 1: line[x] = (line[x] + a) & 255
            elif ft == 2: line[x] = (line[x] + up) & 255
            elif ft == 3: line[x] = (line[x] + (a + up) // 2) & 255
            elif ft == 4:
                p = a + up - c
                pa, pb, pc = abs(p - a), abs(p - up), abs(p - c)
                line[x] = (line[x] + (a if pa <= pb and pa <= pc else up if pb <= pc else c)) & 255
        rows.append([line[x * bpp] for x in range(w)])
        prev = line
    return w, h, rows


def attr(name, typ, data):
    return name.encode() + b"\0" + typ.encode() + b"\0" + struct.pack("<i", len(data)) + data


def write_exr(path, w, h, rows):
    hdr = b"\x76\x2f\x31\x01" + struct.pack("<i", 2)
    hdr += attr("channels", "chlist", b"R\0" + struct.pack("<iB3xii", 2, 0, 1, 1) + b"\0")
    hdr += attr("compression", "compression", b"\0")
    hdr += attr("dataWindow", "box2i", struct.pack("<4i", 0, 0, w - 1, h - 1))
    hdr += attr("displayWindow", "box2i", struct.pack("<4i", 0, 0, w - 1, h - 1))
    hdr += attr("lineOrder", "lineOrder", b"\0")
    hdr += attr("pixelAspectRatio", "float", struct.pack("<f", 1))
    hdr += attr("screenWindowCenter", "v2f", struct.pack("<2f", 0, 0))
    hdr += attr("screenWindowWidth", "float", struct.pack("<f", 1)) + b"\0"
    start = len(hdr) + 8 * h
    lines = [struct.pack("<ii", y, 4 * w) + struct.pack("<%df" % w, *[1.0 if v > 127 else 0.0 for v in rows[y]]) for y in range(h)]
    offs, o = [], start
    for l in lines:
        offs.append(o)
        o += len(l)
    with open(path, "wb") as f:
        f.write(hdr + struct.pack("<%dQ" % h, *offs) + b"".join(lines))


if __name__ == "__main__":
    w, h, rows = read_png(sys.argv[1])
    write_exr(sys.argv[2], w, h, rows)
    print("%s: %d of %d pixels" % (sys.argv[2], sum(v > 127 for r in rows for v in r), w * h))
