#!/bin/sh
# t1010: every stored type (int8 .. float64), both byte orders, in raw,
# NRRD, NIfTI-1 (.nii, .hdr/.img), NIfTI-2 (.nii.gz) and MetaImage (.mha,
# .mhd, zlib .mha) renders through bin/vprender the same image as the same
# values in a float32 NRRD, within 1/255 per channel; so does a NIfTI
# int16 with scl_slope/scl_inter (stored 2v + 40, slope 0.5, inter -20)
# and signed data with a transfer function over negative values.  The
# files come from a small writer in Python (standard library only;
# the NIfTI-1 part is tests/niftiw.py).
. "$(dirname "$0")/../lib.sh"
command -v python3 >/dev/null 2>&1 || skip_all "python3 is not installed"
TESTS=$TOP/tests python3 - <<'EOF' || fail "the file writer failed"
import struct, gzip, zlib, math, os, sys
sys.path.insert(0, os.environ['TESTS'])
import niftiw
from niftiw import T, pack
N = 20
def ball(off):
    # a smooth ball, values 0..100 (integers: every type holds them)
    v = []
    for z in range(N):
        for y in range(N):
            for x in range(N):
                r = math.sqrt((x - 9.5) ** 2 + (y - 8.7) ** 2 + (z - 10.2) ** 2)
                v.append(int(max(0, min(100, 100 * (8.5 - r) / 3.0))) + off)
    return v
def nrrd(path, vals, t, be):
    code, name = T[t][0], T[t][1]
    with open(path, 'wb') as f:
        f.write(('NRRD0004\ntype: %s\ndimension: 3\nsizes: %d %d %d\n'
                 'endian: %s\nencoding: raw\n\n' % (name, N, N, N,
                 'big' if be else 'little')).encode())
        f.write(pack(vals, code, be))
def nifti1(vals, t, be, **kw):
    return niftiw.nifti1(vals, t, be, (N, N, N), **kw)
def nifti2(vals, t, be):
    e = '>' if be else '<'
    code, dt = T[t][0], T[t][2]
    h = bytearray(544)
    struct.pack_into(e + 'i', h, 0, 540)
    h[4:12] = b'n+2\0\r\n\x1a\n'
    struct.pack_into(e + 'hh', h, 12, dt, 8 * struct.calcsize(code))
    struct.pack_into(e + '8q', h, 16, 3, N, N, N, 1, 1, 1, 1)
    struct.pack_into(e + '8d', h, 104, 1, 1, 1, 1, 1, 1, 1, 1)
    struct.pack_into(e + 'q', h, 168, 544)
    return bytes(h) + pack(vals, code, be)
def meta(path, vals, t, be, local=True, comp=False):
    code, name = T[t][0], T[t][3]
    data = pack(vals, code, be)
    if comp:
        data = zlib.compress(data)
    hdr = ('ObjectType = Image\nNDims = 3\nDimSize = %d %d %d\n'
           'ElementType = %s\nBinaryDataByteOrderMSB = %s\n%s'
           'ElementDataFile = %s\n' % (N, N, N, name, 'True' if be else
           'False', 'CompressedData = True\nCompressedDataSize = %d\n'
           % len(data) if comp else '', 'LOCAL' if local else
           path + '.raw')).encode()
    with open(path, 'wb') as f:
        f.write(hdr + (data if local else b''))
    if not local:
        open(path + '.raw', 'wb').write(data)
scenes = open('cases.txt', 'w')
for signed in (0, 1):
    vals = ball(-50 if signed else 0)
    nrrd('ref%d.nrrd' % signed, vals, 'float32', 0)
    for t in T:
        if signed and t.startswith('u'):
            continue
        for be in (0, 1):
            b = '%s_%d_%d' % (t, be, signed)
            open(b + '.raw', 'wb').write(b'SKIPSKIP' + pack(vals, T[t][0], be))
            scenes.write('%d raw %s.raw raw %d %d %d %s %s 8\n' %
                         (signed, b, N, N, N, t, 'be' if be else 'le'))
            nrrd(b + '.nrrd', vals, t, be)
            h, d = nifti1(vals, t, be)
            open(b + '.nii', 'wb').write(h + d)
            gzip.open(b + '.nii.gz', 'wb').write(nifti2(vals, t, be))
            h, d = nifti1(vals, t, be, magic=b'ni1', off=0.0)
            open(b + '.hdr', 'wb').write(h[:348])
            open(b + '.img', 'wb').write(d)
            meta(b + '.mha', vals, t, be)
            meta(b + '.mhd', vals, t, be, local=False)
            meta(b + '_z.mha', vals, t, be, comp=True)
            for ext in ('nrrd', 'nii', 'nii.gz', 'hdr', 'mha', 'mhd',
                        'z.mha'):
                name = b + ('_z.mha' if ext == 'z.mha' else '.' + ext)
                scenes.write('%d %s %s\n' % (signed, ext, name))
# rescaled: stored 2v + 40 as int16, scl_slope 0.5, scl_inter -20
vals = ball(0)
h, d = nifti1([2 * v + 40 for v in vals], 'int16', 1, slope=0.5, inter=-20.0)
open('scl.nii', 'wb').write(h + d)
scenes.write('0 scl scl.nii\n')
EOF
# one vprender run renders every case (a 'volume' line, then 'render')
awk '{ tf = $1 ? "-50 0 50 0.9" : "0 0 100 0.9"
       printf "volume %s\nopacity scalar %s\nrender c%d.png\n", \
              substr($0, index($0, $3)), tf, NR }' cases.txt >body.scene
{ printf 'image 48 48\nshading phong 0.3 0.6 0.3 10\nrotate y 30\nrotate x -25\n'
  printf 'volume ref0.nrrd\nopacity scalar 0 0 100 0.9\nrender ref0.png\n'
  printf 'volume ref1.nrrd\nopacity scalar -50 0 50 0.9\nrender ref1.png\n'
  cat body.scene; } >all.scene
"$BIN/vprender" --quiet all.scene </dev/null 2>err.txt ||
    { cat err.txt; fail "vprender failed"; }
TESTS=$TOP/tests python3 - <<'EOF' || fail "images differ (above)"
import os, sys
sys.path.insert(0, os.environ['TESTS'])
import pngr
def png(path):
    return pngr.read(path)[3]
ref = [png('ref0.png'), png('ref1.png')]
for r in ref:
    lit = sum(1 for i in range(0, len(r), 3) if r[i] > 20)
    if lit < 300:
        print('FAIL: the float32 reference shows only %d lit pixels' % lit)
        sys.exit(1)
bad = 0
cases = open('cases.txt').read().split('\n')[:-1]
for k, line in enumerate(cases, 1):
    signed, kind, name = line.split(' ', 2)
    img = png('c%d.png' % k)
    d = max(abs(x - y) for x, y in zip(img, ref[int(signed)]))
    if d > 1 or len(img) != len(ref[0]):
        print("FAIL: '%s' (%s) differs from its float32 copy by %d/255"
              % (name, kind, d))
        bad += 1
if len(cases) < 161:
    print('FAIL: only %d cases' % len(cases))
    bad += 1
print('# %d files (8 types x 2 byte orders x 8 layouts, signed and '
      'rescaled) match their float32 copy within 1/255' % len(cases))
sys.exit(1 if bad else 0)
EOF
