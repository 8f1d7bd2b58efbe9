#!/bin/sh
# t2013: the default view of data in patient space shows the patient from
# the front, head up (README "Spacing and orientation"), through
# bin/master at P = 2 and 3.
#  1. A synthetic patient (NIfTI, 1 mm, written by tests/niftiw.py): a
#     grey body, a red ball above its head (superior), a green ball at
#     the patient's left and a blue ball at the nose (anterior), stored
#     twice: in RAS index order (identity rotation in the sform) and in
#     LPS index order (i toward the left, j toward the back: the sform
#     flips x and y).  In both files and at both P, with shading off:
#     the red ball's pixels lie above the body's centre, the green ball's
#     right of it (a patient seen from the front has the left on the
#     viewer's right), and the blue ball shows in front of the body's
#     centre (seen from the back it would be hidden behind the body).
#  2. The README's command for the ch2 MRI template (mricron-data),
#     `bin/master -n 3 -o ch2.png tests/data/ch2.scene`, as written,
#     from the top of the tree (only the output goes into the test's
#     directory, as -o TRASH/ch2.png): its frame is the README's
#     picture tests/data/ch2-front.png (PSNR >= 30 dB; the picture upside
#     down gives < 20 dB, so the test can tell), and it is head-up by
#     itself: the neck and shoulders (the bottom fifth of the rows) show
#     more of the head than the crown (the top fifth).
. "$(dirname "$0")/../lib.sh"
[ -x "$BIN/master" ] && [ -x "$BIN/slave" ] || skip_all "bin/master or bin/slave not built"
command -v python3 >/dev/null 2>&1 || skip_all "python3 is not installed"
TESTS=$TOP/tests python3 - <<'EOF' || fail "the file writer failed"
import os, sys
sys.path.insert(0, os.environ['TESTS'])
import niftiw
D = (60, 56, 72)
C = (29.5, 27.5, 33.5)      # the volume's centre: world (RAS, mm) 0 0 0
# (RAS centre, radii, value): body, superior, left (RAS -x), anterior
BLOBS = (((0, 0, 0), (14, 15, 20), 100), ((0, 0, 27), (5, 5, 5), 200),
         ((-21, 0, 0), (5, 5, 5), 150), ((0, 19, 0), (5, 5, 5), 250))
def value(p):
    for c, r, v in BLOBS:
        if sum(((p[q] - c[q]) / r[q]) ** 2 for q in range(3)) <= 1:
            return v
    return 0
# index i, j, k -> RAS (i - C0, j - C1, k - C2)
ras = [value((i - C[0], j - C[1], k - C[2]))
       for k in range(D[2]) for j in range(D[1]) for i in range(D[0])]
# LPS index order: i toward the left, j toward the back, so RAS
# (-(i - C0), -(j - C1), k - C2): both index axes reversed
lps = [ras[(k * D[1] + D[1] - 1 - j) * D[0] + D[0] - 1 - i]
       for k in range(D[2]) for j in range(D[1]) for i in range(D[0])]
def write(name, vals, sx, sy):
    rows = ((sx, 0, 0, -sx * C[0]), (0, sy, 0, -sy * C[1]),
            (0, 0, 1, -C[2]))
    h, d = niftiw.nifti1(vals, 'uint8', 0, D, units=2, sform=rows)
    open(name, 'wb').write(h + d)
write('ras.nii', ras, 1.0, 1.0)
write('lps.nii', lps, -1.0, -1.0)
EOF
for v in ras lps; do
    cat <<EOS
volume $v.nii
image 96 96
opacity scalar 0 0 90 0 95 1 255 1
color 95 0.5 0.5 0.5 100 0.5 0.5 0.5 150 0 1 0 200 1 0 0 250 0 0 1
shading off
render $v.png
EOS
done >patient.scene
pvm_start
for P in 2 3; do
    mkdir p$P
    (cd p$P && timeout 120 "$BIN/master" -n $P --quiet ../patient.scene </dev/null >out.txt 2>err.txt) ||
        { cat p$P/err.txt; fail "master -n $P failed"; }
done
TESTS=$TOP/tests python3 - <<'EOF' || fail "the default view is not the patient from the front, head up (above)"
import os, sys
sys.path.insert(0, os.environ['TESTS'])
import pngr
bad = 0
for P in (2, 3):
    for v in ('ras', 'lps'):
        w, h, ch, px = pngr.read('p%d/%s.png' % (P, v))
        pts = {'grey': [], 'red': [], 'green': [], 'blue': []}
        for y in range(h):
            for x in range(w):
                r, g, b = px[(y * w + x) * ch:(y * w + x) * ch + 3]
                if max(r, g, b) < 40:
                    continue
                if r > 2 * g and r > 2 * b:
                    pts['red'].append((x, y))
                elif g > 2 * r and g > 2 * b:
                    pts['green'].append((x, y))
                elif b > 2 * r and b > 2 * g:
                    pts['blue'].append((x, y))
                elif abs(r - g) < 20 and abs(g - b) < 20:
                    pts['grey'].append((x, y))
        def mean(name, q):
            p = pts[name]
            return sum(t[q] for t in p) / len(p) if p else float('nan')
        n = {k: len(p) for k, p in pts.items()}
        gx, gy = mean('grey', 0), mean('grey', 1)
        ok = (min(n.values()) >= 20 and mean('red', 1) < gy - 15 and
              mean('green', 0) > gx + 10 and
              abs(mean('blue', 0) - gx) < 4 and abs(mean('blue', 1) - gy) < 4)
        print('# P=%d %s.nii: pixels %s; body centre (%.1f, %.1f), '
              'superior ball (%.1f, %.1f), left ball (%.1f, %.1f), '
              'anterior ball (%.1f, %.1f): %s'
              % (P, v, n, gx, gy, mean('red', 0), mean('red', 1),
                 mean('green', 0), mean('green', 1), mean('blue', 0),
                 mean('blue', 1), 'ok' if ok else 'FAIL'))
        bad += not ok
sys.exit(1 if bad else 0)
EOF
CH2=/usr/share/mricron/templates/ch2.nii.gz
[ -r "$CH2" ] || skip_all "$CH2 not installed (mricron-data, scripts/deps.sh); the synthetic patient passed"
(cd "$TOP" && timeout 300 bin/master -n 3 -o "$TRASH/ch2.png" tests/data/ch2.scene </dev/null >"$TRASH/ch2-out.txt" 2>"$TRASH/ch2-err.txt") ||
    { cat ch2-err.txt; fail "the README's ch2 command failed"; }
psnr() { "$BIN/vprender" --compare "$1" "$2" | awk '{ print ($4 == "inf") ? 999 : $4 }'; }
p=$(psnr "$TOP/tests/data/ch2-front.png" ch2.png)
awk -v a="$p" 'BEGIN { exit !(a >= 30) }' ||
    fail "ch2.png: PSNR $p dB against the README picture tests/data/ch2-front.png (< 30)"
REF=$TOP/tests/data/ch2-front.png TESTS=$TOP/tests python3 - <<'EOF' || fail "ch2.png is not head-up (above)"
import os, sys
sys.path.insert(0, os.environ['TESTS'])
import pngr
w, h, ch, px = pngr.read('ch2.png')
def lit(y0, y1):
    return sum(1 for y in range(y0, y1) for x in range(w)
               if max(px[(y * w + x) * ch:(y * w + x) * ch + 3]) > 30)
top, bottom = lit(0, h // 5), lit(h - h // 5, h)
print('# ch2.png: lit pixels in the top fifth %d, in the bottom fifth %d'
      % (top, bottom))
# the README picture turned by 180 degrees (pixel order reversed):
# the PSNR bound can tell an upside-down frame
rw, rh, rch, ref = pngr.read(os.environ['REF'])
rot = [ref[i * rch:i * rch + 3] for i in range(rw * rh)][::-1]
se = sum((a - b) ** 2 for i in range(w * h)
         for a, b in zip(px[i * ch:i * ch + 3], rot[i]))
import math
prot = 10 * math.log10(255 ** 2 * 3 * w * h / se) if se else 999
print('# ch2.png against the README picture turned upside down: PSNR '
      '%.1f dB (< 20)' % prot)
if prot >= 20:
    sys.exit(1)
sys.exit(0 if bottom > 2 * top else 1)
EOF
say "ch2: the README command's frame against tests/data/ch2-front.png: PSNR $p dB (>= 30)"
