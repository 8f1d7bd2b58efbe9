#!/bin/sh
# tests/run.sh: run unit test binaries and integration scripts, print one
# line per test, and end with 'N passed, N failed, N skipped'.
#
# Unit binaries ($BUILD/tests/test_*) print TAP; each "ok"/"not ok" line
# counts as a test ("# SKIP" ok lines count as skipped).  Integration
# scripts (tests/integration/t*.sh) count as one test each: exit 0 passes,
# exit 77 skips (the reason is the script's last stdout line), anything
# else fails.  Usage: run.sh [unit|integration] [PATTERN]
# UNIT_SKIP="test_a test_b" leaves those unit binaries out (make check-unit).
set -u
BUILD=${BUILD:-build/release}
which=${1:-all}
pat=${2:-}
top=$(cd "$(dirname "$0")/.." && pwd)
logdir=$top/build/testlogs
# sanitizer builds: ignore libpvm's own leaks (exported so that pvmd and
# the slaves it spawns inherit it)
export LSAN_OPTIONS="suppressions=$top/tests/lsan.supp${LSAN_OPTIONS:+:$LSAN_OPTIONS}"
mkdir -p "$logdir"
pass=0 fail=0 skip=0

run_unit() {
    found=0
    for t in "$top/$BUILD"/tests/test_*; do
        [ -x "$t" ] || continue
        case "$t" in *.o|*.d) continue ;; esac
        name=$(basename "$t")
        [ -n "$pat" ] && case "$name" in *$pat*) ;; *) continue ;; esac
        case " ${UNIT_SKIP:-} " in *" $name "*) continue ;; esac
        found=$((found + 1))
        log=$logdir/$name.log
        (cd "$top" && timeout 600 "$t") >"$log" 2>&1
        rc=$?
        p=$(grep -c '^ok ' "$log" | tr -d ' ')
        s=$(grep -c '^ok .*# SKIP' "$log" | tr -d ' ')
        f=$(grep -c '^not ok ' "$log" | tr -d ' ')
        p=$((p - s))
        if [ "$rc" -ne 0 ] && [ "$f" -eq 0 ]; then
            f=1
            echo "not ok - $name: exited with status $rc (see $log)"
            tail -5 "$log" | sed 's/^/    /'
        fi
        grep -E '^(not ok|ok) ' "$log" | sed "s/^/$name: /"
        echo "# $name: $p ok, $f not ok, $s skipped"
        pass=$((pass + p)) fail=$((fail + f)) skip=$((skip + s))
    done
    if [ "$found" -eq 0 ] && [ -z "$pat" ]; then
        echo "not ok - no unit test binaries in $top/$BUILD/tests (run make tests)"
        fail=$((fail + 1))
    fi
}

run_integration() {
    for t in "$top"/tests/integration/t*.sh; do
        [ -f "$t" ] || continue
        name=$(basename "$t" .sh)
        [ -n "$pat" ] && case "$name" in *$pat*) ;; *) continue ;; esac
        log=$logdir/$name.log
        start=$(date +%s)
        (cd "$top" && BUILD=$BUILD timeout 900 sh "$t" </dev/null) >"$log" 2>&1
        rc=$?
        secs=$(( $(date +%s) - start ))
        if [ "$rc" -eq 0 ]; then
            echo "ok - $name (${secs}s)"; pass=$((pass + 1))
        elif [ "$rc" -eq 77 ]; then
            why=$(tail -1 "$log")
            echo "ok - $name # SKIP $why"; skip=$((skip + 1))
        else
            echo "not ok - $name: exit $rc (${secs}s, log $log)"
            tail -15 "$log" | sed 's/^/    /'
            fail=$((fail + 1))
        fi
    done
}

case "$which" in
    unit) run_unit ;;
    integration) run_integration ;;
    *) run_unit; run_integration ;;
esac

echo "$pass passed, $fail failed, $skip skipped"
[ "$fail" -eq 0 ]
