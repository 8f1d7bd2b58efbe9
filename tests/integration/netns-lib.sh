# tests/integration/netns-lib.sh: a two-host PVM lab on one machine, for
# tests and benchmarks that run the master across hosts (sourced after
# tests/lib.sh; not a test itself: its name does not start with 't').
#
# Two network namespaces joined by a veth pair stand for two hosts:
#   pvmhostA 10.77.0.1   (the master's host)
#   pvmhostB 10.77.0.2
# Each command run "on" a host gets its own UTS namespace (hostname),
# a private hosts file bind-mounted over /etc/hosts (the mount lives in
# a mount namespace of its own, so it vanishes with its processes and
# never touches the real /etc/hosts), and its own PVM_TMP.  pvmd starts
# the pvmd of pvmhostB through $PVM_RSH, here a fake rsh that enters
# namespace B the same way.  Nothing leaves the namespaces: the only
# addresses are on the veth pair inside them.
#
#   lab_setup            create the lab; skip_all (exit 77) with the
#                        reason if it cannot (not root, no 'ip', ...)
#   lab_on A|B CMD ARGS  run CMD on a host (exec: keeps the pid)
#   lab_hide_on_b DIR    hide DIR from host B (an empty tmpfs over it in
#                        B's pvmd's mount namespace) for the next VM
#   lab_pids A|B         pids of all processes in a host's namespace
#   lab_halt             halt a virtual machine still running in the lab
#   lab_teardown         halt, end what is left in the two namespaces
#                        (by pid; they are ours), delete them, remove
#                        the lab's files; safe to call twice
# Also sets LAB (a directory), LAB_HOSTS, LAB_RSH, LAB_TMP_A, LAB_TMP_B,
# LAB_NS_A, LAB_NS_B.

LAB_UP=0
LAB_TMP_A= LAB_TMP_B= LAB_NS_A= LAB_NS_B=

lab_setup() {
    [ "$(id -u)" = 0 ] || skip_all "needs root (network namespaces)"
    command -v ip >/dev/null 2>&1 || skip_all "no 'ip' (iproute2)"
    command -v unshare >/dev/null 2>&1 || skip_all "no 'unshare' (util-linux)"
    command -v pvm >/dev/null 2>&1 || skip_all "pvm console not installed"
    LAB=$TRASH/lab
    mkdir -p "$LAB"
    LAB_NS_A=vrA$$ LAB_NS_B=vrB$$
    if ! _lab_err=$(ip netns add "$LAB_NS_A" 2>&1); then
        skip_all "cannot create a network namespace (ip netns add: $_lab_err)"
    fi
    LAB_UP=1
    if ! _lab_err=$( {
            ip netns add "$LAB_NS_B" &&
            ip link add "vr$$a" netns "$LAB_NS_A" type veth peer name "vr$$b" netns "$LAB_NS_B" &&
            ip -n "$LAB_NS_A" addr add 10.77.0.1/24 dev "vr$$a" &&
            ip -n "$LAB_NS_B" addr add 10.77.0.2/24 dev "vr$$b" &&
            ip -n "$LAB_NS_A" link set lo up && ip -n "$LAB_NS_B" link set lo up &&
            ip -n "$LAB_NS_A" link set "vr$$a" up && ip -n "$LAB_NS_B" link set "vr$$b" up
        } 2>&1); then
        lab_teardown
        skip_all "cannot build the two-host lab: $_lab_err"
    fi
    if ! unshare --uts true 2>/dev/null; then
        lab_teardown
        skip_all "cannot create a UTS namespace (unshare --uts)"
    fi
    LAB_TMP_A=$(mktemp -d /tmp/pvmt.XXXXXX)
    LAB_TMP_B=$(mktemp -d /tmp/pvmt.XXXXXX)
    LAB_HOSTS=$LAB/hosts
    cat >"$LAB_HOSTS" <<EOF
127.0.0.1 localhost
10.77.0.1 pvmhostA
10.77.0.2 pvmhostB
EOF
    : >"$LAB/hide-b"
    LAB_RSH=$LAB/fakersh
    # fakersh HOST [-l USER] COMMAND...: what rsh would do, into the lab
    cat >"$LAB_RSH" <<EOF
#!/bin/sh
h=\$1; shift
[ "\${1:-}" = "-l" ] && shift 2
case \$h in
    pvmhostA) ns=$LAB_NS_A; tmp=$LAB_TMP_A ;;
    pvmhostB) ns=$LAB_NS_B; tmp=$LAB_TMP_B ;;
    *) echo "fakersh: no such lab host '\$h'" >&2; exit 1 ;;
esac
hide=
[ "\$h" = pvmhostB ] && hide=\$(cat "$LAB/hide-b")
exec ip netns exec "\$ns" unshare --uts sh -c '
    hostname "\$1" && mount --bind "\$2" /etc/hosts || exit 1
    if [ -n "\$4" ]; then mount -t tmpfs lab-hide "\$4" || exit 1; fi
    export PVM_TMP="\$3"; shift 4; exec sh -c "\$*"' sh "\$h" "$LAB_HOSTS" "\$tmp" "\$hide" "\$@"
EOF
    chmod +x "$LAB_RSH"
    # rsh's default location is where pvmd looks without PVM_RSH
    export PVM_RSH=$LAB_RSH
    say "lab: $LAB_NS_A (pvmhostA 10.77.0.1) <-> $LAB_NS_B (pvmhostB 10.77.0.2)"
}

lab_on() {
    _lab_h=$1; shift
    case $_lab_h in
        A) _lab_ns=$LAB_NS_A _lab_tmp=$LAB_TMP_A _lab_name=pvmhostA ;;
        B) _lab_ns=$LAB_NS_B _lab_tmp=$LAB_TMP_B _lab_name=pvmhostB ;;
        *) fail "lab_on: no host '$_lab_h'" ;;
    esac
    ip netns exec "$_lab_ns" unshare --uts sh -c '
        hostname "$1" && mount --bind "$2" /etc/hosts || exit 1
        export PVM_TMP="$3"; shift 3; exec "$@"' sh "$_lab_name" "$LAB_HOSTS" "$_lab_tmp" "$@"
}

lab_hide_on_b() {
    printf '%s\n' "$1" >"$LAB/hide-b"
}

lab_pids() {
    case $1 in
        A) ip netns pids "$LAB_NS_A" 2>/dev/null ;;
        B) ip netns pids "$LAB_NS_B" 2>/dev/null ;;
    esac
}

# lab_wait_empty SECONDS: until no process is left in either namespace.
lab_wait_empty() {
    _lab_i=0
    while [ $_lab_i -lt $(($1 * 10)) ]; do
        [ -z "$(lab_pids A)$(lab_pids B)" ] && return 0
        sleep 0.1; _lab_i=$((_lab_i + 1))
    done
    return 1
}

lab_halt() {
    for _lab_h in A B; do
        case $_lab_h in A) _lab_tmp=$LAB_TMP_A ;; B) _lab_tmp=$LAB_TMP_B ;; esac
        # a lab that failed half-way has no PVM_TMP yet
        [ -n "$_lab_tmp" ] || continue
        if [ -f "$_lab_tmp/pvmd.$(id -u)" ]; then
            (lab_on $_lab_h sh -c 'echo halt | timeout 20 pvm' >/dev/null 2>&1) 2>/dev/null || true
        fi
    done
}

lab_teardown() {
    [ "$LAB_UP" = 1 ] || return 0
    LAB_UP=0
    lab_halt
    lab_wait_empty 5 || {
        # only processes inside the two namespaces this script created
        for _lab_p in $(lab_pids A) $(lab_pids B); do kill -TERM "$_lab_p" 2>/dev/null; done
        lab_wait_empty 3 || for _lab_p in $(lab_pids A) $(lab_pids B); do
            kill -KILL "$_lab_p" 2>/dev/null; done
        lab_wait_empty 2 || echo "lab: processes left: $(lab_pids A) $(lab_pids B)" >&2
    }
    [ -n "$LAB_NS_A" ] && ip netns del "$LAB_NS_A" 2>/dev/null
    [ -n "$LAB_NS_B" ] && ip netns del "$LAB_NS_B" 2>/dev/null
    [ -n "$LAB_TMP_A" ] && rm -rf "$LAB_TMP_A"
    [ -n "$LAB_TMP_B" ] && rm -rf "$LAB_TMP_B"
    return 0
}
