#!/bin/sh
# scripts/bench.sh: `make bench`.  Runs the renderer benchmark (ours vs
# VolPack, side by side in one run) and the parallel pipeline benchmark
# (per-phase times for P = 1, 2, 4, 8), each printing Markdown tables;
# the whole output is also saved to build/bench/report.md.
set -u
top=$(cd "$(dirname "$0")/.." && pwd)
cd "$top" || exit 1
mkdir -p build/bench
out=build/bench/report.md
{
    echo "# make bench, $(date -u '+%Y-%m-%d %H:%M UTC'), $(nproc) cores"
    echo
    for s in scripts/bench_render.sh scripts/bench_effects.sh scripts/bench_pvm.sh; do
        if [ -f "$s" ]; then
            sh "$s" || echo "($s failed with status $?)"
        else
            echo "($s not present)"
        fi
        echo
    done
} 2>&1 | tee "$out"
echo "report: $out"
