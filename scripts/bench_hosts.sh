#!/bin/sh
# scripts/bench_hosts.sh: per-phase frame times with the PEs on one host
# and spread over two, in the two-host lab of
# tests/integration/netns-lib.sh (two network namespaces on this
# machine joined by a veth pair).  Both "hosts" share this machine's
# CPUs, so the numbers show the cost of the network path (veth, TCP
# between hosts, UDP between the pvmds), not a speed-up.  Needs root;
# prints "skipped" and exits 0 otherwise.
#
#   sh scripts/bench_hosts.sh [FRAMES] [SIZE] [P]     (default 24 256 4)
#
# Runs (brainsmall, an orbit of FRAMES frames, P PEs):
#   1 host      --host .                   all PEs next to the master
#   2 hosts     --host pvmhostB --host .   PE 0 and every 2nd PE on B
#   2 hosts, pvmd route  the same with --no-direct
#   2 hosts, PE 0 next to the master   --host . --host pvmhostB
# and prints the master's median-per-phase table of each as Markdown.
# "total" is the master's wall time per frame: it includes sending the
# finished image from PE 0 to the master, which crosses hosts when PE 0
# is on B.
set -u
TOP=$(cd "$(dirname "$0")/.." && pwd)
BIN=${BENCH_BIN:-$TOP/bin}
FRAMES=${1:-24} SIZE=${2:-256} P=${3:-4}
TRASH=$TOP/build/bench_hosts
export PVM_ROOT=${PVM_ROOT:-/usr/lib/pvm3} PVM_ALLOW_ROOT=1
export MALLOC_MMAP_THRESHOLD_=268435456 MALLOC_TRIM_THRESHOLD_=268435456
skip_all() { echo "bench_hosts: skipped: $*"; exit 0; }
fail() { echo "bench_hosts: error: $*" >&2; exit 1; }
say() { echo "# $*" >&2; }
[ -x "$BIN/master" ] && [ -x "$BIN/slave" ] || skip_all "bin/master or bin/slave not built"
vol=/usr/share/doc/libvolpack1-dev/examples/brainsmall.den
[ -r "$vol" ] || skip_all "no $vol (libvolpack1-dev)"
rm -rf "$TRASH"
mkdir -p "$TRASH"
cd "$TRASH" || exit 1
. "$TOP/tests/integration/netns-lib.sh"
trap lab_teardown EXIT
trap 'exit 130' INT TERM
lab_setup

{
    printf 'volume %s\nimage %s %s\n' "$vol" "$SIZE" "$SIZE"
    printf 'opacity scalar 0 0 40 0 110 0.6 255 1\n'
    printf 'shading phong 0.2 0.7 0.3 10\nmax-ray-opacity 0.95\n'
    printf 'rotate x -20\n'
    sh "$TOP/scripts/orbit.sh" "$FRAMES" y
} >scene.txt

run() {     # run TITLE master-options...
    title=$1; shift
    d=$(echo "$title" | tr -c 'a-z0-9\n' '_')
    mkdir -p "$d"
    lab_on A timeout 300 "$BIN/master" -n "$P" -o "$d/f%04d.png" \
        --timing "$d/timing.csv" "$@" scene.txt </dev/null >"$d/out" 2>"$d/err" ||
        { cat "$d/err" >&2; fail "$title: master failed"; }
    lab_wait_empty 10 || fail "$title: processes left in the lab"
    echo
    echo "$title ($(grep '^master: [0-9]* PEs on' "$d/err" | sed 's/^master: //'))"
    echo
    grep "^|" "$d/out"
}

echo "brainsmall, ${SIZE}x${SIZE}, P = $P, $FRAMES frames of an orbit; median ms per phase (max over PEs)"
run "1 host" --host .
run "2 hosts" --host pvmhostB --host .
run "2 hosts, pvmd route" --host pvmhostB --host . --no-direct
run "2 hosts, PE 0 next to the master" --host . --host pvmhostB
