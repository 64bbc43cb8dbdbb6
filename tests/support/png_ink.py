#!/usr/bin/env python3
"""The ink on a PNG screenshot, for the report's browser test: decodes an 8-bit RGB or RGBA PNG
(the PNG specification, W3C 2003: zlib IDAT, the five row filters) and prints two shares of its
pixels: those that are not white (anything drawn), and those with a colour (a plot's series,
not the black and grey of text and axes).

    png_ink.py FILE.png     ->  "ink 0.0834 colour 0.0121"
"""
import struct
import sys
import zlib


def pixels(path):
    data = open(path, "rb").read()
    assert data[:8] == b"\x89PNG\r\n\x1a\n", "not a PNG"
    at, idat, width = 8, b"", 0
    while at < len(data):
        n, kind = struct.unpack(">I4s", data[at:at + 8])
        body = data[at + 8:at + 8 + n]
        if kind == b"IHDR":
            width, height, depth, colour = struct.unpack(">IIBB", body[:10])
            assert depth == 8 and colour in (2, 6), "8-bit RGB or RGBA only"
            bpp = 3 if colour == 2 else 4
        elif kind == b"IDAT":
            idat += body
        at += 12 + n
    raw = zlib.decompress(idat)
    stride = width * bpp
    prev = bytearray(stride)
    for y in range(height):
        f = raw[y * (stride + 1)]
        line = bytearray(raw[y * (stride + 1) + 1:(y + 1) * (stride + 1)])
        for i in range(stride):
            a = line[i - bpp] if i >= bpp else 0
            b = prev[i]
            c = prev[i - bpp] if i >= bpp else 0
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
        yield from (line[i:i + 3] for i in range(0, stride, bpp))
        prev = line


def main():
    total = ink = colour = 0
    for r, g, b in pixels(sys.argv[1]):
        total += 1
        if min(r, g, b) < 235:
            ink += 1
        if max(r, g, b) - min(r, g, b) > 60:
            colour += 1
    print(f"ink {ink / total:.4f} colour {colour / total:.4f}")


if __name__ == "__main__":
    main()
