#!/usr/bin/env python3
"""The ideal-tone floor of a design's regions for a thread palette.

    floor.py DESIGN.json IMAGE --size-mm N --palette CSV|GPL|brother|janome|exact
             [--report REPORT.json] [--samples 3000] [--seed 0] [--steps 64]

For each region: the image blurred with a Gaussian of --blur-mm (1 mm, in image px:
1 mm * px per mm, px per mm = longest side of the regions' bounding box in px / size_mm)
in linear light, over the region's pixels eroded by --erode-mm (1 mm, a square window as
score.py's masks_e). For every pair of distinct threads (bg, fg), each pixel gets the
coverage t in [0, 1] that minimises CIEDE2000 between it and (1 - t) bg + t fg mixed in
linear light; the pair's error is the mean over the pixels, and the floor is the least over
the pairs: what score.py's dE00_lin would read if the file sewed that pair with perfect
coverage everywhere (thread width, gaps and fabric aside). Also the best single thread.

The mixes are symmetric, (bg, fg, t) = (fg, bg, 1 - t), so each unordered pair is solved
once: the N (N - 1) ordered pairs have N (N - 1) / 2 distinct floors. Of a pair, `bg` is the
thread with the larger mean share (the paper's s1: the one laid everywhere first).

Speed: pixels are subsampled (--samples, fixed --seed); the pairs are ranked by CIEDE2000 at
the t that minimises the Euclidean Lab distance (one matrix product per chunk), and the
--shortlist best are solved on the full t grid (--steps values), then refined between the
neighbouring grid values. --exhaustive solves every pair on the full grid (slow; to check
the shortlist).

--palette exact: no catalogue; the candidates are --exact-colors colours of the region's
own blurred pixels chosen by farthest-point sampling in Lab, so the floor approximates the
best two-colour linear mix of the image's colours.

--report REPORT.json (the `embroider convert --report` file): adds, per region, the error
of the pair the binary sewed (its `background_thread` / `foreground_thread`), solved the
same way: `dE00_lin - used` is what coverage and rendering lose, `used - floor` what the
choice of pair loses.

Prints one JSON object.
"""
import argparse
import csv
import json
import math
import os
import re
import sys

import numpy as np
from PIL import Image, ImageDraw, ImageFilter
from scipy.ndimage import gaussian_filter
from skimage.color import rgb2lab

HERE = os.path.dirname(os.path.abspath(__file__))
DATA = os.path.join(HERE, "..", "..", "embroider-color", "src", "data")
HEX = re.compile(r"^#?[0-9A-Fa-f]{6}$")


# ---------------------------------------------------------------- colour

def lin(c):
    c = np.asarray(c, float)
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)


def enc(c):
    c = np.clip(np.asarray(c, float), 0, 1)
    return np.where(c <= 0.0031308, c * 12.92, 1.055 * c ** (1 / 2.4) - 0.055)


def lab_of_lin(c):
    """Lab (D65) of linear-light RGB, any leading shape."""
    c = np.asarray(c, float)
    return rgb2lab(enc(c).reshape(-1, 1, 3)).reshape(c.shape)


def de00(l1, l2):
    """CIEDE2000 (kL = kC = kH = 1) between broadcastable Lab arrays (last axis 3); the
    formula of Sharma, Wu and Dalal (2005), as skimage's deltaE_ciede2000."""
    L1, a1, b1 = l1[..., 0], l1[..., 1], l1[..., 2]
    L2, a2, b2 = l2[..., 0], l2[..., 1], l2[..., 2]
    C1 = np.hypot(a1, b1)
    C2 = np.hypot(a2, b2)
    Cb7 = ((C1 + C2) * 0.5) ** 7
    G = 0.5 * (1 - np.sqrt(Cb7 / (Cb7 + 25.0 ** 7)))
    a1p = (1 + G) * a1
    a2p = (1 + G) * a2
    C1p = np.hypot(a1p, b1)
    C2p = np.hypot(a2p, b2)
    h1p = np.arctan2(b1, a1p) % (2 * np.pi)
    h2p = np.arctan2(b2, a2p) % (2 * np.pi)
    zero = (C1p * C2p) == 0
    dh = h2p - h1p
    dh = np.where(dh > np.pi, dh - 2 * np.pi, np.where(dh < -np.pi, dh + 2 * np.pi, dh))
    dh = np.where(zero, 0.0, dh)
    dL = L2 - L1
    dC = C2p - C1p
    dH = 2 * np.sqrt(C1p * C2p) * np.sin(dh / 2)
    Lb = (L1 + L2) * 0.5
    Cb = (C1p + C2p) * 0.5
    hs = h1p + h2p
    far = np.abs(h1p - h2p) > np.pi
    hb = np.where(far, np.where(hs < 2 * np.pi, hs + 2 * np.pi, hs - 2 * np.pi), hs) * 0.5
    hb = np.where(zero, hs, hb)
    T = (1 - 0.17 * np.cos(hb - math.radians(30)) + 0.24 * np.cos(2 * hb)
         + 0.32 * np.cos(3 * hb + math.radians(6)) - 0.20 * np.cos(4 * hb - math.radians(63)))
    dtheta = math.radians(30) * np.exp(-(((np.degrees(hb) - 275) / 25) ** 2))
    Cb7p = Cb ** 7
    RC = 2 * np.sqrt(Cb7p / (Cb7p + 25.0 ** 7))
    SL = 1 + 0.015 * (Lb - 50) ** 2 / np.sqrt(20 + (Lb - 50) ** 2)
    SC = 1 + 0.045 * Cb
    SH = 1 + 0.015 * Cb * T
    RT = -np.sin(2 * dtheta) * RC
    x, y, z = dL / SL, dC / SC, dH / SH
    return np.sqrt(np.maximum(x * x + y * y + z * z + RT * y * z, 0))


# ---------------------------------------------------------------- inputs

def builtin_path(name):
    """The CSV of a built-in chart name (`brother` -> brother_pec.csv, `madeira-polyneon` ->
    madeira_polyneon.csv), or None."""
    stem = name.replace("-", "_")
    if not re.match(r"^[a-z0-9_]+$", stem) or not os.path.isdir(DATA):
        return None
    for f in sorted(os.listdir(DATA)):
        if f == stem + ".csv" or (f.startswith(stem + "_") and f.endswith(".csv")):
            return os.path.join(DATA, f)
    return None


def read_palette(spec):
    """[(code, name, (r, g, b))] from our CSV (built-in `index,code,name,#RRGGBB`, the index
    possibly empty, or user `code,name,color[,brand]`), a GIMP .gpl, or a built-in name."""
    path = spec if os.path.exists(spec) else builtin_path(spec)
    if path is None:
        sys.exit("floor.py: %s: neither a palette file nor a built-in chart in %s" % (spec, DATA))
    lines = open(path, encoding="utf-8-sig").read().splitlines()
    out = []
    if lines and lines[0].strip().lower().startswith("gimp palette"):
        for ln in lines[1:]:
            t = ln.strip()
            if not t or t.startswith("#") or re.match(r"^(name|columns)\s*:", t, re.I):
                continue
            w = t.split()
            rgb = tuple(int(v) for v in w[:3])
            name = " ".join(w[3:]) or "#%02X%02X%02X" % rgb
            out.append((str(len(out) + 1), name, rgb))
    else:
        body = [ln for ln in lines if ln.strip() and not ln.lstrip().startswith("#")]
        if body and body[0].strip().lower().startswith("code,"):
            body = body[1:]
        for row in csv.reader(body):
            f = [v.strip() for v in row]
            k = next((i for i, v in enumerate(f) if v.startswith("#") and HEX.match(v)), None)
            if k is None:  # user CSV with a bare RRGGBB
                k = 2
            if k >= len(f) or not HEX.match(f[k]):
                sys.exit("%s: no #RRGGBB colour in %r" % (path, ",".join(row)))
            h = f[k].lstrip("#")
            rgb = tuple(int(h[i:i + 2], 16) for i in (0, 2, 4))
            code, name = (f[k - 2], f[k - 1]) if k >= 2 else (str(len(out) + 1), f[0])
            out.append((code, name, rgb))
    if len(out) < 2:
        sys.exit("%s: fewer than two colours" % path)
    return os.path.basename(path), out


def load_regions(path):
    d = json.load(open(path))
    regions, holes = {}, {}
    for s in d["shapes"]:
        if s.get("shape_type") != "polygon":
            continue
        if s["label"].startswith("region-"):
            regions[s["label"]] = np.array(s["points"], float)
        elif s["label"].startswith("hole-"):
            holes.setdefault("region-" + s["label"][5:], []).append(np.array(s["points"], float))
    return regions, holes


def hexs(rgb):
    return "#%02X%02X%02X" % tuple(int(v) for v in rgb)


# ---------------------------------------------------------------- solving

def best_t_grid(P, A, B, steps):
    """For pixels P (n, 3 Lab) and pairs (A, B) (m, 3 linear), the per-pixel least CIEDE2000
    over a t grid: returns (err (m, n), t (m, n))."""
    ts = np.linspace(0, 1, steps)
    errs, tbest = [], []
    for a, b in zip(A, B):
        M = lab_of_lin((1 - ts)[:, None] * a + ts[:, None] * b)  # (steps, 3)
        D = de00(P[:, None, :], M[None, :, :])  # (n, steps)
        k = np.argmin(D, 1)
        # refine between the neighbouring grid values
        lo = ts[np.maximum(k - 1, 0)]
        hi = ts[np.minimum(k + 1, steps - 1)]
        sub = np.linspace(0, 1, 9)
        tt = lo[:, None] + (hi - lo)[:, None] * sub[None]  # (n, 9)
        Mf = lab_of_lin((1 - tt)[..., None] * a + tt[..., None] * b)  # (n, 9, 3)
        Df = de00(P[:, None, :], Mf)
        j = np.argmin(Df, 1)
        errs.append(Df[np.arange(len(P)), j])
        tbest.append(tt[np.arange(len(P)), j])
    return np.array(errs), np.array(tbest)


def rank_pairs(P, lin_threads, pairs, steps, chunk=64):
    """Proxy error per pair: CIEDE2000 at the t of least Euclidean Lab distance."""
    ts = np.linspace(0, 1, steps)
    P32 = P.astype(np.float32)
    out = np.empty(len(pairs))
    for s in range(0, len(pairs), chunk):
        pc = pairs[s:s + chunk]
        A, B = lin_threads[pc[:, 0]], lin_threads[pc[:, 1]]
        M = lab_of_lin((1 - ts)[None, :, None] * A[:, None] + ts[None, :, None] * B[:, None])  # (c, steps, 3)
        Mf = M.reshape(-1, 3).astype(np.float32)
        d2 = (Mf * Mf).sum(1)[None] - 2 * (P32 @ Mf.T)  # (n, c*steps); |P|^2 is common to all
        k = np.argmin(d2.reshape(len(P), len(pc), steps), 2)  # (n, c)
        sel = M[np.arange(len(pc))[None, :], k]  # (n, c, 3)
        out[s:s + len(pc)] = de00(P32[:, None, :], sel.astype(np.float32)).mean(0)
    return out


def farthest_colours(P, k):
    """k rows of P by farthest-point sampling (Euclidean Lab), from the row farthest from the mean."""
    i = int(np.argmax(((P - P.mean(0)) ** 2).sum(1)))
    chosen = [i]
    d = ((P - P[i]) ** 2).sum(1)
    for _ in range(min(k, len(P)) - 1):
        i = int(np.argmax(d))
        if d[i] <= 0:
            break
        chosen.append(i)
        d = np.minimum(d, ((P - P[i]) ** 2).sum(1))
    return chosen


def solve_palette(info, P, T, a):
    """The best single thread and the floor over the pairs of T, into info."""
    Tlin = lin(np.array([t[2] for t in T], float) / 255.0)
    TL = lab_of_lin(Tlin)
    Ds = de00(P[:, None, :], TL[None]).mean(0)
    j = int(np.argmin(Ds))
    info["single"] = {"code": T[j][0], "name": T[j][1], "hex": hexs(T[j][2]), "dE00": round(float(Ds[j]), 3)}
    iu, ju = np.triu_indices(len(T), 1)
    pairs = np.stack([iu, ju], 1)
    if a.exhaustive:
        short = pairs
    else:
        big = len(pairs) > 5000  # beyond ~100 threads: rank on fewer pixels, solve more pairs
        nr = min(a.rank_samples, 300) if big else a.rank_samples
        proxy = rank_pairs(P[:nr], Tlin, pairs, max(8, a.steps // 2))
        short = pairs[np.argsort(proxy, kind="stable")[:max(a.shortlist, 96) if big else a.shortlist]]
    errs, tb = best_t_grid(P, Tlin[short[:, 0]], Tlin[short[:, 1]], a.steps)
    means = errs.mean(1)
    b = int(np.argmin(means))
    i0, j0 = short[b]
    share = float(tb[b].mean())  # mean share of the second thread
    bg, fg = (i0, j0) if share <= 0.5 else (j0, i0)
    desc = lambda i: {"code": T[i][0], "name": T[i][1], "hex": hexs(T[i][2])}
    info["floor"] = round(float(means[b]), 3)
    info["pair"] = {"bg": desc(bg), "fg": desc(fg), "fg_share": round(min(share, 1 - share), 4),
                    "p90": round(float(np.percentile(errs[b], 90)), 3)}
    info["pairs_solved"] = int(len(short))


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter, epilog=__doc__)
    ap.add_argument("design")
    ap.add_argument("image")
    ap.add_argument("--size-mm", type=float, required=True)
    ap.add_argument("--palette", default="brother", help="CSV or .gpl file, a built-in chart name (brother, janome, isacord, ...: the CSV in embroider-core/src/data), or exact")
    ap.add_argument("--blur-mm", type=float, default=1.0)
    ap.add_argument("--erode-mm", type=float, default=1.0)
    ap.add_argument("--samples", type=int, default=3000, help="pixels per region (default 3000)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--steps", type=int, default=64, help="t grid (default 64), then refined")
    ap.add_argument("--shortlist", type=int, default=32, help="pairs solved on the full grid (default 32)")
    ap.add_argument("--rank-samples", type=int, default=1000, help="pixels used to rank the pairs (default 1000)")
    ap.add_argument("--exhaustive", action="store_true", help="solve every pair on the full grid")
    ap.add_argument("--exact-colors", type=int, default=64)
    ap.add_argument("--report", help="embroider's --report JSON: also score the pair it sewed")
    ap.add_argument("--base", help="an earlier output for the same design, image and palette: reuse its "
                    "floors and compute only the sewn pair (--report)")
    a = ap.parse_args()

    regions, holes = load_regions(a.design)
    if not regions:
        sys.exit("%s: no region-N polygons" % a.design)
    allp = np.vstack(list(regions.values()))
    longest_px = float(max(allp.max(0) - allp.min(0)))
    px_per_mm = longest_px / a.size_mm
    sigma = a.blur_mm * px_per_mm
    r_erode = int(round(a.erode_mm * px_per_mm))

    img = np.asarray(Image.open(a.image).convert("RGB"), float) / 255.0
    H, W = img.shape[:2]
    L = lin(img)
    blurred = np.stack([gaussian_filter(L[..., c], sigma, mode="nearest") for c in range(3)], -1)

    if a.palette == "exact":
        pal_name, threads = "exact", None
    else:
        pal_name, threads = read_palette(a.palette)
    base = json.load(open(a.base)) if a.base else None
    used = {}
    if a.report and os.path.exists(a.report):
        rep = json.load(open(a.report))
        th = rep.get("threads", [])
        for r in rep.get("regions", []):
            bi, fi = r.get("background_thread"), r.get("foreground_thread")
            if bi is not None and fi is not None and bi < len(th) and fi < len(th) and bi != fi:
                used[r.get("label", "region-%d" % r.get("number", 0))] = (th[bi], th[fi])

    res = {"design": a.design, "palette": pal_name, "size_mm": a.size_mm,
           "px_per_mm": round(px_per_mm, 4), "sigma_px": round(sigma, 3), "erode_px": r_erode,
           "threads": None if threads is None else len(threads),
           "ordered_pairs": None if threads is None else len(threads) * (len(threads) - 1),
           "regions": {}}
    rng = np.random.default_rng(a.seed)
    for k in sorted(regions, key=lambda s: int(s.split("-")[1]) if s.split("-")[1].isdigit() else s):
        im = Image.new("L", (W, H), 0)
        ImageDraw.Draw(im).polygon([tuple(p) for p in regions[k]], fill=255)
        for h in holes.get(k, []):
            ImageDraw.Draw(im).polygon([tuple(p) for p in h], fill=0)
        if r_erode > 0:
            im = im.filter(ImageFilter.MinFilter(2 * r_erode + 1))
        m = np.asarray(im) > 0
        ys, xs = np.nonzero(m)
        info = {"pixels": int(len(ys))}
        if len(ys) == 0:
            res["regions"][k] = info
            continue
        sel = rng.choice(len(ys), size=min(a.samples, len(ys)), replace=False)
        Plin = blurred[ys[sel], xs[sel]]
        P = lab_of_lin(Plin)
        info["samples"] = int(len(sel))
        if base is not None:
            info = dict(base["regions"].get(k, info))
            info.pop("used", None)
        else:
            if threads is None:
                cand = farthest_colours(P, a.exact_colors)
                T = [("px%d" % i, "image", tuple(np.round(enc(Plin[i]) * 255).astype(int))) for i in cand]
            else:
                T = threads
            solve_palette(info, P, T, a)
        if k in used:
            tb_, tf_ = used[k]
            A = lin(np.array([int(tb_["hex"].lstrip("#")[i:i + 2], 16) for i in (0, 2, 4)], float) / 255.0)
            B = lin(np.array([int(tf_["hex"].lstrip("#")[i:i + 2], 16) for i in (0, 2, 4)], float) / 255.0)
            e, t_ = best_t_grid(P, A[None], B[None], a.steps)
            info["used"] = {"bg": {"name": tb_.get("name"), "hex": tb_["hex"].upper()},
                            "fg": {"name": tf_.get("name"), "hex": tf_["hex"].upper()},
                            "dE00": round(float(e[0].mean()), 3), "fg_share": round(float(t_[0].mean()), 4)}
            if threads is not None:  # is the sewn pair of the floor's palette at all?
                have = {hexs(t[2]) for t in threads}
                info["used"]["in_palette"] = tb_["hex"].upper() in have and tf_["hex"].upper() in have
        res["regions"][k] = info
    print(json.dumps(res))


if __name__ == "__main__":
    main()
