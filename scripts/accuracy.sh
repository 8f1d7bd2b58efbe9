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
# Then the same scenes through the real parallel pipeline: bin/master
# with P = 1, 2, 4, 8 PEs (a private PVM: PVM_TMP=$(mktemp -d), the
# master starts and halts its own pvmd) and bin/vprender (in process), at
# quality 1 1 (the VolPack settings) and 2 2, each frame's 8-bit PNG
# against the reference's 8-bit PNG; appended to report.md and
# tradeoff.tsv (mode master-pP / vprender), work files in
# build/accuracy/pvm/.
# Environment: BUILD (default build/release), ACC_REPEAT (frames per
# median, default 5), ACC_REF_STEP (reference step, default 0.125),
# ACC_QUICK=1 (fewer configurations), ACC_PVM=0 (skip the parallel
# runs), ACC_PVM_P (PE counts, default "1 2 4 8"), ACC_PVM_ONLY=1 (redo
# only the parallel runs on the output of an earlier run), ACC_PYTHON
# (the python with VTK for the VTK peer, default /usr/bin/python3).
# Peers: VolPack (bench/peer_volpack) and VTK's CPU ray caster
# (tests/bench/peer_vtk.py under xvfb-run) render the same scenes; their
# points go on the plot and into report.md (skipped, with the reason,
# where absent).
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
if [ "${ACC_PVM_ONLY:-0}" = 1 ] && [ -f "$out/report.md" ]; then
    # drop the parallel part of the earlier run; keep the rest
    sed -i '/^<!-- pvm -->$/,$d' "$out/report.md"
    sed -i '/^# pvm rows/,$d' "$out/tradeoff.tsv"
else
    "$bin" "$@" || { echo "accuracy: error: '$bin' failed" >&2; exit 1; }
fi

# ---- the parallel pipeline: bin/master with P PEs ----
names=$(grep -v '^#' "$out/tradeoff.tsv" | awk 'NF { print $1 }' | uniq)
nfr=$((${ACC_REPEAT:-5} + 1))   # frame 0 is the warm-up (classification)
last=$((nfr - 1))
pdir=$out/pvm
median() {  # median of the numbers on stdin, "nan" if none
    sort -g | awk '{ a[NR] = $1 } END {
        if (NR == 0) print "nan"
        else if (NR % 2) print a[(NR + 1) / 2]
        else print (a[NR / 2] + a[NR / 2 + 1]) / 2 }'
}
frame_ms() {  # $1 timing CSV: median of total_ms - write_ms, frames 1..
    awk -F, 'NR > 2 { print $8 - $7 }' "$1" | median
}
pvm_skip=
if [ "${ACC_PVM:-1}" = 0 ]; then
    pvm_skip="ACC_PVM=0"
elif [ ! -x bin/master ] || [ ! -x bin/slave ] || [ ! -x bin/vprender ]; then
    pvm_skip="bin/master, bin/slave or bin/vprender not built (make all)"
elif [ ! -x "${PVM_ROOT:-/usr/lib/pvm3}/lib/pvmd" ]; then
    pvm_skip="no pvmd in ${PVM_ROOT:-/usr/lib/pvm3}/lib"
fi
{
    echo "<!-- pvm -->"
    echo "# The parallel pipeline: P = 1 vs P = 8"
    echo
} > "$out/pvm.md"
if [ -n "$pvm_skip" ]; then
    echo "skipped: $pvm_skip" >> "$out/pvm.md"
    echo >> "$out/pvm.md"
    echo "accuracy: parallel runs skipped: $pvm_skip" >&2
else
    export PVM_ROOT=${PVM_ROOT:-/usr/lib/pvm3} PVM_ALLOW_ROOT=1
    PVM_TMP=$(mktemp -d /tmp/pvmt.XXXXXX) || exit 1
    export PVM_TMP
    pvm_cleanup() {
        # the master halts the pvmd it started; halt one left behind
        if [ -f "$PVM_TMP/pvmd.$(id -u)" ]; then
            (echo halt | timeout 20 pvm >/dev/null 2>&1) 2>/dev/null || true
        fi
        rm -rf "$PVM_TMP"
    }
    trap pvm_cleanup EXIT
    trap 'exit 130' INT TERM
    rm -rf "$pdir"
    mkdir -p "$pdir"
    cat >> "$out/pvm.md" <<EOF
The same scenes rendered by the whole pipeline: \`bin/master -n P\`
(PVM, one brick per PE, binary-swap compositing, collect to PE 0, warp,
PNG written by the master) and, for comparison, \`bin/vprender\` (the
same renderer in one process, no PVM).  Scene files:
\`$pdir/SCENE-qQ.scene\` (the settings above plus \`quality\` and
$nfr \`render\` lines of the same view).  Time: median over frames
1..$last of \`total_ms - write_ms\` from \`--timing\` (frame 0, which
classifies, is left out, and so is writing the PNG): for the master the
wall time of a frame of an animation as the master sees it, messages
included; for vprender the time of vp_render().  Times are on a 2-core
machine, so P > 2 PEs share 2 cores: the P = 4 and 8 rows measure the
overhead of the decomposition, not a speed-up.

Error: the frame's 8-bit RGB PNG (composited over the background, as
the master writes it by default) against the reference's 8-bit RGB PNG
(\`ref_SCENE.png\`), over R, G, B in 0..1 (PSNR against peak 1).  This
compares like with like, but it is not the same measure as the tables
above (float premultiplied RGBA, no rounding): each image is rounded to
8 bits, which adds up to 1/255 (0.0039) to a pixel's difference.
"vs P=1" and "vs in-process" are the largest channel difference, in
1/255 units, against the P = 1 frame and the \`vprender\` frame.
max-ray-opacity is 1 in all these scenes, so the image should not
depend on P beyond float rounding (tests/integration/t2001-p-invariance.sh
asserts 1/255).

EOF
    printf 'Load average at the start of these runs: %s (P > 2 rows and\nrepeated runs vary by tens of percent here; compare rows, not runs).\n\n' \
        "$(cut -d' ' -f1-3 /proc/loadavg 2>/dev/null)" >> "$out/pvm.md"
    printf '# pvm rows: rmse over 8-bit RGB PNGs (not float RGBA); mode master-pP or vprender\n' \
        >> "$out/tradeoff.tsv"
    ok_runs=0
    bad_runs=0
    for s in $names; do
        [ -f "$out/pvm_$s.scene" ] || continue
        {
            echo "## $s (parallel pipeline)"
            echo
            echo "| run | P | quality | ms/frame | RMSE | max abs | PSNR dB | vs P=1 (1/255) | vs in-process (1/255) |"
            echo "|---|---|---|---|---|---|---|---|---|"
        } >> "$out/pvm.md"
        for q in "1 1" "2 2"; do
            tag=q$(echo "$q" | tr -d ' ')
            sf=$s-$tag.scene
            {
                cat "$out/pvm_$s.scene"
                echo "quality $q"
                i=0
                while [ $i -lt $nfr ]; do echo "render f$i.png"; i=$((i + 1)); done
            } > "$pdir/$sf"
            for P in vp ${ACC_PVM_P:-1 2 4 8}; do
                d=$pdir/$s-$tag-$P
                mkdir -p "$d"
                if [ "$P" = vp ]; then
                    run=vprender; pes=-; mode=vprender
                    (cd "$d" && timeout 300 "$top/bin/vprender" --quiet \
                        --timing t.csv "../$sf" </dev/null >out.txt 2>err.txt)
                else
                    run=master; pes=$P; mode=master-p$P
                    (cd "$d" && timeout 300 "$top/bin/master" -n "$P" --quiet \
                        --timing t.csv "../$sf" </dev/null >out.txt 2>err.txt)
                fi
                rc=$?
                img=$d/f$last.png
                if [ $rc -ne 0 ] || [ ! -f "$img" ] || [ ! -f "$d/t.csv" ]; then
                    why=$(grep -v '^\[t' "$d/err.txt" | tail -n 1)
                    echo "accuracy: $s $tag $run $pes failed (exit $rc): $why" >&2
                    echo "| $run | $pes | $q | failed (exit $rc): $why ||||||" >> "$out/pvm.md"
                    bad_runs=$((bad_runs + 1))
                    continue
                fi
                e=$("$bin" --png-error "$out/ref_$s.png" "$img")
                if [ -z "$e" ]; then
                    echo "| $run | $pes | $q | no error measure (see stderr) ||||||" >> "$out/pvm.md"
                    bad_runs=$((bad_runs + 1))
                    continue
                fi
                ok_runs=$((ok_runs + 1))
                ms=$(frame_ms "$d/t.csv")
                set -- $e
                rmse=$2 maxabs=$4 psnr=$6
                v1=-
                vv=-
                [ "$P" != vp ] && [ -f "$pdir/$s-$tag-1/f$last.png" ] &&
                    v1=$("$bin" --png-error "$pdir/$s-$tag-1/f$last.png" "$img" | awk '{ print $8 }')
                [ "$P" != vp ] && [ -f "$pdir/$s-$tag-vp/f$last.png" ] &&
                    vv=$("$bin" --png-error "$pdir/$s-$tag-vp/f$last.png" "$img" | awk '{ print $8 }')
                printf '| %s | %s | %s | %.2f | %.5f | %.4f | %.2f | %s | %s |\n' \
                    "$run" "$pes" "$q" "$ms" "$rmse" "$maxabs" "$psnr" "$v1" "$vv" \
                    >> "$out/pvm.md"
                printf '%s\t%s\t%s\t0\t%s\t%s\t%s\t0\t1\t0\t0\n' "$s" "$ms" \
                    "$rmse" "$mode" "${q% *}" "${q#* }" >> "$out/tradeoff.tsv"
            done
        done
        echo >> "$out/pvm.md"
        echo "accuracy: $s: parallel pipeline done"
    done
    pvm_cleanup
    trap - EXIT
    echo "accuracy: parallel runs: $ok_runs ok, $bad_runs failed"
fi
cat >> "$out/pvm.md" <<'EOF'
# What is not a knob

**Normal encoding.**  Fixed, no knob: every voxel's gradient direction
is quantised to an octahedral map of the unit sphere on a 128 x 128 grid
(2^14 = 16384 directions, cells of about 1.4 degrees) plus one code for
a zero gradient (ambient only, never NaN): 16385 codes, kept in 16 bits;
shading is a table lookup per code (the post-classified path shades
the exact normal of each interpolated gradient instead).  Gradient magnitudes (for the
gradient opacity term) are quantised to 4096 levels; voxel opacities
are kept as floats, not 8 bits.  Its error is in every row above; the
"vs finest" column removes the sampling error but keeps this one.

**Compositing precision in the exchange.**  Fixed, no knob: binary-swap
exchanges and composites premultiplied float RGBA (32 bits a channel),
and the collect to PE 0 sends float RGBA too (zlib, lossless); there is
no 8-bit exchange option.  So P changes only the order of float
rounding (see the "vs P=1" columns).  The one 8-bit step is the PNG the
master writes.

EOF
cat "$out/pvm.md" >> "$out/report.md"

# ---- peers: VolPack and VTK render the same scenes ----
# VolPack 1.0b3 (libvolpack1-dev, through bench/peer_volpack: the brain
# scene, VolPack's own example) and VTK 9.1's CPU ray caster
# (python3-vtk9, tests/bench/peer_vtk.py under xvfb-run: the scenes
# without depth cueing, which VTK does not have), each at its own
# knobs, registered to the reference on a 1/4-pixel grid (accuracy
# --png-error-reg), over 8-bit RGB PNGs like the pipeline rows.
peer_py=${ACC_PYTHON:-/usr/bin/python3}
{
    echo "# Peers: VolPack and VTK on the same scenes"
    echo
    echo "Error: the peer's 8-bit RGB PNG against the reference's 8-bit RGB PNG"
    echo "(as the pipeline rows above), after registering it to the reference"
    echo "(a shift on a 1/4-pixel grid within 1.5 pixels; VolPack's warp puts"
    echo "its image up to 1.25 pixels off ours).  Time: median of the renders"
    echo "after an untimed one (VolPack: vpRenderClassifiedVolume; VTK: one"
    echo "vtkRenderWindow::Render() offscreen under Xvfb, which includes"
    echo "drawing the image)."
    echo
    echo "| scene | peer | knobs | ms/frame | RMSE | PSNR dB | shift (px) |"
    echo "|---|---|---|---|---|---|---|"
} > "$out/peers.md"
printf '# peer rows: rmse over 8-bit RGB PNGs after registration; mode peer-volpack or peer-vtk-sD\n' \
    >> "$out/tradeoff.tsv"
peer_row() {  # scene name knobs png ms mode
    e=$("$bin" --png-error-reg "$out/ref_$1.png" "$4")
    [ -n "$e" ] || { echo "| $1 | $2 | $3 | no error measure |||" >> "$out/peers.md"; return; }
    set -- "$@" $e
    # $8 rmse, $12 psnr, $16 $17 the shift
    printf '| %s | %s | %s | %.2f | %.5f | %.2f | %s %s |\n' "$1" "$2" "$3" \
        "$5" "$8" "${12}" "${16}" "${17}" >> "$out/peers.md"
    printf '%s\t%s\t%s\t0\t%s\t1\t1\t0\t1\t0\t0\n' "$1" "$5" "$8" "$6" \
        >> "$out/tradeoff.tsv"
}
pv=$BUILD/bench/peer_volpack
if [ -x "$pv" ] && [ -r /usr/share/doc/libvolpack1-dev/examples/brainsmall.den ] &&
    [ -f "$out/ref_brain.png" ]; then
    r=$("$pv" /usr/share/doc/libvolpack1-dev/examples/brainsmall.den \
        "$out/peer_volpack_brain.png" "${ACC_REPEAT:-5}")
    if [ -n "$r" ]; then
        peer_row brain VolPack "rendervolume settings" \
            "$out/peer_volpack_brain.png" "$(echo "$r" | awk '{ print $2 }')" peer-volpack
    else
        echo "| brain | VolPack | failed (see stderr) |||||" >> "$out/peers.md"
    fi
    echo "accuracy: VolPack peer done"
else
    echo "| brain | VolPack | skipped: $pv or brainsmall.den (libvolpack1-dev) missing |||||" >> "$out/peers.md"
    echo "accuracy: VolPack peer skipped ($pv or libvolpack1-dev missing)" >&2
fi
if ! command -v xvfb-run >/dev/null 2>&1; then
    vtk_skip="xvfb-run not installed (xvfb)"
elif ! "$peer_py" -c 'import vtk' >/dev/null 2>&1; then
    vtk_skip="$peer_py cannot import vtk (python3-vtk9)"
else
    vtk_skip=
fi
if [ -n "$vtk_skip" ]; then
    echo "| all | VTK | skipped: $vtk_skip |||||" >> "$out/peers.md"
    echo "accuracy: VTK peer skipped: $vtk_skip" >&2
else
    for s in $names; do
        [ -f "$out/pvm_$s.scene" ] && [ -f "$out/vol_$s.nrrd" ] || continue
        if grep -q '^depthcue' "$out/pvm_$s.scene"; then
            echo "| $s | VTK | skipped: the scene uses depth cueing, which VTK lacks |||||" >> "$out/peers.md"
            continue
        fi
        for sd in 1 0.5 0.25; do
            png=$out/peer_vtk_${s}_$sd.png
            r=$(xvfb-run -a "$peer_py" tests/bench/peer_vtk.py "$out/pvm_$s.scene" \
                "$out/vol_$s.nrrd" "$png" "$sd" "${ACC_REPEAT:-5}" 2>"$out/peer_vtk.err" |
                awk '$1 == "ms" { print $2 }')
            if [ -n "$r" ] && [ -f "$png" ]; then
                peer_row "$s" VTK "sample distance $sd" "$png" "$r" "peer-vtk-s$sd"
            else
                echo "| $s | VTK | sample distance $sd: failed ($(tail -n 1 "$out/peer_vtk.err")) |||||" >> "$out/peers.md"
            fi
        done
        echo "accuracy: VTK peer $s done"
    done
fi
echo >> "$out/peers.md"
cat "$out/peers.md" >> "$out/report.md"

if command -v gnuplot >/dev/null 2>&1; then
    # per scene: all points and the Pareto-optimal ones (joined in order
    # of time), once against the reference (columns 3, 4) and once
    # against our finest configuration (columns 10, 11; its own zero
    # error cannot go on a log axis and is left out)
    for s in $names; do
        awk -v s="$s" '$1 == s && $5 !~ /^(master|vprender|peer)/ { print $2, $3 }' \
            "$out/tradeoff.tsv" > "$out/all_$s.dat"
        awk -v s="$s" '$1 == s && $5 == "peer-volpack" { print $2, $3 }' \
            "$out/tradeoff.tsv" > "$out/volpack_$s.dat"
        awk -v s="$s" '$1 == s && $5 ~ /^peer-vtk/ { print $2, $3 }' \
            "$out/tradeoff.tsv" | sort -g > "$out/vtk_$s.dat"
        awk -v s="$s" '$1 == s && $5 ~ /^master/ { print $2, $3 }' \
            "$out/tradeoff.tsv" > "$out/pvm_$s.dat"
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
            if [ "$1" = all ] && [ -s "$out/pvm_$s.dat" ]; then
                printf ", '%s/pvm_%s.dat' using 1:2 with points pt 9 ps 1.3 " \
                    "$out" "$s"
                printf "lc %d title '%s master P=1..8 (8-bit RGB)'" "$i" "$s"
            fi
            if [ "$1" = all ] && [ -s "$out/volpack_$s.dat" ]; then
                printf ", '%s/volpack_%s.dat' using 1:2 with points pt 5 ps 2 " \
                    "$out" "$s"
                printf "lc %d title '%s VolPack'" "$i" "$s"
            fi
            if [ "$1" = all ] && [ -s "$out/vtk_$s.dat" ]; then
                printf ", '%s/vtk_%s.dat' using 1:2 with linespoints pt 13 ps 2 " \
                    "$out" "$s"
                printf "dt 2 lc %d title '%s VTK ray caster'" "$i" "$s"
            fi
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
        echo "set key bottom left font ',9'"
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
