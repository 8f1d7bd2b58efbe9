#!/bin/sh
# scripts/deb-check.sh: install build/pvr_*.deb (from 'make deb') on
# this machine, render the frame of 'make demo' from the installed files
# in a scratch directory, compare it with the installed pvr-render, and
# purge the package, checking that no file of it is left; the pvm console
# spawns pvr-master by its bare name (the package's link in PVM's path).  It changes
# the system: meant for a fresh root (a container, a debootstrap chroot),
# as root.
#
#   make deb && sh scripts/deb-check.sh
set -eu
deb=$(ls build/pvr_*.deb | tail -1)
[ "$(id -u)" = 0 ] || { echo "deb-check: needs root (it installs $deb)" >&2; exit 1; }
dpkg -i "$deb"
files=$(dpkg -L pvr)
for f in /usr/bin/pvr-master /usr/bin/pvr-render /usr/libexec/pvr/pvr-slave \
         /usr/lib/pvm3/bin/LINUX64/pvr-master /usr/share/pvr/demo.scene \
         /usr/share/man/man5/pvr-scene.5.gz; do
    [ -e "$f" ] || { echo "deb-check: $f not installed" >&2; exit 1; }
done
dir=$(mktemp -d)
# the installed programs only: nothing of a build tree on PATH
(
cd "$dir"
PATH=/usr/bin:/bin
pvr-master --version
pvr-render --mkvol phantom 128 phantom.nrrd
printf 'volume phantom.nrrd\nrender demo.png\n' |
    PVM_ALLOW_ROOT=1 pvr-master -n 2 /usr/share/pvr/demo.scene
printf 'volume phantom.nrrd\nrender ref.png\n' | pvr-render /usr/share/pvr/demo.scene
cmp=$(pvr-render --compare demo.png ref.png)
echo "deb-check: pvr-master's frame against pvr-render's: $cmp"
echo "$cmp" | awk '{ if ($6 < 0.99) exit 1 }' ||
    { echo "deb-check: the frames disagree" >&2; exit 1; }
# the pvm console finds pvr-master by its bare name through the
# package's link in $PVM_ROOT/bin/LINUX64 (the pvmd's default ep=)
unset PVM_PATH
export PVM_ROOT=/usr/lib/pvm3 PVM_ALLOW_ROOT=1
PVM_TMP=$(mktemp -d /tmp/pvmt.XXXXXX)
export PVM_TMP
{ cat /usr/share/pvr/demo.scene; echo "volume $dir/phantom.nrrd"; echo "render $dir/console.png"; } >console.scene
mkfifo cin
pvm -nlocalhost <cin >cout 2>&1 &
exec 3>cin
echo "spawn -> pvr-master -n 2 --quiet $dir/console.scene" >&3
i=0
while [ ! -f console.png ] && [ $i -lt 300 ]; do sleep 0.1; i=$((i + 1)); done
sleep 1
echo halt >&3
exec 3>&-
wait
rm -rf "$PVM_TMP"
[ -f console.png ] || { cat cout; echo "deb-check: the console did not run pvr-master" >&2; exit 1; }
cmp=$(pvr-render --compare console.png ref.png)
echo "deb-check: 'spawn -> pvr-master' from the pvm console: $cmp"
)
cd /
rm -rf "$dir"
dpkg --purge pvr
left=
for f in $files; do
    [ -d "$f" ] && continue
    [ -e "$f" ] || [ -L "$f" ] && left="$left $f"
done
for d in /usr/libexec/pvr /usr/share/pvr /usr/share/doc/pvr; do
    [ -e "$d" ] && left="$left $d"
done
[ -z "$left" ] || { echo "deb-check: left after purge:$left" >&2; exit 1; }
dpkg -s pvr >/dev/null 2>&1 && { echo "deb-check: pvr still known to dpkg" >&2; exit 1; }
echo "deb-check: installed, rendered, purged; nothing left"
