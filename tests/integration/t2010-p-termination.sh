#!/bin/sh
# t2010: P and early ray termination, at the README's settings (VolPack's
# rendervolume scene: min-opacity 0.05, max-ray-opacity 0.95, Phong, depth
# cue 1.4 1.5).  Each PE stops a ray when the opacity of ITS brick reaches
# m = max-ray-opacity (it cannot know what lies in front), so with m < 1
# the image may depend on P, within the bound the README states:
#
#   - a pixel whose opacity stays below m on the whole ray is the same for
#     every P (no brick stops it) and so is its alpha when it does not;
#   - in a pixel where it reaches m, alpha differs by at most 1 - m and each
#     premultiplied colour channel by at most 2 (1 - m) K, K = max(1,
#     depth-cue front): every image lies within (1 - m) K of the image
#     without termination, and P = 1 below it.
#
# For the README scene (black background, RGB output) that is
# 2 * 0.05 * 1.4 = 0.14, i.e. 36/255 with the 8-bit rounding.  The test
# checks P = 1..8 at two views against vprender, P = 1 against vprender
# within 1/255 (one brick: the same stops), and prints the worst seen.
. "$(dirname "$0")/../lib.sh"
[ -x "$BIN/master" ] && [ -x "$BIN/slave" ] || skip_all "bin/master or bin/slave not built"
b=/usr/share/doc/libvolpack1-dev/examples/brainsmall.den
[ -r "$b" ] || skip_all "VolPack's brainsmall.den not installed (libvolpack1-dev)"
pvm_start
m=0.95
K=1.4
bound=$(awk -v m=$m -v k=$K 'BEGIN { printf "%d", int(2 * (1 - m) * k * 255) + 1 }')
{
    cat <<EOS
volume $b
image 512 512
opacity scalar 0 0 24 1 255 1
opacity gradient 0 0 5 0 20 1 221 1
min-opacity 0.05
max-ray-opacity $m
shading phong 0.18 0.35 0.39 10
light 0.3 0.3 1
depthcue $K 1.5
rotate y 130
rotate x -15
render readme.png
view reset
rotate y 40
rotate x 25
render v2.png
EOS
} >scene.txt
mkdir ref && (cd ref && "$BIN/vprender" --quiet ../scene.txt </dev/null) || fail "vprender failed"
worst=0
for P in 1 2 3 4 5 6 7 8; do
    mkdir p$P
    (cd p$P && timeout 120 "$BIN/master" -n $P --quiet ../scene.txt </dev/null >out.txt 2>err.txt) ||
        { cat p$P/err.txt; fail "master -n $P failed"; }
    pw=0
    for f in ref/*.png; do
        n=$(basename "$f")
        [ -f "p$P/$n" ] || fail "P=$P: no $n"
        d=$(png_maxdiff "$f" "p$P/$n" | awk '{print $2}')
        [ "$d" -gt "$pw" ] && pw=$d
        if [ $P -eq 1 ]; then
            [ "$d" -le 1 ] || fail "P=1 view $n: differs from vprender by $d/255 (one brick stops rays as vprender does)"
        fi
        [ "$d" -le "$bound" ] || fail "P=$P view $n: differs from vprender by $d/255 > $bound/255 = 2 (1 - $m) $K"
    done
    [ "$pw" -gt "$worst" ] && worst=$pw
    say "P=$P: 2 views within $pw/255 of vprender (bound $bound/255)"
done
say "worst over P = 1..8 and the views: $worst/255 (bound $bound/255)"
