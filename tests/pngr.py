# tests/pngr.py: the PNG reader of the integration tests (Python standard
# library only; imported with sys.path.insert(0, TOP/tests)).  Reads the
# PNGs the renderers write: 8-bit RGB or RGBA, not interlaced, any of
# the five row filters (PNG specification, section 9).
import struct
import zlib


def read(path):
    """(width, height, channels, pixels): pixels row by row from the top,
    channels bytes a pixel (3 or 4)."""
    d = open(path, 'rb').read()
    pos, idat, w, h, ch = 8, b'', 0, 0, 3
    while pos < len(d):
        n, kind = struct.unpack('>I4s', d[pos:pos + 8])
        body = d[pos + 8:pos + 8 + n]
        if kind == b'IHDR':
            w, h, _, ct = struct.unpack('>IIBB', body[:10])
            ch = 4 if ct == 6 else 3
        elif kind == b'IDAT':
            idat += body
        pos += 12 + n
    raw, out, stride = zlib.decompress(idat), bytearray(), w * ch
    prev = bytearray(stride)
    for y in range(h):
        f = raw[y * (stride + 1)]
        line = bytearray(raw[y * (stride + 1) + 1:(y + 1) * (stride + 1)])
        for i in range(stride):
            a = line[i - ch] if i >= ch else 0
            b, c = prev[i], (prev[i - ch] if i >= ch else 0)
            if f == 1:
                line[i] = (line[i] + a) & 255
            elif f == 2:
                line[i] = (line[i] + b) & 255
            elif f == 3:
                line[i] = (line[i] + (a + b) // 2) & 255
            elif f == 4:
                p = a + b - c
                pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
                pr = a if pa <= pb and pa <= pc else (b if pb <= pc else c)
                line[i] = (line[i] + pr) & 255
        out += line
        prev = line
    return w, h, ch, bytes(out)
