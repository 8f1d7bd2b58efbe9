#!/bin/sh
# t2014: cuts learnt per view key (--balance-margin): an orbit of 14
# frames around y crosses the principal axes +z, +x, -z, -x and back to
# +z.  At P = 2 and 3 every frame is within 1/255 of vprender's (the
# moving cuts never change the picture); every frame is sent with the
# cuts last learnt for its own view key, or, for a key not seen yet,
# those of the other side of its axis, or the split as made (checked
# against the master's --verbose log, replayed in order); all four keys
# are seen; the +z key, left at frame 1 and met again at frame 13,
# comes back with the cuts it had learnt, not those of -x just before.
. "$(dirname "$0")/../lib.sh"
[ -x "$BIN/master" ] && [ -x "$BIN/slave" ] || skip_all "bin/master or bin/slave not built"
pvm_start
orbit_look 72 64 14
for P in 2 3; do
    timeout 120 "$BIN/master" -n $P --balance-margin 20 --verbose \
        -o p${P}_%04d.png look.txt <orbit.txt >out$P.txt 2>err$P.txt ||
        { cat err$P.txt; fail "master -n $P failed on the orbit"; }
    i=0
    while [ $i -lt 14 ]; do
        f=$(printf 'p%d_%04d.png' $P $i)
        [ -f "$f" ] || fail "P=$P: no frame $f"
        d=$(png_maxdiff "$(printf 'ref/frame%04d.png' $i)" "$f" | awk '{print $2}')
        [ "$d" -le 1 ] || fail "P=$P: orbit frame $i differs from vprender by $d/255"
        i=$((i + 1))
    done
    # replay the log: learnt[k] is the last 'cuts for the key' line of
    # key k; a frame sent with key k must carry learnt[k], else
    # learnt[k xor 1], else the split (the first frame's boxes)
    awk -v P=$P '
        function boxes() { return substr($0, index($0, " pe 0 [")) }
        function other(k) { return k % 2 ? k - 1 : k + 1 }
        # a (re-)split: its bricks are the split, nothing is learnt
        /^master: pe [0-9]+ brick / {
            if ($3 == 0) { split0 = ""; delete learnt }
            split0 = split0 " pe " $3 " " $5 "x" $6 "x" $7
            next
        }
        / view key [0-9], sent with / {
            k = $6 + 0; b = boxes(); sent++
            seen[k] = 1
            want = (k in learnt) ? learnt[k] : (other(k) in learnt) ? learnt[other(k)] : split0
            if (b != want) { printf "frame %s key %d sent%s, expected%s\n", $3, k, b, want; bad++ }
            if (k in learnt) own++
            next
        }
        / \(view key [0-9]\): render times / { learnt[$6 + 0] = boxes(); nl++ }
        END {
            for (k in seen) nk++
            printf "P=%d: %d frames sent, %d learnt, %d keys, %d with their own key\047s cuts, %d wrong\n", P, sent, nl, nk, own, bad
            exit !(bad == 0 && sent >= 14 && nk == 4 && nl >= 10 && own > 0)
        }' err$P.txt >replay$P.txt || { cat replay$P.txt; fail "P=$P: frames not sent with the cuts of their view key"; }
    say "$(tail -1 replay$P.txt)"
    # keys in orbit order: +z (5), +x (0), -z (4), -x (1), +z again
    keys=$(sed -n 's/.* view key \([0-9]\), sent with .*/\1/p' err$P.txt | uniq | tr -d '\n')
    [ "$keys" = 50415 ] || fail "P=$P: view keys in the orbit's order $keys (expected 50415)"
done
say "14 orbit frames at P=2 and 3 match vprender, each sent with its key's cuts"
