#!/bin/sh
# scripts/demo.sh (make demo): render the default scene with the master
# and its slaves, an orbit of 24 frames of VolPack's brainsmall MRI head
# (or a 128^3 phantom when VolPack's examples are not installed), into
# build/demo/, and print the timing table.  The master starts its own
# private pvmd (in a fresh PVM_TMP) and halts it at the end.
#
#   sh scripts/demo.sh [P] [FRAMES]       (defaults: CPUs, 24)
set -eu
TOP=$(cd "$(dirname "$0")/.." && pwd)
BIN=$TOP/bin
P=${1:-$(nproc 2>/dev/null || echo 2)}
N=${2:-24}
out=$TOP/build/demo
export PVM_ROOT=${PVM_ROOT:-/usr/lib/pvm3} PVM_ALLOW_ROOT=1
for b in master slave vprender; do
    [ -x "$BIN/$b" ] || { echo "demo: bin/$b is not built (run make)" >&2; exit 1; }
done
rm -rf "$out"
mkdir -p "$out"
vol=/usr/share/doc/libvolpack1-dev/examples/brainsmall.den
if [ ! -r "$vol" ]; then
    vol=$out/phantom.nrrd
    echo "demo: $vol (VolPack's brainsmall.den is not installed)"
    "$BIN/vprender" --mkvol phantom 128 "$vol"
fi
# the look lives in scripts/demo.scene (also installed as
# share/pvr/demo.scene); the volume comes first
{ echo "# demo scene: $vol"; echo "volume $vol"; cat "$TOP/scripts/demo.scene"; } >"$out/scene.txt"
sh "$TOP/scripts/orbit.sh" "$N" y >"$out/orbit.txt"
PVM_TMP=$(mktemp -d /tmp/pvmt.XXXXXX)
export PVM_TMP
trap 'rm -rf "$PVM_TMP"' EXIT
echo "demo: $N frames on $P PEs into $out"
"$BIN/master" -n "$P" -o "$out/frame%04d.png" --timing "$out/timing.csv" \
    --frames "$N" "$out/scene.txt" <"$out/orbit.txt"
echo "demo: frames $out/frame0000.png .. $(ls "$out"/frame*.png | tail -1); timing $out/timing.csv"
