#!/bin/sh
# t2004: settings that change between frames reach every PE: a new image
# size, a new transfer function, a different volume (re-decomposed and
# re-read by each PE), and back; with 3 PEs each frame equals vprender's
# within 1/255, also when --rebalance re-splits the volume after the
# transfer function changes.  Also --alpha writes RGBA frames.
. "$(dirname "$0")/../lib.sh"
[ -x "$BIN/master" ] && [ -x "$BIN/slave" ] || skip_all "bin/master or bin/slave not built"
pvm_start
vol=$(test_volume)
"$BIN/vprender" --mkvol phantom 40 ph.nrrd || fail "cannot make a phantom"
cat >scene.txt <<EOS
volume $vol
image 64 48
max-ray-opacity 1
render
image 50 70
rotate x 30
render
opacity scalar 0 0 100 0 200 1 255 1
render
volume ph.nrrd
render
rotate y 100
render
volume $vol
render
EOS
mkdir ref
(cd ref && "$BIN/vprender" --quiet ../scene.txt </dev/null) || fail "vprender failed"
timeout 60 "$BIN/master" -n 3 --quiet -o m%d.png scene.txt </dev/null >out.txt 2>err.txt ||
    { cat err.txt; fail "master failed"; }
for i in 0 1 2 3 4 5; do
    d=$(png_maxdiff ref/frame000$i.png m$i.png | awk '{print $2}')
    [ "$d" -le 1 ] || fail "frame $i differs from vprender by $d/255"
done
# --rebalance 1: a new k-d split (and brick re-reads) after every
# transfer-function change, since any measured imbalance exceeds 1.01
timeout 60 "$BIN/master" -n 3 --quiet --rebalance 1 --verbose -o r%d.png scene.txt </dev/null >out.txt 2>err.txt ||
    { cat err.txt; fail "master --rebalance failed"; }
n=$(grep -c 'master: pe 0 brick' err.txt)
[ "$n" -ge 4 ] || fail "expected at least 4 decompositions with --rebalance, saw $n"
for i in 0 1 2 3 4 5; do
    d=$(png_maxdiff ref/frame000$i.png r$i.png | awk '{print $2}')
    [ "$d" -le 1 ] || fail "--rebalance frame $i differs from vprender by $d/255"
done
timeout 60 "$BIN/master" -n 2 --quiet --alpha -o a%d.png scene.txt </dev/null >out.txt 2>err.txt ||
    { cat err.txt; fail "master --alpha failed"; }
# PNG colour type (byte 25 of the file): 6 = RGBA
t=$(od -An -j25 -N1 -tu1 a0.png | tr -d ' ')
[ "$t" = 6 ] || fail "--alpha frame has PNG colour type $t (expected 6)"
say "6 frames with size, TF and volume changes match vprender"
