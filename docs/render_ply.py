#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
"""Renders a coloured PLY (vertices with red/green/blue, triangles, edges) to
PNG by orthographic projection with a z-buffer: triangles flat-shaded, edges
as lines, lone vertices as dots. Standard library only (no numpy).

    python3 docs/render_ply.py FEATURES.ply OUT.png [--size 700] [--azimuth 35]
                               [--elevation 30] [--views 2]

Used for the feature pictures of docs/perception.md (the paper's Fig. 17).
"""
import argparse
import math
import struct
import sys
import zlib

TYPES = {"char": "b", "int8": "b", "uchar": "B", "uint8": "B", "short": "h", "int16": "h",
         "ushort": "H", "uint16": "H", "int": "i", "int32": "i", "uint": "I", "uint32": "I",
         "float": "f", "float32": "f", "double": "d", "float64": "d"}


def read_ply(path):
    data = open(path, "rb").read()
    end = data.index(b"end_header\n") + len(b"end_header\n")
    header = data[:end].decode("ascii").splitlines()
    fmt = None
    elements = []
    for line in header:
        t = line.split()
        if not t:
            continue
        if t[0] == "format":
            fmt = t[1]
        elif t[0] == "element":
            elements.append([t[1], int(t[2]), []])
        elif t[0] == "property":
            if t[1] == "list":
                elements[-1][2].append((t[4], TYPES[t[2]], TYPES[t[3]]))
            else:
                elements[-1][2].append((t[2], TYPES[t[1]], None))
    out = {}
    if fmt == "ascii":
        tokens = data[end:].split()
        pos = 0
        for name, count, props in elements:
            rows = []
            for _ in range(count):
                row = {}
                for pname, ptype, vtype in props:
                    if vtype is None:
                        row[pname] = float(tokens[pos]); pos += 1
                    else:
                        n = int(tokens[pos]); pos += 1
                        row[pname] = [float(x) for x in tokens[pos:pos + n]]; pos += n
                rows.append(row)
            out[name] = rows
    else:
        pos = end
        for name, count, props in elements:
            rows = []
            simple = all(v is None for _, _, v in props)
            if simple:
                f = "<" + "".join(p for _, p, _ in props)
                size = struct.calcsize(f)
                names = [n for n, _, _ in props]
                for _ in range(count):
                    rows.append(dict(zip(names, struct.unpack_from(f, data, pos))))
                    pos += size
            else:
                for _ in range(count):
                    row = {}
                    for pname, ptype, vtype in props:
                        if vtype is None:
                            (row[pname],) = struct.unpack_from("<" + ptype, data, pos)
                            pos += struct.calcsize(ptype)
                        else:
                            (n,) = struct.unpack_from("<" + ptype, data, pos)
                            pos += struct.calcsize(ptype)
                            row[pname] = list(struct.unpack_from("<%d%s" % (n, vtype), data, pos))
                            pos += n * struct.calcsize(vtype)
                    rows.append(row)
            out[name] = rows
    return out


def write_png(path, w, h, rgb):
    raw = b"".join(b"\x00" + bytes(rgb[y * w * 3:(y + 1) * w * 3]) for y in range(h))

    def chunk(tag, body):
        return struct.pack(">I", len(body)) + tag + body + struct.pack(">I", zlib.crc32(tag + body) & 0xFFFFFFFF)

    png = b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0))
    png += chunk(b"IDAT", zlib.compress(raw, 6)) + chunk(b"IEND", b"")
    open(path, "wb").write(png)


def render(ply, size, azimuth, elevation, splat=0.003, cull=True):
    verts = ply.get("vertex", [])
    faces = ply.get("face", [])
    edges = ply.get("edge", [])
    az, el = math.radians(azimuth), math.radians(elevation)
    # Camera basis: view direction d (towards the scene), right r, up u.
    d = (-math.cos(el) * math.cos(az), -math.cos(el) * math.sin(az), -math.sin(el))
    r = (-math.sin(az), math.cos(az), 0.0)
    u = (d[1] * r[2] - d[2] * r[1], d[2] * r[0] - d[0] * r[2], d[0] * r[1] - d[1] * r[0])
    u = tuple(-x for x in u)
    P = []
    for v in verts:
        p = (v["x"], v["y"], v["z"])
        P.append((sum(a * b for a, b in zip(p, r)), sum(a * b for a, b in zip(p, u)),
                  sum(a * b for a, b in zip(p, d))))
    if not P:
        return [255] * (size * size * 3)
    xs = [p[0] for p in P]; ys = [p[1] for p in P]
    span = max(max(xs) - min(xs), max(ys) - min(ys)) or 1.0
    scale = 0.9 * size / span
    cx = 0.5 * (max(xs) + min(xs)); cy = 0.5 * (max(ys) + min(ys))
    S = [((p[0] - cx) * scale + size / 2, size / 2 - (p[1] - cy) * scale, p[2]) for p in P]
    C = [(int(v.get("red", 200)), int(v.get("green", 200)), int(v.get("blue", 200))) for v in verts]
    zbuf = [float("inf")] * (size * size)
    img = [255] * (size * size * 3)

    def put(x, y, z, c):
        if 0 <= x < size and 0 <= y < size:
            k = y * size + x
            if z < zbuf[k]:
                zbuf[k] = z
                img[3 * k:3 * k + 3] = c

    used = [False] * len(verts)
    for f in faces:
        idx = f["vertex_indices"]
        for t in range(1, len(idx) - 1):
            a, b, c = S[idx[0]], S[idx[t]], S[idx[t + 1]]
            for i in (idx[0], idx[t], idx[t + 1]):
                used[i] = True
            # Shade by the 3D normal against the view direction.
            pa, pb, pc = P[idx[0]], P[idx[t]], P[idx[t + 1]]
            e1 = [pb[i] - pa[i] for i in range(3)]; e2 = [pc[i] - pa[i] for i in range(3)]
            n = (e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2], e1[0] * e2[1] - e1[1] * e2[0])
            nl = math.sqrt(sum(x * x for x in n)) or 1.0
            # Triangles are wound counter-clockwise around their outward
            # normal. (r, u, d) is left-handed, so this cross product is minus
            # the true normal: the face looks at the viewer when n[2] > 0.
            if cull and n[2] < 0:
                continue
            shade = 0.45 + 0.55 * abs(n[2]) / nl
            col = [int(min(255, ch * shade)) for ch in C[idx[0]]]
            x0 = max(int(min(a[0], b[0], c[0])), 0); x1 = min(int(max(a[0], b[0], c[0])) + 1, size - 1)
            y0 = max(int(min(a[1], b[1], c[1])), 0); y1 = min(int(max(a[1], b[1], c[1])) + 1, size - 1)
            den = (b[1] - c[1]) * (a[0] - c[0]) + (c[0] - b[0]) * (a[1] - c[1])
            if abs(den) < 1e-12:
                continue
            for y in range(y0, y1 + 1):
                for x in range(x0, x1 + 1):
                    w0 = ((b[1] - c[1]) * (x + 0.5 - c[0]) + (c[0] - b[0]) * (y + 0.5 - c[1])) / den
                    w1 = ((c[1] - a[1]) * (x + 0.5 - c[0]) + (a[0] - c[0]) * (y + 0.5 - c[1])) / den
                    w2 = 1 - w0 - w1
                    if w0 >= -1e-9 and w1 >= -1e-9 and w2 >= -1e-9:
                        put(x, y, w0 * a[2] + w1 * b[2] + w2 * c[2], col)
    bias = 0.002 * span
    for e in edges:
        i, j = int(e["vertex1"]), int(e["vertex2"])
        used[i] = used[j] = True
        a, b = S[i], S[j]
        n = int(max(abs(b[0] - a[0]), abs(b[1] - a[1]))) + 1
        for k in range(n + 1):
            t = k / n
            x = a[0] + t * (b[0] - a[0]); y = a[1] + t * (b[1] - a[1]); z = a[2] + t * (b[2] - a[2]) - bias
            for dx in (0, 1):
                for dy in (0, 1):
                    put(int(x) + dx, int(y) + dy, z, list(C[i]))
    # Lone vertices (the cloud or sub-features) as opaque square splats of
    # `splat` metres, light, so the surface hides what lies behind it.
    half = max(1, int(0.5 * splat * scale))
    for i, s in enumerate(S):
        if not used[i]:
            col = [min(255, 90 + c) for c in C[i]]
            for dx in range(-half, half + 1):
                for dy in range(-half, half + 1):
                    put(int(s[0]) + dx, int(s[1]) + dy, s[2] + bias, col)
    return img


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("ply")
    ap.add_argument("png")
    ap.add_argument("--size", type=int, default=700)
    ap.add_argument("--azimuth", type=float, default=35.0)
    ap.add_argument("--elevation", type=float, default=30.0)
    ap.add_argument("--views", type=int, default=1, help="1, or 2 (second view from behind)")
    ap.add_argument("--splat", type=float, default=0.003, help="size of lone vertices, metres")
    ap.add_argument("--no-cull", action="store_true", help="draw back-facing triangles too")
    a = ap.parse_args()
    ply = read_ply(a.ply)
    img = render(ply, a.size, a.azimuth, a.elevation, a.splat, not a.no_cull)
    w = a.size
    if a.views == 2:
        img2 = render(ply, a.size, a.azimuth + 180.0, a.elevation, a.splat, not a.no_cull)
        rows = []
        for y in range(a.size):
            rows += img[y * a.size * 3:(y + 1) * a.size * 3] + [255] * 30 + img2[y * a.size * 3:(y + 1) * a.size * 3]
        img = rows
        w = 2 * a.size + 10
    write_png(a.png, w, a.size, img)


if __name__ == "__main__":
    sys.exit(main())
