#!/bin/sh
# t1002: started from the pvm console with 'spawn -> master -n 2
# /abs/scene.txt'.  There pvm_parent() is PvmParentNotSet and the working
# directory is $HOME, so the master must find bin/slave through
# /proc/self/exe and put relative output names (and find relative volume
# names) next to the scene file.
. "$(dirname "$0")/../lib.sh"
[ -x "$BIN/master" ] && [ -x "$BIN/slave" ] || skip_all "bin/master or bin/slave not built"
pvm_start
vol=$(test_volume)
mkdir sc
ln -s "$vol" sc/vol.${vol##*.}
cat >sc/scene.txt <<EOS
volume vol.${vol##*.}
image 64 64
opacity scalar 0 0 60 0 140 1 255 1
render
rotate y 40
render
EOS
mkfifo cin
pvm <cin >cout 2>&1 &
cpid=$!
exec 3>cin
echo "spawn -> $BIN/master -n 2 --quiet $TRASH/sc/scene.txt" >&3
i=0
while [ ! -f sc/frame0001.png ] && [ $i -lt 300 ]; do sleep 0.1; i=$((i + 1)); done
[ -f sc/frame0000.png ] && [ -f sc/frame0001.png ] || { cat cout; fail "no frames next to the scene"; }
# the master and its slaves leave the VM
i=0
while [ "$(pvm_ntasks)" -gt 0 ] && [ $i -lt 50 ]; do sleep 0.2; i=$((i + 1)); done
[ "$(pvm_ntasks)" -eq 0 ] || { cat cout; fail "tasks still in the VM after the run"; }
echo quit >&3
exec 3>&-
wait $cpid
grep -q 'error' cout && { cat cout; fail "errors in the console output"; }
say "console spawn wrote $(ls sc/*.png | wc -l) frames next to the scene"
