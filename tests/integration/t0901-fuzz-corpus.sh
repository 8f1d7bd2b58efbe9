#!/bin/sh
# t0901: the fuzz corpus and every crash the fuzzers found
# (tests/fuzz/corpus/NAME, tests/fuzz/crashes/NAME) replayed through
# each harness built with gcc and a file driver (no libFuzzer needed):
# the scene parser, the volume header readers, the message unpacks, our
# deflate encoder (pngz, checked against libdeflate's inflater).
# Each harness must return on every file (a crash, abort or sanitizer
# report in a DEBUG=1 build fails the test).
. "$(dirname "$0")/../lib.sh"
n=0
for h in scene volume msg pngz; do
    run=$TOP/$BUILD/fuzz/fuzz_${h}_run
    [ -x "$run" ] || fail "$run not built (make tests)"
    set -- "$TOP/tests/fuzz/corpus/$h"/*
    [ -e "$1" ] || fail "no corpus for $h"
    for c in "$TOP/tests/fuzz/crashes/$h"/*; do [ -f "$c" ] && set -- "$@" "$c"; done
    (cd "$TRASH" && "$run" "$@") >run-$h.txt 2>&1 ||
        { tail -20 run-$h.txt; fail "harness $h failed on its corpus"; }
    grep -q "^1\.\.$#\$" run-$h.txt || { tail -5 run-$h.txt; fail "harness $h did not finish its $# files"; }
    n=$((n + $#))
    say "ok: $h: $# files"
done
say "ok: $n corpus and crash files replayed"
