#!/bin/sh
# t2001: P-invariance.  The same scene rendered by the master with
# P = 1, 2, 3, 4, 5, 7 and 8 PEs gives images within 1/255 per channel of
# each other and of the single-process renderer (vprender), at views
# along each axis (both directions), on the 45-degree boundaries where
# the principal viewing axis switches, and at random views.
#
# max-ray-opacity is 1.0 here: early ray termination happens per brick
# (a PE cannot know what lies in front of its brick), so with a threshold
# below 1 the images legitimately depend on P.  Phong shading is on, so
# gradients across brick faces (the ghost border) are exercised too.
. "$(dirname "$0")/../lib.sh"
[ -x "$BIN/master" ] && [ -x "$BIN/slave" ] || skip_all "bin/master or bin/slave not built"
pvm_start
vol=$(test_volume)
{
    cat <<EOS
volume $vol
image 112 100
opacity scalar 0 0 50 0 120 0.5 255 0.9
color 0 1 0.7 0.5 255 1 1 1
shading phong 0.25 0.6 0.3 12
light 0.3 0.5 1
max-ray-opacity 1.0
EOS
    # name, then rotations
    awk 'BEGIN {
        v["ax+z"] = ""; v["ax-z"] = "rotate y 180"; v["ax+x"] = "rotate y 90"
        v["ax-x"] = "rotate y -90"; v["ax+y"] = "rotate x 90"; v["ax-y"] = "rotate x -90"
        v["b-y45"] = "rotate y 45"; v["b-x45"] = "rotate x 45"; v["b-y-45"] = "rotate y -45"
        v["b-y135"] = "rotate y 135"; v["b-z45x45"] = "rotate z 45|rotate x 45"
        v["b-diag"] = "rotate y 45|rotate x 35.26439"
        srand(20261213)
        for (i = 1; i <= 6; i++)
            v["rnd" i] = sprintf("rotate x %.3f|rotate y %.3f|rotate z %.3f",
                                 rand() * 360 - 180, rand() * 360 - 180, rand() * 360 - 180)
        for (k in v) {
            print "view reset"
            n = split(v[k], r, "|")
            for (j = 1; j <= n; j++) if (r[j] != "") print r[j]
            print "render " k ".png"
        }
    }'
} >scene.txt
nviews=$(grep -c '^render' scene.txt)
mkdir ref && (cd ref && "$BIN/vprender" --quiet ../scene.txt </dev/null) || fail "vprender failed"
# vprender resolves 'render NAME' against its working directory
worst=0
for P in 1 2 3 4 5 7 8; do
    mkdir p$P
    (cd p$P && timeout 120 "$BIN/master" -n $P --quiet ../scene.txt </dev/null >out.txt 2>err.txt) ||
        { cat p$P/err.txt; fail "master -n $P failed"; }
    for f in ref/*.png; do
        b=$(basename "$f")
        [ -f "p$P/$b" ] || fail "P=$P: no $b"
        d1=$(png_maxdiff "$f" "p$P/$b" | awk '{print $2}')
        d2=$(png_maxdiff "p1/$b" "p$P/$b" | awk '{print $2}')
        [ "$d1" -gt "$worst" ] && worst=$d1
        [ "$d2" -gt "$worst" ] && worst=$d2
        [ "$d1" -le 1 ] || fail "P=$P view $b: differs from vprender by $d1/255"
        [ "$d2" -le 1 ] || fail "P=$P view $b: differs from P=1 by $d2/255"
    done
    say "P=$P: $nviews views within 1/255 of vprender and of P=1"
done
say "worst difference over all P and views: $worst/255"
