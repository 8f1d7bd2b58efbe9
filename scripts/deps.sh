#!/bin/sh
# scripts/deps.sh: install the Debian packages the project needs.
#
# Idempotent: checks each package with dpkg-query first, runs
# 'apt-get update' once only when something is missing, then installs
# just the missing ones.  When not root it prints the exact apt-get line
# instead and exits 1.  Called by the Makefile when a dependency is
# missing, and by .ci/run.
set -eu

# product: pvm pvm-dev libpng-dev zlib1g-dev pkg-config libmicrohttpd-dev
# (master --serve), libdeflate-dev (the PNG frames' compressor),
# libnifti2-dev (NIfTI headers and qform math),
# dpkg-dev (make deb: dpkg-shlibdeps; build-essential brings it too)
# tests and benchmarks only: libvolpack1-dev (the reference peer),
# gnuplot-nox (make accuracy), valgrind, iproute2 (the two-host test),
# chromium chromium-driver python3-selenium (the viewer's browser test
# and make bench-web), mricron-data (real MRI volumes in NIfTI for the
# tests and the README), python3-vtk9 xvfb xauth (VTK's CPU ray caster,
# offscreen under Xvfb, a peer on make accuracy's plot)
PKGS="pvm pvm-dev libpng-dev zlib1g-dev libdeflate-dev pkg-config libmicrohttpd-dev libnifti2-dev dpkg-dev gcc make libvolpack1-dev gnuplot-nox valgrind iproute2 chromium chromium-driver python3-selenium mricron-data python3-vtk9 xvfb xauth"
# 'deps.sh --fuzz' (make fuzz): clang and its libFuzzer runtime only
# (make check replays the fuzz corpus with gcc and needs neither)
if [ "${1:-}" = "--fuzz" ]; then
    PKGS="clang libclang-rt-14-dev"
    shift
fi

missing=""
for p in $PKGS; do
    st=$(dpkg-query -W -f='${Status}' "$p" 2>/dev/null || true)
    case "$st" in
        *"install ok installed"*) ;;
        *) missing="$missing $p" ;;
    esac
done

if [ -z "$missing" ]; then
    [ "${1:-}" = "-q" ] || echo "deps: all packages present"
    exit 0
fi

cmd="apt-get install -y --no-install-recommends$missing"
if [ "$(id -u)" != 0 ]; then
    echo "deps: missing Debian packages:$missing" >&2
    echo "deps: run as root:  apt-get update && $cmd" >&2
    exit 1
fi

echo "deps: installing:$missing"
export DEBIAN_FRONTEND=noninteractive
apt-get update -qq </dev/null
# shellcheck disable=SC2086
apt-get install -y -qq --no-install-recommends $missing </dev/null
echo "deps: done"
