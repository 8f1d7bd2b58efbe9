#!/bin/sh
# scripts/bench_orbit.sh: what users do, an orbit (a new view every
# frame), end to end.  Prints the Markdown tables of the README's
# benchmark section:
#
#  1. bin/master -n 1 against -n 2, end-to-end frames per second (the
#     master's time per frame: send, render, composite, collect, warp,
#     image to the master, waiting for the writer; PNG frames written),
#     on brainsmall and its 2x, 4x (and 8x) upsampled copies at 512^2
#     and 1024^2, in turns (P = 1 first in odd rounds, P = 2 first in
#     even ones), medians over the rounds of the per-round ratio; the
#     worst frame after the first against the median, which frame it was
#     and which phase made it slow; and each phase's median at P = 1 and
#     P = 2 (where the time per frame goes);
#  2. our renderer against VolPack on the same orbit at VolPack's
#     settings, frame by frame in turns (bench_vp -O);
#  3. the same orbit through VTK's CPU ray caster (2 threads, offscreen
#     under xvfb-run; skipped with a message when python3-vtk9 or xvfb
#     is missing) next to VolPack and us;
#  4. peak memory per voxel: ours (vprender, P = 1), VolPack, VTK.
#
#   sh scripts/bench_orbit.sh [quick]
#
# Environment: BENCH_FRAMES (orbit frames, default 36; quick 12),
# BENCH_ROUNDS (default 3; quick 2), BENCH_8X=1 adds the 1024x1024x672
# copy (built once, about 1 GB in build/volcache, 4 GB per run),
# BENCH_SIZES (default "512 1024"; quick "512"), BENCH_SCALES (the
# volumes by upsampling factor, default "1 2 4", quick "1 2"; overrides
# BENCH_8X), BENCH_E2E_ONLY=1 stops after table 1, BENCH_MASTER_ARGS
# adds options to every master run (e.g. "--balance-margin 8" for an A/B
# of the moving cuts).  Upsampled copies are
# cached in build/volcache (make clean removes them).
set -eu
TOP=$(cd "$(dirname "$0")/.." && pwd)
BUILD=${BUILD:-build/release}
BIN=${BENCH_BIN:-$TOP/bin}
export PVM_ROOT=${PVM_ROOT:-/usr/lib/pvm3} PVM_ALLOW_ROOT=1
quick=0
[ "${1:-}" = quick ] && quick=1
if [ $quick = 1 ]; then
    FRAMES=${BENCH_FRAMES:-12} ROUNDS=${BENCH_ROUNDS:-2}
    SIZES=${BENCH_SIZES:-512} SCALES="1 2"
else
    FRAMES=${BENCH_FRAMES:-36} ROUNDS=${BENCH_ROUNDS:-3}
    SIZES=${BENCH_SIZES:-512 1024} SCALES="1 2 4"
    [ "${BENCH_8X:-0}" = 1 ] && SCALES="$SCALES 8"
fi
SCALES=${BENCH_SCALES:-$SCALES}
. "$TOP/scripts/bench_lib.sh"
if [ ! -r "$BENCH_BRAIN" ] || [ ! -x "$BIN/master" ]; then
    echo "bench_orbit: needs $BENCH_BRAIN (libvolpack1-dev) and bin/master; skipped" >&2
    exit 0
fi
work=$TOP/build/bench_orbit
rm -rf "$work"
mkdir -p "$work"

dims_of() {
    case $1 in 1) echo 128x128x84 ;; 2) echo 256x256x168 ;;
        4) echo 512x512x336 ;; 8) echo 1024x1024x672 ;; esac
}
sh "$TOP/scripts/orbit.sh" $((FRAMES + 1)) y >"$work/orbit.txt"

# run P VOL SIZE TAG: one orbit through the master; prints "ms_per_frame
# worst_over_median" from the timing CSV (frame 0, which classifies,
# left out)
run() {
    d=$work/$4
    mkdir -p "$d"
    bench_look "$2" "$3" >"$d/scene.txt"
    PVM_TMP=$(mktemp -d /tmp/pvmt.XXXXXX)
    export PVM_TMP
    # shellcheck disable=SC2086
    if ! timeout 1200 "$BIN/master" -n "$1" ${BENCH_MASTER_ARGS:-} --quiet -o "$d/f%04d.png" \
        --timing "$d/t.csv" "$d/scene.txt" <"$work/orbit.txt" \
        >"$d/out.txt" 2>"$d/err.txt"; then
        echo "bench_orbit: run $4 failed:" >&2
        cat "$d/err.txt" >&2
        rm -rf "$PVM_TMP"
        return 1
    fi
    rm -rf "$PVM_TMP"
    # after frame 0: the mean total, the worst total over the median, which
    # frame that was and the phase that exceeded its own median most
    # there (other = total minus the phases: the image to the master,
    # the next frame's message, the wait for the writer); then each
    # phase's median, and the CPU time of the PNG write and of the
    # master's main thread (columns found by their header names)
    awk -F, -v ph="setup render composite collect write warp other total write_cpu main_cpu" '
        function median(a, n,   i, j, v, b) {
            for (i = 1; i <= n; i++) b[i] = a[i]
            for (i = 2; i <= n; i++) { v = b[i]; for (j = i - 1; j >= 1 && b[j] > v; j--) b[j + 1] = b[j]; b[j + 1] = v }
            return n % 2 ? b[(n + 1) / 2] : (b[n / 2] + b[n / 2 + 1]) / 2
        }
        NR == 1 { for (i = 1; i <= NF; i++) c[$i] = i; next }
        NR > 2 {
            n++; fr[n] = $c["frame"]
            v[1, n] = $c["setup_ms"]; v[2, n] = $c["render_ms"]
            v[3, n] = $c["composite_ms"]; v[4, n] = $c["collect_ms"]
            v[5, n] = $c["write_ms"]; v[6, n] = $c["warp_ms"]
            v[8, n] = $c["total_ms"]
            v[7, n] = v[8, n] - (v[1, n] + v[2, n] + v[3, n] + v[4, n] + v[6, n])
            v[9, n] = $c["write_cpu_ms"]; v[10, n] = $c["main_cpu_ms"]
            s += v[8, n]
            # the PE load: render CPU, PE 0 with its serial work for
            # the image (what --balance-margin balances); max/mean
            k = split($c["pe_render_ms"], pe, " ")
            if (k > 0 && ("pe0_serial_ms" in c)) pe[1] += $c["pe0_serial_ms"]
            lm = 0; ls = 0
            for (i = 1; i <= k; i++) { ls += pe[i]; if (pe[i] > lm) lm = pe[i] }
            bal[n] = ls > 0 ? lm * k / ls : 1
            if (bal[n] > balw) balw = bal[n]
        }
        END {
            np = split(ph, name, " ")
            for (k = 1; k <= np; k++) {
                for (i = 1; i <= n; i++) col[i] = v[k, i]
                m[k] = median(col, n)
            }
            w = 1
            for (i = 2; i <= n; i++) if (v[8, i] > v[8, w]) w = i
            wp = 1
            for (k = 2; k < 8; k++)
                if (v[k, w] - m[k] > v[wp, w] - m[wp]) wp = k
            printf "%.3f %.2f %d %s %.1f", s / n, v[8, w] / m[8], fr[w], name[wp], v[wp, w] - m[wp]
            for (k = 1; k <= np; k++) printf " %.2f", m[k]
            printf " %.3f %.3f\n", median(bal, n), balw
        }' "$d/t.csv"
    rm -f "$d"/f*.png
}
med() { sort -g | awk '{ v[++n] = $1 } END { print n % 2 ? v[(n + 1) / 2] : (v[n / 2] + v[n / 2 + 1]) / 2 }'; }

echo "## Orbits end to end: master -n 1 against -n 2 ($(nproc) CPUs)"
echo
echo "brainsmall and its upsampled copies, VolPack's rendervolume look,"
echo "an orbit of $FRAMES frames around y (a new view every frame), PNG"
echo "frames written; ms per frame = the master's time per frame after the"
echo "first (the sum of these is the run's wall time), fps = 1000 / ms;"
echo "medians over $ROUNDS rounds in turns; speed-up = median of the per-round"
echo "ratio P=1 / P=2; worst = the slowest frame after the first over the median"
echo "(median over the rounds), and in the round where it was largest: that"
echo "frame's index and the phase that exceeded its own median most there;"
echo "PE load = per frame after the first, the P=2 PEs' max/mean thread CPU"
echo "(render, PE 0 with its warp and image send), median and worst frame"
echo "(median over the rounds)."
echo "Load average at the start: $(cut -d' ' -f1-3 /proc/loadavg)."
echo
echo "| volume | image | P=1 ms | P=1 fps | P=2 ms | P=2 fps | speed-up | worst/median P=1 | P=2 | worst frame P=1 | P=2 | P=2 PE load median | worst |"
echo "|---|---|---|---|---|---|---|---|---|---|---|---|---|"
: >"$work/phases"
for sc in $SCALES; do
    v=$(bench_volume $sc)
    for size in $SIZES; do
        : >"$work/r1" ; : >"$work/r2"; : >"$work/q"; : >"$work/x1"; : >"$work/x2"
        r=1
        while [ $r -le $ROUNDS ]; do
            if [ $((r % 2)) = 1 ]; then order="1 2"; else order="2 1"; fi
            for P in $order; do
                line=$(run $P "$v" $size "s${sc}i${size}p${P}r$r")
                echo "$line" | cut -d' ' -f1 >>"$work/r$P"
                echo "$line" >>"$work/x$P"
            done
            paste -d' ' "$work/r1" "$work/r2" | tail -1 | awk '{ printf "%.4f\n", $1 / $2 }' >>"$work/q"
            r=$((r + 1))
        done
        a=$(med <"$work/r1") b=$(med <"$work/r2") q=$(med <"$work/q")
        w1=$(cut -d' ' -f2 "$work/x1" | med) w2=$(cut -d' ' -f2 "$work/x2" | med)
        l2=$(cut -d' ' -f16 "$work/x2" | med) lw2=$(cut -d' ' -f17 "$work/x2" | med)
        # the round with the largest worst/median: "frame F: PHASE +MS"
        f1=$(sort -k2,2g "$work/x1" | tail -1 | awk '{ printf "%d: %s +%.1f ms", $3, $4, $5 }')
        f2=$(sort -k2,2g "$work/x2" | tail -1 | awk '{ printf "%d: %s +%.1f ms", $3, $4, $5 }')
        for P in 1 2; do
            # per-phase medians, median over the rounds
            k=6
            ph="$sc $size $P"
            while [ $k -le 15 ]; do
                ph="$ph $(cut -d' ' -f$k "$work/x$P" | med)"
                k=$((k + 1))
            done
            echo "$ph" >>"$work/phases"
        done
        echo "$sc $size $a $b" >>"$work/e2e"
        awk -v d="$(dims_of $sc)" -v s=$size -v a=$a -v b=$b -v q=$q -v w1=$w1 -v w2=$w2 \
            -v f1="$f1" -v f2="$f2" -v l2="$l2" -v lw2="$lw2" 'BEGIN {
            printf "| %s | %d^2 | %.1f | %.1f | %.1f | %.1f | %.2f | %.2f | %.2f | %s | %s | %.3f | %.3f |\n", d, s, a, 1000 / a, b, 1000 / b, q, w1, w2, f1, f2, l2, lw2 }'
    done
done
echo
echo "Per-phase medians (ms per frame after the first, max over PEs; median"
echo "over the rounds): setup = frame message sent (or the PE free, if"
echo "later) to render start; composite = binary-swap; collect = pieces to"
echo "PE 0; warp = PE 0's one warp; write = the writer thread's PNG (off the"
echo "critical path unless the next image waits for it); other = total"
echo "minus setup, render, composite, collect and warp (the image to the"
echo "master, the next frame's message); write CPU = the PNG write's CPU"
echo "time, main CPU = the master's main thread's (receive, send, hand"
echo "over): on 2 cores at P = 2 every CPU ms outside the render is taken"
echo "from the PEs."
echo
echo "| volume | image | P | setup | render | composite | collect | write | warp | other | total | write CPU | main CPU |"
echo "|---|---|---|---|---|---|---|---|---|---|---|---|---|"
while read -r sc size P rest; do
    echo "$rest" | awk -v d="$(dims_of $sc)" -v s=$size -v p=$P '{
        printf "| %s | %d^2 | %d |", d, s, p
        for (i = 1; i <= NF; i++) printf " %.2f |", $i
        printf "\n" }'
done <"$work/phases"
echo
[ "${BENCH_E2E_ONLY:-0}" = 1 ] && exit 0

echo "## Orbit renders against VolPack (single-threaded, in turns)"
echo
echo "bench_vp -O $FRAMES: every frame a new view, each renderer rebuilding its"
echo "view-dependent tables; medians over all frames of $ROUNDS orbits."
echo
sc_list=$(echo "$SCALES" | sed 's/ 8//')
"$TOP/$BUILD/bench/bench_vp" -O "$FRAMES" -s "$sc_list" -i "256 512" -r "$ROUNDS"
echo

echo "## VTK 9.1 CPU ray caster on the same orbit (2 threads, 512^2)"
echo
vtk_ok=1
if ! command -v xvfb-run >/dev/null 2>&1 || ! /usr/bin/python3 -c 'import vtk' 2>/dev/null; then
    echo "(skipped: needs python3-vtk9 and xvfb: apt-get install python3-vtk9 xvfb)"
    vtk_ok=0
fi
if [ $vtk_ok = 1 ]; then
    echo "vtkFixedPointVolumeRayCastMapper, one sample per voxel, the same ramps and"
    echo "Phong terms, median ms per frame of $FRAMES (render only, no file"
    echo "written), next to master -n 2 end to end (table 1, PNG written)."
    echo
    echo "| volume | VTK ms | master -n 2 ms | VTK / ours |"
    echo "|---|---|---|---|"
    for sc in $SCALES; do
        v=$(bench_volume $sc)
        set -- $(xvfb-run -a /usr/bin/python3 "$TOP/tests/bench/vtk_orbit.py" "$v" 512 "$FRAMES" 2 2>/dev/null)
        echo "$sc vtk $2 $4 $5" >>"$work/vtk"
        o=$(awk -v s=$sc '$1 == s && $2 == 512 { print $4 }' "$work/e2e")
        awk -v d="$(dims_of $sc)" -v t=$2 -v o="${o:-0}" 'BEGIN {
            r = (o > 0) ? sprintf("%.1f", t / o) : "-"
            printf "| %s | %.1f | %.1f | %s |\n", d, t, o, r }'
    done
    echo
fi

echo "## Peak memory per voxel (one process, all three axis copies)"
echo
echo "| volume | ours (P = 1) B/voxel | VolPack B/voxel | VTK B/voxel |"
echo "|---|---|---|---|"
for sc in $(echo "$SCALES" | sed 's/ 8//'); do
    set -- $("$TOP/$BUILD/bench/bench_vp" -m ours -s $sc)
    o=$(awk -v a=$1 -v b=$2 'BEGIN { printf "%.2f", a / b }')
    set -- $("$TOP/$BUILD/bench/bench_vp" -m volpack -s $sc 2>/dev/null || echo 0 1)
    w=$(awk -v a=$1 -v b=$2 'BEGIN { printf "%.2f", a / b }')
    t=-
    if [ -f "$work/vtk" ]; then
        t=$(awk -v s=$sc '$1 == s { printf "%.2f", $4 / $5 }' "$work/vtk")
    fi
    echo "| $(dims_of $sc) | $o | $w | ${t:--} |"
done
