#!/bin/sh
# t4002: 'make install DESTDIR=D PREFIX=/usr' and 'make uninstall' as a
# normal user (nobody, through setpriv): every write outside D would
# fail for that user (the old install wrote a link under /usr/lib/pvm3
# and failed before the man page), so success shows the install stays
# inside D; the files are those of root's install (t4001), and all go.
# When nobody cannot read the tree (a clone under /root), it installs
# from a copy of the tree and the build.
. "$(dirname "$0")/../lib.sh"
command -v make >/dev/null || skip_all "make not installed"
command -v setpriv >/dev/null || skip_all "setpriv (util-linux) not installed"
[ "$(id -u)" = 0 ] || skip_all "not root: cannot switch to an unprivileged user"
uid=$(id -u nobody 2>/dev/null) || skip_all "no user 'nobody'"
gid=$(id -g nobody)
as_nobody() { setpriv --reuid="$uid" --regid="$gid" --clear-groups env HOME=/nonexistent "$@"; }
as_nobody true 2>/dev/null || skip_all "user nobody cannot run programs here (in a chroot whose root directory is private to root, the loader cannot open libc)"
as_nobody test -w /usr/share && skip_all "user nobody can write /usr/share: the test would show nothing"
SRC=$TOP D=$TRASH/dest
chmod 755 "$TRASH"
if ! as_nobody test -r "$TOP/Makefile" -a -x "$TOP/$BUILD/bin"; then
    # a private parent directory (a clone in /root): install from a copy
    # of the tree and this build, times kept so nothing is rebuilt
    SRC=$(mktemp -d /tmp/pvr-t4002.XXXXXX)
    D=$SRC.dest
    trap 'rm -rf "$SRC" "$D"; pvm_stop' EXIT
    tar -C "$TOP" --exclude=./.git --exclude=./build -cf - . | tar -C "$SRC" -xpf - \
        || fail "cannot copy the tree"
    mkdir -p "$SRC/$BUILD"
    tar -C "$TOP/$BUILD" -cf - . | tar -C "$SRC/$BUILD" -xpf - || fail "cannot copy $BUILD"
    chown -R "$uid:$gid" "$SRC"
    chmod 755 "$SRC"
    say "nobody cannot read $TOP: installing from a copy in $SRC"
fi
mkdir "$D" && chown "$uid:$gid" "$D"
as_nobody make -s -C "$SRC" install DESTDIR="$D" PREFIX=/usr BUILD="$BUILD" >install.log 2>&1 \
    || { cat install.log; fail "make install as nobody failed"; }
n=$(find "$D" ! -type d | wc -l)
[ "$n" -ge 9 ] || fail "only $n files installed"
bad=$(find "$D" ! -user nobody)
[ -z "$bad" ] || fail "files not owned by nobody: $bad"
for f in usr/bin/pvr-master usr/bin/pvr-render usr/libexec/pvr/pvr-slave usr/share/man/man5/pvr-scene.5; do
    [ -f "$D/$f" ] || fail "not installed: $f"
done
as_nobody "$D/usr/bin/pvr-master" --version >version.txt || fail "installed pvr-master --version as nobody"
say "as nobody: $n files, $(cat version.txt)"
as_nobody make -s -C "$SRC" uninstall DESTDIR="$D" PREFIX=/usr BUILD="$BUILD" >uninstall.log 2>&1 \
    || { cat uninstall.log; fail "make uninstall as nobody failed"; }
left=$(find "$D" ! -type d)
[ -z "$left" ] || fail "make uninstall left: $left"
say "uninstall as nobody removed all $n files"
