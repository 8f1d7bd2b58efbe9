#!/bin/sh
# t3001: bad input gives one clear error before anything is spawned: a
# bad scene line (file, line and command named), bad options (value and
# range named), a bad output pattern, a missing or truncated volume, and
# a missing slave executable.  Each run must exit non-zero, print exactly
# one 'master: error:' line containing the expected text, start no pvmd
# and write no frame.
. "$(dirname "$0")/../lib.sh"
[ -x "$BIN/master" ] || skip_all "bin/master not built"
PVM_TMP=$(mktemp -d /tmp/pvmt.XXXXXX); export PVM_TMP
trap 'rm -rf "$PVM_TMP"' EXIT
vol=$(test_volume)

expect_error() {    # expect_error TEXT master-args...
    want=$1; shift
    timeout 30 "$@" </dev/null >out.txt 2>err.txt
    rc=$?
    [ $rc -ne 0 ] || fail "'$*' succeeded (expected an error with: $want)"
    [ $rc -ne 124 ] || fail "'$*' timed out"
    n=$(grep -c '^master: error: ' err.txt)
    [ "$n" -eq 1 ] || { cat err.txt; fail "'$*': $n error lines (expected 1)"; }
    grep -qF -- "$want" err.txt || { cat err.txt; fail "'$*': stderr lacks: $want"; }
    [ ! -f "$PVM_TMP/pvmd.$(id -u)" ] || fail "'$*' started a pvmd"
    ls ./*.png >/dev/null 2>&1 && fail "'$*' wrote a frame"
    say "ok: $(cat err.txt)"
}

printf 'volume %s\nimage 64 64\nrotate w 10\nrender\n' "$vol" >bad.txt
expect_error "bad.txt:3: 'rotate'" "$BIN/master" -n 2 bad.txt
printf 'volume %s\nimage 64 64\nrender\nopacity scalar 0 0 255\n' "$vol" >bad2.txt
expect_error "bad2.txt:4: 'opacity'" "$BIN/master" -n 2 bad2.txt
# a setting the renderer refuses (the settings table) at its line
printf 'volume %s\nimage 64 64\nquality 3 1\nrender\n' "$vol" >bad3.txt
expect_error "bad3.txt:3: 'quality': SLICES_PER_VOXEL 3 out of range for 'slices_per_voxel' (expected 1, 2 or 4)" "$BIN/master" -n 2 bad3.txt
printf 'volume %s\nimage 64 64\nrender\n' "$vol" >good.txt
expect_error "bad value for '-n': '0' (expected an integer 1..256)" "$BIN/master" -n 0 good.txt
expect_error "bad value for '--timeout': 'soon'" "$BIN/master" --timeout soon good.txt
expect_error "unknown option '--frobnicate'" "$BIN/master" --frobnicate good.txt
expect_error "bad value for '-o': 'f%s.png'" "$BIN/master" -o 'f%s.png' good.txt
expect_error "cannot open scene 'nosuch.txt'" "$BIN/master" nosuch.txt

printf 'volume %s/none.den\nimage 64 64\nrender\n' "$TRASH" >novol.txt
expect_error "none.den" "$BIN/master" -n 2 novol.txt
head -c 5000 "$vol" >short.${vol##*.}
printf 'volume short.%s\nimage 64 64\nrender\n' "${vol##*.}" >short.txt
expect_error "short.${vol##*.}" "$BIN/master" -n 2 short.txt
grep -q "short.txt:3: 'render'" err.txt || fail "truncated volume error does not name the scene line"

mkdir voldir
printf 'volume voldir\nimage 64 64\nrender\n' >dirvol.txt
expect_error "dirvol.txt:3: 'render'" "$BIN/master" -n 2 dirvol.txt
if [ "$(id -u)" != 0 ]; then    # root reads mode-000 files anyway
    cp "$vol" noread.${vol##*.}
    chmod 000 noread.${vol##*.}
    printf 'volume noread.%s\nimage 64 64\nrender\n' "${vol##*.}" >noread.txt
    expect_error "Permission denied" "$BIN/master" -n 2 noread.txt
fi

mkdir lone
cp "$BIN/master" lone/master
expect_error "cannot find the slave executable '$TRASH/lone/slave'" "$TRASH/lone/master" -n 2 good.txt
