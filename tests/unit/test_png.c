/*
 * test_png.c: common/png_out.h: the PNG writer (our chunk writer around
 * our encoder or libdeflate) against libpng's reader, an independent decoder that
 * checks every chunk's CRC, the zlib stream's Adler-32 and the filter
 * bytes.  Every colour type we write (grey, RGB, RGBA), sizes of one
 * pixel and odd widths, levels 0 (stored, filter None), 1 (our encoder,
 * pngz.c) and 2 and 9 (libdeflate's), the last three with the Up
 * filter: what libpng reads back equals, byte for byte, what was
 * written, also through one state kept across frames of changing size
 * (reserved ahead or not).  The float entry points quantise as
 * png_out_to_rgb8/rgba8 say; a bad channel count and an unwritable path
 * are refused naming the file.
 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include "png_out.h"
#include "tap.h"

/* Deterministic pixels with smooth runs (what the Up filter meets) and
 * noise (what it does not). */
static void fill(unsigned char *p, size_t n, unsigned seed)
{
    size_t i;

    for (i = 0; i < n; i++) {
        seed = seed * 1103515245u + 12345u;
        p[i] = (unsigned char)(i % 7 == 0 ? seed >> 16 : (i / 5) & 0xff);
    }
}

/* Read path back as RGBA; compare with pix of ch channels (grey
 * expanded to RGB, alpha 255 where there is none).  1 if equal. */
static int same_as_read(const char *path, int w, int h, int ch,
                        const unsigned char *pix, char *err, size_t errlen)
{
    unsigned char *got;
    int rw, rh, i, c, ok;

    if (png_in_read(path, &rw, &rh, &got, err, errlen) != 0)
        return 0;
    ok = rw == w && rh == h;
    for (i = 0; ok && i < w * h; i++) {
        for (c = 0; c < 3; c++)
            ok = ok && got[4 * i + c] == pix[ch * i + (ch == 1 ? 0 : c)];
        ok = ok && got[4 * i + 3] == (ch == 4 ? pix[4 * i + 3] : 255);
    }
    if (!ok)
        snprintf(err, errlen, "pixels or size differ");
    free(got);
    return ok;
}

int main(void)
{
    static const int sizes[][2] = { { 1, 1 }, { 7, 3 }, { 33, 17 },
                                    { 256, 64 } };
    static const int levels[] = { 0, 1, 2, 9 };
    static const int chans[] = { 1, 3, 4 };
    const char *dir = tap_tmpdir("test_png");
    char path[96], err[600];
    size_t si, li, ci;

    if (dir == NULL)
        return tap_done();
    snprintf(path, sizeof path, "%s/t.png", dir);
    for (li = 0; li < sizeof levels / sizeof levels[0]; li++) {
        png_out_level_set(levels[li]);
        for (si = 0; si < sizeof sizes / sizeof sizes[0]; si++)
            for (ci = 0; ci < sizeof chans / sizeof chans[0]; ci++) {
                int w = sizes[si][0], h = sizes[si][1], ch = chans[ci];
                size_t n = (size_t)w * (size_t)h * (size_t)ch;
                unsigned char *pix = malloc(n);
                int ok;
                err[0] = '\0';
                fill(pix, n, (unsigned)(w * 31 + ch));
                ok = png_out_write8(NULL, path, w, h, ch, pix, err, sizeof err) == 0
                    && same_as_read(path, w, h, ch, pix, err, sizeof err);
                tap_ok(ok, "level %d, %dx%d, %d channel(s): libpng reads "
                       "back what was written %s", levels[li], w, h, ch, err);
                free(pix);
            }
    }
    {   /* stored (level 0) is larger than level 1 on smooth pixels, and
         * a level outside 0..9 is refused */
        static unsigned char pix[64 * 64 * 3];
        struct stat s0, s1;
        memset(pix, 90, sizeof pix);
        png_out_level_set(0);
        png_out_write8(NULL, path, 64, 64, 3, pix, err, sizeof err);
        stat(path, &s0);
        png_out_level_set(1);
        png_out_write8(NULL, path, 64, 64, 3, pix, err, sizeof err);
        stat(path, &s1);
        tap_ok(s0.st_size > 64 * 64 * 3 && s1.st_size < 1000, "level 0 "
               "stores (%lld bytes > the pixels' %d), level 1 compresses "
               "a flat image to %lld bytes (< 1000)",
               (long long)s0.st_size, 64 * 64 * 3, (long long)s1.st_size);
        tap_ok(png_out_level_set(10) == -1 && png_out_level_set(-1) == -1,
               "levels outside 0..9 are refused");
    }
    {   /* the float entry point writes what png_out_to_rgb8/rgba8 say */
        float f[3 * 2 * 4] = {
            0.5f, 0.25f, 0, 0.5f,   1, 1, 1, 1,        0, 0, 0, 0,
            0.1f, 0.2f, 0.3f, 0.6f, 2, -1, 0.5f, 1,    0, 0, 0.4f, 0.4f,
        };
        static const float bg[3] = { 0.2f, 0.4f, 1 };
        unsigned char want[3 * 2 * 4];
        png_out_to_rgb8(want, f, 6, bg);
        tap_ok(png_out_write(NULL, path, 3, 2, f, bg, 0, err, sizeof err) == 0
               && same_as_read(path, 3, 2, 3, want, err, sizeof err),
               "float RGB over a background: as png_out_to_rgb8 %s", err);
        tap_ok(want[0] == 153 && want[1] == 115 && want[2] == 128,
               "0.5 premultiplied over (0.2, 0.4, 1) at alpha 0.5: "
               "(153, 115, 128), got (%d, %d, %d)", want[0], want[1],
               want[2]);
        png_out_to_rgba8(want, f, 6);
        tap_ok(png_out_write(NULL, path, 3, 2, f, NULL, 1, err, sizeof err) == 0
               && same_as_read(path, 3, 2, 4, want, err, sizeof err),
               "float RGBA: as png_out_to_rgba8 %s", err);
        tap_ok(want[0] == 255 && want[1] == 128 && want[3] == 128
               && want[8] == 0 && want[11] == 0,
               "un-premultiplied: (0.5, 0.25, 0, 0.5) -> (255, 128, 0, 128),"
               " alpha 0 -> 0; got (%d, %d, %d, %d)", want[0], want[1],
               want[2], want[3]);
    }
    {   /* one state kept across frames, as the master's writer keeps it:
         * frames that grow, shrink, change channels and level (its
         * buffers and compressor reused or replaced) each read back as
         * written; and a float frame through the same state */
        static const int seq[][4] = { { 33, 17, 3, 1 }, { 256, 64, 4, 1 },
                                      { 7, 3, 1, 1 }, { 256, 64, 3, 9 },
                                      { 300, 70, 4, 0 }, { 1, 1, 3, 1 } };
        png_out *po = png_out_new();
        size_t k;
        int all = po != NULL;
        png_out_level_set(1);
        tap_ok(po && png_out_reserve(po, 256, 64, 4) == 0
               && png_out_reserve(po, 0, 64, 4) == -1
               && png_out_reserve(po, 8, 8, 2 + 3) == -1,
               "png_out_reserve readies a 256x64 RGBA state and refuses "
               "0x64 and 5 channels");
        for (k = 0; all && k < sizeof seq / sizeof seq[0]; k++) {
            int w = seq[k][0], h = seq[k][1], ch = seq[k][2];
            size_t n = (size_t)w * (size_t)h * (size_t)ch;
            unsigned char *pix = malloc(n);
            err[0] = '\0';
            fill(pix, n, (unsigned)(k + 5));
            png_out_level_set(seq[k][3]);
            all = pix && png_out_write8(po, path, w, h, ch, pix, err,
                                        sizeof err) == 0
                && same_as_read(path, w, h, ch, pix, err, sizeof err);
            free(pix);
        }
        tap_ok(all, "one state across %zu frames of changing size, "
               "channels and level: each reads back as written %s", k, err);
        {
            float f[4 * 3] = { 0.5f, 0.25f, 0, 0.5f, 1, 1, 1, 1, 0, 0, 0, 0 };
            unsigned char want[4 * 3];
            png_out_to_rgba8(want, f, 3);
            tap_ok(png_out_write(po, path, 3, 1, f, NULL, 1, err,
                                 sizeof err) == 0
                   && same_as_read(path, 3, 1, 4, want, err, sizeof err),
                   "a float frame through the kept state %s", err);
        }
        png_out_level_set(1);
        png_out_free(po);
    }
    {
        unsigned char px[4] = { 1, 2, 3, 4 };
        char bad[128];
        tap_ok(png_out_write8(NULL, path, 1, 1, 2, px, err, sizeof err) == -1
               && strstr(err, "2 channels") && strstr(err, path),
               "2 channels refused: %s", err);
        snprintf(bad, sizeof bad, "%s/no/such/dir/x.png", dir);
        tap_ok(png_out_write8(NULL, bad, 1, 1, 3, px, err, sizeof err) == -1
               && strstr(err, bad) != NULL,
               "an unwritable path is refused naming it: %s", err);
        tap_ok(png_out_write8(NULL, path, 0, 1, 3, px, err, sizeof err) == -1
               && strstr(err, "0x1") != NULL, "a 0x1 image is refused: %s",
               err);
    }
    return tap_done();
}
