#!/bin/sh
# scripts/bench.sh: `make bench`.  Runs the orbit benchmark first (what
# users do: master -n 1 vs -n 2 end to end, ours vs VolPack and VTK on
# the same orbit, memory per voxel), then the renderer benchmark (ours vs
# VolPack on repeated views), the effects ladder and the parallel
# pipeline's phases (P = 1, 2, 4, 8), each printing Markdown tables; the
# whole output is also saved to build/bench/report.md, with the time the
# run took.  `make bench QUICK=1` (BENCH_QUICK=1) runs only the orbit
# benchmark's quick mode (brainsmall and 2x at 512^2, a few minutes).
set -u
top=$(cd "$(dirname "$0")/.." && pwd)
cd "$top" || exit 1
mkdir -p build/bench
out=build/bench/report.md
{
    echo "# make bench, $(date -u '+%Y-%m-%d %H:%M UTC'), $(nproc) cores"
    echo
    t0=$(date +%s)
    if [ "${BENCH_QUICK:-0}" = 1 ]; then
        sh scripts/bench_orbit.sh quick || echo "(bench_orbit.sh failed with status $?)"
    else
        for s in scripts/bench_orbit.sh scripts/bench_render.sh scripts/bench_effects.sh scripts/bench_pvm.sh; do
            if [ -f "$s" ]; then
                sh "$s" || echo "($s failed with status $?)"
            else
                echo "($s not present)"
            fi
            echo
        done
    fi
    echo "make bench took $(( $(date +%s) - t0 )) s"
} 2>&1 | tee "$out"
echo "report: $out"
