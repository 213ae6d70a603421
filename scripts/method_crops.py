#!/usr/bin/env python3
"""The README's method picture: one crop of the default demo rendered by every P-NDF method
(and brute force), tiled 4 × 2 into one PNG.

    cargo build --release && python3 scripts/method_crops.py [OUT.png]

Order, left to right and top to bottom: brute force (`--method reference`, 256 rays per
pixel), exact, auto, lod, smooth, yan14, yan16, wu25. Default output:
docs/images/methods.png. Needs only Python 3 (the PNGs are read and written with zlib).
"""
import os
import struct
import subprocess
import sys
import tempfile
import zlib

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
GLINTS = os.path.join(ROOT, "target", "release", "glints")
CROP = (300, 240, 480, 375)  # x0, y0, x1, y1 of the 800×600 demo: plate glints, flake sphere
METHODS = ["reference", "exact", "auto", "lod", "smooth", "yan14", "yan16", "wu25"]
COLUMNS = 4


def read_png(path):
    data = open(path, "rb").read()
    assert data[:8] == b"\x89PNG\r\n\x1a\n", path
    pos, idat, width, height, channels = 8, b"", 0, 0, 0
    while pos < len(data):
        (length,) = struct.unpack(">I", data[pos : pos + 4])
        kind, body = data[pos + 4 : pos + 8], data[pos + 8 : pos + 8 + length]
        pos += 12 + length
        if kind == b"IHDR":
            width, height, depth, colour = struct.unpack(">IIBB", body[:10])
            assert depth == 8 and colour in (2, 6), (path, depth, colour)
            channels = 3 if colour == 2 else 4
        elif kind == b"IDAT":
            idat += body
    raw, stride = zlib.decompress(idat), width * channels
    rows, prev = [], bytearray(stride)
    for y in range(height):
        f, line = raw[y * (stride + 1)], bytearray(raw[y * (stride + 1) + 1 : (y + 1) * (stride + 1)])
        for i in range(stride):
            a = line[i - channels] if i >= channels else 0
            b, c = prev[i], prev[i - channels] if i >= channels else 0
            if f == 1:
                line[i] = (line[i] + a) & 255
            elif f == 2:
                line[i] = (line[i] + b) & 255
            elif f == 3:
                line[i] = (line[i] + (a + b) // 2) & 255
            elif f == 4:
                p = a + b - c
                pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
                line[i] = (line[i] + (a if pa <= pb and pa <= pc else b if pb <= pc else c)) & 255
        rows.append(bytes(line if channels == 3 else bytearray(v for k, v in enumerate(line) if k % 4 != 3)))
        prev = line
    return width, height, rows


def write_png(path, width, height, rows):
    def chunk(kind, body):
        return struct.pack(">I", len(body)) + kind + body + struct.pack(">I", zlib.crc32(kind + body))

    raw = b"".join(b"\x00" + r for r in rows)
    with open(path, "wb") as f:
        f.write(b"\x89PNG\r\n\x1a\n")
        f.write(chunk(b"IHDR", struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0)))
        f.write(chunk(b"IDAT", zlib.compress(raw, 9)))
        f.write(chunk(b"IEND", b""))


def main():
    out = sys.argv[1] if len(sys.argv) > 1 else os.path.join(ROOT, "docs", "images", "methods.png")
    crop = ",".join(map(str, CROP))
    tiles = []
    with tempfile.TemporaryDirectory() as tmp:
        for m in METHODS:
            png = os.path.join(tmp, m + ".png")
            cmd = [GLINTS, "render", "--quiet", "--method", m, "--crop", crop,
                   "-o", os.path.join(tmp, m + ".exr"), "--png", png]
            print(" ".join(cmd[1:]), flush=True)
            subprocess.run(cmd, check=True)
            tiles.append(read_png(png))
    w, h = tiles[0][0], tiles[0][1]
    rows_out = []
    for r in range(0, len(tiles), COLUMNS):
        group = tiles[r : r + COLUMNS]
        for y in range(h):
            rows_out.append(b"".join(t[2][y] for t in group))
    write_png(out, w * COLUMNS, h * ((len(tiles) + COLUMNS - 1) // COLUMNS), rows_out)
    print(out)


if __name__ == "__main__":
    main()
