#!/bin/sh
# scripts/bench_effects.sh: what each effect costs (issue 6), as Markdown.
# Called by scripts/bench.sh (make bench builds first; this script builds
# nothing).  Runs $BUILD/bench/bench_effects on brainsmall at 512x512 (many
# frames, 3 interleaved rounds) and on brainsmall upsampled 4x (fewer
# frames, one round: its first frames alone take most of the run), ours
# beside VolPack 1.0b3.
#
# usage: sh scripts/bench_effects.sh [-r FRAMES] [-b ROUNDS] [-q] [-p DIR]
#   -r FRAMES  frames per round at 1x (default 9); 4x uses (FRAMES+1)/2, >= 2
#   -b ROUNDS  rounds at 4x (default 1; each adds ~35 s of first frames)
#   -q         quick: 1x only (a few seconds instead of about 2 minutes)
#   -p DIR     also write every scene's last frame as PNG into DIR
# environment: BUILD (default build/release), the make build directory.
set -u
top=$(cd "$(dirname "$0")/.." && pwd)
cd "$top" || exit 1
BUILD=${BUILD:-build/release}
frames=9
rounds4=1
quick=0
pngdir=
while getopts "r:b:qp:" opt; do
    case $opt in
    r) frames=$OPTARG ;;
    b) rounds4=$OPTARG ;;
    q) quick=1 ;;
    p) pngdir=$OPTARG ;;
    *) echo "usage: sh scripts/bench_effects.sh [-r FRAMES] [-b ROUNDS] [-q]" \
            "[-p DIR]" >&2
       exit 2 ;;
    esac
done
case $frames in
''|*[!0-9]*) echo "bench_effects.sh: error: bad value for '-r': '$frames'" \
                  "(expected 1..64)" >&2; exit 2 ;;
esac
if [ "$frames" -lt 1 ] || [ "$frames" -gt 64 ]; then
    echo "bench_effects.sh: error: bad value for '-r': '$frames' (expected" \
         "1..64)" >&2
    exit 2
fi
case $rounds4 in
[1-8]) ;;
*) echo "bench_effects.sh: error: bad value for '-b': '$rounds4' (expected" \
        "1..8)" >&2; exit 2 ;;
esac
big=$(((frames + 1) / 2))
[ "$big" -lt 2 ] && big=2

bin=$BUILD/bench/bench_effects
echo "## Simulate only the effects a scene calls for (issue 6)"
echo
if [ ! -x "$bin" ]; then
    echo "($bin not built: run 'make BUILD=$BUILD tests' first)"
    exit 1
fi
popt=
if [ -n "$pngdir" ]; then
    mkdir -p "$pngdir" || exit 1
    popt="-p $pngdir"
fi
echo "$(nproc) cores, load $(cut -d' ' -f1-3 /proc/loadavg) at the start," \
     "$(date -u '+%Y-%m-%d %H:%M UTC')."
echo
status=0
start=$(date +%s)
echo "Command: \`$bin -u 1 -r $frames -R 3 $popt\`"
echo
# shellcheck disable=SC2086
"$bin" -u 1 -r "$frames" -R 3 $popt || status=$?
if [ "$quick" -eq 0 ]; then
    echo "Command: \`$bin -u 4 -r $big -R $rounds4 $popt\`"
    echo
    # shellcheck disable=SC2086
    "$bin" -u 4 -r "$big" -R "$rounds4" $popt || status=$?
fi
echo "(bench_effects: $(( $(date +%s) - start )) s)"
exit $status
