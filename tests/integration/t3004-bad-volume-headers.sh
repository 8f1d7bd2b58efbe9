#!/bin/sh
# t3004: bad NIfTI, MetaImage and NRRD headers and a bad 'spacing' line
# are refused by the master before anything is spawned: exit non-zero,
# exactly one 'master: error:' line naming the scene line, the file and
# the header field, no pvmd started, no frame written.  The files are
# written by a few lines of Python (standard library only).
. "$(dirname "$0")/../lib.sh"
[ -x "$BIN/master" ] || skip_all "bin/master not built"
command -v python3 >/dev/null 2>&1 || skip_all "python3 is not installed"
PVM_TMP=$(mktemp -d /tmp/pvmt.XXXXXX); export PVM_TMP
trap 'rm -rf "$PVM_TMP"' EXIT

python3 - <<'EOF' || fail "the file writer failed"
import struct, gzip
def nii(path, pixdim=(1, 1, 1), dim0=3, dt=2, bitpix=8, intent=0, n=64,
        gz=False):
    h = bytearray(352)
    struct.pack_into('<i', h, 0, 348)
    struct.pack_into('<8h', h, 40, dim0, 4, 4, 4, 2, 1, 1, 1)
    struct.pack_into('<3h', h, 68, intent, dt, bitpix)
    struct.pack_into('<8f', h, 76, 1, *pixdim, 1, 1, 1, 1)
    struct.pack_into('<f', h, 108, 352)
    h[344:348] = b'n+1\0'
    data = bytes(h) + bytes(n)
    (gzip.open if gz else open)(path, 'wb').write(data)
nii('pix0.nii', pixdim=(1, 0, 1))
nii('time.nii', dim0=4)
nii('rgb.nii', dt=128, bitpix=24, n=192)
nii('vector.nii', intent=1007)
nii('trunc.nii', n=63)
nii('cut.nii.gz', gz=True)
d = open('cut.nii.gz', 'rb').read()
open('cut.nii.gz', 'wb').write(d[:len(d) - 6])
open('nd2.mha', 'wb').write(b'NDims = 2\nDimSize = 4 4\n'
                            b'ElementType = MET_UCHAR\nElementDataFile = LOCAL\n'
                            + bytes(16))
open('gone.mhd', 'wb').write(b'NDims = 3\nDimSize = 4 4 4\n'
                             b'ElementType = MET_UCHAR\nElementDataFile = gone.raw\n')
open('sing.nrrd', 'wb').write(b'NRRD0004\ntype: uchar\ndimension: 3\n'
                              b'sizes: 4 4 4\nspace: RAS\nencoding: raw\n'
                              b'space directions: (1,0,0) (2,0,0) (0,0,1)\n\n'
                              + bytes(64))
open('ok.nrrd', 'wb').write(b'NRRD0004\ntype: uchar\ndimension: 3\n'
                            b'sizes: 4 4 4\nencoding: raw\n\n' + bytes(64))
EOF

expect_error() {    # expect_error TEXT1 TEXT2 SCENE
    timeout 30 "$BIN/master" -n 2 "$3" </dev/null >out.txt 2>err.txt
    rc=$?
    [ $rc -ne 0 ] || fail "'$3' succeeded (expected an error with: $1)"
    [ $rc -ne 124 ] || fail "'$3' timed out"
    n=$(grep -c '^master: error: ' err.txt)
    [ "$n" -eq 1 ] || { cat err.txt; fail "'$3': $n error lines (expected 1)"; }
    grep -qF -- "$1" err.txt || { cat err.txt; fail "'$3': stderr lacks: $1"; }
    grep -qF -- "$2" err.txt || { cat err.txt; fail "'$3': stderr lacks: $2"; }
    [ ! -f "$PVM_TMP/pvmd.$(id -u)" ] || fail "'$3' started a pvmd"
    ls ./*.png >/dev/null 2>&1 && fail "'$3' wrote a frame"
    say "ok: $(cat err.txt)"
}
bad() {             # bad FILE TEXT: a scene rendering FILE fails with TEXT
    printf 'volume %s\nimage 32 32\nrender\n' "$1" >"$1.scene"
    expect_error "$1': $2" "$1.scene:3: 'render'" "$1.scene"
}
bad pix0.nii "field 'pixdim[2]' is 0"
bad time.nii "field 'dim[4]' is 2 with dim[0] = 4"
bad rgb.nii "field 'datatype' is 128 (RGB24)"
bad vector.nii "field 'intent_code' is 1007 (Vector)"
bad trunc.nii "file is truncated at 415 bytes"
bad cut.nii.gz "gzip data inflates to"
bad nd2.mha "field 'NDims' is '2'"
bad sing.nrrd "field 'space directions': the axis directions"
printf 'volume gone.mhd\nimage 32 32\nrender\n' >gone.scene
expect_error "cannot open data file" "gone.raw' named by" gone.scene
printf 'volume ok.nrrd\nspacing 1 0 1\nimage 32 32\nrender\n' >sp.scene
expect_error "sp.scene:2: 'spacing': SY 0 out of range (expected a spacing > 0)" \
    "spacing" sp.scene
