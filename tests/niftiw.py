# tests/niftiw.py: the NIfTI-1 writer of the integration tests (Python
# standard library only; imported by t1010 and t2012 with
# sys.path.insert(0, TOP/tests)).  Field offsets from the NIfTI-1 header
# layout (nifti1.h): dim at 40, datatype/bitpix at 70, pixdim at 76,
# vox_offset/scl_slope/scl_inter at 108, xyzt_units at 123, qform_code/
# sform_code at 252, quatern_b..qoffset_z at 256, srow_x/y/z at 280,
# magic at 344.
import struct

T = {  # our name: (struct code, NRRD name, NIfTI datatype, MetaImage name)
    'int8': ('b', 'signed char', 256, 'MET_CHAR'),
    'uint8': ('B', 'uchar', 2, 'MET_UCHAR'),
    'int16': ('h', 'short', 4, 'MET_SHORT'),
    'uint16': ('H', 'ushort', 512, 'MET_USHORT'),
    'int32': ('i', 'int', 8, 'MET_INT'),
    'uint32': ('I', 'uint', 768, 'MET_UINT'),
    'float32': ('f', 'float', 16, 'MET_FLOAT'),
    'float64': ('d', 'double', 64, 'MET_DOUBLE'),
}


def pack(vals, code, be):
    return struct.pack(('>' if be else '<') + code * len(vals), *vals)


def nifti1(vals, t, be, dims, magic=b'n+1', off=352.0, slope=0.0,
           inter=0.0, sform=None, qform=None, qfac=1.0, units=0):
    """Header (352 bytes) and data of a NIfTI-1 volume of type t, x
    fastest.  sform: 3 rows of 4 (srow_x/y/z, sform_code 1); qform:
    (b, c, d, ox, oy, oz) with qfac (qform_code 1).  units: xyzt_units."""
    e = '>' if be else '<'
    code, dt = T[t][0], T[t][2]
    h = bytearray(352)
    struct.pack_into(e + 'i', h, 0, 348)
    struct.pack_into(e + '8h', h, 40, 3, dims[0], dims[1], dims[2], 1, 1, 1,
                     1)
    struct.pack_into(e + 'hh', h, 70, dt, 8 * struct.calcsize(code))
    struct.pack_into(e + '8f', h, 76, qfac, 1, 1, 1, 1, 1, 1, 1)
    struct.pack_into(e + 'fff', h, 108, off, slope, inter)
    h[123] = units
    struct.pack_into(e + 'hh', h, 252, 1 if qform else 0, 1 if sform else 0)
    if qform:
        struct.pack_into(e + '6f', h, 256, *qform)
    if sform:
        struct.pack_into(e + '12f', h, 280, *(sform[0] + sform[1] +
                                              sform[2]))
    h[344:348] = magic + b'\0'
    return bytes(h), pack(vals, code, be)
