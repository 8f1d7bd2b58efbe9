#!/bin/sh
# t4006: the README's commands can run from a clone as written: the scene
# the Usage section shows is tests/data/head.scene line for line (the
# commands name that file), every path of the repository that a command
# line of README.md or HACKING.md names exists after the build, and the
# Usage section's orbit runs through vprender on that scene (two frames,
# not the README's 36 at P = 4: those take seconds, and the master's run
# is the same pipe).
. "$(dirname "$0")/../lib.sh"
[ -x "$BIN/vprender" ] || skip_all "bin/vprender not built"
# the indented block after the line that introduces the scene file
awk '/^`tests\/data\/head.scene`, a scene/ { on = 1; next }
     on && /^    / { sub(/^    /, ""); print; got = 1; next }
     on && got && !/^    / { exit }' "$TOP/README.md" >readme.scene
[ -s readme.scene ] || fail "no scene block after 'tests/data/head.scene, a scene' in README.md"
cmp -s readme.scene "$TOP/tests/data/head.scene" \
    || { diff readme.scene "$TOP/tests/data/head.scene"; fail "README.md's scene and tests/data/head.scene differ"; }
say "README's scene is tests/data/head.scene ($(wc -l <readme.scene) lines)"
# repository paths on the command lines (indented lines, fenced shell)
n=0
for f in README.md HACKING.md; do
    for p in $(sed -n 's/^    \(.*\)$/\1/p; /^```sh$/,/^```$/p' "$TOP/$f" \
               | grep -oE '(^|[ |(])(bin|scripts|tests|common|master|volpack|slave)/[A-Za-z0-9_./-]*[A-Za-z0-9_]' \
               | sed 's/^[ |(]//' | sort -u); do
        case $p in *NAME*|*NNNN*) continue ;; esac   # placeholders
        n=$((n + 1))
        [ -e "$TOP/$p" ] || fail "$f names '$p', which is not in the tree"
    done
done
[ $n -ge 5 ] || fail "only $n paths found on the command lines"
say "$n repository paths named on command lines, each in the tree"
vol=$(sed -n 's/^volume //p' "$TOP/tests/data/head.scene")
[ -f "$vol" ] || skip_all "$vol not installed (libvolpack1-dev)"
"$TOP/scripts/orbit.sh" 2 y | "$BIN/vprender" --quiet -o 'orbit/f%04d.png' "$TOP/tests/data/head.scene" \
    || fail "scripts/orbit.sh 2 y | vprender tests/data/head.scene failed"
[ -s head.png ] && [ -s orbit/f0001.png ] && [ -s orbit/f0002.png ] \
    || fail "the scene's frame and the orbit's two are not all written: $(ls -R)"
say "the orbit of the Usage section renders head.png and orbit/f0001-f0002.png"
