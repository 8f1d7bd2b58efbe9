#!/bin/sh
# t2007: voxel spacing through the master.  A 65^3 ball and its copies
# holding every 2nd slice along z, every 4th along z and every 2nd along
# y (detached NRRD headers with 'spacings' set to the slice step, the
# data cut out with perl) render the ball's silhouette (alpha >= 1/2,
# intersection over union from 'vprender --compare') at P = 1..5 in all
# four modes, and in bin/refrender.  The copies' boxes are k*m voxels long
# (66 or 68 against 65), so their scenes 'scale' by (k*m)/65 to compare
# at the same world scale.  Bounds (as test_geom): 0.97, and for every
# 4th slice on the pre-classified paths 0.95 (opacities interpolated over
# 4 world units widen the silhouette where it leaves the coarse axis).
. "$(dirname "$0")/../lib.sh"
[ -x "$BIN/master" ] && [ -x "$BIN/slave" ] || skip_all "bin/master or bin/slave not built"
# a ball with a smooth edge: a 33^3 sphere resampled (trilinear) to 65^3
"$BIN/vprender" --mkvol sphere 33 s33.nrrd >/dev/null &&
    "$BIN/vprender" --resample s33.nrrd 1.97 ball.nrrd >/dev/null || fail "mkvol failed"
hdr=$(sed '/^$/q' ball.nrrd | wc -c)
tail -c +$((hdr + 1)) ball.nrrd >ball.raw
[ "$(wc -c <ball.raw)" -eq $((65 * 65 * 65)) ] || fail "ball.raw has the wrong size"
nhdr() {    # name sizes... spacings...
    printf 'NRRD0004\ntype: uint8\ndimension: 3\nsizes: %s %s %s\nspacings: %s %s %s\nencoding: raw\ndata file: %s.raw\n\n' \
        "$2" "$3" "$4" "$5" "$6" "$7" "$1" >"$1.nhdr"
}
nhdr ball 65 65 65 1 1 1
# every k-th slice along axis a of the 65^3 raw volume (perl-base is
# essential on Debian)
decimate() {    # axis k out
    perl -e 'my ($a, $k) = @ARGV; local $/; binmode STDIN; binmode STDOUT;
        my $v = <STDIN>; my $n = 65; my $o = "";
        for (my $z = 0; $z < $n; $z += ($a == 2 ? $k : 1)) {
            for (my $y = 0; $y < $n; $y += ($a == 1 ? $k : 1)) {
                $o .= substr($v, ($z * $n + $y) * $n, $n);
            }
        }
        print $o;' "$1" "$2" <ball.raw >"$3" || fail "decimate $1 $2 failed"
}
for k in 2 4; do
    decimate 2 $k z$k.raw
    nhdr z$k 65 65 $((64 / k + 1)) 1 1 $k
done
decimate 1 2 y2.raw
nhdr y2 65 33 65 1 2 1
{
    for v in ball:1 z2:1.015385 z4:1.046154 y2:1.015385; do
        name=${v%%:*} sc=${v#*:}
        for m in classified octree brute post; do
            cat <<EOS
volume $name.nhdr
image 96 96
opacity scalar 0 0 90 0 110 0.4 255 0.4
shading phong 0.2 0.7 0.3 10
mode $m
view reset
rotate y 35
rotate x -25
scale $sc
render $name-$m.png
EOS
        done
    done
} >scene.txt
pvm_start
worst=1
for P in 1 2 3 4 5; do
    mkdir p$P
    (cd p$P && timeout 120 "$BIN/master" -n $P --quiet --alpha ../scene.txt </dev/null >out.txt 2>err.txt) ||
        { cat p$P/err.txt; fail "master -n $P failed"; }
    for c in z2 z4 y2; do
        for m in classified octree brute post; do
            iou=$("$BIN/vprender" --compare p$P/ball-$m.png p$P/$c-$m.png | awk '{print $6}')
            bound=0.97
            [ $c = z4 ] && [ $m != post ] && bound=0.95
            awk -v a="$iou" -v b="$bound" 'BEGIN { exit !(a >= b) }' ||
                fail "P=$P $c $m: IoU $iou < $bound"
            worst=$(awk -v a="$iou" -v w="$worst" 'BEGIN { print (a < w) ? a : w }')
        done
    done
done
say "master P=1..5, 4 modes, 3 copies: worst IoU $worst"
# the reference ray caster reads the same headers (RGB PNGs: silhouettes
# from the background pixel)
for c in ball:1 z2:1.015385; do
    name=${c%%:*} sc=${c#*:}
    cat >ref-$name.txt <<EOS
volume $name.nhdr
image 64 64
opacity scalar 0 0 90 0 110 0.4 255 0.4
rotate y 35
rotate x -25
scale $sc
render ref-$name.png
EOS
    "$BIN/refrender" --step 0.5 ref-$name.txt >/dev/null 2>ref.err || { cat ref.err; fail "refrender failed"; }
done
iou=$("$BIN/vprender" --compare ref-ball.png ref-z2.png | awk '{print $6}')
awk -v a="$iou" 'BEGIN { exit !(a >= 0.97) }' || fail "refrender z2: IoU $iou < 0.97"
say "refrender every 2nd slice along z: IoU $iou"
