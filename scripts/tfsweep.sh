#!/bin/sh
# scripts/tfsweep.sh N [LO HI [WIDTH]]: print the frame commands of a
# transfer-function sweep: N frames whose opacity ramp rises from 0 to 1
# over [T, T+WIDTH] with T going from LO to HI (defaults 20 200 40, in
# scalar units of a uint8 volume).  The view stays fixed, so each frame
# sends only the transfer function.  Pipe into 'master -' after a scene:
#   scripts/tfsweep.sh 20 | bin/master -n 4 -o sweep/f%04d.png scene.txt
set -eu
usage() { echo "usage: tfsweep.sh N [LO HI [WIDTH]]" >&2; exit 2; }
[ $# -ge 1 ] || usage
n=$1 lo=${2:-20} hi=${3:-200} w=${4:-40}
case "$n" in ''|*[!0-9]*) usage ;; esac
[ "$n" -ge 1 ] || usage
awk -v n="$n" -v lo="$lo" -v hi="$hi" -v w="$w" 'BEGIN {
    printf "# transfer-function sweep: %d frames, threshold %g..%g\n", n, lo, hi
    for (i = 0; i < n; i++) {
        t = (n > 1) ? lo + (hi - lo) * i / (n - 1) : lo
        if (t < 0.001) t = 0.001
        top = t + w
        if (top < 255)
            printf "opacity scalar 0 0 %.3f 0 %.3f 1 255 1\n", t, top
        else
            printf "opacity scalar 0 0 %.3f 0 %.3f 1\n", t, top
        print "render"
    }
}'
