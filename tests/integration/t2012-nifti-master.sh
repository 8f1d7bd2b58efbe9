#!/bin/sh
# t2012: NIfTI files through bin/master at P > 1.
#  1. Orientation: three blobs of different sizes (40x34x28, uint8) are
#     stored once in canonical order (identity sform) and three times
#     reordered, each with the transform that maps the new index order
#     back onto the same world positions: (a) axes permuted (z, x, y) and
#     the new x reversed, in the sform; (b) x and y reversed, in the
#     qform only (quaternion (0, 0, 1): 180 degrees about z); (c) z
#     reversed with the right sform and a wrong (identity) qform, so
#     sform must win over qform; (d) (a)'s data as NRRD, its 'space
#     directions' and 'space origin' in RAS and in LPS.  Rendered by the master at P = 3 they
#     give the canonical file's image (PSNR >= 40 dB; the bricks cut the
#     reordered data elsewhere, so the images agree to the P-invariance
#     bound, not bit for bit), and (a)'s data with an identity sform does
#     not (PSNR < 25 dB: the test can tell).
#  2. Types: the blobs as int16 in Hounsfield-like units (air -1000,
#     blobs up to +400, a transfer function over negative values) and as
#     float64 render at P = 2 the image vprender renders from the same
#     file (max-ray-opacity 1, so P changes an image by at most rounding:
#     max channel difference <= 2/255).
# The files come from tests/niftiw.py (Python standard library).
. "$(dirname "$0")/../lib.sh"
[ -x "$BIN/master" ] && [ -x "$BIN/slave" ] || skip_all "bin/master or bin/slave not built"
command -v python3 >/dev/null 2>&1 || skip_all "python3 is not installed"
TESTS=$TOP/tests python3 - <<'EOF' || fail "the file writer failed"
import math, os, sys
sys.path.insert(0, os.environ['TESTS'])
import niftiw
D = (40, 34, 28)
BLOBS = ((12, 10, 9, 7), (27, 20, 14, 5), (17, 24, 20, 4))
def field(x, y, z):
    f = 0.0
    for bx, by, bz, r in BLOBS:
        d = math.sqrt((x - bx) ** 2 + (y - by) ** 2 + (z - bz) ** 2)
        f = max(f, 128 + 16 * (r - d))
    return min(255.0, max(0.0, f))
vol = {}
for z in range(D[2]):
    for y in range(D[1]):
        for x in range(D[0]):
            vol[x, y, z] = field(x, y, z)
IDENT = ((1, 0, 0, 0), (0, 1, 0, 0), (0, 0, 1, 0))
def write(name, t, vals, dims, **kw):
    h, d = niftiw.nifti1(vals, t, 0, dims, units=2, **kw)
    open(name, 'wb').write(h + d)
def reorder(src, flip):
    # new axis q is old axis src[q], reversed where flip[q]; returns the
    # values (x fastest), the new dims and the sform rows mapping the new
    # index onto the old index (= world, mm)
    nd = tuple(D[src[q]] for q in range(3))
    vals = []
    for k in range(nd[2]):
        for j in range(nd[1]):
            for i in range(nd[0]):
                n, o = (i, j, k), [0, 0, 0]
                for q in range(3):
                    o[src[q]] = nd[q] - 1 - n[q] if flip[q] else n[q]
                vals.append(int(vol[tuple(o)]))
    rows = [[0.0] * 4 for _ in range(3)]
    for q in range(3):
        rows[src[q]][q] = -1.0 if flip[q] else 1.0
        rows[src[q]][3] = nd[q] - 1.0 if flip[q] else 0.0
    return vals, nd, tuple(tuple(r) for r in rows)
canon = [int(vol[x, y, z]) for z in range(D[2]) for y in range(D[1])
         for x in range(D[0])]
write('canon.nii', 'uint8', canon, D, sform=IDENT)
v, nd, rows = reorder((2, 0, 1), (1, 0, 0))
write('perm.nii', 'uint8', v, nd, sform=rows)
write('perm-nomatrix.nii', 'uint8', v, nd, sform=IDENT)
# the same reordered data as NRRD: 'space directions' are the sform's
# columns, 'space origin' its last; once in RAS as written, once in LPS
# (x and y negated: the same world points)
def nrrd(name, space, sx, sy):
    dirs = ' '.join('(%g,%g,%g)' % (sx * rows[0][q], sy * rows[1][q],
                                    rows[2][q]) for q in range(3))
    hdr = ('NRRD0004\ntype: uint8\ndimension: 3\nsizes: %d %d %d\n'
           'space: %s\nspace directions: %s\nspace origin: (%g,%g,%g)\n'
           'encoding: raw\n\n' % (nd + (space, dirs, sx * rows[0][3],
                                          sy * rows[1][3], rows[2][3])))
    open(name, 'wb').write(hdr.encode() + bytes(v))
nrrd('perm-ras.nrrd', 'RAS', 1, 1)
nrrd('perm-lps.nrrd', 'left-posterior-superior', -1, -1)
v, nd, rows = reorder((0, 1, 2), (1, 1, 0))
assert rows == ((-1, 0, 0, D[0] - 1), (0, -1, 0, D[1] - 1), (0, 0, 1, 0))
write('qflip.nii', 'uint8', v, nd,
      qform=(0.0, 0.0, 1.0, D[0] - 1.0, D[1] - 1.0, 0.0))
v, nd, rows = reorder((0, 1, 2), (0, 0, 1))
write('zflip.nii', 'uint8', v, nd, sform=rows, qform=(0, 0, 0, 0, 0, 0))
# types: Hounsfield-like int16 (0..255 -> -1000..+400) and float64
hu = [int(round(-1000 + 1400 * c / 255.0)) for c in canon]
write('hu16.nii', 'int16', hu, D, sform=IDENT)
write('f64.nii', 'float64', [c / 255.0 * 3.5 - 1.25 for c in canon], D,
      sform=IDENT)
EOF
view='rotate y 35
rotate x -25'
for v in canon.nii perm.nii perm-nomatrix.nii qflip.nii zflip.nii \
         perm-ras.nrrd perm-lps.nrrd; do
    cat <<EOS
volume $v
image 96 96
opacity scalar 0 0 110 0 150 0.5 255 0.5
shading phong 0.2 0.7 0.3 10
view reset
$view
render o-${v%.*}.png
EOS
done >orient.scene
frame() {   # volume ramp name
    cat <<EOS
volume $1
image 96 96
opacity scalar $2
shading phong 0.2 0.7 0.3 10
max-ray-opacity 1
view reset
$view
render $3.png
EOS
}
{
    frame hu16.nii "-1000 0 -396 0 -176.5 0.5 400 0.5" t-hu16
    frame f64.nii "-1.25 0 0.2598 0 0.8088 0.5 2.25 0.5" t-f64
} >types.scene
pvm_start
timeout 120 "$BIN/master" -n 3 --quiet orient.scene </dev/null >out3.txt 2>err3.txt ||
    { cat err3.txt; fail "master -n 3 failed"; }
# PSNR in dB, 999 for identical images (--compare prints inf)
psnr() { "$BIN/vprender" --compare "$1" "$2" | awk '{ print ($4 == "inf") ? 999 : $4 }'; }
for v in perm.nii qflip.nii zflip.nii perm-ras.nrrd perm-lps.nrrd; do
    p=$(psnr o-canon.png o-${v%.*}.png)
    awk -v a="$p" 'BEGIN { exit !(a >= 40) }' ||
        fail "$v at P=3: PSNR $p dB against the canonical file (< 40)"
    say "$v at P=3: PSNR $p dB against the canonical file (>= 40; 999: identical)"
done
p=$(psnr o-canon.png o-perm-nomatrix.png)
awk -v a="$p" 'BEGIN { exit !(a < 25) }' ||
    fail "perm-nomatrix.nii: PSNR $p dB against the canonical file: the reordering does not show (expected < 25)"
say "the same reordered data without its matrix: PSNR $p dB (< 25)"
mkdir vp
timeout 120 "$BIN/master" -n 2 --quiet types.scene </dev/null >out2.txt 2>err2.txt ||
    { cat err2.txt; fail "master -n 2 failed"; }
(cd vp && "$BIN/vprender" --quiet ../types.scene </dev/null >/dev/null 2>err.txt) ||
    { cat vp/err.txt; fail "vprender failed"; }
for t in hu16 f64; do
    r=$("$BIN/vprender" --compare vp/t-$t.png t-$t.png)
    d=$(echo "$r" | awk '{print $2}')
    [ "$d" -le 2 ] || fail "$t.nii: master P=2 vs vprender: $r (max difference > 2)"
    # the frame shows the blobs (not an empty image that trivially agrees)
    u=$("$BIN/vprender" --compare vp/t-$t.png o-canon.png | awk '{print $6}')
    awk -v a="$u" 'BEGIN { exit !(a >= 0.9) }' ||
        fail "$t.nii: silhouette IoU $u against the uint8 file's (< 0.9)"
    say "$t.nii: master P=2 vs vprender: $r; silhouette against uint8 IoU $u"
done
