#!/bin/sh
# scripts/orbit.sh N AXIS [DEGREES]: print the frame commands of an orbit
# of N frames around AXIS (x, y or z) covering DEGREES (default 360),
# for the master or vprender to read on standard input, e.g.
#   scripts/orbit.sh 36 y | bin/master -n 4 -o frames/f%04d.png scene.txt
# where scene.txt sets the volume and the look but renders nothing.
set -eu
usage() { echo "usage: orbit.sh N x|y|z [DEGREES]" >&2; exit 2; }
[ $# -ge 2 ] || usage
n=$1 axis=$2 deg=${3:-360}
case "$n" in ''|*[!0-9]*) usage ;; esac
[ "$n" -ge 1 ] || usage
case "$axis" in x|y|z) ;; *) usage ;; esac
awk -v n="$n" -v axis="$axis" -v deg="$deg" 'BEGIN {
    step = deg / n
    printf "# orbit: %d frames around %s, %g degrees each\n", n, axis, step
    for (i = 0; i < n; i++) {
        if (i > 0) printf "rotate %s %.6f\n", axis, step
        print "render"
    }
}'
