#!/bin/sh
# scripts/bench_ab.sh OLD NEW SCENE...: the same orbit through two
# builds' bin/vprender in turns, for an A/B of a change to the renderer
# (for example the volpack layout change of issue 15 against e1d2326):
#
#   git clone -q . /tmp/old && (cd /tmp/old && git checkout -q REV &&
#       make -j2)
#   sh scripts/bench_ab.sh /tmp/old . scene.txt
#
# OLD and NEW are two built trees.  Each SCENE sets the volume and the
# look and renders nothing; the orbit is scripts/orbit.sh's (BENCH_VIEWS
# frames around y, default 73, a new view every frame).  Each round runs
# OLD then NEW, the next NEW then OLD (BENCH_ROUNDS rounds, default 12);
# a run's figure is the median render_ms (and vp_composite_ms) of its
# timing CSV over the frames after the first (frame 0 classifies).
# Prints, per scene, the median over rounds of NEW / OLD with the
# range: below 1 is faster.  The frames are written to a scratch
# directory and compared, so an A/B of a change that alters the images
# says so.
set -eu
[ $# -ge 3 ] || { echo "usage: bench_ab.sh OLD NEW SCENE..." >&2; exit 2; }
old=$(cd "$1" && pwd) new=$(cd "$2" && pwd)
shift 2
for t in "$old" "$new"; do
    [ -x "$t/bin/vprender" ] || { echo "bench_ab: no $t/bin/vprender (build it)" >&2; exit 2; }
done
top=$(cd "$(dirname "$0")/.." && pwd)
views=${BENCH_VIEWS:-73} rounds=${BENCH_ROUNDS:-12}
work=$(mktemp -d "${TMPDIR:-/tmp}/bench_ab.XXXXXX")
trap 'rm -rf "$work"' EXIT INT TERM
sh "$top/scripts/orbit.sh" "$views" y >"$work/orbit.txt"

# run TREE SCENE TAG: prints "render_ms vp_composite_ms" medians
run() {
    "$1/bin/vprender" --quiet --timing "$work/$3.csv" \
        -o "$work/$3-%03d.png" "$2" <"$work/orbit.txt" >/dev/null
    awk -F, 'NR == 1 { for (i = 1; i <= NF; i++) c[$i] = i; next }
        NR > 2 { r[++n] = $c["render_ms"]; v[n] = $c["vp_composite_ms"] }
        function med(a, n,   i, j, t) {
            for (i = 2; i <= n; i++) for (j = i; j > 1 && a[j-1] > a[j]; j--) {
                t = a[j]; a[j] = a[j-1]; a[j-1] = t }
            return n % 2 ? a[(n + 1) / 2] : (a[n / 2] + a[n / 2 + 1]) / 2 }
        END { printf "%.4f %.4f\n", med(r, n), med(v, n) }' "$work/$3.csv"
}

echo "| scene | render NEW/OLD median | range | vp_composite NEW/OLD median | range | images |"
echo "|---|---|---|---|---|---|"
for s in "$@"; do
    : >"$work/ratios"
    i=0
    while [ $i -lt "$rounds" ]; do
        if [ $((i % 2)) -eq 0 ]; then
            a=$(run "$old" "$s" old); b=$(run "$new" "$s" new)
        else
            b=$(run "$new" "$s" new); a=$(run "$old" "$s" old)
        fi
        echo "$a $b" >>"$work/ratios"
        i=$((i + 1))
    done
    same=identical
    "$new/bin/vprender" --compare "$work/old-001.png" "$work/new-001.png" \
        | grep -q 'maxdiff 0 ' || same=differ
    awk -v s="$(basename "$s")" -v same="$same" '
        { r[NR] = $3 / $1; v[NR] = $4 / $2 }
        function med(a, n,   i, j, t) {
            for (i = 2; i <= n; i++) for (j = i; j > 1 && a[j-1] > a[j]; j--) {
                t = a[j]; a[j] = a[j-1]; a[j-1] = t }
            return n % 2 ? a[(n + 1) / 2] : (a[n / 2] + a[n / 2 + 1]) / 2 }
        END { n = NR; mr = med(r, n); lo = r[1]; hi = r[n]
              mv = med(v, n)
              printf "| %s | %.3f | %.3f-%.3f | %.3f | %.3f-%.3f | %s |\n",
                  s, mr, lo, hi, mv, v[1], v[n], same }' "$work/ratios"
done
