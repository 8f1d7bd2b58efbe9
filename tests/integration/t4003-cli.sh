#!/bin/sh
# t4003: both programs parse their options the same way (common/opt.c):
# --version prints "NAME (pvr) VERSION"; '--timing=FILE' and '-oPATTERN'
# work as '--timing FILE' and '-o PATTERN' in the master and in
# vprender (one frame each, the CSV written); a flag given a value and
# an empty value are refused naming the option.
. "$(dirname "$0")/../lib.sh"
[ -x "$BIN/master" ] && [ -x "$BIN/vprender" ] || skip_all "bin/master or bin/vprender not built"
v=$(sed -n 's/^#define PVR_VERSION "\(.*\)"/\1/p' "$TOP/common/version.h")
for p in master vprender refrender; do
    out=$("$BIN/$p" --version) || fail "$p --version failed"
    [ "$out" = "$p (pvr) $v" ] || fail "$p --version: '$out' (expected '$p (pvr) $v')"
done
vol=$(test_volume)
printf 'volume %s\nimage 48 48\nopacity scalar 0 0 60 0 140 1 255 1\nrender\n' "$vol" >s.scene
"$BIN/vprender" --quiet --timing=v.csv -ov%d.png s.scene || fail "vprender with --timing=v.csv"
env -u PVR_JOIN "$BIN/master" -n 2 --quiet --timing=m.csv -om%d.png s.scene </dev/null \
    || fail "master with --timing=m.csv"
for f in v.csv m.csv v0.png m0.png; do [ -s "$f" ] || fail "$f not written"; done
[ "$(wc -l <v.csv)" -eq 2 ] && [ "$(wc -l <m.csv)" -eq 2 ] || fail "expected a header and one row in each CSV"
for p in master vprender; do
    "$BIN/$p" --alpha=1 s.scene >err.txt 2>&1 && fail "$p accepted --alpha=1"
    grep -q "option '--alpha' takes no value" err.txt || { cat err.txt; fail "$p: message for --alpha=1"; }
    "$BIN/$p" --timing= s.scene >err.txt 2>&1 && fail "$p accepted --timing="
    grep -q "bad value for '--timing': ''" err.txt || { cat err.txt; fail "$p: message for --timing="; }
done
say "both programs: --version, --timing=FILE, -oPATTERN; flags with values refused"
