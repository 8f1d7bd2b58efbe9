#!/bin/sh
# t4004: the manual pages cover what the programs accept: every command
# the scene parser knows (its own list, from the error for an unknown
# command) has an entry in common/pvr-scene.5, every option of
# 'master --help' is in master/pvr-master.1 and every option of
# 'vprender --help' in master/pvr-render.1; with groff installed the pages
# format without a warning.
. "$(dirname "$0")/../lib.sh"
[ -x "$BIN/master" ] && [ -x "$BIN/vprender" ] || skip_all "bin/master or bin/vprender not built"
printf 'no-such-command\n' | "$BIN/vprender" - >err.txt 2>&1 && fail "unknown command accepted"
cmds=$(sed -n 's/.*unknown command (expected one of \(.*\))$/\1/p' err.txt | tr -d ',')
[ -n "$cmds" ] || { cat err.txt; fail "no command list in the parser's error"; }
n=0
for c in $cmds; do
    n=$((n + 1))
    grep -q "^\.B[I]* \"*$c[\" ]" "$TOP/common/pvr-scene.5" || grep -q "^\.B[I]* \"*$c\"*$" "$TOP/common/pvr-scene.5" \
        || fail "scene command '$c' has no entry in common/pvr-scene.5"
    grep -q "^$c\b" "$TOP/common/pvr-scene.5" || fail "scene command '$c' not in the SYNOPSIS of common/pvr-scene.5"
done
check_opts() {     # PROGRAM PAGE
    k=0
    for o in $("$BIN/$1" --help | sed -n 's/^  \(-[^ ]*\).*/\1/p'); do
        k=$((k + 1))
        r=$(printf '%s' "$o" | sed 's/-/\\\\-/g')
        grep -q "^\.B[IR]* .*$r\b" "$TOP/master/$2" || fail "option $o of $1 not in master/$2"
    done
    [ $k -ge 5 ] || fail "only $k options in $1 --help"
    say "$1: $k options, all in master/$2"
}
check_opts master pvr-master.1
check_opts vprender pvr-render.1
if command -v groff >/dev/null 2>&1; then
    for p in "$TOP"/master/*.1 "$TOP"/common/*.5; do
        w=$(groff -man -Tutf8 -ww -z "$p" 2>&1)
        [ -z "$w" ] || fail "$(basename "$p"): groff warns: $w"
    done
    say "groff formats every page without a warning"
fi
say "scene language: $n commands, each in common/pvr-scene.5"
