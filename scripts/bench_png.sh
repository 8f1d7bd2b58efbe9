#!/bin/sh
# scripts/bench_png.sh: speed against size of the PNG encoders on orbit
# frames ('make bench-png'): renders BENCH_PNG_VIEWS views (default 4,
# around y) of the 4x brainsmall copy (build/volcache, made once as
# scripts/bench_lib.sh makes it) at 512^2 and 1024^2, in the grey look
# of the orbit benchmark (tests/bench/ab-grey.scene) and the coloured
# one (ab-rgb.scene), as RGB and as RGBA (--alpha) PNGs, then runs
# tests/bench/bench_png.c on each kind (BENCH_PNG_ROUNDS rounds in
# turns, default 9) and prints its table: CPU ms a frame (median and
# range over rounds) and bytes, per encoder.
#
#   sh scripts/bench_png.sh          (BENCH_PNG_SCALE=1: brainsmall)
set -eu
top=$(cd "$(dirname "$0")/.." && pwd)
TOP=$top
BUILD=${BUILD:-build/release}
BIN=$top/bin
bench=$top/$BUILD/bench/bench_png
views=${BENCH_PNG_VIEWS:-4} rounds=${BENCH_PNG_ROUNDS:-9}
scale=${BENCH_PNG_SCALE:-4}
. "$top/scripts/bench_lib.sh"
if [ ! -r "$BENCH_BRAIN" ] || [ ! -x "$BIN/vprender" ] || [ ! -x "$bench" ]; then
    echo "bench_png: needs $BENCH_BRAIN (libvolpack1-dev), bin/vprender and $bench; skipped" >&2
    exit 0
fi
vol=$(bench_volume "$scale")
work=$(mktemp -d "${TMPDIR:-/tmp}/bench_png.XXXXXX")
trap 'rm -rf "$work"' EXIT INT TERM
sh "$top/scripts/orbit.sh" "$views" y >"$work/orbit.txt"
echo "bench_png: $(basename "$vol"), $views views, $rounds rounds, commit $(git -C "$top" rev-parse --short HEAD 2>/dev/null || echo '?')"
for look in grey rgb; do
    for size in 512 1024; do
        sed "s|^volume .*|volume $vol|; s|^image .*|image $size $size|" \
            "$top/tests/bench/ab-$look.scene" >"$work/scene.txt"
        for kind in rgb rgba; do
            d=$work/$look-$size-$kind
            mkdir -p "$d"
            alpha=
            [ $kind = rgba ] && alpha=--alpha
            # shellcheck disable=SC2086
            "$BIN/vprender" --quiet $alpha -o "$d/f%02d.png" "$work/scene.txt" \
                <"$work/orbit.txt" >/dev/null
            echo "## $look look, $size^2, $kind"
            "$bench" -r "$rounds" "$d"/f*.png
        done
    done
done
