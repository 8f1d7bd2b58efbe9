#!/bin/sh
# t1900-valgrind: valgrind (memcheck, full leak check) finds nothing on a
# small render through all four paths, the quality knobs, shading,
# colour, gradient opacity and depth cue, in the single-process renderer
# (the same library code the slaves run).
. "$(dirname "$0")/../lib.sh"
command -v valgrind >/dev/null 2>&1 || skip_all "valgrind not installed"
if ldd "$BIN/vprender" 2>/dev/null | grep -q libasan; then
    skip_all "sanitizer build: valgrind does not run under ASan"
fi
"$BIN/vprender" --mkvol ml 20 ml.nrrd || fail "mkvol"
cat >s.scene <<'S'
volume ml.nrrd
image 40 33
opacity scalar 0 0 128 0.5 255 1
opacity gradient 0 0 10 1
color 0 1 0 0 255 0 0 1
shading phong 0.1 0.6 0.3 20 two-sided
light 0.3 0.3 1
depthcue 1 0.5
rotate y 30
rotate x 20
render a.png
mode octree
rotate y 45
render b.png
mode brute
quality 2 2
render c.png
mode post
rotate x -40
render d.png
S
valgrind --error-exitcode=9 --leak-check=full --errors-for-leak-kinds=definite,indirect \
    -q "$BIN/vprender" --quiet s.scene 2>vg.log
rc=$?
cat vg.log
[ $rc -eq 0 ] || fail "valgrind exit $rc"
[ -s vg.log ] && fail "valgrind printed diagnostics"
for f in a b c d; do [ -s $f.png ] || fail "no frame $f.png"; done
echo "valgrind: clean"
