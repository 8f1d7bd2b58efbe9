/*
 * fuzz_pngz.c: our deflate encoder (common/pngz.c) on arbitrary bytes:
 * the first byte picks the pixel size (1..4), the next two the row
 * length (up to 40000, beyond the 32 KiB window too), the rest is the
 * input.  The stream must stay within pngz_bound and inflate with
 * libdeflate to the input, or the harness aborts.
 */
#include <libdeflate.h>
#include <stdlib.h>
#include <string.h>

#include "fuzz.h"
#include "pngz.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    static pngz *z;
    static struct libdeflate_decompressor *dz;
    size_t bpp, stride, n, cap, zlen, got = 0;
    unsigned char *out, *back;

    if (size < 3)
        return 0;
    if (z == NULL && (z = pngz_new()) == NULL)
        abort();
    if (dz == NULL && (dz = libdeflate_alloc_decompressor()) == NULL)
        abort();
    bpp = 1 + data[0] % 4;
    stride = bpp + (size_t)(data[1] | data[2] << 8) % 40000;
    data += 3;
    n = size - 3;
    cap = pngz_bound(n);
    out = malloc(cap);
    back = malloc(n + 1);
    if (out == NULL || back == NULL)
        abort();
    zlen = pngz_compress(z, out, cap, data, n, bpp, stride);
    if (zlen == 0 || zlen > cap
        || libdeflate_zlib_decompress(dz, out, zlen, back, n, &got)
        != LIBDEFLATE_SUCCESS || got != n || memcmp(back, data, n) != 0)
        abort();
    free(out);
    free(back);
    return 0;
}
