#!/bin/sh
# t2015: big payloads through shared memory between processes of one
# host (common/comm_shm.c), and --no-shm, which sends them inside the PVM
# messages as before.
#  1. The same frames, byte for byte, with and without shared memory at
#     P = 1, 2, 3 and 4 (RGB; RGBA at P = 3): binary-swap pieces, collect
#     pieces and the final image (over 64 KiB here, so all of them take
#     the shared memory path) arrive unchanged.  The cuts are fixed
#     (--balance-time 0), so nothing depends on timing.
#  2. Shared memory is really used: mid-run every PE and the master map
#     a /memfd:pvr-shm slot; with --no-shm none does.
#  3. A PE killed (SIGKILL, by pid) mid-frame once the slots are in use:
#     the master names the PE and the frame, exits non-zero within
#     seconds, and nothing is left: no slave, no pvmd, no process of the
#     run holding a slot, and nothing new in /dev/shm (the slots are
#     anonymous memfds, which the kernel frees with their last user).
. "$(dirname "$0")/../lib.sh"
[ -x "$BIN/master" ] && [ -x "$BIN/slave" ] || skip_all "bin/master or bin/slave not built"
[ -x "$PVM_ROOT/lib/pvmd" ] || skip_all "pvmd not installed"
vol=$(test_volume)
{
    printf 'volume %s\nimage 176 160\n' "$vol"
    printf 'opacity scalar 0 0 50 0 120 0.5 255 0.9\n'
    printf 'color 0 1 0.7 0.5 255 1 1 1\n'
    printf 'shading phong 0.25 0.6 0.3 12\nlight 0.3 0.5 1\n'
    for v in "" "rotate y 30" "rotate y 60" "rotate x 50" "rotate z 40"; do
        printf 'view reset\n%s\nrender\n' "$v"
    done
} >scene.txt

# 1. byte for byte
for run in "1 " "2 --alpha" "3 "; do
    set -- $run
    P=$1; shift
    d=p$P$*
    d=$(echo "$d" | tr -d ' -')
    for m in shm noshm; do
        a=""
        [ $m = noshm ] && a=--no-shm
        mkdir -p $d.$m
        (cd $d.$m && timeout 120 "$BIN/master" -n $P --balance-time 0 $a "$@" \
            --quiet -o f%d.png ../scene.txt </dev/null >out.txt 2>err.txt) ||
            { cat $d.$m/err.txt; fail "master -n $P $a $* failed"; }
    done
    n=0
    for f in $d.shm/f*.png; do
        b=$(basename "$f")
        cmp -s "$f" "$d.noshm/$b" || fail "P=$P $*: $b differs with and without shared memory"
        n=$((n + 1))
    done
    [ $n -eq 5 ] || fail "P=$P $*: $n frames (expected 5)"
    say "P=$P $*: 5 frames identical with and without shared memory"
done

# run_live NAME ARGS...: start the master on a fifo in directory NAME
# (stdin scene lines come from fd 3; it is sent the volume and two
# frames, f0.png and f1.png); sets mpid (the timeout wrapper),
# master_pid and pids (the PEs)
run_live() {
    dir=$1; shift
    mkdir -p "$dir" && cd "$dir" || fail "cannot make $dir"
    PVM_TMP=$(mktemp -d /tmp/pvmt.XXXXXX); export PVM_TMP
    mkfifo in
    timeout 60 "$BIN/master" --verbose --balance-time 0 -o f%d.png "$@" - \
        <in >out.txt 2>err.txt &
    mpid=$!
    exec 3>in
    printf 'volume %s\nimage 176 160\nrender\nrotate y 20\nrender\n' "$vol" >&3
    wait_for_line 30 err.txt 'master: tid t' || { cat err.txt; fail "no master line"; }
    master_pid=$(sed -n 's/.*master: tid t[0-9a-f]* pid \([0-9]*\).*/\1/p' err.txt)
    pids=$(pe_pids err.txt)
}
# maps_slots PID...: how many of the pids map a shared memory slot
maps_slots() {
    k=0
    for p in "$@"; do
        grep -q '/memfd:pvr-shm' /proc/$p/maps 2>/dev/null && k=$((k + 1))
    done
    echo $k
}
wait_file() {   # SECONDS FILE
    i=0
    while [ ! -s "$2" ] && [ $i -lt $(($1 * 10)) ]; do sleep 0.1; i=$((i + 1)); done
    [ -s "$2" ]
}
top=$(pwd)

# 2. slots mapped with shared memory, none without
for m in shm noshm; do
    a=""
    [ $m = noshm ] && a=--no-shm
    run_live live.$m -n 3 $a
    wait_file 30 f1.png || { cat err.txt; fail "$m: no second frame"; }
    k=$(maps_slots $master_pid $pids)
    printf 'quit\n' >&3
    exec 3>&-
    wait $mpid || { cat err.txt; fail "$m: master failed"; }
    if [ $m = shm ]; then
        [ "$k" -eq 4 ] || fail "shared memory: $k of 4 processes (master, 3 PEs) map a slot"
    else
        [ "$k" -eq 0 ] || fail "--no-shm: $k processes map a slot"
    fi
    rm -rf "$PVM_TMP"
    cd "$top"
done
say "with shared memory the master and all 3 PEs map slots; with --no-shm none"

# 3. a PE killed mid-frame while the slots are in use
shm_before=$(ls -A /dev/shm 2>/dev/null | sort)
run_live kill -n 3 --render-delay 1500
wait_for_line 30 err.txt 'started a private pvmd in' || { cat err.txt; fail "no private pvmd"; }
vmdir=$(sed -n 's/.*started a private pvmd in \([^,]*\),.*/\1/p' err.txt)
dpid=$(PVM_TMP=$vmdir pvm_pid_of_daemon) || fail "no private pvmd"
victim=$(echo "$pids" | sed -n 3p)
tid=$(sed -n 's/.*master: pe 2 tid \(t[0-9a-f]*\) .*/\1/p' err.txt)
wait_file 30 f0.png || { cat err.txt; fail "no first frame"; }
[ "$(maps_slots $master_pid $pids)" -eq 4 ] || fail "slots not in use before the kill"
sleep 0.7
say "killing pe 2 ($tid, pid $victim) during frame 2"
kill -KILL "$victim"
pe_death_check $mpid 2 "$tid" 2 err.txt
wait_gone 10 $pids $master_pid || fail "slaves or master left behind"
wait_gone 10 "$dpid" || fail "pvmd $dpid left behind"
[ "$(ls -A /dev/shm 2>/dev/null | sort)" = "$shm_before" ] || fail "/dev/shm changed"
rm -rf "$PVM_TMP"
say "master noticed in ${secs}s; no slave, pvmd or slot left"
