#!/bin/sh
# t2006: the master's frame pipeline (a writer thread writes frame N
# while the PEs render frame N+1).  With 2 PEs and 12 orbit frames:
# every frame is there, equal to vprender's within 1/255, and the timing
# CSV lists the frames once each, in order.  The same file named by two
# consecutive frames ends up holding the second (writes keep their
# order).  A frame that cannot be written stops the run with an error
# naming that frame, non-zero, after the frames before it were written
# complete, with no temporary file and no slave left behind.
. "$(dirname "$0")/../lib.sh"
[ -x "$BIN/master" ] && [ -x "$BIN/slave" ] || skip_all "bin/master or bin/slave not built"
pvm_start
orbit_look 80 64 12
timeout 60 "$BIN/master" -n 2 -o o%04d.png --timing t.csv look.txt \
    <orbit.txt >out.txt 2>err.txt || { cat err.txt; fail "master failed on the orbit"; }
i=0
while [ $i -lt 12 ]; do
    f=$(printf 'o%04d.png' $i)
    [ -f "$f" ] || fail "no frame $f"
    d=$(png_maxdiff "ref/$(printf 'frame%04d.png' $i)" "$f" | awk '{print $2}')
    [ "$d" -le 1 ] || fail "frame $i differs from vprender by $d/255"
    i=$((i + 1))
done
rows=$(awk -F, 'NR > 1 { printf "%s ", $1 }' t.csv)
[ "$rows" = "0 1 2 3 4 5 6 7 8 9 10 11 " ] || fail "timing rows '$rows', expected 0..11 in order"
say "12 frames written by the pipeline match vprender, rows in order"

# two frames to one name: the later one wins
{ cat look.txt; echo "render same.png"; echo "rotate y 90"; echo "render same.png"; } >same.txt
(cd ref && "$BIN/vprender" --quiet -o s%d.png - <../same.txt) || fail "vprender failed"
timeout 60 "$BIN/master" -n 2 --quiet same.txt </dev/null >out2.txt 2>err2.txt ||
    { cat err2.txt; fail "master failed writing one name twice"; }
d=$(png_maxdiff ref/same.png same.png | awk '{print $2}')
[ "$d" -le 1 ] || fail "same.png is not the second frame (differs by $d/255)"
say "a name written twice holds the later frame"

# frame 3 cannot be written: error names it, frames 0-2 are complete
{ cat look.txt; echo "render"; echo "rotate y 30"; echo "render"; echo "render";
  echo "render nodir/x.png"; echo "render"; echo "render"; } >bad.txt
rm -f frame*.png
# (a directory where the frame should go: output directories are made
# before the run, so a missing one would not fail mid-run)
mkdir -p nodir/x.png
timeout 60 "$BIN/master" -n 2 --quiet bad.txt </dev/null >out3.txt 2>err3.txt &&
    fail "master succeeded although frame 3 cannot be written"
grep -q "master: error: frame 4: cannot write '.*nodir/x.png" err3.txt ||
    { cat err3.txt; fail "the error does not name frame 4 and its file"; }
for i in 0 1 2; do
    [ -f frame000$i.png ] || fail "frame $i before the failing one is missing"
    "$BIN/vprender" --compare frame000$i.png frame000$i.png >/dev/null ||
        fail "frame $i is not a complete PNG"
done
ls | grep -q '\.tmp' && fail "a temporary file is left: $(ls | grep '\.tmp')"
n=$(pvm_ntasks)
[ "$n" -le 1 ] || fail "$n tasks left in the virtual machine"
say "a write error stops the run naming the frame, earlier frames intact"
