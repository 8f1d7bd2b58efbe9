#!/bin/sh
# t1003: frame commands on standard input ('master -'), here a
# transfer-function sweep from scripts/tfsweep.sh: every frame arrives,
# each equals vprender's for the same input within 1/255, the frames
# differ from each other (so the new transfer function reached every PE
# without a view change), and the CSV has one row per frame.
. "$(dirname "$0")/../lib.sh"
[ -x "$BIN/master" ] && [ -x "$BIN/slave" ] || skip_all "bin/master or bin/slave not built"
pvm_start
vol=$(test_volume)
{
    printf 'volume %s\nimage 80 80\nmax-ray-opacity 1\nrotate y 20\n' "$vol"
    sh "$TOP/scripts/tfsweep.sh" 5 30 160
} >in.txt
mkdir ref
(cd ref && "$BIN/vprender" --quiet - <../in.txt) || fail "vprender failed"
timeout 60 "$BIN/master" -n 3 -o m%d.png --timing t.csv - <in.txt >out.txt 2>err.txt ||
    { cat err.txt; fail "master - failed"; }
for i in 0 1 2 3 4; do
    [ -f m$i.png ] || fail "no frame m$i.png"
    d=$(png_maxdiff ref/frame000$i.png m$i.png | awk '{print $2}')
    [ "$d" -le 1 ] || fail "frame $i differs from vprender by $d/255"
done
d=$(png_maxdiff m0.png m4.png | awk '{print $2}')
[ "$d" -gt 10 ] || fail "first and last sweep frames are the same ($d/255)"
[ "$(wc -l <t.csv)" -eq 6 ] || fail "expected 5 timing rows, got $(($(wc -l <t.csv) - 1))"
say "5 sweep frames from stdin match vprender; first vs last differ by $d/255"
