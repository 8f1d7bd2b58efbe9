#!/bin/sh
# t2003: PE 0 does not poll while the master is idle.  After a first
# frame the master waits on its standard input; over a 5 s idle wait PE
# 0's CPU time (utime + stime from /proc/PID/stat) must stay near zero
# (at most 3 clock ticks, i.e. 30 ms at 100 Hz, against 500 ticks for a
# polling loop).  PE 0 sleeps in poll() on the doorbell socket.  The
# doorbell's listening socket is closed once the master (holding the
# per-run cookie) is connected, so nobody else can ring it; a connection
# attempt must fail and the next frame must still work.
. "$(dirname "$0")/../lib.sh"
[ -x "$BIN/master" ] && [ -x "$BIN/slave" ] || skip_all "bin/master or bin/slave not built"
pvm_start
vol=$(test_volume)
mkfifo in
timeout 60 "$BIN/master" -n 2 --verbose --quiet -o f%d.png - <in >out.txt 2>err.txt &
mpid=$!
exec 3>in
printf 'volume %s\nimage 64 64\nrender\n' "$vol" >&3
i=0
while [ ! -f f0.png ] && [ $i -lt 300 ]; do sleep 0.1; i=$((i + 1)); done
[ -f f0.png ] || { cat err.txt; fail "first frame not written"; }
pe0=$(pe_pids err.txt | head -1)
[ -n "$pe0" ] && [ -r /proc/$pe0/stat ] || fail "cannot find PE 0's pid"
cpu() { awk '{ sub(/^.*\) /, ""); print $12 + $13 }' /proc/$1/stat; }
sleep 0.5
a=$(cpu $pe0)
sleep 5
b=$(cpu $pe0)
ticks=$((b - a))
say "PE 0 (pid $pe0) used $ticks clock ticks in 5 s idle (CLK_TCK $(getconf CLK_TCK))"
port=$(sed -n 's/.*doorbell port \([0-9]*\).*/\1/p' err.txt)
if command -v bash >/dev/null 2>&1 && [ -n "$port" ]; then
    if bash -c "exec 5<>/dev/tcp/127.0.0.1/$port && echo ring >&5" 2>/dev/null; then
        fail "could connect to the doorbell port $port after setup"
    fi
    say "doorbell port $port refuses connections after setup"
fi
printf 'rotate y 30\nrender\nquit\n' >&3
exec 3>&-
wait $mpid; rc=$?
[ $rc -eq 0 ] || { cat err.txt; fail "master exited with $rc"; }
[ -f f1.png ] || fail "no frame after the idle wait"
[ $ticks -le 3 ] || fail "PE 0 used $ticks ticks while idle (expected <= 3)"
