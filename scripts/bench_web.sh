#!/bin/sh
# scripts/bench_web.sh (make bench-web): interaction latency of the
# browser viewer, measured in headless Chromium (scripts/bench_web.py):
# brainsmall with P = 2 at 256^2 and 512^2, shaded, quality 2 1 (so
# drags draw drafts at one slice per voxel and the release refines).
# Each size runs ROUNDS times in turns (default 3); every line is one
# round.  The master starts its own private pvmd and halts it at quit.
#
#   sh scripts/bench_web.sh            (ROUNDS=3 STEPS=30 by default)
set -eu
TOP=$(cd "$(dirname "$0")/.." && pwd)
BIN=$TOP/bin
ROUNDS=${ROUNDS:-3}
export PVM_ROOT=${PVM_ROOT:-/usr/lib/pvm3} PVM_ALLOW_ROOT=1
vol=/usr/share/doc/libvolpack1-dev/examples/brainsmall.den
[ -r "$vol" ] || { echo "bench-web: needs $vol (libvolpack1-dev)" >&2; exit 1; }
[ -x /usr/bin/chromium ] && [ -x /usr/bin/chromedriver ] ||
    { echo "bench-web: needs chromium and chromium-driver (scripts/deps.sh)" >&2; exit 1; }
out=$TOP/build/bench-web
rm -rf "$out"
mkdir -p "$out"
mpid=
trap '[ -n "$mpid" ] && kill -INT $mpid 2>/dev/null || true' EXIT
r=1
while [ $r -le "$ROUNDS" ]; do
    for n in ${SIZES:-256 512}; do
        cat >"$out/scene$n.txt" <<EOF
volume $vol
image $n $n
opacity scalar 0 0 40 0 120 0.8 255 1
shading phong 0.2 0.7 0.3 10
rotate y 30
rotate x -20
quality 2 1
render
EOF
        PVM_TMP=$(mktemp -d /tmp/pvmb.XXXXXX)
        export PVM_TMP
        "$BIN/master" --serve 127.0.0.1:0 -n 2 --quiet -o "$out/s%04d.png" \
            "$out/scene$n.txt" >"$out/url.txt" 2>"$out/err$n.txt" &
        mpid=$!
        i=0
        while ! grep -q 'viewer at' "$out/url.txt" && [ $i -lt 300 ]; do
            sleep 0.1; i=$((i + 1))
        done
        url=$(sed -n 's/^master: viewer at //p' "$out/url.txt")
        [ -n "$url" ] || { cat "$out/err$n.txt"; kill -INT $mpid; exit 1; }
        /usr/bin/python3 "$TOP/scripts/bench_web.py" "$url" "${n}^2" ||
            kill -INT $mpid 2>/dev/null || true
        wait $mpid || true
        mpid=
        rm -rf "$PVM_TMP"
    done
    r=$((r + 1))
done
