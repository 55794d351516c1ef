#!/usr/bin/env python3
"""Two-colour gradient designs with known truth, for score.py --truth.

    gradients.py OUTDIR [--size 400] [--only NAME[,NAME...]]

Writes, for each of ramp, bands, arc, wave and vortex:

  NAME.png        the image (SIZE x SIZE px): one region whose pixel colour is the
                  linear-light blend (1 - t) c1 + t c2 of two 8-bit sRGB colours, encoded
                  back to sRGB and rounded; outside the region the background colour
  NAME.json       the Labelme 5 design: polygon `region-1` (a rounded square or a disc with
                  a margin), 5-10 two-point lines `direction-1`, imagePath NAME.png,
                  imageData null
  NAME.npz        the truth for score.py: `t` (share of c2, NaN outside the region), `dx`,
                  `dy` (unit true stitch direction, everywhere), `region` (1 inside, 0
                  outside), `s1` = [c1], `s2` = [c2] (uint8, one row per region)

The blend is in linear light, so `t` is both the tone score.py's `cov_mae` compares
against and the coverage of c2 that reproduces the pixel with threads c1, c2 (score.py's
`cov_mae_lin` assumes the held-out images' sRGB blend and is not the right figure here).
The background is ivory #FFFFF0, score.py's default fabric, so the 1 mm blur at the region's
edge mixes in the same colour on the render and on the image. Deterministic: no random
numbers.
"""
import argparse
import json
import math
import os

import numpy as np
from PIL import Image, ImageDraw, ImageFilter

BACKGROUND = (0xFF, 0xFF, 0xF0)


def hexrgb(h):
    h = h.lstrip("#")
    return tuple(int(h[i:i + 2], 16) for i in (0, 2, 4))


def lin(c):
    c = np.asarray(c, float)
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)


def enc(c):
    c = np.clip(np.asarray(c, float), 0, 1)
    return np.where(c <= 0.0031308, c * 12.92, 1.055 * c ** (1 / 2.4) - 0.055)


def rounded_square(n, margin, radius, per_corner=6):
    """Clockwise (in image coordinates, y down) rounded square with 4 * per_corner vertices."""
    lo, hi = margin + radius, n - margin - radius
    centres = [(hi, lo, -90), (hi, hi, 0), (lo, hi, 90), (lo, lo, 180)]  # start angle, deg
    pts = []
    for cx, cy, a0 in centres:
        for k in range(per_corner):
            a = math.radians(a0 + 90.0 * k / (per_corner - 1))
            pts.append((cx + radius * math.cos(a), cy + radius * math.sin(a)))
    return pts


def disc(n, radius, count=40):
    c = n / 2.0
    return [(c + radius * math.cos(2 * math.pi * k / count), c + radius * math.sin(2 * math.pi * k / count))
            for k in range(count)]


def poly_mask(poly, n):
    im = Image.new("L", (n, n), 0)
    ImageDraw.Draw(im).polygon([(x, y) for x, y in poly], fill=255)
    return np.asarray(im) > 0


def normalise_in(t, mask):
    """Stretch t linearly so that it spans exactly [0, 1] over the region's pixels."""
    lo, hi = t[mask].min(), t[mask].max()
    return np.clip((t - lo) / (hi - lo), 0, 1)


def unit(dx, dy):
    n = np.maximum(np.hypot(dx, dy), 1e-12)
    return dx / n, dy / n


def strokes_from_field(points, field, half_len):
    """Two-point strokes centred on `points`, along the unit field (function of x, y)."""
    out = []
    for x, y in points:
        ux, uy = field(np.array(x, float), np.array(y, float))
        ux, uy = float(ux), float(uy)
        out.append(((x - half_len * ux, y - half_len * uy), (x + half_len * ux, y + half_len * uy)))
    return out


def design(name, n):
    """Returns (polygon, t(x, y) before normalisation, direction field, stroke centres,
    stroke half-length, c1, c2, description)."""
    c = n / 2.0
    s = n / 400.0  # the figures below are for 400 px
    if name == "ramp":
        poly = rounded_square(n, 30 * s, 50 * s)
        t = lambda x, y: x
        field = lambda x, y: unit(np.zeros_like(x), np.ones_like(y))
        centres = [(x * s, 200 * s) for x in (50, 105, 160, 215, 270, 325)]
        return poly, t, field, centres, 110 * s, "#1B2A4A", "#EFE3C2", \
            "navy to cream, linear in x; strokes along the iso-lines (vertical)"
    if name == "bands":
        poly = rounded_square(n, 30 * s, 60 * s)
        P = 120.0 * s  # period across the stripes
        t = lambda x, y: 0.5 - 0.5 * np.cos(2 * np.pi * ((x + y) / math.sqrt(2)) / P)
        field = lambda x, y: unit(np.ones_like(x), np.ones_like(y))  # across the stripes
        centres = [(x * s, y * s) for x, y in ((110, 110), (200, 200), (290, 290), (120, 250), (250, 120), (190, 320), (320, 190), (80, 190), (190, 80))]
        return poly, t, field, centres, 45 * s, "#B3202A", "#F5F3EE", \
            "brick red and off-white diagonal stripes (cosine, period 120 px across); strokes across the stripes"
    if name == "arc":
        poly = rounded_square(n, 30 * s, 40 * s)
        ox, oy = 20 * s, n - 20 * s  # centre of the arcs, near the bottom-left corner
        t = lambda x, y: np.hypot(x - ox, y - oy)
        field = lambda x, y: unit(-(y - oy), x - ox)  # tangent to the arcs
        centres = []
        for r, angs in ((140, (-35, -60)), (220, (-20, -45, -70)), (300, (-25, -50, -75)), (380, (-35, -55))):
            for a in angs:
                centres.append((ox + r * s * math.cos(math.radians(a)), oy + r * s * math.sin(math.radians(a))))
        return poly, t, field, centres, 35 * s, "#2E5E3A", "#E0B84A", \
            "forest green to gold, radial about a point near the bottom-left corner; strokes along the arcs"
    if name == "wave":
        poly = rounded_square(n, 30 * s, 50 * s)
        A, L, P = 25.0 * s, 200.0 * s, 140.0 * s
        t = lambda x, y: 0.5 + 0.5 * np.sin(2 * np.pi * (y - A * np.sin(2 * np.pi * x / L)) / P)
        field = lambda x, y: unit(np.ones_like(x), A * 2 * np.pi / L * np.cos(2 * np.pi * x / L))
        centres = [(x * s, y * s) for x, y in ((70, 100), (170, 100), (270, 100), (330, 100), (100, 220), (200, 220), (300, 220), (70, 320), (170, 320), (280, 320))]
        return poly, t, field, centres, 28 * s, "#1C6F78", "#F08A70", \
            "teal and coral wavy bands (sine in y - 25 sin(2 pi x / 200), period 140 px); strokes along the waves"
    if name == "vortex":
        poly = disc(n, 170 * s)
        t = lambda x, y: 0.5 - 0.5 * np.cos(np.arctan2(y - c, x - c))
        swirl = math.radians(20.0)  # the flow turns 20 degrees inward from the circles: a spiral

        def field(x, y):
            rx, ry = unit(x - c, y - c)
            tx, ty = -ry, rx
            return unit(math.cos(swirl) * tx - math.sin(swirl) * rx, math.cos(swirl) * ty - math.sin(swirl) * ry)
        centres = []
        for r, count, a0 in ((70, 3, 30), (135, 5, 0)):
            for k in range(count):
                a = math.radians(a0 + 360.0 * k / count)
                centres.append((c + r * s * math.cos(a), c + r * s * math.sin(a)))
        return poly, t, field, centres, 25 * s, "#4B2A7B", "#F2A03D", \
            "purple to orange, angular (0.5 - 0.5 cos theta about the centre); strokes along a 20-degree inward spiral"
    raise ValueError(name)


NAMES = ["ramp", "bands", "arc", "wave", "vortex"]


def make(name, n, outdir):
    poly, tf, field, centres, half, h1, h2, what = design(name, n)
    c1, c2 = np.array(hexrgb(h1)), np.array(hexrgb(h2))
    mask = poly_mask(poly, n)
    yy, xx = np.mgrid[0:n, 0:n].astype(float)
    xx += 0.5
    yy += 0.5  # pixel centres
    t = normalise_in(tf(xx, yy), mask)
    mix = (1 - t)[..., None] * lin(c1 / 255.0) + t[..., None] * lin(c2 / 255.0)
    img = np.round(enc(mix) * 255).astype(np.uint8)
    # Paint the gradient two pixels beyond the outline, so the outline's pixels are all tone.
    grown = np.asarray(Image.fromarray(mask.astype(np.uint8) * 255).filter(ImageFilter.MaxFilter(5))) > 0
    img[~grown] = BACKGROUND
    Image.fromarray(img).save(os.path.join(outdir, name + ".png"))
    dx, dy = field(xx, yy)
    np.savez_compressed(os.path.join(outdir, name + ".npz"),
                        t=np.where(mask, t, np.nan).astype(np.float32),
                        dx=dx.astype(np.float32), dy=dy.astype(np.float32),
                        region=mask.astype(np.int32),
                        s1=c1.astype(np.uint8)[None], s2=c2.astype(np.uint8)[None])
    strokes = strokes_from_field(centres, field, half)
    for a, b in strokes:  # every stroke end inside the region
        for x, y in (a, b):
            assert mask[int(y), int(x)], (name, a, b)
    shapes = [{"label": "region-1", "points": [[round(x, 3), round(y, 3)] for x, y in poly],
               "group_id": None, "shape_type": "polygon", "flags": {}}]
    for a, b in strokes:
        shapes.append({"label": "direction-1", "points": [[round(a[0], 3), round(a[1], 3)], [round(b[0], 3), round(b[1], 3)]],
                       "group_id": None, "shape_type": "line", "flags": {}})
    doc = {"version": "5.0.1", "flags": {}, "shapes": shapes, "imagePath": name + ".png", "imageData": None,
           "imageHeight": n, "imageWidth": n,
           "description": what + "; c1 %s, c2 %s, t = share of c2 in linear light" % (h1, h2)}
    with open(os.path.join(outdir, name + ".json"), "w") as f:
        json.dump(doc, f, indent=1)
    return {"name": name, "c1": h1, "c2": h2, "strokes": len(strokes), "vertices": len(poly),
            "region_px": int(mask.sum()), "what": what}


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("outdir")
    ap.add_argument("--size", type=int, default=400, help="image side in px (default 400)")
    ap.add_argument("--only", help="comma-separated subset of " + ",".join(NAMES))
    a = ap.parse_args()
    os.makedirs(a.outdir, exist_ok=True)
    names = a.only.split(",") if a.only else NAMES
    for nm in names:
        print(json.dumps(make(nm, a.size, a.outdir)))


if __name__ == "__main__":
    main()
