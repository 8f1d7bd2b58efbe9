#!/bin/sh
# t3011: a volume that is not a regular file is refused with a clear
# message, at once, by the master (before anything is spawned) and by
# vprender: a FIFO (which used to block both in open() forever), a FIFO
# as the data file of a detached NRRD header, a character device; and a
# raw SKIP near 2^64 no longer wraps past the size check.
. "$(dirname "$0")/../lib.sh"
[ -x "$BIN/vprender" ] && [ -x "$BIN/master" ] || skip_all "binaries not built"
PVM_TMP=$(mktemp -d /tmp/pvmt.XXXXXX); export PVM_TMP
trap 'rm -rf "$PVM_TMP"' EXIT
"$BIN/vprender" --mkvol sphere 16 vol.nrrd || fail "mkvol"

both_fail() {   # both_fail TEXT SCENE
    for prog in vprender master; do
        timeout 20 "$BIN/$prog" --quiet -n 1 "$2" </dev/null >out.txt 2>err.txt
        [ "$prog" = vprender ] &&
            timeout 20 "$BIN/$prog" --quiet "$2" </dev/null >out.txt 2>err.txt
        rc=$?
        [ $rc -ne 124 ] || fail "$prog hung on $2"
        [ $rc -ne 0 ] || fail "$prog accepted $2"
        grep -qF -- "$1" err.txt || { cat err.txt; fail "$prog $2: stderr lacks: $1"; }
        [ ! -f "$PVM_TMP/pvmd.$(id -u)" ] || fail "$prog started a pvmd"
        say "ok: $(head -1 err.txt)"
    done
}

mkfifo fifo.nrrd
printf 'volume fifo.nrrd\nimage 24 24\nrender\n' >fifo.txt
both_fail "fifo.nrrd': it is a FIFO (expected a regular file)" fifo.txt

mkfifo data.raw
printf 'NRRD0004\ntype: uchar\ndimension: 3\nsizes: 16 16 16\nencoding: raw\ndata file: data.raw\n' >det.nhdr
printf 'volume det.nhdr\nimage 24 24\nrender\n' >det.txt
both_fail "det.nhdr': it is a FIFO" det.txt

printf 'volume /dev/zero raw 16 16 16 uint8\nimage 24 24\nrender\n' >dev.txt
both_fail "it is a character device" dev.txt

head -c 4096 /dev/zero >small.raw
printf 'volume small.raw raw 16 16 16 uint8 le 18446744073709551000\nimage 24 24\nrender\n' >skip.txt
both_fail "18446744073709551000-byte skip + 16x16x16 uint8 = more than 2^64 bytes" skip.txt
printf 'volume small.raw raw 16 16 16 uint8 le 18446744073709547616\nimage 24 24\nrender\n' >skip2.txt
both_fail "is truncated at 4096 bytes" skip2.txt
