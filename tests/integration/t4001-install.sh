#!/bin/sh
# t4001: 'make install DESTDIR=D PREFIX=/usr' as root writes only under
# D (nothing new under /usr, /etc, /opt, /var/lib or the source tree),
# the installed pvr-master renders a frame from another directory with
# its slave from D/usr/libexec/pvr (nothing of the build tree on PATH)
# and agrees with the installed pvr-render; the pvm console finds
# pvr-master through the pvmd's executable path (PVM_PATH, the ep=);
# 'make uninstall' with the same arguments leaves no file under D.
. "$(dirname "$0")/../lib.sh"
command -v make >/dev/null || skip_all "make not installed"
[ "$(id -u)" = 0 ] || skip_all "not root (t4002 is the normal-user install)"
D=$TRASH/dest
stamp=$TRASH/stamp
touch "$stamp"
sleep 1
make -s -C "$TOP" install DESTDIR="$D" PREFIX=/usr BUILD="$BUILD" >install.log 2>&1 \
    || { cat install.log; fail "make install failed"; }
# nothing outside D changed (build/testlogs and build/trash are this run's)
find /usr /etc /opt /var/lib "$TOP" -xdev -newer "$stamp" 2>/dev/null \
    | grep -v -e "^$TOP/build/testlogs" -e "^$TOP/build/trash" >outside.txt || true
[ -s outside.txt ] && { cat outside.txt; fail "make install wrote outside DESTDIR"; }
(cd "$D" && find . ! -type d | sort) >files.txt
say "installed $(wc -l <files.txt) files: $(tr '\n' ' ' <files.txt)"
for f in ./usr/bin/pvr-master ./usr/bin/pvr-render ./usr/libexec/pvr/pvr-slave \
         ./usr/share/man/man1/pvr-master.1 ./usr/share/man/man1/pvr-render.1 \
         ./usr/share/man/man5/pvr-scene.5 ./usr/share/pvr/demo.scene; do
    grep -qx "$f" files.txt || fail "not installed: $f"
done
for f in ./usr/bin/master ./usr/bin/slave ./usr/bin/vprender ./usr/bin/refrender; do
    grep -qx "$f" files.txt && fail "installed under a clashing or test name: $f"
done

# the installed programs, from another directory, without the tree
mkdir elsewhere && cd elsewhere || exit 1
P=$D/usr/bin
env PATH=/usr/bin:/bin "$P/pvr-render" --mkvol phantom 64 phantom.nrrd || fail "pvr-render --mkvol"
printf 'volume phantom.nrrd\nrender m.png\n' | env -u PVR_JOIN PATH=/usr/bin:/bin \
    "$P/pvr-master" -n 2 --quiet "$D/usr/share/pvr/demo.scene" >master.out 2>&1 \
    || { cat master.out; fail "installed pvr-master failed"; }
printf 'volume phantom.nrrd\nrender r.png\n' | env PATH=/usr/bin:/bin \
    "$P/pvr-render" --quiet "$D/usr/share/pvr/demo.scene" || fail "installed pvr-render failed"
cmp=$("$P/pvr-render" --compare m.png r.png) || fail "compare"
say "installed master against installed render: $cmp"
# max-ray-opacity 0.98 in the demo look: bricks stop rays on their own
# opacity (README, Accuracy: 2 (1 - m) K per channel); the silhouettes agree
echo "$cmp" | awk '{ if ($6 < 0.99) exit 1 }' || fail "master and render disagree: $cmp"

# without its slave the installed master names where it looked
mv "$D/usr/libexec/pvr/pvr-slave" "$TRASH/pvr-slave.away"
printf 'volume phantom.nrrd\nrender m2.png\n' | env -u PVR_JOIN "$P/pvr-master" -n 1 \
    "$D/usr/share/pvr/demo.scene" >noslave.out 2>&1 && fail "ran without its slave"
grep -q "libexec/pvr/pvr-slave" noslave.out || { cat noslave.out; fail "error does not name the slave's path"; }
mv "$TRASH/pvr-slave.away" "$D/usr/libexec/pvr/pvr-slave"

# the console: 'spawn -> pvr-master' by its bare name through PVM_PATH
{ cat "$D/usr/share/pvr/demo.scene"; echo "volume phantom.nrrd"; echo "render c.png"; } >console.scene
TEST_PVM_PATH=$P:$PVM_ROOT/lib
pvm_start
mkfifo cin
pvm <cin >cout 2>&1 &
cpid=$!
exec 3>cin
echo "spawn -> pvr-master -n 2 --quiet $TRASH/elsewhere/console.scene" >&3
i=0
while [ ! -f c.png ] && [ $i -lt 300 ]; do sleep 0.1; i=$((i + 1)); done
[ -f c.png ] || { cat cout; fail "the console did not find pvr-master in PVM_PATH"; }
i=0
while [ "$(pvm_ntasks)" -gt 0 ] && [ $i -lt 50 ]; do sleep 0.2; i=$((i + 1)); done
echo quit >&3
exec 3>&-
wait $cpid
pvm_stop
cd "$TRASH" || exit 1

make -s -C "$TOP" uninstall DESTDIR="$D" PREFIX=/usr BUILD="$BUILD" >uninstall.log 2>&1 \
    || { cat uninstall.log; fail "make uninstall failed"; }
left=$(cd "$D" && find . ! -type d)
[ -z "$left" ] || fail "make uninstall left: $left"
say "uninstall removed all $(wc -l <files.txt) files"
