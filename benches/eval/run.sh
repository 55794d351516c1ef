#!/usr/bin/env bash
# Colour evaluation: the feather (99 mm), the eagle (100 mm) and five two-colour gradients
# (100 mm, scored against their truth; also with --palette exact), one table line per region.
#
#   benches/eval/run.sh [EXTRA embroider convert ARGS...]     e.g. run.sh --palette exact
#
# Environment:
#   EMBROIDER      the binary (default: target/release/embroider of this workspace)
#   PYTHON         a Python with pyembroidery numpy scipy pillow scikit-image (default /work/venv/bin/python)
#   SHARED         the authors' material (default: ../shared beside the workspace)
#   FLOOR_PALETTE  palette file (CSV or .gpl) for the floor, instead of the one in use
#   KEEP           keep every output (PES, SVG, reports, scores, floors) in this directory
#   FLOOR_CACHE    cache of floor results (default ${TMPDIR:-/tmp}/embroider-eval-floor; "" = none)
#   ONLY           space-separated subset of: feather eagle ramp bands arc wave vortex
# See benches/eval/README.md for the columns.
set -uo pipefail

HERE=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
ROOT=$(cd "$HERE/../.." && pwd)
EMBROIDER=${EMBROIDER:-$ROOT/target/release/embroider}
PYTHON=${PYTHON:-/work/venv/bin/python}
SHARED=${SHARED:-$(cd "$ROOT/.." && pwd)/shared}
SCORE_DIR=$SHARED/tools
export SCORE_DIR PYTHONDONTWRITEBYTECODE=1
FLOOR_CACHE=${FLOOR_CACHE-${TMPDIR:-/tmp}/embroider-eval-floor}
ONLY=${ONLY:-feather eagle ramp bands arc wave vortex}
DATA=$ROOT/embroider-core/src/data

[ -x "$EMBROIDER" ] || { echo "run.sh: no binary at $EMBROIDER (cargo build --release, or set EMBROIDER)" >&2; exit 2; }
[ -f "$SCORE_DIR/score.py" ] || { echo "run.sh: no score.py under $SCORE_DIR (set SHARED)" >&2; exit 2; }

# The palette in use (the last --palette wins) and the thread width, from the extra arguments;
# ARGS_NOPAL is the extra arguments without --palette, for the extra exact runs.
PALETTE=brother PAL_EXPLICIT="" THREAD_MM=0.4 ARGS_NOPAL=()
args=("$@")
for ((i = 0; i < ${#args[@]}; i++)); do
    a=${args[i]}
    case $a in
        --palette) PALETTE=${args[i + 1]:-} PAL_EXPLICIT=1; i=$((i + 1)); continue ;;
        --palette=*) PALETTE=${a#--palette=} PAL_EXPLICIT=1; continue ;;
        --thread-mm) THREAD_MM=${args[i + 1]:-}; ARGS_NOPAL+=("$a" "$THREAD_MM"); i=$((i + 1)); continue ;;
        --thread-mm=*) THREAD_MM=${a#--thread-mm=} ;;
    esac
    ARGS_NOPAL+=("$a")
done

floor_palette() { # the floor's palette for an embroider --palette value: exact, or a file
    local stem=${1//-/_} f
    if [ "$1" = exact ]; then echo exact; return; fi
    if [ -n "${FLOOR_PALETTE:-}" ]; then echo "$FLOOR_PALETTE"; return; fi
    if [ -f "$1" ]; then echo "$1"; return; fi
    for f in "$DATA/$stem.csv" "$DATA/$stem"_*.csv; do # brother -> brother_pec.csv
        if [ -f "$f" ]; then echo "$f"; return; fi
    done
    echo "$1" # not found: floor.py says so, the row shows no floor
}

WORK=${KEEP:-$(mktemp -d "${TMPDIR:-/tmp}/embroider-eval.XXXXXX")}
mkdir -p "$WORK"
[ -n "${KEEP:-}" ] || trap 'rm -rf "$WORK"' EXIT
[ -z "$FLOOR_CACHE" ] || mkdir -p "$FLOOR_CACHE"

"$PYTHON" "$HERE/gradients.py" "$WORK/gradients" >/dev/null || { echo "run.sh: gradients.py failed" >&2; exit 1; }

floor() { # design image size palette report out
    local key=""
    if [ -n "$FLOOR_CACHE" ]; then
        key=$({ cat "$HERE/floor.py" "$1" "$2"; [ "$4" = exact ] || cat "$4" 2>/dev/null; echo "$3 $4"; } | sha1sum | cut -c1-16)
        if [ -f "$FLOOR_CACHE/$key.json" ]; then
            cp "$FLOOR_CACHE/$key.json" "$6.base"
        fi
    fi
    # The cached part is the palette's floor; the sewn pair ("used") depends on the run.
    if [ -f "$6.base" ]; then
        "$PYTHON" "$HERE/floor.py" "$1" "$2" --size-mm "$3" --palette "$4" --report "$5" \
            --base "$6.base" >"$6" 2>"$6.err"
    else
        "$PYTHON" "$HERE/floor.py" "$1" "$2" --size-mm "$3" --palette "$4" --report "$5" >"$6" 2>"$6.err"
        [ -z "$key" ] || [ ! -s "$6" ] || cp "$6" "$FLOOR_CACHE/$key.json"
    fi
}

STATUS=0
one() { # name design size palette explicit truth -- extra args
    local name=$1 design=$2 size=$3 pal=$4 explicit=$5 truth=$6 cat; shift 6
    local tag=$name.$pal image fp colours flag=""
    tag=${tag//\//_}
    image=$("$PYTHON" "$HERE/evaltool.py" image "$design")
    if ! "$EMBROIDER" convert "$design" --size-mm "$size" -o "$WORK/$tag.pes" --svg "$WORK/$tag.svg" \
        --report "$WORK/$tag.report.json" -q "$@" 2>"$WORK/$tag.err"; then
        echo "{\"error\": \"embroider failed: $(head -c 200 "$WORK/$tag.err" | tr -d '"\n')\"}" >"$WORK/$tag.score.json"
        STATUS=1
    else
        colours=$("$PYTHON" "$HERE/evaltool.py" colors "$WORK/$tag.pes" "$WORK/$tag.svg" 2>>"$WORK/$tag.err")
        [ -n "$colours" ] || flag=pec
        "$PYTHON" "$SCORE_DIR/score.py" "$WORK/$tag.pes" "$design" --image "$image" --size-mm "$size" \
            --thread-mm "$THREAD_MM" ${truth:+--truth "$truth"} ${colours:+--colors "$colours"} \
            >"$WORK/$tag.score.json" 2>>"$WORK/$tag.err" || STATUS=1
    fi
    # Without --palette the binary's default is in use: take its name from the report
    # (`catalogue`), as the default may change; brother when the report does not say.
    if [ -z "$explicit" ]; then
        cat=$("$PYTHON" "$HERE/evaltool.py" catalogue "$WORK/$tag.report.json")
        [ -z "$cat" ] || pal=$cat
    fi
    fp=$(floor_palette "$pal")
    floor "$design" "$image" "$size" "$fp" "$WORK/$tag.report.json" "$WORK/$tag.floor.json"
    "$PYTHON" "$HERE/evaltool.py" row "$name" "$pal" "$WORK/$tag.score.json" "$WORK/$tag.floor.json" \
        "$WORK/$tag.report.json" "$flag"
}

"$PYTHON" "$HERE/evaltool.py" header
for d in $ONLY; do
    case $d in
        feather) one feather "$SHARED/fixtures/feather/feather.json" 99 "$PALETTE" "$PAL_EXPLICIT" "" "$@" ;;
        eagle) one eagle "$ROOT/embroider-cli/tests/fixtures/eagle/eagle.json" 100 "$PALETTE" "$PAL_EXPLICIT" "" "$@" ;;
        ramp | bands | arc | wave | vortex)
            g=$WORK/gradients/$d
            one "$d" "$g.json" 100 "$PALETTE" "$PAL_EXPLICIT" "$g.npz" "$@"
            [ "$PALETTE" = exact ] || one "$d" "$g.json" 100 exact 1 "$g.npz" "${ARGS_NOPAL[@]}" --palette exact
            ;;
        *) echo "run.sh: unknown design $d" >&2; STATUS=2 ;;
    esac
done
[ -z "${KEEP:-}" ] || echo "outputs kept in $WORK" >&2
exit $STATUS
