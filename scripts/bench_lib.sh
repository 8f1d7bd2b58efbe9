# scripts/bench_lib.sh: what the orbit benchmarks share, sourced by
# bench_orbit.sh, bench_shm.sh and bench_png.sh after they set TOP (the
# checkout) and BIN (its bin/).
#
#   BENCH_BRAIN          VolPack's brainsmall.den (libvolpack1-dev)
#   bench_volume SCALE   the path of brainsmall upsampled SCALE times
#                        (SCALE 1: brainsmall itself), built once into
#                        build/volcache (make clean removes it)
#   bench_look VOL SIZE  VolPack's rendervolume look on VOL at SIZE^2,
#                        no render line

BENCH_BRAIN=/usr/share/doc/libvolpack1-dev/examples/brainsmall.den

bench_volume() {
    if [ "$1" = 1 ]; then echo "$BENCH_BRAIN"; return; fi
    mkdir -p "$TOP/build/volcache"
    _v=$TOP/build/volcache/brain${1}x.nrrd
    [ -f "$_v" ] || "$BIN/vprender" --resample "$BENCH_BRAIN" "$1" "$_v" >&2
    echo "$_v"
}

bench_look() {
    printf 'volume %s\nimage %s %s\n' "$1" "$2" "$2"
    printf 'opacity scalar 0 0 24 1 255 1\n'
    printf 'opacity gradient 0 0 5 0 20 1 221 1\n'
    printf 'min-opacity 0.05\nmax-ray-opacity 0.95\n'
    printf 'shading phong 0.18 0.35 0.39 10\nlight 0.3 0.3 1\n'
    printf 'depthcue 1.4 1.5\nrotate x -15\n'
}
