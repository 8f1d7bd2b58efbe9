#!/bin/sh
# t2007: voxel spacing through the master, along every axis, on a ball
# and on real MRI data.  Copies made by 'vprender --decimate' (every k-th
# voxel, spacing times k, origin kept): of a 65^3 ball, every 4th slice
# along x, every 2nd and 4th along y and z; of the ch2 MRI
# template (mricron-data) at 2 mm (every 2nd voxel of the 1 mm file,
# 91x109x91), every 2nd along x, 4th along y, 3rd along z, with a scalar
# opacity ramp and with a gradient-opacity ramp as well.  Each copy's
# voxel centres span its original's (64 and 90/108 divide by k), so only
# the framing differs where the copy's box (k*m cells) is the largest
# extent: those scenes 'scale' by that box over the original's.
#
# Checked at P = 1..5, two modes a P so that each mode meets every copy
# at two or three P (the brick-level P x mode x axis grid is test_geom's):
#  - the copy's silhouette (alpha >= 1/2, IoU from 'vprender --compare')
#    matches the original's, IoU >= 0.97, in every mode at the default
#    max-anisotropy (1.5: an every-4th-slice axis is refined by 3, an
#    every-2nd or 3rd by 2 before pre-classification; this ball's sharp
#    edge every 4th slice along x keeps 0.968 with max-anisotropy 2,
#    0.950 with 0);
#  - every frame has the silhouette of vprender's frame of the same scene
#    (IoU >= 0.99: the bricks, ghosts and the k-d split honour spacing).
# bin/refrender: the ball's every 2nd slice along z and every 4th along
# x, and ch2's every 4th along y, keep the silhouette (>= 0.97).
. "$(dirname "$0")/../lib.sh"
[ -x "$BIN/master" ] && [ -x "$BIN/slave" ] || skip_all "bin/master or bin/slave not built"
CH2=/usr/share/mricron/templates/ch2.nii.gz
[ -r "$CH2" ] || skip_all "$CH2 not installed (mricron-data, scripts/deps.sh)"
# a ball with a smooth edge: a 33^3 sphere resampled (trilinear) to 65^3,
# given spacing 1 by a detached header
"$BIN/vprender" --mkvol sphere 33 s33.nrrd >/dev/null &&
    "$BIN/vprender" --resample s33.nrrd 1.97 s65.nrrd >/dev/null || fail "mkvol failed"
hdr=$(sed '/^$/q' s65.nrrd | wc -c)
tail -c +$((hdr + 1)) s65.nrrd >ball.raw
[ "$(wc -c <ball.raw)" -eq $((65 * 65 * 65)) ] || fail "ball.raw has the wrong size"
printf 'NRRD0004\ntype: uint8\ndimension: 3\nsizes: 65 65 65\nspacings: 1 1 1\nencoding: raw\ndata file: ball.raw\n\n' >ball.nhdr
"$BIN/vprender" --decimate "$CH2" 2 ch2.nrrd >/dev/null || fail "decimate $CH2 failed"
# name source factors scale (scale: the copy's largest box extent over
# the original's: ball 65, ch2 at 2 mm 218 mm along y)
copies="bx4:ball.nhdr:4,1,1:1.046154 by2:ball.nhdr:1,2,1:1.015385 by4:ball.nhdr:1,4,1:1.046154
bz2:ball.nhdr:1,1,2:1.015385 bz4:ball.nhdr:1,1,4:1.046154
cx2:ch2.nrrd:2,1,1:1 cy4:ch2.nrrd:1,4,1:1.027523 cz3:ch2.nrrd:1,1,3:1"
for c in $copies; do
    IFS=: read -r name src f sc <<EOF
$c
EOF
    "$BIN/vprender" --decimate "$src" "$f" "$name.nrrd" >/dev/null || fail "decimate $src $f failed"
done
# one frame: volume mode scale name [g: ch2 with a gradient-opacity ramp
# as well, VolPack's brainsmall one: surfaces, where the value changes by
# 20 or more a mm, opaque]
frame() {
    case $1 in
        ball.nhdr|b*) tf="opacity scalar 0 0 90 0 110 0.4 255 0.4" ;;
        *) tf="opacity scalar 0 0 30 0 60 0.5 255 0.5" ;;
    esac
    [ "${5:-}" = g ] && tf="$tf
opacity gradient 0 0 5 0 20 1 221 1"
    cat <<EOS
volume $1
image 96 96
$tf
shading phong 0.2 0.7 0.3 10
mode $2
view reset
rotate y 35
rotate x -25
scale $3
render $4-$2.png
EOS
}
modes="classified octree brute post"
mode_at() { echo $modes | cut -d' ' -f$(( ($1 - 1) % 4 + 1 )); }
all() {     # the scene of every volume in the given modes
    for m in "$@"; do
        frame ball.nhdr "$m" 1 ball
        frame ch2.nrrd "$m" 1 ch2
        frame ch2.nrrd "$m" 1 ch2g g
        for c in $copies; do
            name=${c%%:*} sc=${c##*:}
            frame "$name.nrrd" "$m" "$sc" "$name"
            case $name in c*) frame "$name.nrrd" "$m" "$sc" "${name}g" g ;; esac
        done
    done
}
# vprender's frames of every scene: the single-process reference
mkdir vp
all $modes >scene-vp.txt
(cd vp && timeout 300 "$BIN/vprender" --alpha --quiet ../scene-vp.txt >/dev/null 2>err.txt) ||
    { cat vp/err.txt; fail "vprender failed"; }
iou() { "$BIN/vprender" --compare "$1" "$2" | awk '{print $6}'; }
ge() { awk -v a="$1" -v b="$2" 'BEGIN { exit !(a >= b) }'; }
# the copies compared with their originals: every copy, and ch2's with
# the gradient ramp too
pairs=$(for c in $copies; do
    name=${c%%:*}
    echo "$name"
    case $name in c*) echo "${name}g" ;; esac
done)
pvm_start
worst=1 worst_vp=1
for P in 1 2 3 4 5; do
    m1=$(mode_at $P) m2=$(mode_at $((P + 1)))
    mkdir p$P
    all "$m1" "$m2" >scene-p$P.txt
    (cd p$P && timeout 300 "$BIN/master" -n $P --quiet --alpha ../scene-p$P.txt </dev/null >out.txt 2>err.txt) ||
        { cat p$P/err.txt; fail "master -n $P failed"; }
    for m in $m1 $m2; do
        for name in $pairs; do
            case $name in b*) orig=ball ;; *g) orig=ch2g ;; *) orig=ch2 ;; esac
            u=$(iou p$P/$orig-$m.png p$P/$name-$m.png)
            ge "$u" 0.97 || fail "P=$P $name $m: IoU $u against the original < 0.97"
            worst=$(awk -v a="$u" -v w="$worst" 'BEGIN { print (a < w) ? a : w }')
        done
        for name in ball ch2 ch2g $pairs; do
            v=$(iou vp/$name-$m.png p$P/$name-$m.png)
            ge "$v" 0.99 || fail "P=$P $name $m: IoU $v against vprender's frame < 0.99"
            worst_vp=$(awk -v a="$v" -v w="$worst_vp" 'BEGIN { print (a < w) ? a : w }')
        done
    done
done
say "master P=1..5, 4 modes, 8 copies (ball x4 y2 y4 z2 z4, ch2 x2 y4 z3, ch2's with a scalar and with a scalar x gradient ramp): worst IoU against the original $worst (>= 0.97), against vprender's frames $worst_vp (>= 0.99)"
# the reference ray caster reads the same headers (RGB PNGs: silhouettes
# from the background pixel)
for c in ball:ball.nhdr:1 bz2:bz2.nrrd:1.015385 bx4:bx4.nrrd:1.046154 \
         ch2:ch2.nrrd:1 cy4:cy4.nrrd:1.027523; do
    IFS=: read -r name vol sc <<EOF
$c
EOF
    case $name in
        c*) tf="opacity scalar 0 0 30 0 60 0.5 255 0.5" ;;
        *) tf="opacity scalar 0 0 90 0 110 0.4 255 0.4" ;;
    esac
    cat >ref-$name.txt <<EOS
volume $vol
image 64 64
$tf
rotate y 35
rotate x -25
scale $sc
render ref-$name.png
EOS
    "$BIN/refrender" --step 0.5 ref-$name.txt >/dev/null 2>ref.err || { cat ref.err; fail "refrender failed"; }
done
for name in bz2 bx4 cy4; do
    case $name in c*) orig=ch2 ;; *) orig=ball ;; esac
    u=$(iou ref-$orig.png ref-$name.png)
    ge "$u" 0.97 || fail "refrender $name: IoU $u < 0.97"
    say "refrender $name: IoU $u"
done
