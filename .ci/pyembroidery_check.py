#!/usr/bin/env python3
"""Reads embroidery files with pyembroidery (an independent reader) and prints, per file, a
JSON object with its record counts and bounds:

    {"file": "sample.dst", "records": ..., "stitches": ..., "jumps": ..., "trims": ...,
     "color_changes": ..., "stops": ..., "bounds": [min_x, min_y, max_x, max_y]}

Bounds are in 0.1 mm, y down, over every record pyembroidery returns.

With --compare OURS.json (the output of `cargo run -p embroider-stitch --example
write_samples -- DIR`), also checks that stitch counts, thread changes and bounds agree with
our readers, file by file, and exits with status 1 when they do not. Thread changes are
pyembroidery's colour changes plus stops: its PES reader turns a colour change between two
blocks with the same palette colour into a stop. Jumps and trims are printed, not compared:
pyembroidery infers trims from runs of jumps (DST: three or more; JEF: a jump over 3 mm)
and so counts them by other conventions than ours (see docs/formats.md).

Usage: pyembroidery_check.py [--compare OURS.json] FILE...
Needs pyembroidery (pip install pyembroidery), for example in a virtual environment.
"""

import argparse
import json
import os
import sys

try:
    import pyembroidery
except ImportError:
    sys.stderr.write("pyembroidery_check: pyembroidery is not installed (pip install pyembroidery)\n")
    sys.exit(2)


def summary(path):
    pattern = pyembroidery.read(path)
    if pattern is None:
        raise ValueError("pyembroidery could not read %s" % path)
    count = pattern.count_stitch_commands
    bounds = pattern.bounds() if pattern.stitches else (0, 0, 0, 0)
    return {
        "file": os.path.basename(path),
        "records": len(pattern.stitches),
        "stitches": count(pyembroidery.STITCH),
        "jumps": count(pyembroidery.JUMP),
        "trims": count(pyembroidery.TRIM),
        "color_changes": count(pyembroidery.COLOR_CHANGE),
        "stops": count(pyembroidery.STOP),
        "bounds": [int(round(v)) for v in bounds],
    }


def compare(theirs, ours):
    """Differences between pyembroidery's summary and ours for one file."""
    problems = []
    if theirs["stitches"] != ours["stitches"]:
        problems.append("stitches: pyembroidery %d, ours %d" % (theirs["stitches"], ours["stitches"]))
    changes = theirs["color_changes"] + theirs["stops"]
    if changes != ours["color_changes"]:
        problems.append("thread changes: pyembroidery %d, ours %d" % (changes, ours["color_changes"]))
    if list(theirs["bounds"]) != list(ours["bounds"]):
        problems.append("bounds: pyembroidery %s, ours %s" % (theirs["bounds"], ours["bounds"]))
    return problems


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--compare", metavar="OURS.json", help="our readers' summary to check against")
    parser.add_argument("files", nargs="+")
    args = parser.parse_args()

    results = [summary(f) for f in args.files]
    print("[\n" + ",\n".join("  " + json.dumps(r) for r in results) + "\n]")

    if args.compare:
        with open(args.compare) as f:
            ours = {entry["file"]: entry for entry in json.load(f)}
        failed = False
        for theirs in results:
            mine = ours.get(theirs["file"])
            if mine is None:
                sys.stderr.write("%s: not in %s\n" % (theirs["file"], args.compare))
                failed = True
                continue
            problems = compare(theirs, mine)
            for p in problems:
                sys.stderr.write("%s: %s\n" % (theirs["file"], p))
            failed = failed or bool(problems)
            if theirs["trims"] != mine["trims"] or theirs["jumps"] != mine["jumps"]:
                sys.stderr.write(
                    "%s: note: trims/jumps pyembroidery %d/%d, ours %d/%d (conventions differ)\n"
                    % (theirs["file"], theirs["trims"], theirs["jumps"], mine["trims"], mine["jumps"])
                )
        if failed:
            sys.exit(1)
        sys.stderr.write("pyembroidery_check: %d files agree\n" % len(results))


if __name__ == "__main__":
    main()
