/*
 * png_out.c: PNG writing (our chunk writer around our deflate encoder,
 * pngz.c, or libdeflate's zlib compressor) and reading (libpng; the
 * only file that includes png.h).
 * See png_out.h.
 */
#include "png_out.h"
#include "outfile.h"
#include "pngz.h"

#include <errno.h>
#include <libdeflate.h>
#include <png.h>
#include <setjmp.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

static unsigned char to8(float v)
{
    if (!(v > 0.0f))        /* also catches NaN */
        return 0;
    if (v >= 1.0f)
        return 255;
    return (unsigned char)(v * 255.0f + 0.5f);
}

void png_out_to_rgb8(unsigned char *out, const float *rgba, size_t npix,
                     const float bg[3])
{
    static const float black[3] = {0, 0, 0};
    size_t i;
    if (!bg)
        bg = black;
    for (i = 0; i < npix; i++) {
        const float *p = rgba + 4 * i;
        float t = 1.0f - p[3];
        out[3 * i + 0] = to8(p[0] + t * bg[0]);
        out[3 * i + 1] = to8(p[1] + t * bg[1]);
        out[3 * i + 2] = to8(p[2] + t * bg[2]);
    }
}

struct png_err {
    char msg[200];
};

static void on_png_error(png_structp png, png_const_charp text)
{
    struct png_err *e = png_get_error_ptr(png);
    snprintf(e->msg, sizeof e->msg, "%s", text);
    png_longjmp(png, 1);
}

static void on_png_warning(png_structp png, png_const_charp text)
{
    (void)png;
    (void)text;
}

/* compression level of every PNG written after png_out_level_set
 * (process-wide; set it before any writer thread starts) */
static int png_level = 1;

int png_out_level_set(int level)
{
    if (level < 0 || level > 9)
        return -1;
    png_level = level;
    return 0;
}

static void put_be32(unsigned char *p, uint32_t v)
{
    p[0] = (unsigned char)(v >> 24);
    p[1] = (unsigned char)(v >> 16);
    p[2] = (unsigned char)(v >> 8);
    p[3] = (unsigned char)v;
}

/* One PNG chunk: length, type, data, CRC-32 of type and data. */
static int put_chunk(FILE *f, const char *type, const unsigned char *data,
                     size_t n)
{
    unsigned char head[8], crc[4];
    uint32_t c;

    put_be32(head, (uint32_t)n);
    memcpy(head + 4, type, 4);
    c = (uint32_t)libdeflate_crc32(0, head + 4, 4);
    if (n > 0)
        c = (uint32_t)libdeflate_crc32(c, data, n);
    put_be32(crc, c);
    if (fwrite(head, 1, 8, f) != 8 || (n > 0 && fwrite(data, 1, n, f) != n)
        || fwrite(crc, 1, 4, f) != 4)
        return -1;
    return 0;
}

/* What a writer keeps across frames: the filtered rows, the zlib
 * stream, the 8-bit pixels of a float frame and the compressor, each
 * grown to the largest frame seen and then reused.  Allocating them for
 * every frame made each write touch fresh pages (the first write of a
 * run cost twice the CPU of later ones) and, at 1024^2, copy them. */
struct png_out {
    unsigned char *raw, *z, *pix;
    size_t raw_cap, z_cap, pix_cap;
    pngz *pz;                   /* level 1 */
    struct libdeflate_compressor *cz;   /* levels 0 and 2..9 */
    int cz_level;               /* the level cz was made for */
};

png_out *png_out_new(void)
{
    return calloc(1, sizeof(png_out));
}

void png_out_free(png_out *po)
{
    if (po == NULL)
        return;
    pngz_free(po->pz);
    libdeflate_free_compressor(po->cz);
    free(po->raw);
    free(po->z);
    free(po->pix);
    free(po);
}

/* Make *buf hold at least n bytes (its old contents are not kept).
 * Returns 0 or -1. */
static int grow(unsigned char **buf, size_t *cap, size_t n)
{
    unsigned char *p;

    if (n <= *cap)
        return 0;
    p = malloc(n);
    if (p == NULL)
        return -1;
    free(*buf);
    *buf = p;
    *cap = n;
    return 0;
}

/* Make po's compressor for the current level; the stream's bound for
 * rawlen bytes in *cap.  Returns 0 or -1 (out of memory). */
static int compressor_get(png_out *po, size_t rawlen, size_t *cap)
{
    if (png_level == 1) {
        if (po->pz == NULL && (po->pz = pngz_new()) == NULL)
            return -1;
        *cap = pngz_bound(rawlen);
        return 0;
    }
    if (po->cz == NULL || po->cz_level != png_level) {
        libdeflate_free_compressor(po->cz);
        po->cz = libdeflate_alloc_compressor(png_level);
        po->cz_level = png_level;
        if (po->cz == NULL)
            return -1;
    }
    *cap = libdeflate_zlib_compress_bound(po->cz, rawlen);
    return 0;
}

int png_out_reserve(png_out *po, int w, int h, int channels)
{
    size_t rawlen = ((size_t)w * (size_t)channels + 1) * (size_t)h, cap;

    if (w < 1 || h < 1 || channels < 1 || channels > 4
        || compressor_get(po, rawlen, &cap) != 0
        || grow(&po->raw, &po->raw_cap, rawlen) != 0
        || grow(&po->z, &po->z_cap, cap) != 0)
        return -1;
    memset(po->raw, 0, po->raw_cap);
    memset(po->z, 0, po->z_cap);
    return 0;
}

/* Rows of 8-bit pixels with `channels` channels written to path through
 * outfile.c (a temporary file renamed into place, or in place for a
 * device or FIFO) as a PNG: IHDR, the zlib stream in IDAT chunks, IEND.
 *
 * Our own chunk writer (libpng stays the reader) around one of two
 * compressors, by level (README, "PNG frames": measured on orbit frames
 * in turns by CPU time, tests/bench/bench_png.c):
 *   1     our encoder (pngz.c), the default: 0.36-0.72x the CPU of
 *         libdeflate's level 1 on orbit frames (grey and colour, RGB
 *         and RGBA, 512^2 and 1024^2), -3 % to +18 % of its size;
 *   2..9  libdeflate's levels, smaller and slower;
 *   0     libdeflate's stored blocks and the filter None.
 * Levels 1..9 use the Up filter (measured against None, Sub, Paeth and
 * all five with zlib: as fast as Sub, 9-15 % smaller; Paeth 20 %
 * slower). */
static int write_rows(png_out *po, const char *path, int w, int h,
                      int channels, const unsigned char *pix, char *err,
                      size_t errlen)
{
    size_t rowlen = (size_t)w * (size_t)channels, stride = rowlen + 1;
    size_t rawlen = stride * (size_t)h, cap, zlen, off, i;
    unsigned char ihdr[13];
    outfile of;
    FILE *f;
    int y;

    if (compressor_get(po, rawlen, &cap) != 0
        || grow(&po->raw, &po->raw_cap, rawlen) != 0
        || grow(&po->z, &po->z_cap, cap) != 0)
        goto out_nomem;
    for (y = 0; y < h; y++) {
        unsigned char *r = po->raw + (size_t)y * stride;
        const unsigned char *cur = pix + (size_t)y * rowlen;
        if (png_level == 0 || y == 0) {
            /* filter None; Up of the first row equals None */
            r[0] = png_level == 0 ? 0 : 2;
            memcpy(r + 1, cur, rowlen);
        } else {
            const unsigned char *up = cur - rowlen;
            r[0] = 2;
            for (i = 0; i < rowlen; i++)
                r[1 + i] = (unsigned char)(cur[i] - up[i]);
        }
    }
    if (png_level == 1)
        zlen = pngz_compress(po->pz, po->z, cap, po->raw, rawlen,
                             (size_t)channels, stride);
    else
        zlen = libdeflate_zlib_compress(po->cz, po->raw, rawlen, po->z, cap);
    if (zlen == 0) {
        snprintf(err, errlen, "cannot write '%s': the compressor's output "
                 "exceeded its own bound (%zu bytes)", path, cap);
        return -1;
    }

    if (outfile_open(&of, &f, path, err, errlen) != 0)
        return -1;
    put_be32(ihdr, (uint32_t)w);
    put_be32(ihdr + 4, (uint32_t)h);
    ihdr[8] = 8;                /* bit depth */
    ihdr[9] = channels == 4 ? 6 : channels == 3 ? 2 : 0;   /* colour type */
    ihdr[10] = ihdr[11] = ihdr[12] = 0;   /* deflate, adaptive, no interlace */
    if (fwrite("\x89PNG\r\n\x1a\n", 1, 8, f) != 8
        || put_chunk(f, "IHDR", ihdr, sizeof ihdr) != 0)
        goto out_io;
    /* IDAT chunks of at most 1 GiB (a chunk's length is below 2^31) */
    for (off = 0; off < zlen; off += 1u << 30) {
        size_t n = zlen - off < (1u << 30) ? zlen - off : (1u << 30);
        if (put_chunk(f, "IDAT", po->z + off, n) != 0)
            goto out_io;
    }
    if (put_chunk(f, "IEND", NULL, 0) != 0)
        goto out_io;
    return outfile_commit(&of, f, err, errlen);

out_io:
    snprintf(err, errlen, "cannot write '%s': %s", path, strerror(errno));
    outfile_abort(&of, f);
    return -1;
out_nomem:
    snprintf(err, errlen, "cannot write '%s': out of memory", path);
    return -1;
}

/* write_rows through po, or through a state of its own when po is NULL */
static int write_with(png_out *po, const char *path, int w, int h,
                      int channels, const unsigned char *pix, char *err,
                      size_t errlen)
{
    png_out *own = po ? NULL : png_out_new();
    int rc;

    if (po == NULL && own == NULL) {
        snprintf(err, errlen, "cannot write '%s': out of memory", path);
        return -1;
    }
    rc = write_rows(po ? po : own, path, w, h, channels, pix, err, errlen);
    png_out_free(own);
    return rc;
}

void png_out_to_rgba8(unsigned char *out, const float *rgba, size_t npix)
{
    size_t i;

    for (i = 0; i < npix; i++) {
        const float *p = rgba + 4 * i;
        float a = p[3];
        float inv = a > 1e-7f ? 1.0f / a : 0.0f;
        out[4 * i + 0] = to8(p[0] * inv);
        out[4 * i + 1] = to8(p[1] * inv);
        out[4 * i + 2] = to8(p[2] * inv);
        out[4 * i + 3] = to8(a);
    }
}

/* w x h at least 1x1, else -1 with err naming path */
static int size_check(const char *path, int w, int h, char *err,
                      size_t errlen)
{
    if (w >= 1 && h >= 1)
        return 0;
    snprintf(err, errlen, "cannot write '%s': image size %dx%d (expected "
             "at least 1x1)", path, w, h);
    return -1;
}

int png_out_write8(png_out *po, const char *path, int w, int h,
                   int channels, const unsigned char *pix, char *err,
                   size_t errlen)
{
    if (size_check(path, w, h, err, errlen) != 0)
        return -1;
    if (channels != 1 && channels != 3 && channels != 4) {
        snprintf(err, errlen, "cannot write '%s': %d channels (expected 1, "
                 "3 or 4)", path, channels);
        return -1;
    }
    return write_with(po, path, w, h, channels, pix, err, errlen);
}

int png_out_write(png_out *po, const char *path, int w, int h,
                  const float *rgba, const float bg[3], int keep_alpha,
                  char *err, size_t errlen)
{
    size_t npix = (size_t)w * (size_t)h;
    int ch = keep_alpha ? 4 : 3, rc = -1;
    png_out *own = NULL;

    if (size_check(path, w, h, err, errlen) != 0)
        return -1;
    if (po == NULL && (po = own = png_out_new()) == NULL)
        goto out_nomem;
    if (grow(&po->pix, &po->pix_cap, npix * (size_t)ch) != 0)
        goto out_nomem;
    if (keep_alpha)
        png_out_to_rgba8(po->pix, rgba, npix);
    else
        png_out_to_rgb8(po->pix, rgba, npix, bg);
    rc = write_rows(po, path, w, h, ch, po->pix, err, errlen);
    png_out_free(own);
    return rc;

out_nomem:
    snprintf(err, errlen, "cannot write '%s': out of memory", path);
    png_out_free(own);
    return -1;
}

int png_out_write_grey(const char *path, int w, int h, const float *v,
                       char *err, size_t errlen)
{
    size_t npix = (size_t)w * (size_t)h, i;
    unsigned char *pix;
    int rc;

    if (size_check(path, w, h, err, errlen) != 0)
        return -1;
    pix = malloc(npix);
    if (!pix) {
        snprintf(err, errlen, "cannot write '%s': out of memory", path);
        return -1;
    }
    for (i = 0; i < npix; i++)
        pix[i] = to8(v[i]);
    rc = write_with(NULL, path, w, h, 1, pix, err, errlen);
    free(pix);
    return rc;
}

int png_in_read(const char *path, int *w, int *h, unsigned char **rgba,
                char *err, size_t errlen)
{
    FILE *f;
    png_structp png = NULL;
    png_infop info = NULL;
    struct png_err pe = {""};
    unsigned char sig[8];
    unsigned char *volatile pix = NULL;
    png_uint_32 pw, ph, y;

    *rgba = NULL;
    f = fopen(path, "rb");
    if (!f) {
        snprintf(err, errlen, "cannot open '%s': %s", path, strerror(errno));
        return -1;
    }
    if (fread(sig, 1, 8, f) != 8 || png_sig_cmp(sig, 0, 8) != 0) {
        snprintf(err, errlen, "'%s' is not a PNG file", path);
        fclose(f);
        return -1;
    }
    png = png_create_read_struct(PNG_LIBPNG_VER_STRING, &pe, on_png_error,
                                 on_png_warning);
    if (png)
        info = png_create_info_struct(png);
    if (!png || !info) {
        snprintf(err, errlen, "cannot read '%s': out of memory", path);
        goto out_fail;
    }
    if (setjmp(png_jmpbuf(png))) {
        snprintf(err, errlen, "cannot read '%s': libpng: %s", path, pe.msg);
        goto out_fail;
    }
    png_init_io(png, f);
    png_set_sig_bytes(png, 8);
    png_read_info(png, info);
    png_set_expand(png);
    png_set_strip_16(png);
    png_set_gray_to_rgb(png);
    png_set_add_alpha(png, 0xff, PNG_FILLER_AFTER);
    png_read_update_info(png, info);
    pw = png_get_image_width(png, info);
    ph = png_get_image_height(png, info);
    pix = malloc((size_t)pw * ph * 4);
    if (!pix) {
        snprintf(err, errlen, "cannot read '%s': out of memory", path);
        goto out_fail;
    }
    for (y = 0; y < ph; y++)
        png_read_row(png, pix + (size_t)y * pw * 4, NULL);
    png_read_end(png, NULL);
    png_destroy_read_struct(&png, &info, NULL);
    fclose(f);
    *w = (int)pw;
    *h = (int)ph;
    *rgba = pix;
    return 0;

out_fail:
    free(pix);
    png_destroy_read_struct(&png, &info, NULL);
    fclose(f);
    return -1;
}
