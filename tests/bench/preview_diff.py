#!/usr/bin/env python3
"""Compares two sets of `onav-dataset preview` views of the same scenes and poses: the RGB
views' per-channel difference (mean absolute, RMS, the share off by more than 16 of 255, per
view), and whether the depth and semantic views are byte-identical. Used to measure what a
renderer change does to what the agent sees (docs/BENCHMARKS.md, "generated houses, baked").

    tests/bench/preview_diff.py BEFORE_DIR AFTER_DIR

Each directory holds one sub-directory per scene, as `onav-dataset preview --out` writes it,
under the same names in both. Plain Python (zlib): 8-bit RGB PNGs, not interlaced."""
import glob
import os
import struct
import sys
import zlib


def read_png(path):
    data = open(path, 'rb').read()
    if data[:8] != b'\x89PNG\r\n\x1a\n':
        sys.exit(f'{path}: not a PNG')
    i, idat, width, height = 8, b'', 0, 0
    while i < len(data):
        n, kind = struct.unpack('>I4s', data[i:i + 8])
        chunk = data[i + 8:i + 8 + n]
        i += 12 + n
        if kind == b'IHDR':
            width, height, depth, colour, _, _, interlace = struct.unpack('>IIBBBBB', chunk)
            if depth != 8 or colour != 2 or interlace:
                sys.exit(f'{path}: not 8-bit RGB without interlacing')
        elif kind == b'IDAT':
            idat += chunk
    raw, bpp, stride = zlib.decompress(idat), 3, width * 3
    out, prev, p = bytearray(height * stride), bytearray(stride), 0
    for y in range(height):
        kind, line = raw[p], bytearray(raw[p + 1:p + 1 + stride])
        p += 1 + stride
        for x in range(stride):
            a = line[x - bpp] if x >= bpp else 0
            b = prev[x]
            c = prev[x - bpp] if x >= bpp else 0
            if kind == 1:
                line[x] = (line[x] + a) & 255
            elif kind == 2:
                line[x] = (line[x] + b) & 255
            elif kind == 3:
                line[x] = (line[x] + (a + b) // 2) & 255
            elif kind == 4:
                pa, pb, pc = abs(b - c), abs(a - c), abs(a + b - 2 * c)
                line[x] = (line[x] + (a if pa <= pb and pa <= pc else b if pb <= pc else c)) & 255
        out[y * stride:(y + 1) * stride] = line
        prev = line
    return out


def main():
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    before, after = sys.argv[1], sys.argv[2]
    views = sorted(glob.glob(os.path.join(before, '*', '*_rgb.png')))
    if not views:
        sys.exit(f'{before}: no */*_rgb.png views')
    total = squares = off = count = 0
    per_view = []
    for path in views:
        other = os.path.join(after, os.path.relpath(path, before))
        a, b = read_png(path), read_png(other)
        if len(a) != len(b):
            sys.exit(f'{path} and {other}: different sizes')
        d = [abs(x - y) for x, y in zip(a, b)]
        total += sum(d)
        squares += sum(v * v for v in d)
        off += sum(1 for v in d if v > 16)
        count += len(d)
        per_view.append((sum(d) / len(d), os.path.relpath(path, before)))
        for kind in ('depth', 'sem'):
            p = path[:-len('_rgb.png')] + f'_{kind}.png'
            q = other[:-len('_rgb.png')] + f'_{kind}.png'
            if open(p, 'rb').read() != open(q, 'rb').read():
                print(f'{os.path.relpath(p, before)}: differs')
    print(f'{len(views)} views: mean absolute difference {total / count:.2f} of 255 a channel, '
          f'RMS {(squares / count) ** 0.5:.2f}, {100 * off / count:.1f} % of channel values off by more than 16')
    for mean, name in sorted(per_view, reverse=True)[:3]:
        print(f'  {name}: {mean:.1f}')


main()
