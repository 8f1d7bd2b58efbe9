#!/bin/sh
# t3013: input lines.  A line over 8190 characters is an error naming
# the line, and no piece of it is executed (a long comment ending in
# 'render' used to be split and render a frame); a NUL byte is an error
# naming the line (it used to cut the line silently, or give a false
# "line too long").  Both hold for a scene file and for standard input,
# in the master (before anything is spawned) and in vprender.  On an
# interactive standard input (a pseudo-terminal, made by script(1)) a
# bad line is reported and the session goes on.
. "$(dirname "$0")/../lib.sh"
[ -x "$BIN/vprender" ] && [ -x "$BIN/master" ] || skip_all "binaries not built"
PVM_TMP=$(mktemp -d /tmp/pvmt.XXXXXX); export PVM_TMP
trap 'rm -rf "$PVM_TMP"' EXIT
"$BIN/vprender" --mkvol sphere 16 vol.nrrd || fail "mkvol"
long=$(head -c 9000 /dev/zero | tr '\0' 'x')
printf 'volume vol.nrrd\nimage 24 24\n# %s render\n' "$long" >long.txt
printf 'volume vol.nrrd\nimage 24 24\0 render\nrender\n' >nul.txt

refuse() {      # refuse TEXT PROG ARGS...: fails naming TEXT, no frame, no pvmd
    want=$1; shift
    rm -f ./*.png
    timeout 30 "$@" >out.txt 2>err.txt
    rc=$?
    [ $rc -ne 0 ] && [ $rc -ne 124 ] || { cat err.txt; fail "$*: exit $rc (expected an error)"; }
    grep -qF -- "$want" err.txt || { cat err.txt; fail "$*: stderr lacks: $want"; }
    ls ./*.png >/dev/null 2>&1 && fail "$*: a frame was rendered from a bad line"
    [ ! -d "$PVM_TMP" ] || [ -z "$(ls "$PVM_TMP")" ] || fail "$*: a virtual machine was started"
    say "ok: $(head -1 err.txt)"
}
for prog in vprender "master -n 1"; do
    refuse "long.txt:3: line too long (expected at most 8190 characters" $BIN/$prog -o f%d.png long.txt </dev/null
    refuse "nul.txt:2: NUL byte in the line" $BIN/$prog -o f%d.png nul.txt </dev/null
    refuse "-:3: line too long" $BIN/$prog -o f%d.png - <long.txt
    refuse "-:2: NUL byte in the line" $BIN/$prog -o f%d.png - <nul.txt
done

# interactive: the bad lines are reported, the frame after them is made
command -v script >/dev/null 2>&1 || skip_all "no script(1) for a terminal session"
rm -f ./*.png
printf 'volume vol.nrrd\nimage 24 24\nrotate w 10\nimage 24 24\0x\nrender\nquit\n' |
    timeout 30 script -qec "$BIN/vprender -o t%d.png -" /dev/null >tty.txt 2>&1
grep -q "'rotate'" tty.txt || { cat tty.txt; fail "the bad command was not reported"; }
grep -q "NUL byte" tty.txt || { cat tty.txt; fail "the NUL line was not reported"; }
[ -f t0.png ] || { cat tty.txt; fail "the session ended at the bad line (no frame after it)"; }
say "ok: on a terminal the bad lines were reported and the frame after them rendered"
