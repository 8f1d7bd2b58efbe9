#!/bin/sh
# t1001: one frame started from a shell (private VM from lib.sh): the
# master's image at P = 1 and P = 2 equals the single-process renderer's
# within 1/255 per channel, and the timing CSV has the documented header
# and one row per frame.
. "$(dirname "$0")/../lib.sh"
[ -x "$BIN/master" ] && [ -x "$BIN/slave" ] || skip_all "bin/master or bin/slave not built"
pvm_start
vol=$(test_volume)
cat >scene.txt <<EOS
volume $vol
image 96 80
opacity scalar 0 0 60 0 140 0.8 255 1
color 0 1 0.8 0.6 255 1 1 1
shading phong 0.2 0.7 0.3 10
max-ray-opacity 1.0
rotate y 30
rotate x -20
render
EOS
"$BIN/vprender" --quiet -o ref%d.png scene.txt </dev/null || fail "vprender failed"
for P in 1 2; do
    timeout 60 "$BIN/master" -n $P -o p$P-%d.png --timing t$P.csv scene.txt \
        </dev/null >out$P.txt 2>err$P.txt || { cat err$P.txt; fail "master -n $P failed"; }
    [ -f p$P-0.png ] || fail "no frame p$P-0.png"
    d=$(png_maxdiff ref0.png p$P-0.png | awk '{print $2}')
    say "P=$P: max diff to vprender $d/255"
    [ "$d" -le 1 ] || fail "P=$P differs from vprender by $d/255"
    head -1 t$P.csv | grep -q '^frame,pes,setup_ms,render_ms,composite_ms,collect_ms,write_ms,total_ms,composite_bytes,collect_bytes' ||
        fail "bad timing header: $(head -1 t$P.csv)"
    [ "$(wc -l <t$P.csv)" -eq 2 ] || fail "expected 1 timing row"
    awk -F, -v P=$P 'NR == 2 && ($1 != 0 || $2 != P || $4 <= 0 || $8 <= 0) { exit 1 }' t$P.csv ||
        fail "bad timing row: $(sed -n 2p t$P.csv)"
    grep -q '^| PEs | setup | render | composite | collect | write | total' out$P.txt ||
        fail "no summary table on stdout"
done
