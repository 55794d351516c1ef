#!/usr/bin/env python3
"""Writes a comb-shaped Labelme design (issue 12): one region `region-1` with N sawtooth teeth
(2 N + 3 vertices) over a 400 x 400 px gradient image, and a stroke `direction-1` along the
teeth. Usage: comb.py TEETH OUT.json (the PNG is written next to it as OUT.png)."""
import json, os, struct, sys, zlib

def png(path, w, h):
    rows = bytearray()
    for y in range(h):
        rows.append(0)
        for x in range(w):
            rows += bytes((40 + x * 200 // w, 60 + y * 180 // h, 120))
    def chunk(kind, data):
        c = struct.pack(">I", len(data)) + kind + data
        return c + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF)
    with open(path, "wb") as f:
        f.write(b"\x89PNG\r\n\x1a\n")
        f.write(chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0)))
        f.write(chunk(b"IDAT", zlib.compress(bytes(rows), 9)))
        f.write(chunk(b"IEND", b""))

def comb(teeth, size=400.0):
    pitch = size / teeth
    base, tip, bottom = 200.0, 0.0, size
    pts = []
    for i in range(teeth):
        pts.append([i * pitch, base])
        pts.append([i * pitch + pitch / 2, tip])
    pts += [[size, base], [size, bottom], [0.0, bottom]]
    return pts

def main():
    teeth, out = int(sys.argv[1]), sys.argv[2]
    stem = os.path.splitext(out)[0]
    png(stem + ".png", 400, 400)
    doc = {
        "version": "5.0.1", "flags": {},
        "shapes": [
            {"label": "region-1", "points": comb(teeth), "group_id": None,
             "shape_type": "polygon", "flags": {}},
            {"label": "direction-1", "points": [[50.0, 300.0], [350.0, 300.0]],
             "group_id": None, "shape_type": "line", "flags": {}},
        ],
        "imagePath": os.path.basename(stem + ".png"), "imageData": None,
        "imageHeight": 400, "imageWidth": 400,
    }
    with open(out, "w") as f:
        json.dump(doc, f)

main()
