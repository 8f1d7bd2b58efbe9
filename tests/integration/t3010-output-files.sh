#!/bin/sh
# t3010: output files are safe to write.  A character device (mknod'ed
# here) and a FIFO at the output path are written in place and survive
# as they were; a FIFO without a reader is an error, not a hang; a
# socket, a block device and a symbolic link are refused; a farm of
# symbolic links planted under every temporary name the old scheme
# (NAME.tmp.PID) could use changes no file; one pattern check for both
# programs (%n and %s refused, f%d%%.png accepted); several frames into
# one name is an error unless --same-name; a missing output directory is
# made before anything is spawned; errors name the output, never a
# temporary file, and no temporary file is left.
. "$(dirname "$0")/../lib.sh"
[ -x "$BIN/vprender" ] && [ -x "$BIN/master" ] || skip_all "binaries not built"
PVM_TMP=$(mktemp -d /tmp/pvmt.XXXXXX); export PVM_TMP
trap 'rm -rf "$PVM_TMP"' EXIT
"$BIN/vprender" --mkvol sphere 16 vol.nrrd || fail "mkvol"
printf 'volume vol.nrrd\nimage 24 24\nrender\n' >one.txt
printf 'volume vol.nrrd\nimage 24 24\nrender\nrotate y 10\nrender\n' >two.txt

no_temps() {    # no temporary file anywhere under the trash directory
    t=$(find . -name '*.tmp' -o -name '*.tmp.[0-9]*' | head -3)
    [ -z "$t" ] || fail "temporary files left: $t"
}
vp_err() {      # vp_err TEXT args...: vprender fails with TEXT on stderr
    want=$1; shift
    timeout 20 "$BIN/vprender" --quiet "$@" </dev/null >out.txt 2>err.txt
    rc=$?
    [ $rc -ne 0 ] || fail "vprender $* succeeded (expected: $want)"
    [ $rc -lt 124 ] || { cat err.txt; fail "vprender $* hung or crashed (status $rc)"; }
    grep -qF -- "$want" err.txt || { cat err.txt; fail "vprender $*: stderr lacks: $want"; }
    grep -q '\.tmp' err.txt && fail "vprender $*: error names a temporary file: $(cat err.txt)"
    say "ok: $(cat err.txt)"
}

# ---- devices and FIFOs: in place, never replaced ----
if mknod null c 1 3 2>/dev/null; then
    timeout 20 "$BIN/vprender" --quiet -o null one.txt </dev/null ||
        fail "vprender -o <char device> failed"
    [ -c null ] || fail "the character device at the output path was replaced"
    timeout 20 "$BIN/vprender" --quiet -o "$TRASH/null" --same-name two.txt </dev/null ||
        fail "vprender -o <char device> --same-name failed"
    [ -c null ] || fail "the character device was replaced by the second frame"
    say "ok: a mknod'ed /dev/null survives as a character device"
else
    say "mknod not permitted here: character device case skipped"
fi
if mknod blk b 7 200 2>/dev/null; then
    vp_err "is a block device" -o blk one.txt
    [ -b blk ] || fail "the block device was replaced"
fi
mkfifo fifo
# The reader must hold the FIFO open before vprender opens it (a FIFO
# without a reader is an error, tested below): with python3 the reader
# opens it read-write at once, says so, and reads up to PNG's IEND chunk;
# a plain 'cat' may not have opened it yet on a loaded machine.
if command -v python3 >/dev/null 2>&1; then
    python3 -c '
import os, sys
fd = os.open(sys.argv[1], os.O_RDWR)
open(sys.argv[3], "w").close()
data = b""
while not data.endswith(b"IEND\xaeB`\x82"):
    chunk = os.read(fd, 65536)
    if not chunk:
        break
    data += chunk
open(sys.argv[2], "wb").write(data)
' fifo from_fifo.png fifo_ready &
    catpid=$!
    i=0; while [ ! -e fifo_ready ] && [ $i -lt 200 ]; do sleep 0.05; i=$((i + 1)); done
else
    cat fifo >from_fifo.png &
    catpid=$!
    sleep 1
fi
timeout 20 "$BIN/vprender" --quiet -o fifo one.txt </dev/null || fail "vprender -o FIFO failed"
wait $catpid
[ -p fifo ] || fail "the FIFO at the output path was replaced"
"$BIN/vprender" --compare from_fifo.png from_fifo.png >/dev/null ||
    fail "what came through the FIFO is not a PNG"
vp_err "it is a FIFO and nothing reads from it" -o fifo one.txt
[ -p fifo ] || fail "the FIFO was replaced"
if command -v python3 >/dev/null 2>&1; then
    python3 -c 'import socket,sys; s=socket.socket(socket.AF_UNIX); s.bind(sys.argv[1])' sock
    vp_err "it is a socket" -o sock one.txt
    [ -S sock ] || fail "the socket at the output path was replaced"
fi
mkdir adir
vp_err "it is a directory" -o adir one.txt

# ---- symbolic links ----
echo "root's secret" >victim
chmod 600 victim
ln -s victim link.png
vp_err "is a symbolic link" -o link.png one.txt
[ -L link.png ] || fail "the symbolic link at the output path was replaced"
mkdir shared
# the old temporary name was NAME.tmp.PID: plant it for the next pids
pid=$(sh -c 'echo $$')
i=0
while [ $i -lt 300 ]; do
    ln -s "$TRASH/victim" "shared/f0000.png.tmp.$((pid + i))"
    ln -s "$TRASH/victim" "shared/.f0000.png.tmp.$((pid + i))"
    i=$((i + 1))
done
timeout 20 "$BIN/vprender" --quiet -o 'shared/f%04d.png' one.txt </dev/null ||
    fail "vprender into the symlink farm failed"
[ "$(cat victim)" = "root's secret" ] || fail "the symlink farm made vprender overwrite another file"
[ -f shared/f0000.png ] && [ ! -L shared/f0000.png ] || fail "no regular frame written"
say "ok: 600 planted symbolic links changed no file"
rm -rf shared

# ---- patterns ----
vp_err "bad value for '-o': 'f%n.png'" -o 'f%n.png' one.txt
vp_err "bad value for '-o': 'f%s.png'" -o 'f%s.png' one.txt
vp_err "bad value for '-o': 'f%d%d.png'" -o 'f%d%d.png' one.txt
timeout 20 "$BIN/vprender" --quiet -o 'pc%d%%.png' one.txt </dev/null || fail "vprender refused f%d%%.png"
[ -f 'pc0%.png' ] || fail "f%d%%.png did not write 'pc0%.png'"
printf 'volume vol.nrrd\nimage 24 24\nrender\n' >"$TRASH/m.txt"
timeout 20 "$BIN/master" -o 'f%n.png' m.txt </dev/null 2>err.txt && fail "master accepted %n"
grep -qF "bad value for '-o': 'f%n.png'" err.txt || fail "master: $(cat err.txt)"

# ---- several frames into one name ----
vp_err "a second frame for output 'same.png'" -o same.png two.txt
timeout 20 "$BIN/vprender" --quiet -o same.png --same-name two.txt </dev/null ||
    fail "--same-name refused"
timeout 20 "$BIN/master" -n 1 -o same.png two.txt </dev/null 2>err.txt && fail "master wrote two frames into one name"
grep -qF "two.txt:5: 'render': a second frame for output 'same.png'" err.txt ||
    { cat err.txt; fail "master's message for two frames into one name"; }
[ ! -f "$PVM_TMP/pvmd.$(id -u)" ] || fail "master started a pvmd before refusing"

# ---- output directories ----
timeout 20 "$BIN/vprender" --quiet -o 'new/dir/f%04d.png' one.txt </dev/null ||
    fail "vprender did not make the output directory"
[ -f new/dir/f0000.png ] || fail "no frame in the new directory"
echo x >plain
vp_err "cannot write 'plain/f0000.png': 'plain' is not a directory" -o 'plain/f%04d.png' one.txt
timeout 20 "$BIN/master" -n 1 -o 'plain/f%04d.png' one.txt </dev/null 2>err.txt && fail "master wrote under a file"
grep -qF "one.txt:3: cannot write 'plain/f0000.png': 'plain' is not a directory" err.txt ||
    { cat err.txt; fail "master's message for a bad output directory"; }
grep -q '\.tmp' err.txt && fail "master names a temporary file"
[ ! -f "$PVM_TMP/pvmd.$(id -u)" ] || fail "master started a pvmd before checking the output directory"
no_temps
say "all output cases hold"
