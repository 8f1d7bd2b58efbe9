#!/bin/sh
# t2005-effects-csv: the timing CSV of the master (P = 2) and of vprender
# lists, per frame, the active effects, the bytes per classified voxel and
# what was rebuilt, and these follow the scene: an unshaded grey frame
# builds only the classified volume; changing a light while shading is
# off rebuilds nothing and changes no pixel; switching shading on builds
# gradients, normals and the shade table; a light change then rebuilds
# only the shade table.  Both write one schema (common/timing.c): the
# same header, every row with as many fields.
. "$(dirname "$0")/../lib.sh"
[ -x "$BIN/master" ] && [ -x "$BIN/slave" ] || skip_all "bin/master or bin/slave not built"
"$BIN/vprender" --mkvol ml 32 ml.nrrd || fail "mkvol"
cat >s.scene <<'S'
volume ml.nrrd
image 64 64
opacity scalar 0 0 100 0.2 255 0.8
max-ray-opacity 1
rotate y 20
render
light 1 0 0.2
render
shading phong 0.2 0.7 0 10
render
light 0 1 1
render
S
pvm_start
timeout 60 "$BIN/master" -n 2 --quiet -o m%d.png --timing m.csv s.scene </dev/null ||
    fail "master failed"
timeout 60 "$BIN/vprender" --quiet -o v%d.png --timing v.csv s.scene </dev/null ||
    fail "vprender failed"
[ "$(head -1 m.csv)" = "$(head -1 v.csv)" ] ||
    fail "master and vprender CSV headers differ: $(head -1 m.csv) / $(head -1 v.csv)"
for f in m.csv v.csv; do
    cat "$f"
    awk -F, 'NR == 1 { n = NF } NF != n { exit 1 }' "$f" ||
        fail "$f: a row with another number of fields than the header"
    head -1 "$f" | grep -q ',bytes_per_voxel,effects,rebuilt\(,\|$\)' || fail "$f: header lacks the effect columns"
    # column by name (1: effects, 2: rebuilt; 0: bytes_per_voxel) of frame r
    col() { awk -F, -v r="$1" -v c="$2" 'NR == 1 { for (i = 1; i <= NF; i++) if ($i == "effects") e = i }
        NR == r + 2 { print $(e - 1 + c) }' "$f"; }
    [ "$(col 0 1)" = none ] || fail "$f frame 0: effects '$(col 0 1)', expected none"
    [ "$(col 0 2)" = classified ] || fail "$f frame 0: rebuilt '$(col 0 2)', expected classified"
    [ "$(col 1 2)" = none ] || fail "$f frame 1: a light change with shading off rebuilt '$(col 1 2)'"
    [ "$(col 2 1)" = shading ] || fail "$f frame 2: effects '$(col 2 1)', expected shading"
    case "$(col 2 2)" in
        *gradient*normals*shade-table*) ;;
        *) fail "$f frame 2: rebuilt '$(col 2 2)', expected gradient, normals and shade-table" ;;
    esac
    [ "$(col 3 2)" = shade-table ] || fail "$f frame 3: rebuilt '$(col 3 2)', expected shade-table"
    b0=$(col 0 0)
    b2=$(col 2 0)
    awk -v a="$b0" -v b="$b2" 'BEGIN { exit !(a > 0 && b > a) }' ||
        fail "$f: bytes per voxel unshaded $b0 not below shaded $b2"
    say "$f: bytes/voxel unshaded $b0, shaded $b2"
done
# the master's rows carry each PE's render time (2 numbers, >= 0)
awk -F, 'NR == 1 { for (i = 1; i <= NF; i++) if ($i == "pe_render_ms") c = i }
    NR > 1 { if (split($c, a, " ") != 2 || a[1] < 0 || a[2] < 0) exit 1 }
    END { if (!c) exit 1 }' m.csv ||
    fail "m.csv: pe_render_ms is not two times per row"
# CPU times of the PNG write (both) and of the master's main thread
# (master only; vprender writes 0): numbers >= 0, the write's > 0
for f in m.csv v.csv; do
    awk -F, 'NR == 1 { for (i = 1; i <= NF; i++) c[$i] = i; next }
        { if (!(c["write_cpu_ms"] && c["main_cpu_ms"]) || !($c["write_cpu_ms"] > 0) || !($c["main_cpu_ms"] >= 0)) exit 1 }' "$f" ||
        fail "$f: write_cpu_ms or main_cpu_ms missing, or not a time"
done
awk -F, 'NR == 1 { for (i = 1; i <= NF; i++) if ($i == "main_cpu_ms") c = i; next }
    { s += $c } END { exit !(s > 0) }' m.csv || fail "m.csv: main_cpu_ms all 0"
for i in 0 1 2 3; do
    d=$("$BIN/vprender" --compare m$i.png v$i.png | awk '{ print $2 }')
    [ "$d" -le 1 ] || fail "frame $i: master and vprender differ by $d/255"
done
d=$("$BIN/vprender" --compare v0.png v1.png | awk '{ print $2 }')
[ "$d" -eq 0 ] || fail "an inactive light changed the image by $d/255"
echo "effects follow the scene"
