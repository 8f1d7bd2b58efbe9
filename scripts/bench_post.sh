#!/bin/sh
# scripts/bench_post.sh [TURNS] [FRAMES]: what the post-classified path
# costs against the classified one, per quality, measured side by side.
#
# Scene: the "brain" scene of make accuracy (VolPack's brainsmall.den with
# its example classification, Phong and depth cue, 256x256, no min-opacity
# or early termination), rendered by bin/vprender.  For each quality
# (1 1, 2 2, 4 2) the two modes take turns, TURNS times (default 5); each
# run renders FRAMES frames (default 4) of the same view and its time is
# the median render_ms of frames 1.. (frame 0 classifies).  Prints, per
# quality, the median ms of each mode and the median and range of the
# per-turn ratio post / classified: on a shared machine the load drifts
# between turns, but both modes of a turn see about the same.
set -u
top=$(cd "$(dirname "$0")/.." && pwd)
turns=${1:-5}
frames=${2:-4}
vol=/usr/share/doc/libvolpack1-dev/examples/brainsmall.den
vp=${VPRENDER:-$top/bin/vprender}
[ -x "$vp" ] || { echo "bench_post: error: '$vp' not built (run make)" >&2; exit 1; }
[ -r "$vol" ] || { echo "bench_post: error: '$vol' missing (apt-get install libvolpack1-dev)" >&2; exit 1; }
dir=$(mktemp -d /tmp/bench_post.XXXXXX) || exit 1
trap 'rm -rf "$dir"' EXIT
median() {
    sort -g | awk '{ a[NR] = $1 } END {
        if (NR == 0) print "nan"
        else if (NR % 2) print a[(NR + 1) / 2]
        else print (a[NR / 2] + a[NR / 2 + 1]) / 2 }'
}
run() {  # mode quality -> median render_ms of frames 1..
    {
        echo "volume $vol"
        echo "image 256 256"
        echo "opacity scalar 0 0 24 1 255 1"
        echo "opacity gradient 0 0 5 0 20 1 221 1"
        echo "shading phong 0.18 0.35 0.39 10"
        echo "light 0.3 0.3 1"
        echo "depthcue 1.4 1.5"
        echo "rotate y 130"
        echo "rotate x -15"
        echo "mode $1"
        echo "quality $2"
        i=0
        while [ $i -lt "$frames" ]; do echo "render f.png"; i=$((i + 1)); done
    } > "$dir/s.scene"
    (cd "$dir" && "$vp" --quiet --timing t.csv s.scene </dev/null) ||
        { echo "bench_post: error: vprender failed ($1, quality $2)" >&2; exit 1; }
    awk -F, 'NR > 2 { print $4 }' "$dir/t.csv" | median
}
printf 'load average at start: %s\n' "$(cut -d' ' -f1-3 /proc/loadavg)"
echo "| quality | classified ms | post ms | post / classified (median, range over $turns turns) |"
echo "|---|---|---|---|"
for q in "1 1" "2 2" "4 2"; do
    : > "$dir/c"
    : > "$dir/p"
    : > "$dir/r"
    t=0
    while [ $t -lt "$turns" ]; do
        c=$(run classified "$q")
        p=$(run post "$q")
        echo "$c" >> "$dir/c"
        echo "$p" >> "$dir/p"
        awk -v c="$c" -v p="$p" 'BEGIN { printf "%.3f\n", p / c }' >> "$dir/r"
        t=$((t + 1))
    done
    printf '| %s | %.1f | %.1f | %.1fx (%.1f-%.1f) |\n' "$q" \
        "$(median < "$dir/c")" "$(median < "$dir/p")" "$(median < "$dir/r")" \
        "$(sort -g "$dir/r" | head -n 1)" "$(sort -g "$dir/r" | tail -n 1)"
done
printf 'load average at end: %s\n' "$(cut -d' ' -f1-3 /proc/loadavg)"
