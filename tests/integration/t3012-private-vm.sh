#!/bin/sh
# t3012: one private virtual machine per run, gone on every exit path.
# Two runs at once by one user, with the same PVM_TMP, both finish
# (they used to share one pvmd, and the first to end halted it under the
# second).  After kill -9, SIGHUP, SIGQUIT or a second SIGINT of the
# master, its pvmd, its slaves and its PVM_TMP directory are gone within
# 10 s.  A stopped PE (SIGSTOP) is gone after --timeout fires.  --join
# names a stale pvmd address file at once.  PVM's [tNNNN] BEGIN / EOF
# lines are not printed without --verbose.
. "$(dirname "$0")/../lib.sh"
[ -x "$BIN/master" ] && [ -x "$BIN/slave" ] || skip_all "bin/master or bin/slave not built"
[ -x "$PVM_ROOT/lib/pvmd" ] || skip_all "pvmd not installed"
PVM_TMP=$(mktemp -d /tmp/pvmt.XXXXXX); export PVM_TMP
trap 'rm -rf "$PVM_TMP"' EXIT
vol=$(test_volume)

# ---- two runs at once ----
printf 'volume %s\nimage 48 48\n' "$vol" >two.txt
i=0; while [ $i -lt 6 ]; do echo "rotate y 15"; echo render; i=$((i + 1)); done >>two.txt
timeout 120 "$BIN/master" -n 2 --render-delay 300 -o a%d.png two.txt </dev/null >a.out 2>a.err &
apid=$!
sleep 0.5
timeout 120 "$BIN/master" -n 2 --render-delay 100 -o b%d.png two.txt </dev/null >b.out 2>b.err
brc=$?
wait $apid; arc=$?
[ $arc -eq 0 ] && [ $brc -eq 0 ] || { cat a.err b.err; fail "two runs at once: exit $arc and $brc"; }
[ -f a5.png ] && [ -f b5.png ] || fail "two runs at once: frames missing"
[ -z "$(ls "$PVM_TMP")" ] || fail "left in PVM_TMP: $(ls "$PVM_TMP")"
say "ok: two runs at once with one PVM_TMP both finished"
# quiet by default: PVM's task output markers only with --verbose
grep -E '^\[t[0-9a-f]+\] (BEGIN|EOF)' a.err b.err && fail "PVM's task markers printed without --verbose"

# ---- every way the master can end ----
start_master() {    # a master waiting for frames on a FIFO; sets mpid vmdir dpid pids
    rm -f in err.txt
    mkfifo in
    "$BIN/master" -n 2 --verbose -o f%d.png - <in >out.txt 2>err.txt &
    mpid=$!
    exec 3>in
    printf 'volume %s\nimage 48 48\nrender\n' "$vol" >&3
    wait_for_line 30 err.txt 'started a private pvmd in' || { cat err.txt; fail "no private pvmd"; }
    vmdir=$(sed -n 's/.*started a private pvmd in \([^,]*\),.*/\1/p' err.txt)
    dpid=$(PVM_TMP=$vmdir pvm_pid_of_daemon) || fail "no pvmd file in $vmdir"
    pids=$(pe_pids err.txt)
    [ -n "$pids" ] || fail "no PE pids"
}
all_gone() {        # all_gone HOW
    wait_gone 10 $dpid $pids || fail "$1: pvmd $dpid or slaves $pids still alive after 10 s"
    i=0; while [ -e "$vmdir" ] && [ $i -lt 50 ]; do sleep 0.2; i=$((i + 1)); done
    [ ! -e "$vmdir" ] || fail "$1: $vmdir left behind: $(ls "$vmdir")"
    say "ok: $1: pvmd $dpid, slaves $(echo $pids) and $vmdir gone"
}
for how in KILL HUP QUIT INT2; do
    start_master
    wait_for_line 30 err.txt 'doorbell port' || fail "no doorbell line"
    i=0; while [ ! -f f0.png ] && [ $i -lt 100 ]; do sleep 0.1; i=$((i + 1)); done
    case $how in
        INT2) kill -INT $mpid; kill -INT $mpid 2>/dev/null || : ;;   # the first may already have ended it
        *) kill -$how $mpid ;;
    esac
    wait $mpid 2>/dev/null
    exec 3>&-
    all_gone "SIG$how"
    rm -f f0.png
done

# ---- a stopped PE and --timeout ----
# 5 s, not less: under ASan on a loaded machine the first frame (which at
# P > 1 also renders once to measure the bricks' times) can take over 2 s,
# and the master would rightly time out before the PE is stopped.  If it
# still does, writing the next line must not kill this shell (SIGPIPE:
# ignored only after the master started, so it keeps the default).
rm -f in err.txt; mkfifo in
"$BIN/master" -n 2 --verbose --timeout 5 -o g%d.png - <in >out.txt 2>err.txt &
mpid=$!
trap '' PIPE
exec 3>in
printf 'volume %s\nimage 48 48\nrender\n' "$vol" >&3
wait_for_line 30 err.txt 'started a private pvmd in' || { cat err.txt; fail "no private pvmd"; }
vmdir=$(sed -n 's/.*started a private pvmd in \([^,]*\),.*/\1/p' err.txt)
dpid=$(PVM_TMP=$vmdir pvm_pid_of_daemon)
pids=$(pe_pids err.txt)
i=0; while [ ! -f g0.png ] && [ $i -lt 300 ]; do sleep 0.1; i=$((i + 1)); done
[ -f g0.png ] || { cat err.txt; fail "no first frame within 30 s"; }
pe1=$(echo $pids | cut -d' ' -f2)
kill -STOP "$pe1"
echo render >&3 || :
wait $mpid; rc=$?
exec 3>&-
[ $rc -ne 0 ] || fail "master did not fail on the stopped PE"
grep -q 'no answer from the slaves within 5 s' err.txt || { cat err.txt; fail "no timeout message"; }
all_gone "stopped PE $pe1 after --timeout"
trap - PIPE

# ---- --join and a stale address file ----
stale=$TRASH/stale; mkdir -p "$stale"
echo "$stale/pvmtmp999999.0" >"$stale/pvmd.$(id -u)"
PVM_TMP=$stale timeout 20 "$BIN/master" --join -n 1 two.txt </dev/null 2>err.txt && fail "joined a stale machine"
grep -qF "stale pvmd address file '$stale/pvmd.$(id -u)'" err.txt || { cat err.txt; fail "stale file not named"; }
say "ok: $(cat err.txt)"

# ---- the progress line with frames from standard input ----
if command -v script >/dev/null 2>&1; then
    printf 'volume %s\nimage 32 32\nrender\n' "$vol" >one.txt
    printf 'rotate y 10\nrender\nrender\nquit\n' |
        PVM_TMP=$PVM_TMP timeout 60 script -qec "$BIN/master -n 1 -o p%d.png $TRASH/one.txt" /dev/null >tty.txt 2>&1
    [ -f p2.png ] || { cat tty.txt; fail "progress: no third frame"; }
    grep -q 'frame [23] of 1' tty.txt && { cat tty.txt; fail "progress: 'frame N of 1' past the scene's count"; }
    grep -q 'frame 3, ' tty.txt || { cat tty.txt; fail "progress: no total-free line for frame 3"; }
    say "ok: progress drops the total once stdin frames outrun the scene"
fi
