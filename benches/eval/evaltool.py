#!/usr/bin/env python3
"""Helpers of run.sh (not meant to be called by hand).

    evaltool.py image DESIGN.json            absolute path of the design's image (imagePath)
    evaltool.py catalogue REPORT.json        the built-in palette the binary used, if it says
    evaltool.py colors FILE.pes PREVIEW.svg  the colour of every colour block score.py sees,
                                             comma-separated, for score.py --colors
    evaltool.py header                       the table's header
    evaltool.py row NAME PALETTE SCORE.json FLOOR.json [REPORT.json] [COLOURS_FLAG]
                                             one table line per region

Why `colors`: PES version 1 (what embroider writes) stores only Brother PEC chart indices, so
a file made with `--palette exact` or a palette file reads back (in pyembroidery, hence in
score.py) with the nearest chart colours, not the threads chosen. The SVG preview draws each
run of stitches in its thread's true colour; consecutive runs of one colour are one block.
The list is printed only when its length matches the blocks score.py counts (pyembroidery,
empty blocks skipped); otherwise nothing, and run.sh marks the row's colours as `pec`.
"""
import json
import os
import sys
import xml.etree.ElementTree as ET


def catalogue(report):
    """The palette the binary says it used (`catalogue` in its report), if a built-in name."""
    try:
        c = json.load(open(report)).get("catalogue")
    except (OSError, ValueError, AttributeError):
        return
    if isinstance(c, str) and c not in ("custom", "exact", ""):
        print(c)


def image(design):
    d = json.load(open(design))
    print(os.path.normpath(os.path.join(os.path.dirname(os.path.abspath(design)), d["imagePath"])))


def colors(pes, svg):
    sys.dont_write_bytecode = True  # no __pycache__ beside the shared scorer
    sys.path.insert(0, os.environ.get("SCORE_DIR", ""))
    import pyembroidery as pe
    import score  # the shared scorer's own block splitting

    runs = []
    for el in ET.parse(svg).getroot().iter():
        if el.tag.rsplit("}", 1)[-1] == "polyline" and el.get("stroke"):
            c = el.get("stroke").lstrip("#").lower()
            if not runs or runs[-1] != c:
                runs.append(c)
    pat = pe.read(pes)
    n = len(score.blocks(pat)) if pat is not None else -1
    if len(runs) == n:
        print(",".join(runs))
    else:
        print("evaltool: %s: %d colour runs in the SVG, %d blocks in the PES; using the PES colours"
              % (os.path.basename(pes), len(runs), n), file=sys.stderr)


COLS = [("design", 8), ("palette", 8), ("region", 8), ("dE00_lin", 8), ("cov_mae_img", 11), ("cov_mae", 7),
        ("sdir_off", 8), ("floor", 6), ("used", 6), ("single", 6), ("sewn bg/fg", 27), ("floor pair bg/fg", 30)]


def fmt(vals):
    return "  ".join(str(v).ljust(w) if i < 3 or i >= 10 else str(v).rjust(w)
                     for i, (v, (_, w)) in enumerate(zip(vals, COLS))).rstrip()


def header():
    print(fmt([c for c, _ in COLS]))


def num(x, nd):
    return "-" if x is None else ("%.*f" % (nd, x))


def short(name, hexv):
    name = (name or "").replace(" ", "")
    return (name[:12] if name and name != "image" else hexv.upper())


def row(name, palette, score_json, floor_json, report_json=None, flag=""):
    try:
        s = json.load(open(score_json))
    except (OSError, ValueError):
        s = {"error": "no score"}
    try:
        f = json.load(open(floor_json))
    except (OSError, ValueError):
        f = {"regions": {}}
    rep = {}
    if report_json and os.path.exists(report_json):
        try:
            r = json.load(open(report_json))
            th = r.get("threads", [])
            for reg in r.get("regions", []):
                bi, fi = reg.get("background_thread"), reg.get("foreground_thread")
                get = lambda i: (th[i].get("name") if th[i].get("brand") != "custom" else None, th[i]["hex"]) \
                    if i is not None and i < len(th) else (None, "?")
                rep[reg.get("label")] = "%s/%s" % (short(*get(bi)), short(*get(fi)))
        except (OSError, ValueError, KeyError, TypeError):
            pass
    if "error" in s:
        print(fmt([name, palette, "-", "FAILED: " + s["error"]]))
        return
    regions = sorted(s["regions"], key=lambda k: int(k.split("-")[1]) if k.split("-")[1].isdigit() else 0)
    for k in regions:
        v = s["regions"][k]
        fl = f["regions"].get(k, {})
        pair = fl.get("pair")
        pair_s = "%s/%s" % (short(pair["bg"]["name"], pair["bg"]["hex"]), short(pair["fg"]["name"], pair["fg"]["hex"])) if pair else "-"
        notes = [flag] if flag else []
        if fl.get("used", {}).get("in_palette") is False:
            notes.append("not in floor palette")
        sewn = rep.get(k, "-") + (" (" + ", ".join(notes) + ")" if notes else "")
        print(fmt([name, palette, k, num(v.get("dE00_lin"), 2), num(v.get("cov_mae_img"), 4), num(v.get("cov_mae"), 4),
                   num(v.get("sdir_off"), 4), num(fl.get("floor"), 2), num(fl.get("used", {}).get("dE00"), 2),
                   num(fl.get("single", {}).get("dE00"), 2), sewn, pair_s]))


def main():
    cmd, args = sys.argv[1], sys.argv[2:]
    {"image": image, "colors": colors, "header": header, "row": row, "catalogue": catalogue}[cmd](*args)


if __name__ == "__main__":
    main()
