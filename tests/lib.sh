# tests/lib.sh: helpers for integration tests (sourced, Git-test style).
#
# Each test gets a private trash directory and, when it calls
# pvm_start, its own private virtual machine: a fresh PVM_TMP under /tmp
# (short enough for sun_path), a pvmd started through the console and
# halted in the EXIT trap.  Only the recorded pvmd pid is ever killed, as
# a last resort.  skip_all REASON exits 77, which the runner reports as
# skipped.
set -u
TOP=$(cd "$(dirname "$0")/../.." && pwd)
BUILD=${BUILD:-build/release}
BIN=$TOP/bin
TEST_NAME=$(basename "$0" .sh)
TRASH=$TOP/build/trash/$TEST_NAME
rm -rf "$TRASH"
mkdir -p "$TRASH"
cd "$TRASH" || exit 1

export PVM_ROOT=${PVM_ROOT:-/usr/lib/pvm3}
export PVM_ALLOW_ROOT=1
export MALLOC_MMAP_THRESHOLD_=268435456 MALLOC_TRIM_THRESHOLD_=268435456
PVMD_PID=
PVM_STARTED=0

skip_all() { echo "$*"; exit 77; }
fail() { echo "FAIL: $*" >&2; exit 1; }
say() { echo "# $*"; }

# The pvmd pid from its socket file name ($PVM_TMP/pvmtmp<pid>.0 is the
# task socket; the daemon address file holds the socket path).
pvm_pid_of_daemon() {
    f=$PVM_TMP/pvmd.$(id -u)
    [ -f "$f" ] || return 1
    sock=$(cat "$f")
    pid=$(basename "$sock" | sed -n 's/^pvmtmp0*\([0-9][0-9]*\)\.0$/\1/p')
    [ -n "$pid" ] && echo "$pid"
}

pvm_start() {
    command -v pvm >/dev/null 2>&1 || skip_all "pvm console not installed"
    [ -x "$PVM_ROOT/lib/pvmd" ] || skip_all "pvmd not installed in $PVM_ROOT/lib"
    PVM_TMP=$(mktemp -d /tmp/pvmt.XXXXXX)
    export PVM_TMP
    # the pvmd's executable search path (ep=); a test may give its own
    export PVM_PATH=${TEST_PVM_PATH:-$BIN:$PVM_ROOT/lib}
    export PVM_WD=$TRASH
    PVM_STARTED=1
    # the masters of this test join this machine (as --join) instead of
    # starting a private one each
    export PVR_JOIN=1
    echo quit | timeout 30 pvm -nlocalhost >/dev/null 2>&1
    f=$PVM_TMP/pvmd.$(id -u)
    i=0
    while [ ! -f "$f" ] && [ $i -lt 50 ]; do sleep 0.1; i=$((i + 1)); done
    [ -f "$f" ] || fail "pvmd did not start (no $f)"
    PVMD_PID=$(pvm_pid_of_daemon || true)
    say "private pvmd pid ${PVMD_PID:-?} in $PVM_TMP"
}

pvm_stop() {
    [ "$PVM_STARTED" = 1 ] || return 0
    PVM_STARTED=0
    if [ -f "$PVM_TMP/pvmd.$(id -u)" ]; then
        (echo halt | timeout 20 pvm >/dev/null 2>&1) 2>/dev/null || true
    fi
    i=0
    while [ -f "$PVM_TMP/pvmd.$(id -u)" ] && [ $i -lt 50 ]; do
        sleep 0.1; i=$((i + 1))
    done
    if [ -n "$PVMD_PID" ] && kill -0 "$PVMD_PID" 2>/dev/null; then
        kill -TERM "$PVMD_PID" 2>/dev/null; sleep 0.5
        kill -KILL "$PVMD_PID" 2>/dev/null || true
    fi
    rm -rf "$PVM_TMP"
}
trap pvm_stop EXIT
trap 'exit 130' INT TERM

# Tasks still enrolled in the private VM (beyond the console query itself).
pvm_ntasks() {
    echo ps | timeout 10 pvm 2>/dev/null | grep -c '^ *[a-z]*  *t[0-9a-f]' || true
}

# Compare two PNGs: prints the max abs channel difference (0..255).
png_maxdiff() {
    "$BIN/vprender" --compare "$1" "$2"
}

# ---- helpers for the master/slave tests ----

# A volume for tests: VolPack's brainsmall.den when installed, else a
# 64^3 phantom made by vprender.  Prints its absolute path.
test_volume() {
    b=/usr/share/doc/libvolpack1-dev/examples/brainsmall.den
    if [ -r "$b" ]; then echo "$b"; return 0; fi
    [ -f "$TRASH/phantom.nrrd" ] ||
        "$BIN/vprender" --mkvol phantom 64 "$TRASH/phantom.nrrd" >&2 ||
        fail "cannot make a phantom volume"
    echo "$TRASH/phantom.nrrd"
}

# orbit_look W H FRAMES: the orbit tests' scene: look.txt (the test
# volume, a W x H image, a grey look, no render), orbit.txt
# ('scripts/orbit.sh FRAMES y'), all.txt (the two together) and vprender's
# frames of it in ref/ (the reference the master's frames are held to).
orbit_look() {
    vol=$(test_volume)
    cat >look.txt <<EOS
volume $vol
image $1 $2
opacity scalar 0 0 60 0 140 0.7 255 1
shading phong 0.3 0.6 0.2 8
max-ray-opacity 1
EOS
    sh "$TOP/scripts/orbit.sh" "$3" y >orbit.txt
    cat look.txt orbit.txt >all.txt
    mkdir ref
    (cd ref && "$BIN/vprender" --quiet - <../all.txt) || fail "vprender failed"
}

# wait_gone SECONDS PID...: wait until none of the pids is alive; returns
# 1 (and names the survivors on stderr) if some still are.
wait_gone() {
    _wg_n=$(($1 * 10)); shift
    _wg_i=0
    while [ $_wg_i -lt $_wg_n ]; do
        _wg_alive=
        for _wg_p in "$@"; do
            kill -0 "$_wg_p" 2>/dev/null && _wg_alive="$_wg_alive $_wg_p"
        done
        [ -z "$_wg_alive" ] && return 0
        sleep 0.1; _wg_i=$((_wg_i + 1))
    done
    echo "still alive:$_wg_alive" >&2
    return 1
}

# wait_for_line SECONDS FILE REGEX: wait until FILE has a line matching.
wait_for_line() {
    _wl_i=0
    while [ $_wl_i -lt $(($1 * 10)) ]; do
        grep -q "$3" "$2" 2>/dev/null && return 0
        sleep 0.1; _wl_i=$((_wl_i + 1))
    done
    return 1
}

# After a PE of a running master was killed: pe_death_check MPID PE TID
# FRAME ERRFILE waits for the master (MPID, under timeout), closes fd 3
# (the master's stdin fifo) and fails unless it exited non-zero within
# 10 s with one error line, 'pe PE (TID) exited during frame FRAME'.
# Call it right after the kill; sets secs (how long the master took).
pe_death_check() {
    _pd_t0=$(date +%s)
    wait "$1"; _pd_rc=$?
    secs=$(( $(date +%s) - _pd_t0 ))
    exec 3>&-
    cat "$5"
    [ $_pd_rc -ne 0 ] || fail "master exited 0 after a slave died"
    [ $_pd_rc -ne 124 ] || fail "master hung after a slave died"
    [ $secs -le 10 ] || fail "master took $secs s to notice"
    grep -q "^master: error: pe $2 ($3) exited during frame $4\$" "$5" ||
        fail "missing 'pe $2 ($3) exited during frame $4'"
    [ "$(grep -c '^master: error' "$5")" -eq 1 ] || fail "more than one error line"
}

# The pids of the PEs a 'master --verbose' run printed to FILE.
pe_pids() {
    sed -n 's/.*master: pe [0-9]* tid t[0-9a-f]* pid \([0-9]*\).*/\1/p' "$1"
}
