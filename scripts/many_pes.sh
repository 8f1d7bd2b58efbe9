#!/bin/sh
# scripts/many_pes.sh [P] [RUNS]: run the master with P PEs (default 256,
# the largest -n) RUNS times in a row (default 10) on a small volume,
# two frames each, and count the runs that exit 0 with both frames.
# Each run has its own private virtual machine.  Slow (tens of seconds
# a run on 2 cores), so it is not part of 'make check'.
set -u
P=${1:-256}
RUNS=${2:-10}
top=$(cd "$(dirname "$0")/.." && pwd)
export PVM_ROOT=${PVM_ROOT:-/usr/lib/pvm3} PVM_ALLOW_ROOT=1
work=$(mktemp -d /tmp/many_pes.XXXXXX)
trap 'rm -rf "$work"' EXIT
cd "$work" || exit 1
"$top/bin/vprender" --mkvol sphere 32 vol.nrrd || exit 1
printf 'volume vol.nrrd\nimage 64 64\nrender\nrotate y 20\nrender\n' >s.txt
ok=0 i=1
while [ $i -le "$RUNS" ]; do
    rm -f f0.png f1.png
    t0=$(date +%s)
    timeout 600 "$top/bin/master" -n "$P" --quiet -o f%d.png s.txt </dev/null >out.txt 2>err.txt
    rc=$?
    if [ $rc -eq 0 ] && [ -f f0.png ] && [ -f f1.png ]; then
        ok=$((ok + 1)); r=ok
    else
        r="FAILED (exit $rc): $(grep -v '^libpvm' err.txt | head -1)"
    fi
    echo "run $i: -n $P $r in $(( $(date +%s) - t0 )) s"
    i=$((i + 1))
done
echo "many_pes: $ok of $RUNS runs with -n $P succeeded"
[ $ok -eq "$RUNS" ]
