#!/bin/sh
# scripts/bench_pvm.sh: the parallel renderer's per-phase times on this
# machine, as the T3D paper's Tables 1 and 2: P = 1, 2, 4, 8 on
# brainsmall (VolPack's 128x128x84 MRI head; a 128^3 phantom if absent)
# at 256^2 and 512^2, the median over FRAMES frames of an orbit (times
# are the maximum over PEs per frame); then collect bytes and time with
# and without zlib, and with PvmRouteDirect on and off.  Prints Markdown
# tables on stdout.  Each run gets its own private pvmd (the master
# starts one in a fresh PVM_TMP and halts it).
#
#   sh scripts/bench_pvm.sh [FRAMES]        (default 20)
#
# BENCH_MASTER_OPTS adds master options to every run (e.g. --slave PATH);
# BENCH_BIN names another directory holding master, slave and vprender.
set -eu
TOP=$(cd "$(dirname "$0")/.." && pwd)
BIN=${BENCH_BIN:-$TOP/bin}
FRAMES=${1:-20}
export PVM_ROOT=${PVM_ROOT:-/usr/lib/pvm3} PVM_ALLOW_ROOT=1
if [ ! -x "$BIN/master" ] || [ ! -x "$BIN/slave" ]; then
    echo "bench_pvm: bin/master and bin/slave are not built; skipped" >&2
    exit 0
fi
if [ ! -x "$PVM_ROOT/lib/pvmd" ]; then
    echo "bench_pvm: no pvmd in $PVM_ROOT/lib; skipped" >&2
    exit 0
fi
work=$TOP/build/bench_pvm
rm -rf "$work"
mkdir -p "$work"
vol=/usr/share/doc/libvolpack1-dev/examples/brainsmall.den
volname=brainsmall
if [ ! -r "$vol" ]; then
    vol=$work/phantom.nrrd
    volname="phantom 128^3"
    "$BIN/vprender" --mkvol phantom 128 "$vol"
fi

# run NAME SIZE P [master options]: prints the medians of one run as
# "render composite collect setup write total ccbytes colbytes fps"
run() {
    name=$1 size=$2 P=$3; shift 3
    d=$work/$name
    mkdir -p "$d"
    {
        printf 'volume %s\nimage %s %s\n' "$vol" "$size" "$size"
        printf 'opacity scalar 0 0 40 0 110 0.6 255 1\n'
        printf 'shading phong 0.2 0.7 0.3 10\nmax-ray-opacity 0.95\n'
        printf 'rotate x -20\n'
    } >"$d/scene.txt"
    # one warm-up frame (classification, first-touch buffers) + FRAMES
    sh "$TOP/scripts/orbit.sh" $((FRAMES + 1)) y >"$d/orbit.txt"
    PVM_TMP=$(mktemp -d /tmp/pvmt.XXXXXX)
    export PVM_TMP
    t0=$(date +%s.%N)
    if ! timeout 600 "$BIN/master" -n "$P" --quiet -o "$d/f%04d.png" \
        --timing "$d/t.csv" ${BENCH_MASTER_OPTS:-} "$@" "$d/scene.txt" \
        <"$d/orbit.txt" \
        >"$d/out.txt" 2>"$d/err.txt"; then
        echo "bench_pvm: run $name failed:" >&2
        cat "$d/err.txt" >&2
        rm -rf "$PVM_TMP"
        return 1
    fi
    t1=$(date +%s.%N)
    rm -rf "$PVM_TMP"
    awk -F, -v t0="$t0" -v t1="$t1" -v n="$FRAMES" '
        function med(col,   i, j, k, t, a) {
            k = 0
            for (i = 3; i <= NR; i++) a[++k] = v[i, col]
            for (i = 2; i <= k; i++) { t = a[i]; for (j = i - 1; j >= 1 && a[j] > t; j--) a[j + 1] = a[j]; a[j + 1] = t }
            return k % 2 ? a[(k + 1) / 2] : (a[k / 2] + a[k / 2 + 1]) / 2
        }
        NR > 1 { for (c = 1; c <= NF; c++) v[NR, c] = $c }
        END {
            printf "%.2f %.2f %.2f %.2f %.2f %.2f %d %d\n", med(4), med(5), med(6),
                med(3), med(7), med(8), med(9), med(10)
        }' "$d/t.csv"
}

echo "## Parallel renderer over PVM on this machine ($(nproc) CPUs)"
echo
echo "Volume: $volname; phong shading; median of $FRAMES orbit frames after"
echo "one warm-up frame; each time is the maximum over PEs for the frame (ms);"
echo "bytes are totals over PEs per frame.  zlib on, PvmRouteDirect."
echo
echo "| image | P | render | composite | collect | setup | write | total | composite bytes | collect bytes |"
echo "|---|---|---|---|---|---|---|---|---|---|"
for size in 256 512; do
    for P in 1 2 4 8; do
        r=$(run "s${size}p$P" $size $P) || exit 1
        set -- $r
        echo "| ${size}x$size | $P | $1 | $2 | $3 | $4 | $5 | $6 | $7 | $8 |"
    done
done
echo
echo "### Collect with and without zlib (512x512, P = 4)"
echo
echo "| collect | collect ms | collect bytes | total ms |"
echo "|---|---|---|---|"
for z in on off; do
    opt=
    [ $z = off ] && opt=--no-zlib
    r=$(run "zlib$z" 512 4 $opt) || exit 1
    set -- $r
    echo "| zlib $z | $3 | $8 | $6 |"
done
echo
echo "### PvmRouteDirect on and off (512x512, P = 4)"
echo
echo "| route | composite ms | collect ms | total ms |"
echo "|---|---|---|---|"
for rt in direct pvmd; do
    opt=
    [ $rt = pvmd ] && opt=--no-direct
    r=$(run "route$rt" 512 4 $opt) || exit 1
    set -- $r
    echo "| $rt | $2 | $3 | $6 |"
done
echo
echo "### PvmFragSize (512x512, P = 4, direct; images are packed in place)"
echo
echo "| PvmFragSize | setup ms | composite ms | collect ms | total ms |"
echo "|---|---|---|---|---|"
for fs in 4080 1048576; do
    r=$(run "frag$fs" 512 4 --frag-size $fs) || exit 1
    set -- $r
    echo "| $fs | $4 | $2 | $3 | $6 |"
done
