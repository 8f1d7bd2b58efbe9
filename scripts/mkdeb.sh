#!/bin/sh
# scripts/mkdeb.sh (make deb): turn the tree 'make install DESTDIR=ROOT
# PREFIX=/usr' wrote into a Debian package with dpkg-deb.  ROOT must be
# WORK/debian/pvr (dpkg-shlibdeps computes Depends from the binaries
# there and wants debian/control beside it).  Adds what only a package
# may add: the link /usr/lib/pvm3/bin/$PVM_ARCH/pvr-master in PVM's
# executable search path (the pvm console's 'spawn -> pvr-master').
#
#   VERSION=V PVM_ARCH=A sh scripts/mkdeb.sh WORK/debian/pvr OUTDIR
set -eu
root=$1 out=$2
work=$(cd "$root/../.." && pwd)
root=$work/debian/pvr
: "${VERSION:?}" "${PVM_ARCH:=LINUX64}"
for t in dpkg-deb dpkg-shlibdeps; do
    command -v $t >/dev/null 2>&1 || { echo "mkdeb: $t not found (apt-get install dpkg-dev)" >&2; exit 1; }
done
arch=$(dpkg --print-architecture)

# Debian's layout: stripped programs, gzipped manual pages, the licence
# as copyright
for f in "$root"/usr/bin/* "$root"/usr/libexec/pvr/*; do
    strip --strip-unneeded --remove-section=.comment "$f"
done
find "$root/usr/share/man" -type f -name '*.[1-9]' -exec gzip -9n {} +
mv "$root/usr/share/doc/pvr/LICENSE" "$root/usr/share/doc/pvr/copyright"
mkdir -p "$root/usr/lib/pvm3/bin/$PVM_ARCH"
ln -s /usr/bin/pvr-master "$root/usr/lib/pvm3/bin/$PVM_ARCH/pvr-master"

printf 'Source: pvr\n\nPackage: pvr\nArchitecture: any\n' >"$work/debian/control"
deps=$(cd "$work" && dpkg-shlibdeps -O -e debian/pvr/usr/bin/pvr-master \
        -e debian/pvr/usr/bin/pvr-render -e debian/pvr/usr/libexec/pvr/pvr-slave \
       | sed -n 's/^shlibs:Depends=//p')
mkdir -p "$root/DEBIAN"
cat >"$root/DEBIAN/control" <<EOC
Package: pvr
Version: $VERSION
Architecture: $arch
Maintainer: pvr authors <pvr@localhost>
Installed-Size: $(du -sk --exclude=DEBIAN "$root" | cut -f1)
Depends: $deps, pvm
Section: science
Priority: optional
Description: parallel shear-warp volume renderer over PVM3
 pvr-master renders scalar volumes (NIfTI, NRRD, MetaImage, VolPack .den,
 raw) with slaves in a private PVM virtual machine, binary-swap
 compositing and PNG frames; pvr-render is the single-process renderer.
 The scene language is described in pvr-scene(5).
EOC
(cd "$root" && find . -path ./DEBIAN -prune -o -type f -print | sed 's|^\./||' \
    | sort | xargs md5sum) >"$root/DEBIAN/md5sums"
mkdir -p "$out"
deb=$out/pvr_${VERSION}_$arch.deb
dpkg-deb --root-owner-group -Zxz --build "$root" "$deb" >/dev/null
echo "mkdeb: $deb"
