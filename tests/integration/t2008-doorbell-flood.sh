#!/bin/sh
# t2008: local processes cannot delay or break the doorbell.  With
# --bell-delay the master shows PE 0's doorbell address and waits before
# it connects; meanwhile 50 silent connections and 5 with a wrong cookie
# are made to it (and kept open).  PE 0 serves all connections at once,
# so the master's connection is accepted while the silent ones are still
# open: the first frame is written while their holder still runs (each
# silent connection used to hold PE 0 for 5 s, so 50 of them outlasted
# the 30 s the doorbell waits and the start failed).  The delay from the
# master's connect to the first frame is measured and printed; the pass
# condition is the order of events, not a time.
. "$(dirname "$0")/../lib.sh"
[ -x "$BIN/master" ] && [ -x "$BIN/slave" ] || skip_all "bin/master or bin/slave not built"
command -v bash >/dev/null 2>&1 || skip_all "no bash (for /dev/tcp)"
pvm_start
vol=$(test_volume)
mkfifo in
timeout 60 "$BIN/master" -n 2 --verbose --bell-delay 1500 -o f%d.png - <in >out.txt 2>err.txt &
mpid=$!
exec 3>in
printf 'volume %s\nimage 48 48\nrender\n' "$vol" >&3
wait_for_line 30 err.txt 'pe 0 listens on' || { cat err.txt; fail "no doorbell address"; }
addr=$(sed -n 's/.*pe 0 listens on \([0-9.]*\):\([0-9]*\);.*/\1 \2/p' err.txt)
set -- $addr
host=$1 port=$2
cat >holder.sh <<EOF
i=10
while [ \$i -lt 60 ]; do eval "exec \$i<>/dev/tcp/$host/$port" || exit 1; i=\$((i + 1)); done
while [ \$i -lt 65 ]; do eval "exec \$i<>/dev/tcp/$host/$port" || exit 1
    printf 'wrong cookie....' >&\$i; i=\$((i + 1)); done
echo ready
exec sleep 60
EOF
bash holder.sh >holder.out 2>holder.err &
hpid=$!
wait_for_line 10 holder.out ready || { cat holder.err; fail "could not open 55 connections to $host:$port"; }
t0=$(date +%s%N)
i=0; while [ ! -f f0.png ] && [ $i -lt 300 ]; do sleep 0.05; i=$((i + 1)); done
t1=$(date +%s%N)
[ -f f0.png ] || { cat err.txt; fail "no first frame with 55 idle connections open"; }
kill -0 $hpid 2>/dev/null || fail "the holder of the silent connections exited before the frame"
say "first frame $(( (t1 - t0) / 1000000 )) ms after 55 connections were open (1500 ms of it the --bell-delay; not asserted)"
kill $hpid 2>/dev/null; wait $hpid 2>/dev/null
echo render >&3
echo quit >&3
exec 3>&-
wait $mpid; rc=$?
[ $rc -eq 0 ] || { cat err.txt; fail "master exited $rc"; }
[ -f f1.png ] || fail "no second frame"
say "ok: PE 0 served the master while 50 silent and 5 wrong connections were open"
