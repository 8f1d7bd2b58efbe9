/*
 * test_pngz.c: common/pngz.h, our deflate encoder, against two
 * independent inflaters, zlib's (uncompress) and libdeflate's: what
 * either reads back equals the input byte for byte, on rendered frames
 * (the committed PNGs in tests/data, Up-filtered as png_out.c does) and
 * on a fuzz of random inputs of every kind the encoder meets or could
 * (noise that it must store, runs, flat and smooth rows, frequencies
 * skewed so far that Huffman codes must be cut to 15 bits, tiny and
 * 1-pixel inputs, rows wider than the 32 KiB window), with a stream no
 * larger than pngz_bound.  Also: frames compress (dynamic blocks pay),
 * noise is stored (no larger than its bound), bad arguments are refused.
 */
#include <libdeflate.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <zlib.h>

#include "png_out.h"
#include "pngz.h"
#include "tap.h"

static unsigned rng = 12345;
static unsigned rnd(void)
{
    rng = rng * 1103515245u + 12345u;
    return rng >> 8;
}

/* Compress in with (bpp, stride) and inflate with both; 1 if both give
 * in back and the stream is within its bound.  *zlen gets its length. */
static int round_trip(pngz *z, struct libdeflate_decompressor *dz,
                      const unsigned char *in, size_t n, size_t bpp,
                      size_t stride, size_t *zlen, char *why, size_t whylen)
{
    size_t cap = pngz_bound(n), got = 0;
    unsigned char *out = malloc(cap), *back = malloc(n + 1);
    uLongf zl = (uLongf)(n + 1);
    int ok = 0, zrc;

    *zlen = 0;
    if (out == NULL || back == NULL) {
        snprintf(why, whylen, "out of memory");
        goto out;
    }
    *zlen = pngz_compress(z, out, cap, in, n, bpp, stride);
    if (*zlen == 0 || *zlen > cap) {
        snprintf(why, whylen, "compress gave %zu (bound %zu)", *zlen, cap);
        goto out;
    }
    zrc = uncompress(back, &zl, out, (uLong)*zlen);
    if (zrc != Z_OK || zl != n || memcmp(back, in, n) != 0) {
        snprintf(why, whylen, "zlib: rc %d, %lu of %zu bytes%s", zrc,
                 (unsigned long)zl, n, zrc == Z_OK && zl == n
                 ? ", bytes differ" : "");
        goto out;
    }
    memset(back, 0, n);
    if (libdeflate_zlib_decompress(dz, out, *zlen, back, n, &got)
        != LIBDEFLATE_SUCCESS || got != n || memcmp(back, in, n) != 0) {
        snprintf(why, whylen, "libdeflate: %zu of %zu bytes", got, n);
        goto out;
    }
    ok = 1;
out:
    free(out);
    free(back);
    return ok;
}

/* The Up filter over h rows of w pixels of ch channels, as png_out.c
 * writes them: a filter byte 2 and each byte minus the one above. */
static unsigned char *up_filter(const unsigned char *pix, int w, int h,
                                int ch, size_t *n)
{
    size_t rowlen = (size_t)w * (size_t)ch, i;
    unsigned char *raw = malloc((rowlen + 1) * (size_t)h);
    int y;

    *n = (rowlen + 1) * (size_t)h;
    for (y = 0; raw && y < h; y++) {
        unsigned char *r = raw + (size_t)y * (rowlen + 1);
        const unsigned char *c = pix + (size_t)y * rowlen;
        r[0] = 2;
        for (i = 0; i < rowlen; i++)
            r[1 + i] = (unsigned char)(c[i] - (y ? c[i - rowlen] : 0));
    }
    return raw;
}

/* One random input of kind k into buf[0..n). */
static void make_input(unsigned char *buf, size_t n, int k)
{
    size_t i = 0;

    switch (k) {
    case 0:                             /* noise */
        for (i = 0; i < n; i++)
            buf[i] = (unsigned char)rnd();
        break;
    case 1:                             /* flat */
        memset(buf, (int)(rnd() & 0xff), n);
        break;
    case 2:                             /* runs of random bytes */
        while (i < n) {
            size_t r = 1 + rnd() % 600, v = rnd() & 0xff;
            while (r-- > 0 && i < n)
                buf[i++] = (unsigned char)v;
        }
        break;
    case 3:                             /* small values, mostly zero */
        for (i = 0; i < n; i++)
            buf[i] = rnd() % 4 ? 0 : (unsigned char)(rnd() % 5 - 2);
        break;
    case 4: {                           /* a skewed alphabet: symbol s
                                         * about twice as often as s+1 */
        for (i = 0; i < n; i++) {
            unsigned r = rnd() & 0xffffff, s = 0;
            while (s < 40 && (r & 1)) {
                r >>= 1;
                s++;
            }
            buf[i] = (unsigned char)(s * 5);
        }
        break;
    }
    default:                            /* pieces of the kinds above */
        while (i < n) {
            size_t r = 1 + rnd() % 5000;
            if (r > n - i)
                r = n - i;
            make_input(buf + i, r, (int)(rnd() % 5));
            i += r;
        }
        break;
    }
}

int main(void)
{
    static const char *frames[] = { "tests/data/ch2-front.png",
                                    "tests/data/viewer.png" };
    struct libdeflate_decompressor *dz = libdeflate_alloc_decompressor();
    pngz *z = pngz_new();
    char why[200];
    size_t f, zlen;
    int it, bad;

    if (z == NULL || dz == NULL) {
        tap_ok(0, "out of memory");
        return tap_done();
    }
    for (f = 0; f < sizeof frames / sizeof frames[0]; f++) {
        unsigned char *rgba, *pix, *raw;
        char err[600];
        int w, h, ch, ok;
        size_t n, i;
        if (png_in_read(frames[f], &w, &h, &rgba, err, sizeof err) != 0) {
            tap_ok(0, "%s", err);
            continue;
        }
        for (ch = 3; ch <= 4; ch++) {
            pix = malloc((size_t)w * h * ch);
            for (i = 0; i < (size_t)w * h; i++)
                memcpy(pix + i * ch, rgba + 4 * i, (size_t)ch);
            raw = up_filter(pix, w, h, ch, &n);
            why[0] = '\0';
            ok = round_trip(z, dz, raw, n, (size_t)ch, (size_t)w * ch + 1,
                            &zlen, why, sizeof why);
            tap_ok(ok,
                   "%s as %s, Up-filtered: zlib and libdeflate read it back "
                   "%s", frames[f], ch == 3 ? "RGB" : "RGBA", why);
            tap_ok(ok && zlen < n / 2, "%s as %s: %zu bytes of %zu (below "
                   "a half)", frames[f], ch == 3 ? "RGB" : "RGBA", zlen, n);
            free(raw);
            free(pix);
        }
        free(rgba);
    }

    /* the fuzz: 400 inputs of every kind, size, pixel and row length */
    bad = 0;
    why[0] = '\0';
    for (it = 0; it < 400 && !bad; it++) {
        int k = it % 6;
        size_t n = it < 40 ? (size_t)it % 9 + 1 : 1 + rnd() % (it % 10 == 0
                                                              ? 300000 : 20000);
        size_t bpp = 1 + rnd() % 4, stride = bpp + rnd() % 3000;
        unsigned char *buf = malloc(n);
        if (it % 50 == 7)
            stride = 32768 + rnd() % 5000;   /* beyond the window */
        make_input(buf, n, k);
        if (!round_trip(z, dz, buf, n, bpp, stride, &zlen, why, sizeof why)) {
            bad = 1;
            tap_diag("input %d: kind %d, %zu bytes, bpp %zu, stride %zu",
                     it, k, n, bpp, stride);
        }
        free(buf);
    }
    tap_ok(!bad, "%d random inputs (noise, flat, runs, small values, skewed "
           "frequencies, mixtures; 1 byte to 300 KB; rows past the window) "
           "read back by zlib and libdeflate %s", it, why);

    {   /* noise is stored: no larger than its bound; flat runs shrink */
        size_t n = 200000;
        unsigned char *buf = malloc(n);
        int ok;
        make_input(buf, n, 0);
        ok = round_trip(z, dz, buf, n, 3, 1537, &zlen, why, sizeof why);
        tap_ok(ok && zlen <= pngz_bound(n) && zlen > n,
               "noise: %zu bytes for %zu, stored (bound %zu) %s", zlen, n,
               pngz_bound(n), why);
        memset(buf, 0, n);
        ok = round_trip(z, dz, buf, n, 3, 1537, &zlen, why, sizeof why);
        tap_ok(ok && zlen < 1000, "zeros: %zu bytes for %zu (< 1000) %s", zlen,
               n, why);
        {
            unsigned char *out = malloc(pngz_bound(n));
            tap_ok(pngz_compress(z, out, 10, buf, n, 3, 1537) == 0
                   && pngz_compress(z, out, pngz_bound(n), buf, 100, 0, 10)
                   == 0 && pngz_compress(z, out, pngz_bound(n), buf, 100, 11,
                                         10) == 0,
                   "a short output, bpp 0 and bpp above the stride are "
                   "refused");
            free(out);
        }
        free(buf);
    }
    pngz_free(z);
    libdeflate_free_decompressor(dz);
    return tap_done();
}
