#!/bin/sh
# t0001: by default the master starts a private pvmd in a fresh PVM_TMP
# of its own (under $PVM_TMP), and halts it and removes the directory at
# exit; with --join (PVR_JOIN=1) it joins the running pvmd and leaves it
# running, with none of its tasks left behind.
. "$(dirname "$0")/../lib.sh"
[ -x "$BIN/master" ] && [ -x "$BIN/slave" ] || skip_all "bin/master or bin/slave not built"
[ -x "$PVM_ROOT/lib/pvmd" ] || skip_all "pvmd not installed"
vol=$(test_volume)
cat >scene.txt <<EOS
volume $vol
image 64 64
opacity scalar 0 0 60 0 140 1 255 1
render a.png
EOS

# 1. no pvmd: the master starts one and halts it
PVM_TMP=$(mktemp -d /tmp/pvmt.XXXXXX); export PVM_TMP
mkfifo in
timeout 60 "$BIN/master" -n 2 --verbose scene.txt <in >out.txt 2>err.txt &
mpid=$!
exec 3>in
wait_for_line 30 err.txt 'started a private pvmd' || { cat err.txt; fail "master did not report a private pvmd"; }
vmdir=$(sed -n 's/.*started a private pvmd in \([^,]*\),.*/\1/p' err.txt)
case "$vmdir" in "$PVM_TMP"/pvr.*) ;; *) fail "private VM directory '$vmdir' not under \$PVM_TMP" ;; esac
dpid=$(PVM_TMP=$vmdir pvm_pid_of_daemon) || fail "no pvmd address file in $vmdir"
say "master $mpid started pvmd $dpid"
kill -0 "$dpid" || fail "pvmd $dpid not running"
echo quit >&3
exec 3>&-
wait $mpid; rc=$?
[ $rc -eq 0 ] || { cat err.txt; fail "master exited with $rc"; }
[ -f a.png ] || fail "no frame written"
wait_gone 10 "$dpid" || fail "pvmd $dpid still running after the master exited"
[ ! -e "$vmdir" ] || fail "private VM directory $vmdir left behind"
for p in $(pe_pids err.txt); do wait_gone 5 "$p" || fail "slave $p left behind"; done
rm -rf "$PVM_TMP"

# 2. a running pvmd: joined, left running, no task of ours left in it
pvm_start
rm -f a.png
timeout 60 "$BIN/master" -n 2 --verbose scene.txt </dev/null >out.txt 2>err.txt ||
    { cat err.txt; fail "master failed on an existing pvmd"; }
[ -f a.png ] || fail "no frame written (existing pvmd)"
grep -q 'started a private pvmd' err.txt && fail "master started a pvmd although told to join"
kill -0 "$PVMD_PID" || fail "the test's pvmd $PVMD_PID was stopped by the master"
for p in $(pe_pids err.txt); do wait_gone 5 "$p" || fail "slave $p left behind"; done
n=$(pvm_ntasks)
[ "$n" -eq 0 ] || fail "$n tasks left in the virtual machine"
say "ok: private pvmd halted; shared pvmd kept with 0 tasks left"
