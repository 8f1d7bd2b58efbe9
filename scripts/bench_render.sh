#!/bin/sh
# scripts/bench_render.sh: our shear-warp renderer against VolPack 1.0b3
# (single-threaded, same run): brainsmall and its 2x and 4x upsamplings,
# 256^2, 512^2 and 1024^2 images, classified and octree paths, TF-change
# cost and bytes per voxel.  Prints a Markdown table.
#   BUILD=build/release sh scripts/bench_render.sh [SCALES] [IMAGES] [RUNS]
# e.g. sh scripts/bench_render.sh "1 2 4" "256 512 1024" 5
set -eu
BUILD=${BUILD:-build/release}
top=$(cd "$(dirname "$0")/.." && pwd)
bin=$top/$BUILD/bench/bench_vp
if [ ! -x "$bin" ]; then
    echo "bench_render.sh: '$bin' not built (run: make BUILD=$BUILD tests)" >&2
    exit 1
fi
exec "$bin" -s "${1:-1 2 4}" -i "${2:-256 512 1024}" -r "${3:-5}"
