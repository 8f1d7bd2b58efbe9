#!/bin/sh
# t4004: the manual pages cover what the programs accept: every command
# the scene parser knows (its own list, from the error for an unknown
# command) has an entry in common/pvr-scene.5, every option of
# 'master --help' is in master/pvr-master.1 and every option of
# 'vprender --help' in master/pvr-render.1, with the range and number
# default --help gives it (both come from the option tables); the
# --timing columns written are those pvr-master.1 lists; with groff
# installed the pages format without a warning.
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
# An option's entry in its page: from its .B/.BI line to the next
# paragraph, as plain words ("\-" as "-").
man_entry() {     # PAGE OPTION
    awk -v o="$2" '
        /^\.(TP|SH)/ { if (on) exit; tp = /^\.TP/; next }
        { l = $0; gsub(/\\-/, "-", l); gsub(/"/, "", l) }
        tp && l ~ /^\.B[IR]* / { split(l, w, " "); if (w[2] == o) on = 1 }
        { tp = 0 }
        on { sub(/^\.[A-Z]+ /, "", l); printf "%s ", l }' "$TOP/master/$1"
}
# Every range and number default that --help prints (from the options
# table) is in the option's entry: "(0..9, default 1)" needs "0..9" and
# "default 1" there.
check_ranges() {  # PROGRAM PAGE
    k=0
    "$BIN/$1" --help | sed -n 's/^  \(-[^ ]*\) .*(\([-0-9.e+]*\.\.[-0-9.e+]*\), default \([^)]*\))$/\1 \2 \3/p' >ranges.txt
    while read -r o r d; do
        k=$((k + 1))
        e=$(man_entry "$2" "$o")
        [ -n "$e" ] || fail "option $o of $1: no entry in master/$2"
        printf '%s\n' "$e" | grep -q -- "\(^\|[^0-9.]\)$r\([^0-9]\|\.\?$\|\.[^0-9]\)" \
            || fail "option $o of $1: --help says $r, master/$2 does not: $e"
        case $d in
        *[!0-9.]*) ;;   # not a number (CPUs, none): the text may differ
        *) printf '%s\n' "$e" | grep -q -- "default:\? $d\([^0-9.]\|\.\?$\|\.[^0-9]\)" \
               || fail "option $o of $1: --help says default $d, master/$2 does not: $e" ;;
        esac
    done <ranges.txt
    [ $k -ge 1 ] || fail "no ranges in $1 --help"
    say "$1: $k ranges and defaults, each as --help gives it in master/$2"
}
check_ranges master pvr-master.1
check_ranges vprender pvr-render.1
# The --timing columns the programs write are the ones pvr-master.1 lists.
"$BIN/vprender" --mkvol sphere 8 v.nrrd >/dev/null || fail "mkvol"
printf 'volume v.nrrd\nimage 8 8\nrender f.png\n' >s.scene
"$BIN/vprender" --quiet --timing t.csv s.scene >/dev/null || fail "vprender --timing"
e=$(man_entry pvr-master.1 --timing)
for c in $(head -1 t.csv | tr ',' ' '); do
    printf '%s\n' "$e" | grep -q "\b$c\b" || fail "timing column $c not in the --timing entry of master/pvr-master.1"
done
say "the $(head -1 t.csv | tr ',' ' ' | wc -w) timing columns are in master/pvr-master.1"
if command -v groff >/dev/null 2>&1; then
    for p in "$TOP"/master/*.1 "$TOP"/common/*.5; do
        w=$(groff -man -Tutf8 -ww -z "$p" 2>&1)
        [ -z "$w" ] || fail "$(basename "$p"): groff warns: $w"
    done
    say "groff formats every page without a warning"
fi
say "scene language: $n commands, each in common/pvr-scene.5"
