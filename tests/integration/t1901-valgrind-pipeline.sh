#!/bin/sh
# t1901-valgrind-pipeline: valgrind (memcheck) finds nothing in the master
# and in every slave (run through a wrapper given as --slave) on a small
# grey, shaded render with P = 3: bricks, ghost borders, binary-swap,
# collect and the warp at PE 0.  libpvm3's own findings are suppressed
# (tests/valgrind.supp).
. "$(dirname "$0")/../lib.sh"
command -v valgrind >/dev/null 2>&1 || skip_all "valgrind not installed"
[ -x "$BIN/master" ] && [ -x "$BIN/slave" ] || skip_all "bin/master or bin/slave not built"
if ldd "$BIN/slave" 2>/dev/null | grep -q libasan; then
    skip_all "sanitizer build: valgrind does not run under ASan"
fi
supp=$TOP/tests/valgrind.supp
slave=$(readlink -f "$BIN/slave")
cat >vgslave <<S
#!/bin/sh
exec valgrind -q --error-exitcode=9 --leak-check=full --errors-for-leak-kinds=definite,indirect --suppressions=$supp --log-file=$TRASH/vg.slave.%p.log $slave "\$@"
S
chmod +x vgslave
"$BIN/vprender" --mkvol ml 24 ml.nrrd || fail "mkvol"
cat >s.scene <<'S'
volume ml.nrrd
image 48 40
opacity scalar 0 0 128 0.5 255 1
opacity gradient 0 0 10 1
shading phong 0.1 0.6 0.3 20
depthcue 1 0.5
rotate y 30
rotate x 20
render
rotate y 50
render
S
pvm_start
timeout 300 valgrind -q --error-exitcode=9 --leak-check=full --errors-for-leak-kinds=definite,indirect \
    --suppressions="$supp" --log-file="$TRASH/vg.master.log" \
    "$BIN/master" -n 3 --quiet --timeout 200 --slave "$TRASH/vgslave" -o f%d.png s.scene </dev/null ||
    { cat vg.*.log; fail "master under valgrind failed"; }
[ -s f0.png ] && [ -s f1.png ] || fail "no frames"
n=$(ls vg.slave.*.log 2>/dev/null | wc -l)
[ "$n" -eq 3 ] || fail "expected 3 slave logs, got $n"
for f in vg.*.log; do
    if [ -s "$f" ]; then cat "$f"; fail "valgrind reported problems in $f"; fi
done
echo "valgrind: master and 3 slaves clean"
