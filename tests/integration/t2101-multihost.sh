#!/bin/sh
# t2101: the master runs its PEs across two hosts.  Two network
# namespaces on this machine stand for hosts pvmhostA (the master's) and
# pvmhostB (netns-lib.sh: veth pair 10.77.0.1/.2, private hosts file,
# own hostname, own PVM_TMP each, a fake rsh for pvmd).  Skipped (77)
# when namespaces cannot be made (not root, no CAP_NET_ADMIN/SYS_ADMIN,
# no iproute2).
#
# 0. Bad host files and --host values: one clear error, no pvmd started
#    (runs even where namespaces cannot be made).
# 1. 'master -n 4 --hosts FILE' (FILE: pvmhostB with ep=, then
#    pvmhostA) puts PEs 0 and 2 on B and 1 and 3 on A (checked by the
#    master's report and by which namespace holds each PE's pid), the
#    doorbell goes from A to PE 0 on B (the master's report, and B's
#    socket table holds the established connection while the master
#    idles), and 4 frames match bin/vprender within 1/255 per channel
#    (P-invariance: compositing does not depend on where PEs run).
#    When the master ends, nothing is left in either namespace.
# 2. A volume that exists on A but not on B: one 'master: error:' line
#    naming the PE, host B and the file; a slave executable missing on B:
#    the error names it, the host and PvmNoFile; B's login environment
#    without PVM_ALLOW_ROOT (root): PvmCantStart, naming the host and the
#    fix; nothing left behind.
# 3. The loopback pitfall: a pvmd under a name that resolves to 127.x
#    cannot add hosts; the master says so before starting anything
#    (--pvmd-name localhost) and when joining such a pvmd (PvmIPLoopback).
# 4. A PE on pvmhostB killed (by its pid, which lives in namespace B):
#    the master names it at the next frame and exits non-zero; nothing
#    is left in either namespace.
# 5. A machine that is already running (a pvmd started as pvmhostA): the
#    master adds pvmhostB, runs, and deletes pvmhostB again at the end;
#    the machine's own pvmd stays.
# 6. (run before 5) PEs on two hosts send no payload through shared
#    memory (--no-shm is not needed across hosts), frames unchanged.
. "$(dirname "$0")/../lib.sh"
. "$TOP/tests/integration/netns-lib.sh"
[ -x "$BIN/master" ] && [ -x "$BIN/slave" ] && [ -x "$BIN/vprender" ] ||
    skip_all "bin/master, bin/slave or bin/vprender not built"
MPID= TMP0=
cleanup() {
    [ -n "$MPID" ] && kill -TERM "$MPID" 2>/dev/null
    exec 3>&- 2>/dev/null
    lab_teardown
    [ -n "$TMP0" ] && rm -rf "$TMP0"
    pvm_stop
}
trap cleanup EXIT
vol=$(test_volume)

# ---- 0. bad host lists: one clear error before anything starts ----
# (no namespaces needed; names that would need DNS are not tried)
TMP0=$(mktemp -d /tmp/pvmt.XXXXXX); PVM_TMP=$TMP0; export PVM_TMP
printf 'volume %s\nimage 32 32\nrender\n' "$vol" >small.txt
expect_error() {    # expect_error TEXT master-args...
    want=$1; shift
    timeout 30 "$BIN/master" -n 2 "$@" small.txt </dev/null >bad.out 2>bad.err
    rc=$?
    [ $rc -ne 0 ] && [ $rc -ne 124 ] || fail "'$*': exit $rc (expected an error with: $want)"
    [ "$(grep -c '^master: error: ' bad.err)" -eq 1 ] || { cat bad.err; fail "'$*': not one error line"; }
    grep -qF -- "$want" bad.err || { cat bad.err; fail "'$*': stderr lacks: $want"; }
    [ ! -e "$PVM_TMP/pvmd.$(id -u)" ] || fail "'$*' started a pvmd"
    say "ok: $(cat bad.err)"
}
expect_error "cannot open hosts file 'nosuch.txt': No such file or directory" --hosts nosuch.txt
printf '# only a comment\n\n' >h0.txt
expect_error "hosts file 'h0.txt' names no host" --hosts h0.txt
printf 'localhost\nlocalhost foo=1\n' >h1.txt
expect_error "h1.txt:2: bad host option 'foo=1' (expected OPTION=VALUE" --hosts h1.txt
printf '* so=never\nlocalhost\n' >h2.txt
expect_error "h2.txt:1: bad host option 'so=never'" --hosts h2.txt
printf 'local/host\n' >h3.txt
expect_error "h3.txt:1: bad host name 'local/host'" --hosts h3.txt
expect_error "bad value for '--host': 'a;b'" --host 'a;b'
expect_error "--host '. ep=/x': host '.' (the master's own) takes no options" --host '. ep=/x'
expect_error "cannot run across hosts: this host's name 'localhost' resolves to 127.0.0.1" \
    --pvmd-name localhost --host localhost
rm -rf "$PVM_TMP"

lab_setup

cat >scene.txt <<EOF
volume $vol
image 96 90
opacity scalar 0 0 50 0 120 0.5 255 0.9
color 0 1 0.7 0.5 255 1 1 1
shading phong 0.25 0.6 0.3 12
light 0.3 0.5 1
max-ray-opacity 1.0
render v0.png
rotate y 35
render v1.png
rotate x 60
render v2.png
view reset
rotate y 90
render v3.png
EOF
mkdir ref && (cd ref && "$BIN/vprender" --quiet ../scene.txt </dev/null) || fail "vprender failed"

# ---- 1. four PEs over two hosts ----
cat >hosts.txt <<EOF
# two lab hosts; PEs go round-robin in this order
* wd=$TRASH
pvmhostB ep=$BIN     # the slave is looked up in ep= on B
pvmhostA             # the master's own host (already in the machine)
EOF
mkdir m1
mkfifo in1
t0=$(date +%s)
lab_on A timeout 60 "$BIN/master" -n 4 --verbose --hosts hosts.txt \
    --timing m1.csv -o m1/f%d.png - <in1 >m1.out 2>m1.err &
MPID=$!
exec 3>in1
sed 's|^render \(.*\)|render m1/\1|' scene.txt >&3
wait_for_line 40 m1.err 'master: tid t' || { cat m1.err; fail "master did not start its PEs"; }
i=0
while [ ! -f m1/v3.png ] && [ $i -lt 300 ]; do sleep 0.1; i=$((i + 1)); done
[ -f m1/v3.png ] || { cat m1.err; fail "frames not written"; }
# the line's own ep= and the '*' line's wd=; pvmhostA is already in
grep -qxF "master: adding host 'pvmhostB ep=$BIN wd=$TRASH'" m1.err ||
    { cat m1.err; fail "pvmhostB not added with its options and the defaults"; }
grep -q '^master: 4 PEs on 2 hosts: pe 0 on pvmhostB, pe 1 on pvmhostA, pe 2 on pvmhostB, pe 3 on pvmhostA$' m1.err ||
    { cat m1.err; fail "PEs not placed round-robin over pvmhostB, pvmhostA"; }
# each PE's pid lives in the namespace of the host it was reported on
pa=" $(lab_pids A | tr '\n' ' ') " pb=" $(lab_pids B | tr '\n' ' ') "
for pe in 0 1 2 3; do
    line=$(grep "^master: pe $pe tid " m1.err)
    pid=$(echo "$line" | sed -n 's/.* pid \([0-9]*\) host .*/\1/p')
    host=$(echo "$line" | sed -n 's/.* host \(.*\)$/\1/p')
    case $host in pvmhostA) set -- "$pa" ;; pvmhostB) set -- "$pb" ;; *) fail "pe $pe: host '$host'" ;; esac
    case $1 in *" $pid "*) ;; *) fail "pe $pe (pid $pid) is not in the namespace of $host" ;; esac
done
say "PEs 0,2 run in $LAB_NS_B (pvmhostB), PEs 1,3 in $LAB_NS_A (pvmhostA)"
# the doorbell crossed hosts: A -> B, and B sees it established
bell=$(grep '^master: doorbell: ' m1.err)
say "$bell"
port=$(echo "$bell" | sed -n 's/.*connected from 10\.77\.0\.1 to 10\.77\.0\.2:\([0-9]*\)$/\1/p')
[ -n "$port" ] || fail "doorbell did not go from pvmhostA (10.77.0.1) to pvmhostB (10.77.0.2)"
est=$(ip netns exec "$LAB_NS_B" ss -Htn state established "( sport = :$port )" 2>/dev/null)
echo "$est" | grep -q '10\.77\.0\.1:' ||
    fail "no established doorbell connection on pvmhostB port $port (ss: '$est')"
say "pvmhostB holds the doorbell connection: $(echo "$est" | awk '{print $3, "<-", $4}')"
echo quit >&3
exec 3>&-
wait $MPID; rc=$?; MPID=
[ $rc -eq 0 ] || { cat m1.err; fail "master exited with $rc"; }
say "run 1 took $(( $(date +%s) - t0 )) s"
worst=0
for f in ref/*.png; do
    b=$(basename "$f")
    [ -f "m1/$b" ] || fail "no m1/$b"
    d=$(png_maxdiff "$f" "m1/$b" | awk '{print $2}')
    [ "$d" -le 1 ] || fail "$b on 2 hosts differs from vprender by $d/255"
    [ "$d" -gt "$worst" ] && worst=$d
done
say "4 frames on 2 hosts within $worst/255 of vprender"
lab_wait_empty 10 || fail "left behind: A: $(lab_pids A) B: $(lab_pids B)"
[ ! -e "$LAB_TMP_A/pvmd.$(id -u)" ] && [ ! -e "$LAB_TMP_B/pvmd.$(id -u)" ] ||
    fail "a pvmd address file is left"
say "after quit: no process left on either host"
awk -F, 'NR > 1 { s += $8; n++ } END { if (n) printf "# timing: %d frames, mean total %.1f ms\n", n, s / n }' m1.csv

# ---- 2. the volume or the slave is missing on host B ----
mkdir aonly
cp "$vol" "aonly/vol.${vol##*.}"
lab_hide_on_b "$TRASH/aonly"
printf 'volume %s/aonly/vol.%s\nimage 64 64\nrender\n' "$TRASH" "${vol##*.}" >aonly.txt
lab_on A timeout 60 "$BIN/master" -n 2 --host pvmhostB --host . -o m2%d.png aonly.txt \
    </dev/null >m2.out 2>m2.err
rc=$?
lab_hide_on_b ""
[ $rc -ne 0 ] && [ $rc -ne 124 ] || { cat m2.err; fail "missing volume on B: exit $rc (expected an error)"; }
n=$(grep -c '^master: error: ' m2.err)
[ "$n" -eq 1 ] || { cat m2.err; fail "$n 'master: error:' lines (expected 1)"; }
grep '^master: error: ' m2.err | grep -q "pe 0: on host pvmhostB: .*aonly/vol.*(every host needs the volume file at the same path)" ||
    { cat m2.err; fail "error does not name pe 0, pvmhostB and the volume"; }
say "$(grep '^master: error: ' m2.err)"
lab_wait_empty 10 || fail "left behind after the error: A: $(lab_pids A) B: $(lab_pids B)"
# the slave executable is missing on host B (and B has no ep=); the
# master spawns it by the real path of its own directory (bin/ may hold
# symlinks into the build directory)
slave=$(readlink -f "$BIN/slave")
lab_hide_on_b "$(dirname "$slave")"
lab_on A timeout 60 "$BIN/master" -n 2 --host pvmhostB --host . -o m2%d.png small.txt \
    </dev/null >m5.out 2>m5.err
rc=$?
lab_hide_on_b ""
[ $rc -ne 0 ] && [ $rc -ne 124 ] || { cat m5.err; fail "missing slave on B: exit $rc (expected an error)"; }
grep '^master: error: ' m5.err | grep -q "cannot spawn '$slave' on host 'pvmhostB': .*PvmNoFile.*same path on every host" ||
    { cat m5.err; fail "error does not name the slave, pvmhostB and PvmNoFile"; }
say "$(grep '^master: error: ' m5.err)"
lab_wait_empty 10 || fail "left behind after the error: A: $(lab_pids A) B: $(lab_pids B)"

# pvmhostB's login environment lacks PVM_ALLOW_ROOT: its pvmd refuses
# to run as root, the master names the host, PvmCantStart and the fix
printf '#!/bin/sh\nexec env -u PVM_ALLOW_ROOT "%s" "$@"\n' "$LAB_RSH" >noroot-rsh
chmod +x noroot-rsh
PVM_RSH=$TRASH/noroot-rsh lab_on A timeout 60 "$BIN/master" -n 2 --host pvmhostB small.txt \
    </dev/null >m8.out 2>m8.err
[ $? -ne 0 ] || fail "a pvmd without PVM_ALLOW_ROOT on pvmhostB was added"
grep -q "^master: error: --host 'pvmhostB': cannot add host 'pvmhostB' to the virtual machine: PvmCantStart (-29): .*PVM_ALLOW_ROOT" m8.err ||
    { cat m8.err; fail "no PvmCantStart error naming pvmhostB and PVM_ALLOW_ROOT"; }
say "$(grep '^master: error: ' m8.err | cut -c1-120)..."
lab_wait_empty 10 || fail "left behind: A: $(lab_pids A) B: $(lab_pids B)"

# ---- 3. the loopback pitfall ----
lab_on A "$BIN/master" -n 2 --pvmd-name localhost --host pvmhostB small.txt </dev/null >m3.out 2>m3.err
[ $? -ne 0 ] || fail "--pvmd-name localhost --host pvmhostB succeeded"
grep -q "^master: error: cannot run across hosts: this host's name 'localhost' resolves to 127.0.0.1: .*PvmIPLoopback.*halt it" m3.err ||
    { cat m3.err; fail "no loopback hint before starting"; }
[ ! -e "$LAB_TMP_A/pvmd.$(id -u)" ] || fail "a pvmd was started despite the error"
# join a pvmd that runs as localhost: PvmIPLoopback with the same hint
lab_on A sh -c 'echo quit | timeout 20 pvm -nlocalhost' >/dev/null 2>&1
[ -e "$LAB_TMP_A/pvmd.$(id -u)" ] || fail "cannot start a pvmd in the lab"
lab_on A "$BIN/master" --join -n 2 --host pvmhostB small.txt </dev/null >m4.out 2>m4.err
rc=$?
lab_halt
[ $rc -ne 0 ] || fail "adding a host to a loopback pvmd succeeded"
grep -q "^master: error: cannot add host 'pvmhostB': the master's pvmd runs as 'localhost' (127.0.0.1): .*PvmIPLoopback.*/etc/hosts" m4.err ||
    { cat m4.err; fail "no loopback hint when joining a loopback pvmd"; }
say "loopback pitfall reported: $(grep '^master: error: ' m4.err | cut -c1-110)..."
lab_wait_empty 10 || fail "left behind: A: $(lab_pids A) B: $(lab_pids B)"

# ---- 4. a PE on the remote host dies: reported at once ----
mkfifo in7
lab_on A timeout 60 "$BIN/master" -n 4 --verbose --host pvmhostB --host . -o m7%d.png - \
    <in7 >m7.out 2>m7.err &
MPID=$!
exec 3>in7
cat small.txt >&3
wait_for_line 40 m7.err 'master: tid t' || { cat m7.err; fail "master did not start its PEs"; }
i=0
while [ ! -f m70.png ] && [ $i -lt 200 ]; do sleep 0.1; i=$((i + 1)); done
victim=$(sed -n 's/^master: pe 2 tid t[0-9a-f]* pid \([0-9]*\) host pvmhostB$/\1/p' m7.err)
case " $(lab_pids B | tr '\n' ' ') " in *" $victim "*) ;; *) fail "pe 2 (pid '$victim') is not on pvmhostB" ;; esac
kill -KILL "$victim"
sleep 0.5
printf 'rotate y 20\nrender\n' >&3
exec 3>&-
wait $MPID; rc=$?; MPID=
[ $rc -ne 0 ] && [ $rc -ne 124 ] || { cat m7.err; fail "killed remote pe: master exit $rc"; }
grep -q '^master: error: pe 2 (t[0-9a-f]*) exited during frame 2$' m7.err ||
    { cat m7.err; fail "the death of pe 2 on pvmhostB was not reported"; }
say "$(grep '^master: error: ' m7.err)"
lab_wait_empty 10 || fail "left behind: A: $(lab_pids A) B: $(lab_pids B)"

# ---- 6. shared memory stays on one host ----
# PE 0 on pvmhostB, PE 1 and the master on pvmhostA: every big payload
# (binary-swap and collect pieces, the 256x256 image) crosses hosts, so
# none goes through shared memory (each slave's --stats line says so),
# and the frames still match vprender
printf 'volume %s\nimage 256 256\nopacity scalar 0 0 50 0 120 0.5 255 0.9\nmax-ray-opacity 1.0\nrender s0.png\nrotate y 40\nrender s1.png\n' \
    "$vol" >shm.txt
(cd ref && "$BIN/vprender" --quiet ../shm.txt </dev/null) || fail "vprender failed"
lab_on A timeout 60 "$BIN/master" -n 2 --stats --balance-time 0 --host pvmhostB --host . \
    shm.txt </dev/null >m8.out 2>m8.err || { cat m8.err; fail "master across hosts failed"; }
[ "$(grep -c '^slave: pe [01]: shared memory: 0 payloads' m8.err)" -eq 2 ] ||
    { cat m8.err; fail "a payload went through shared memory across hosts"; }
for b in s0.png s1.png; do
    d=$(png_maxdiff "ref/$b" "$b" | awk '{print $2}')
    [ "$d" -le 1 ] || fail "$b across hosts differs from vprender by $d/255"
done
say "across hosts no payload took shared memory; frames within 1/255 of vprender"
lab_wait_empty 10 || fail "left behind: A: $(lab_pids A) B: $(lab_pids B)"

# ---- 5. someone else's machine: the master gives back the host it added ----
lab_on A sh -c 'echo quit | timeout 20 pvm -npvmhostA' >/dev/null 2>&1
[ -e "$LAB_TMP_A/pvmd.$(id -u)" ] || fail "cannot start a pvmd as pvmhostA"
mkdir m6
lab_on A timeout 60 "$BIN/master" --join -n 2 --host pvmhostB --host . -o m6/f%d.png small.txt \
    </dev/null >m6.out 2>m6.err || { cat m6.err; fail "master in a running machine failed"; }
grep -q '^master: 2 PEs on 2 hosts: pe 0 on pvmhostB, pe 1 on pvmhostA$' m6.err ||
    { cat m6.err; fail "PEs not on both hosts of a running machine"; }
conf=$(lab_on A sh -c 'echo conf | timeout 20 pvm' 2>/dev/null)
echo "$conf" | grep -q '^ *pvmhostA ' || fail "the machine's pvmd on pvmhostA is gone (conf: $conf)"
echo "$conf" | grep -q '^ *pvmhostB ' && fail "pvmhostB is still in the machine after the master ended"
i=0
while [ -n "$(lab_pids B)" ] && [ $i -lt 50 ]; do sleep 0.1; i=$((i + 1)); done
[ -z "$(lab_pids B)" ] || fail "left behind on pvmhostB: $(lab_pids B)"
say "a running machine keeps its pvmd; pvmhostB, added by the master, was deleted again"
lab_halt
lab_wait_empty 10 || fail "left behind: A: $(lab_pids A) B: $(lab_pids B)"
