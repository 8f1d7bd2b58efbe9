#!/bin/sh
# t3003: a master that dies (SIGKILL, so it cannot clean up) makes its
# slaves exit: PE 0 sees EOF on the doorbell, the others get the
# PvmTaskExit notification they asked for on their parent.  Checked with
# the master idle between frames and with the master killed mid-frame.
. "$(dirname "$0")/../lib.sh"
[ -x "$BIN/master" ] && [ -x "$BIN/slave" ] || skip_all "bin/master or bin/slave not built"
pvm_start
vol=$(test_volume)
for when in idle mid-frame; do
    rm -f in err.txt
    mkfifo in
    delay=0
    [ $when = mid-frame ] && delay=2000
    timeout 60 "$BIN/master" -n 3 --verbose --render-delay $delay -o f%d.png - <in >out.txt 2>err.txt &
    mpid=$!
    exec 3>in
    printf 'volume %s\nimage 64 64\nrender\n' "$vol" >&3
    wait_for_line 30 err.txt 'master: pe 2 tid' || { cat err.txt; fail "no PE list"; }
    pids=$(pe_pids err.txt)
    if [ $when = idle ]; then
        i=0
        while [ ! -f f0.png ] && [ $i -lt 200 ]; do sleep 0.1; i=$((i + 1)); done
        [ -f f0.png ] || fail "no first frame"
    else
        sleep 0.7
    fi
    kill -KILL $mpid
    wait $mpid 2>/dev/null
    exec 3>&-
    wait_gone 10 $pids || fail "$when: slaves still alive 10 s after the master died"
    say "$when: slaves $(echo $pids) exited after the master was killed"
    rm -f f0.png
done
n=$(pvm_ntasks)
[ "$n" -eq 0 ] || fail "$n tasks left in the VM"
