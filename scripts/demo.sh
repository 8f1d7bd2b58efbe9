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
# brainsmall.den carries no orientation: its index axes are the world axes
# (x right, y up, z toward the viewer), and its y index runs from the top
# of the head down, so "rotate x 180" stands the head upright (and shows
# its other side); see "World frame" in the README.
cat >"$out/scene.txt" <<EOS
# demo scene: $vol
volume $vol
image 384 384
background 0.05 0.05 0.1
opacity scalar 0 0 30 0 70 0.6 255 1
opacity gradient 0 0 5 0 20 1 221 1
color 0 0.9 0.6 0.45 100 0.95 0.75 0.6 255 1 1 1
shading phong 0.15 0.7 0.35 20
light 0.4 0.6 1
min-opacity 0.02
max-ray-opacity 0.98
quality 2 1.5
rotate x 180
EOS
sh "$TOP/scripts/orbit.sh" "$N" y >"$out/orbit.txt"
PVM_TMP=$(mktemp -d /tmp/pvmt.XXXXXX)
export PVM_TMP
trap 'rm -rf "$PVM_TMP"' EXIT
echo "demo: $N frames on $P PEs into $out"
"$BIN/master" -n "$P" -o "$out/frame%04d.png" --timing "$out/timing.csv" \
    --frames "$N" "$out/scene.txt" <"$out/orbit.txt"
echo "demo: frames $out/frame0000.png .. $(ls "$out"/frame*.png | tail -1); timing $out/timing.csv"
