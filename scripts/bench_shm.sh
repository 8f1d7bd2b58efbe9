#!/bin/sh
# scripts/bench_shm.sh: the process CPU a frame costs with big payloads
# through shared memory (the default) and inside the PVM messages
# (--no-shm), measured in turns.
#
# bin/master -n P renders bench_orbit.sh's scene (VolPack's look) on an
# orbit of FRAMES views twice; the first pass classifies every axis copy
# and fills every buffer, the second is measured: the CPU time (user +
# system, /proc/PID/stat, which counts exited threads too) of the master
# and of each PE between the end of the first pass and the end of the
# second, divided by FRAMES.  The master's includes its PNG writer, the
# same in both modes.  Rounds alternate which mode runs first.  Prints,
# per image size, the median over rounds of each mode's CPU per frame
# (master, PEs' sum, all) with the range, and the median of the per-round
# saving, and the median end-to-end frame time of each mode.
#
#   sh scripts/bench_shm.sh
#
# Environment: BENCH_SCALE (the volume, brainsmall upsampled; default 4),
# BENCH_SIZES (default "512 1024"), BENCH_FRAMES (default 36),
# BENCH_ROUNDS (default 3), BENCH_PES (default 2).  The upsampled copy is
# cached in build/volcache (scripts/bench_lib.sh).
set -eu
TOP=$(cd "$(dirname "$0")/.." && pwd)
BIN=${BENCH_BIN:-$TOP/bin}
export PVM_ROOT=${PVM_ROOT:-/usr/lib/pvm3} PVM_ALLOW_ROOT=1
SCALE=${BENCH_SCALE:-4}
SIZES=${BENCH_SIZES:-512 1024}
FRAMES=${BENCH_FRAMES:-36}
ROUNDS=${BENCH_ROUNDS:-3}
PES=${BENCH_PES:-2}
. "$TOP/scripts/bench_lib.sh"
if [ ! -r "$BENCH_BRAIN" ] || [ ! -x "$BIN/master" ]; then
    echo "bench_shm: needs $BENCH_BRAIN (libvolpack1-dev) and bin/master; skipped" >&2
    exit 0
fi
work=$TOP/build/bench_shm
rm -rf "$work"
mkdir -p "$work"
vol=$(bench_volume "$SCALE")
tck=$(getconf CLK_TCK)

cpu_ms() {      # PID...: user + system CPU of the processes, ms
    for p in "$@"; do
        # the fields after the command name, which may hold spaces
        sed 's/.*) //' /proc/$p/stat
    done | awk -v t="$tck" '{ s += $12 + $13 } END { printf "%.1f", s * 1000 / t }'
}
wait_file() {   # SECONDS FILE
    i=0
    while [ ! -s "$2" ] && [ $i -lt $(($1 * 10)) ]; do sleep 0.1; i=$((i + 1)); done
    [ -s "$2" ]
}

# run SIZE MODE TAG: prints "master_ms pes_ms total_ms" a frame
run() {
    d=$work/$3
    mkdir -p "$d"
    a=""
    [ "$2" = off ] && a=--no-shm
    PVM_TMP=$(mktemp -d /tmp/pvmt.XXXXXX)
    export PVM_TMP
    rm -f "$d/in"
    mkfifo "$d/in"
    # shellcheck disable=SC2086
    timeout 1200 "$BIN/master" -n "$PES" $a --verbose -o "$d/f%04d.png" \
        --timing "$d/t.csv" - <"$d/in" >"$d/out.txt" 2>"$d/err.txt" &
    mp=$!
    exec 3>"$d/in"
    {
        bench_look "$vol" "$1"
        sh "$TOP/scripts/orbit.sh" "$FRAMES" y | grep -v '^#'
        echo "rotate y $(awk -v n="$FRAMES" 'BEGIN { printf "%f", 360 / n }')"
    } >&3
    last=$(printf '%s/f%04d.png' "$d" $((FRAMES - 1)))
    wait_file 600 "$last" || { cat "$d/err.txt" >&2; return 1; }
    pids="$(sed -n 's/.*master: tid t[0-9a-f]* pid \([0-9]*\).*/\1/p' "$d/err.txt")"
    pes="$(sed -n 's/.*master: pe [0-9]* tid t[0-9a-f]* pid \([0-9]*\).*/\1/p' "$d/err.txt")"
    # shellcheck disable=SC2086
    m0=$(cpu_ms $pids) p0=$(cpu_ms $pes)
    t0=$(awk -F, 'END { print NR }' "$d/t.csv")
    sh "$TOP/scripts/orbit.sh" "$FRAMES" y | grep -v '^#' >&3
    last=$(printf '%s/f%04d.png' "$d" $((2 * FRAMES - 1)))
    wait_file 600 "$last" || { cat "$d/err.txt" >&2; return 1; }
    # shellcheck disable=SC2086
    m1=$(cpu_ms $pids) p1=$(cpu_ms $pes)
    exec 3>&-
    wait $mp || { cat "$d/err.txt" >&2; return 1; }
    rm -rf "$PVM_TMP" "$d"/f*.png
    # the second pass's rows of the timing CSV: median total_ms
    tot=$(awk -F, -v skip="$t0" 'NR == 1 { for (i = 1; i <= NF; i++) c[$i] = i; next }
        NR > skip { print $c["total_ms"] }' "$d/t.csv" | sort -g |
        awk '{ v[++n] = $1 } END { print n % 2 ? v[(n + 1) / 2] : (v[n / 2] + v[n / 2 + 1]) / 2 }')
    awk -v m0="$m0" -v m1="$m1" -v p0="$p0" -v p1="$p1" -v n="$FRAMES" -v t="$tot" \
        'BEGIN { printf "%.2f %.2f %.2f\n", (m1 - m0) / n, (p1 - p0) / n, t }'
}
med() { sort -g | awk '{ v[++n] = $1 } END { print n % 2 ? v[(n + 1) / 2] : (v[n / 2] + v[n / 2 + 1]) / 2 }'; }
rng() { sort -g | awk 'NR == 1 { lo = $1 } { hi = $1 } END { printf "%s-%s", lo, hi }'; }

echo "bench_shm: $(basename "$vol"), P = $PES, $FRAMES frames measured a run, $ROUNDS rounds in turns"
echo
echo "| size | shm | master CPU ms/frame | PEs' CPU ms/frame | all | saved by shm (median of rounds) | total ms/frame |"
echo "|---|---|---|---|---|---|---|"
for size in $SIZES; do
    : >"$work/r.$size"
    r=1
    while [ $r -le "$ROUNDS" ]; do
        if [ $((r % 2)) = 1 ]; then order="on off"; else order="off on"; fi
        for mode in $order; do
            res=$(run "$size" $mode "$size.$mode.$r") || exit 1
            echo "$r $mode $res" >>"$work/r.$size"
        done
        r=$((r + 1))
    done
    for mode in on off; do
        col() { awk -v m=$mode -v k="$1" '$2 == m { print $k }' "$work/r.$size"; }
        all=$(awk -v m=$mode '$2 == m { printf "%.2f\n", $3 + $4 }' "$work/r.$size")
        saved=""
        if [ $mode = on ]; then
            saved=$(awk '{ a[$1, $2] = $3 + $4 } END { for (k = 1; k <= '"$ROUNDS"'; k++) printf "%.2f\n", a[k, "off"] - a[k, "on"] }' "$work/r.$size")
            saved="$(echo "$saved" | med) ($(echo "$saved" | rng))"
        fi
        printf '| %s^2 | %s | %s (%s) | %s (%s) | %s (%s) | %s | %s |\n' "$size" $mode \
            "$(col 3 | med)" "$(col 3 | rng)" "$(col 4 | med)" "$(col 4 | rng)" \
            "$(echo "$all" | med)" "$(echo "$all" | rng)" "$saved" "$(col 5 | med)"
    done
done
