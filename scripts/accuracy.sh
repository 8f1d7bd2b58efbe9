#!/bin/sh
# scripts/accuracy.sh: `make accuracy`.  What accuracy costs in time.
#
# Runs $BUILD/bench/accuracy (tests/bench/accuracy.c): a fixed scene set
# (brainsmall with the VolPack example settings, the same with a colour
# transfer function, the vp_gen sphere, Marschner-Lobb) rendered by our
# renderer under every accuracy knob (mode, slices per voxel, image
# scale, min-opacity, max-ray-opacity), each compared with the finest
# reference (tests/ref, double-precision ray casting).  Writes
#   build/accuracy/report.md     Markdown tables, Pareto front marked
#   build/accuracy/tradeoff.tsv  the data
#   build/accuracy/tradeoff.png  error vs time (gnuplot), fronts as lines
#   build/accuracy/{ref,ours}_SCENE.png
# Environment: BUILD (default build/release), ACC_REPEAT (frames per
# median, default 5), ACC_REF_STEP (reference step, default 0.125),
# ACC_QUICK=1 (fewer configurations).
set -u
top=$(cd "$(dirname "$0")/.." && pwd)
cd "$top" || exit 1
BUILD=${BUILD:-build/release}
out=build/accuracy
bin=$BUILD/bench/accuracy
if [ ! -x "$bin" ]; then
    echo "accuracy: error: '$bin' not built (run 'make BUILD=$BUILD tests')" >&2
    exit 1
fi
mkdir -p "$out"
set -- "$out" --repeat "${ACC_REPEAT:-5}" --ref-step "${ACC_REF_STEP:-0.125}"
[ "${ACC_QUICK:-0}" = 1 ] && set -- "$@" --quick
"$bin" "$@" || { echo "accuracy: error: '$bin' failed" >&2; exit 1; }

if command -v gnuplot >/dev/null 2>&1; then
    # per scene: all points and the Pareto-optimal ones (joined in order
    # of time), once against the reference (columns 3, 4) and once
    # against our finest configuration (columns 10, 11; its own zero
    # error cannot go on a log axis and is left out)
    names=$(grep -v '^#' "$out/tradeoff.tsv" | awk 'NF { print $1 }' | uniq)
    for s in $names; do
        awk -v s="$s" '$1 == s { print $2, $3 }' "$out/tradeoff.tsv" \
            > "$out/all_$s.dat"
        awk -v s="$s" '$1 == s && $4 == 1 { print $2, $3 }' \
            "$out/tradeoff.tsv" | sort -g > "$out/front_$s.dat"
        awk -v s="$s" '$1 == s && $10 > 0 { print $2, $10 }' \
            "$out/tradeoff.tsv" > "$out/allself_$s.dat"
        awk -v s="$s" '$1 == s && $11 == 1 && $10 > 0 { print $2, $10 }' \
            "$out/tradeoff.tsv" | sort -g > "$out/frontself_$s.dat"
    done
    panel() {   # $1 file prefix (all|allself), $2 front prefix, $3 title
        echo "set title '$3'"
        printf "plot "
        i=1
        sep=""
        for s in $names; do
            printf "%s'%s/%s_%s.dat' using 1:2 with points pt 7 ps 0.7 " \
                "$sep" "$out" "$1" "$s"
            printf "lc %d notitle, '%s/%s_%s.dat' using 1:2 " "$i" "$out" "$2" "$s"
            printf "with linespoints pt 6 ps 1.5 lw 2 lc %d title '%s'" "$i" "$s"
            sep=", "
            i=$((i + 1))
        done
        echo
    }
    {
        echo "set terminal pngcairo size 1400,600 noenhanced"
        echo "set output '$out/tradeoff.png'"
        echo "set multiplot layout 1,2"
        echo "set xlabel 'ms per frame (median)'"
        echo "set ylabel 'RMSE (premultiplied RGBA, 0..1)'"
        echo "set logscale xy"
        echo "set grid"
        echo "set key top right"
        panel all front "error vs reference ray caster (lines: Pareto fronts)"
        panel allself frontself \
            "error vs our finest configuration (lines: Pareto fronts)"
        echo "unset multiplot"
    } > "$out/tradeoff.gp"
    if ! gnuplot "$out/tradeoff.gp" 2>"$out/gnuplot.err"; then
        # no cairo in this gnuplot: fall back to the libgd png terminal
        sed -i 's/^set terminal pngcairo.*/set terminal png size 1400,600/' \
            "$out/tradeoff.gp"
        gnuplot "$out/tradeoff.gp" 2>>"$out/gnuplot.err" ||
            echo "accuracy: warning: gnuplot failed (see $out/gnuplot.err)" >&2
    fi
    [ -s "$out/tradeoff.png" ] && echo "accuracy: plot $out/tradeoff.png"
else
    echo "accuracy: warning: gnuplot not found, no plot" >&2
fi
echo "accuracy: report $out/report.md"
