#!/bin/sh
# t2201: the browser viewer, 'master --serve', with 2 PEs.
#
# Part 1 (tests/web/viewer_test.py, headless Chromium through selenium):
# the server refuses requests without the token, with a foreign Host, over
# the body limit, malformed or for other files, and they change nothing;
# on the page a drag, a shift-drag, a wheel zoom, a moved opacity point, a
# colour preset and a shading switch each change the image, and each
# image equals bin/vprender's render of the scene the master saves then
# (PSNR >= 40 dB); bad input typed into the page (unsorted ramp, NaN,
# unknown preset) shows the parser's message and keeps image and state; a
# second tab shows the same state; closing it mid-frame (the PEs sleep
# 150 ms per frame) leaves the master serving; 'quit' on the page ends
# the master with status 0 and every slave gone.
# Part 2: with no pvmd running, a serving master started its own; SIGINT
# ends it with no slave and no pvmd left.
. "$(dirname "$0")/../lib.sh"
[ -x "$BIN/master" ] && [ -x "$BIN/slave" ] || skip_all "bin/master or bin/slave not built"
PY=/usr/bin/python3
[ -x /usr/bin/chromium ] || skip_all "chromium not installed (scripts/deps.sh installs it)"
[ -x /usr/bin/chromedriver ] || skip_all "chromedriver not installed (Debian chromium-driver)"
$PY -c 'import selenium' 2>/dev/null || skip_all "python3-selenium not installed"
pvm_start
vol=$(test_volume)
mkdir out
cat >scene.txt <<EOF
volume $vol
image 96 96
opacity scalar 0 0 40 0 120 0.8 255 1
color 0 1 1 1 255 1 1 1
rotate y 30
rotate x -20
quality 2 1
render
EOF
# a URL on stdout, the rest on stderr; started in the background
serve() {
    timeout 300 "$BIN/master" "$@" >url.txt 2>err.txt &
    mpid=$!
    wait_for_line 60 url.txt 'viewer at http' ||
        { cat err.txt; fail "no URL printed"; }
    url=$(sed -n 's/^master: viewer at //p' url.txt)
    # the master itself, not the timeout(1) around it (--verbose)
    master=$(sed -n 's/^master: tid t[0-9a-f]* pid \([0-9]*\).*/\1/p' err.txt)
    [ -n "$master" ] || { cat err.txt; fail "no master pid printed"; }
}
# whatever fails, a serving master (and its slaves, its pvmd) ends
master=
trap 'if [ -n "$master" ] && kill -INT $master 2>/dev/null; then sleep 1; fi
      pvm_stop' EXIT

serve --serve 127.0.0.1:0 -n 2 --verbose --render-delay 150 -o out/f%04d.png scene.txt
pids=$(pe_pids err.txt)
say "serving at $url, PEs $(echo $pids)"
$PY "$TOP/tests/web/viewer_test.py" "$url" "$BIN" "$TRASH/out" ||
    { tail -20 err.txt; fail "browser checks"; }
wait $mpid; rc=$?
master=
[ $rc -eq 0 ] || { cat err.txt; fail "master after quit exited with $rc"; }
wait_gone 10 $pids || fail "slaves alive after quit"
n=$(pvm_ntasks)
[ "$n" -eq 0 ] || fail "$n tasks left in the VM after quit"
say "quit from the page: master exited 0, slaves $(echo $pids) gone"
ls out/*.png >/dev/null 2>&1 && [ ! -f out/f0000.png ] ||
    fail "expected only saved files in out/ (no frames of the scene)"

# part 2: the master's own pvmd, SIGINT
pvm_stop
PVM_TMP=$(mktemp -d /tmp/pvmt.XXXXXX)
export PVM_TMP
unset PVR_JOIN      # (pvm_start set it) the master makes a private VM
serve --serve 0 -n 2 --verbose -o out/g%04d.png scene.txt
pids=$(pe_pids err.txt)
vmdir=$(sed -n 's/.*started a private pvmd in \([^,]*\),.*/\1/p' err.txt)
pvmd=$(PVM_TMP=$vmdir pvm_pid_of_daemon || true)
[ -n "$pvmd" ] || fail "no pvmd of the master's own"
kill -INT $master
wait $mpid; rc=$?
master=
[ $rc -ne 0 ] || fail "SIGINT: master exited 0"
grep -q 'interrupted by signal' err.txt || { cat err.txt; fail "no message for SIGINT"; }
wait_gone 10 $pids $pvmd || fail "SIGINT: slaves or pvmd left"
say "SIGINT: master exited $rc, slaves $(echo $pids) and pvmd $pvmd gone"
rm -rf "$PVM_TMP"
