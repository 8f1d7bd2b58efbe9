#!/bin/sh
# t2002: the orbit batch script: a scene file that sets the look but
# renders nothing, then 'scripts/orbit.sh 8 y' on standard input, with
# 4 PEs.  Eight frames arrive, each within 1/255 of vprender's, and the
# frame half way round differs from the first.
. "$(dirname "$0")/../lib.sh"
[ -x "$BIN/master" ] && [ -x "$BIN/slave" ] || skip_all "bin/master or bin/slave not built"
pvm_start
orbit_look 72 64 8
timeout 60 "$BIN/master" -n 4 -o o%04d.png look.txt <orbit.txt >out.txt 2>err.txt ||
    { cat err.txt; fail "master failed on the orbit"; }
for i in 0 1 2 3 4 5 6 7; do
    [ -f o000$i.png ] || fail "no frame o000$i.png"
    d=$(png_maxdiff ref/frame000$i.png o000$i.png | awk '{print $2}')
    [ "$d" -le 1 ] || fail "orbit frame $i differs from vprender by $d/255"
done
[ ! -f o0008.png ] || fail "more than 8 frames"
d=$(png_maxdiff o0000.png o0004.png | awk '{print $2}')
[ "$d" -gt 10 ] || fail "frames 0 and 4 of the orbit are the same"
grep -q '^| 4 |' out.txt || fail "no summary row for 4 PEs"
say "8 orbit frames match vprender"
