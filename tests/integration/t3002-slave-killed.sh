#!/bin/sh
# t3002: a slave killed (by its pid, SIGKILL) in the middle of a frame.
# The master must report which PE died and in which frame, exit non-zero
# within seconds, and leave no slave and no pvmd behind (it started its
# own private pvmd here).  --render-delay holds every PE 3 s inside the
# frame so the kill lands mid-frame.
. "$(dirname "$0")/../lib.sh"
[ -x "$BIN/master" ] && [ -x "$BIN/slave" ] || skip_all "bin/master or bin/slave not built"
[ -x "$PVM_ROOT/lib/pvmd" ] || skip_all "pvmd not installed"
PVM_TMP=$(mktemp -d /tmp/pvmt.XXXXXX); export PVM_TMP
vol=$(test_volume)
mkfifo in
timeout 60 "$BIN/master" -n 4 --verbose --render-delay 3000 -o f%d.png - <in >out.txt 2>err.txt &
mpid=$!
exec 3>in
printf 'volume %s\nimage 64 64\nrender\nrender\n' "$vol" >&3
wait_for_line 30 err.txt 'master: pe 3 tid' || { cat err.txt; fail "no PE list"; }
wait_for_line 30 err.txt 'started a private pvmd in' || { cat err.txt; fail "no private pvmd"; }
vmdir=$(sed -n 's/.*started a private pvmd in \([^,]*\),.*/\1/p' err.txt)
dpid=$(PVM_TMP=$vmdir pvm_pid_of_daemon) || fail "no private pvmd"
pids=$(pe_pids err.txt)
victim=$(pe_pids err.txt | sed -n 4p)
tid=$(sed -n 's/.*master: pe 3 tid \(t[0-9a-f]*\) .*/\1/p' err.txt)
sleep 1
say "killing pe 3 ($tid, pid $victim) during frame 1"
kill -KILL "$victim"
pe_death_check $mpid 3 "$tid" 1 err.txt
wait_gone 10 $pids || fail "slaves left behind"
wait_gone 10 "$dpid" || fail "pvmd $dpid left behind"
rm -rf "$PVM_TMP"
say "master noticed in ${secs}s; no slave or pvmd left"
