#!/bin/sh
# t2102: the two-host lab of t2101 (netns-lib.sh) skips with a reason,
# and leaves nothing behind, when it cannot be made half-way: 'ip link
# add' refused (no veth), or no UTS namespace.  Each case runs lab_setup
# in a child shell with a stand-in for the failing tool on PATH, and
# checks exit 77, the reason, and that the namespaces it had made are
# gone (this used to stop on 'LAB_TMP_A: parameter not set' with both
# namespaces left mounted).
. "$(dirname "$0")/../lib.sh"
[ "$(id -u)" = 0 ] || skip_all "needs root (network namespaces)"
command -v ip >/dev/null 2>&1 || skip_all "no 'ip' (iproute2)"
command -v pvm >/dev/null 2>&1 || skip_all "pvm console not installed"
ip netns add "vrprobe$$" 2>/dev/null || skip_all "cannot create a network namespace here"
ip netns del "vrprobe$$"
realip=$(command -v ip)
mkdir -p fake-link fake-uts
cat >fake-link/ip <<EOF
#!/bin/sh
[ "\$1" = link ] && [ "\$2" = add ] && { echo "RTNETLINK answers: Operation not permitted (test)" >&2; exit 2; }
exec $realip "\$@"
EOF
printf '#!/bin/sh\necho "unshare: unshare failed: Operation not permitted (test)" >&2\nexit 1\n' >fake-uts/unshare
chmod +x fake-link/ip fake-uts/unshare
cat >child.sh <<EOF
set -u
TRASH=$TRASH/child
mkdir -p "\$TRASH"
skip_all() { echo "\$*"; exit 77; }
. "$TOP/tests/integration/netns-lib.sh"
trap 'lab_teardown' EXIT
echo "namespaces vrA\$\$ vrB\$\$" >&2
lab_setup
echo "lab made"
EOF
for case in link uts; do
    PATH=$TRASH/fake-$case:$PATH sh child.sh >child.out 2>child.err
    rc=$?
    [ $rc -eq 77 ] || { cat child.out child.err; fail "$case: lab_setup exited $rc (expected 77, skip)"; }
    grep -q 'parameter not set' child.err && fail "$case: $(cat child.err)"
    ns=$(sed -n 's/^namespaces //p' child.err)
    for n in $ns; do
        ip netns list | grep -qw "$n" && { ip netns del "$n"; fail "$case: namespace $n left behind"; }
    done
    say "ok: $case: skipped ($(tail -1 child.out)); namespaces $ns removed"
done
