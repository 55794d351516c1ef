#!/usr/bin/env python3
"""Reads embroidery files with pyembroidery (an independent reader) and prints, per file, a
JSON object with its record counts, bounds and threads:

    {"file": "sample.dst", "records": ..., "stitches": ..., "jumps": ..., "trims": ...,
     "color_changes": ..., "stops": ..., "bounds": [min_x, min_y, max_x, max_y],
     "threads": [{"hex": "#rrggbb", "code": ..., "name": ..., "brand": ...}, ...]}

Bounds are in 0.1 mm, y down, over every record pyembroidery returns. PES files also carry
"version", the PES version pyembroidery found. Thread strings pyembroidery has no value for
are "".

With --compare OURS.json (the output of `cargo run -p embroider-stitch --example
write_samples -- DIR`), also checks that stitch counts, thread changes and bounds agree with
our readers, file by file, and exits with status 1 when they do not. Thread changes are
pyembroidery's colour changes plus stops: its PES reader turns a colour change between two
blocks with the same thread into a stop (and drops the repeated thread). Jumps and trims are
printed, not compared: pyembroidery infers trims from runs of jumps (DST: three or more; JEF:
a jump over 3 mm) and so counts them by other conventions than ours (see docs/formats.md).
An entry of OURS.json that lists "threads" (one per colour block, as objects like the ones
above or as "#rrggbb" strings) is also checked against pyembroidery's threads for PES files.

With --threads DESIGN.json, the design's own threads (the "threads" list of the quality
report that `embroider convert --report` writes: its distinct threads in the order they are
sewn first), checks that pyembroidery reads exactly those threads from every PES file given:
the same colours and, where the report has them, the same code, name and brand, each
distinct thread once, in order of first use.

PES stores threads in its version 5+ header; DST and EXP store none and JEF only palette
indices, so thread checks apply to PES files only.

Usage: pyembroidery_check.py [--compare OURS.json] [--threads DESIGN.json] FILE...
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

THREAD_FIELDS = ("hex", "code", "name", "brand")


def thread_summary(t):
    return {
        "hex": t.hex_color(),
        "code": t.catalog_number or "",
        "name": t.description or "",
        "brand": t.brand or "",
    }


def summary(path):
    pattern = pyembroidery.read(path)
    if pattern is None:
        raise ValueError("pyembroidery could not read %s" % path)
    count = pattern.count_stitch_commands
    bounds = pattern.bounds() if pattern.stitches else (0, 0, 0, 0)
    s = {
        "file": os.path.basename(path),
        "records": len(pattern.stitches),
        "stitches": count(pyembroidery.STITCH),
        "jumps": count(pyembroidery.JUMP),
        "trims": count(pyembroidery.TRIM),
        "color_changes": count(pyembroidery.COLOR_CHANGE),
        "stops": count(pyembroidery.STOP),
        "bounds": [int(round(v)) for v in bounds],
        "threads": [thread_summary(t) for t in pattern.threadlist],
    }
    if is_pes(path):
        s["version"] = pattern.extras.get("version")
    return s


def is_pes(name):
    return name.lower().endswith(".pes")


def as_thread(t):
    """A thread of OURS.json or DESIGN.json: an object with some of THREAD_FIELDS, or a hex
    string. Colours compare in lowercase."""
    if isinstance(t, str):
        t = {"hex": t}
    out = {k: t[k] for k in THREAD_FIELDS if k in t}
    out["hex"] = out["hex"].lower()
    return out


def same_thread(theirs, want):
    return all(theirs[k] == v for k, v in want.items())


def collapse_repeats(threads):
    """Consecutive equal threads as one, as pyembroidery's PES reader keeps them."""
    out = []
    for t in threads:
        if not out or out[-1] != t:
            out.append(t)
    return out


def distinct(threads):
    out = []
    for t in threads:
        if t not in out:
            out.append(t)
    return out


def thread_problems(theirs, want, what):
    """Differences between pyembroidery's threads and the expected ones, which may lack
    some fields (only those present are compared)."""
    if len(theirs) != len(want) or not all(map(same_thread, theirs, want)):
        return ["threads: pyembroidery %s, %s %s" % (json.dumps(theirs), what, json.dumps(want))]
    return []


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
    if is_pes(theirs["file"]) and "threads" in ours:
        # pyembroidery drops a block's thread when it equals the previous one: collapse both
        # lists the same way, over the fields ours has.
        want = [as_thread(t) for t in ours["threads"]]
        keys = set().union(*want) if want else set()
        got = [{k: t[k] for k in THREAD_FIELDS if k in keys} for t in theirs["threads"]]
        problems += thread_problems(collapse_repeats(got), collapse_repeats(want), "ours")
    return problems


def design_threads(path):
    with open(path) as f:
        doc = json.load(f)
    threads = doc.get("threads") if isinstance(doc, dict) else None
    if not isinstance(threads, list) or not threads:
        sys.stderr.write("pyembroidery_check: %s has no \"threads\" list\n" % path)
        sys.exit(2)
    return [as_thread(t) for t in threads]


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--compare", metavar="OURS.json", help="our readers' summary to check against")
    parser.add_argument("--threads", metavar="DESIGN.json", help="the design's threads (a quality report)")
    parser.add_argument("files", nargs="+")
    args = parser.parse_args()

    results = [summary(f) for f in args.files]
    print("[\n" + ",\n".join("  " + json.dumps(r) for r in results) + "\n]")

    failed = False
    checked = 0
    if args.threads:
        want = design_threads(args.threads)
        for theirs in results:
            if not is_pes(theirs["file"]):
                continue
            problems = thread_problems(distinct(theirs["threads"]), want, "design")
            for p in problems:
                sys.stderr.write("%s: %s\n" % (theirs["file"], p))
            failed = failed or bool(problems)
            checked += 1
        if checked == 0:
            sys.stderr.write("pyembroidery_check: --threads given but no PES file to check\n")
            failed = True
        elif not failed:
            sys.stderr.write(
                "pyembroidery_check: %d PES files hold the design's %d threads\n" % (checked, len(want))
            )

    if args.compare:
        with open(args.compare) as f:
            ours = {entry["file"]: entry for entry in json.load(f)}
        mismatch = False
        for theirs in results:
            mine = ours.get(theirs["file"])
            if mine is None:
                sys.stderr.write("%s: not in %s\n" % (theirs["file"], args.compare))
                mismatch = True
                continue
            problems = compare(theirs, mine)
            for p in problems:
                sys.stderr.write("%s: %s\n" % (theirs["file"], p))
            mismatch = mismatch or bool(problems)
            if theirs["trims"] != mine["trims"] or theirs["jumps"] != mine["jumps"]:
                sys.stderr.write(
                    "%s: note: trims/jumps pyembroidery %d/%d, ours %d/%d (conventions differ)\n"
                    % (theirs["file"], theirs["trims"], theirs["jumps"], mine["trims"], mine["jumps"])
                )
            if is_pes(theirs["file"]) and "threads" not in mine:
                sys.stderr.write(
                    "%s: note: %s lists no threads; PES threads not compared\n" % (theirs["file"], args.compare)
                )
        failed = failed or mismatch
        if not mismatch:
            sys.stderr.write("pyembroidery_check: %d files agree\n" % len(results))

    if failed:
        sys.exit(1)


if __name__ == "__main__":
    main()
