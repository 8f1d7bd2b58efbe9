/*
 * png_out.c: PNG writing and reading through libpng (the only file that
 * includes png.h).  See png_out.h.
 */
#include "png_out.h"
#include "outfile.h"

#include <errno.h>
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

/* zlib level of every PNG written after png_out_level_set (process-wide;
 * set it before any writer thread starts) */
static int png_level = 1;

int png_out_level_set(int level)
{
    if (level < 0 || level > 9)
        return -1;
    png_level = level;
    return 0;
}

/* Write rows of 8-bit pixels with `channels` channels to path through
 * outfile.c (a temporary file renamed into place, or in place for a
 * device or FIFO).  The one place with setjmp for writing. */
static int write_rows(const char *path, int w, int h, int channels,
                      const unsigned char *pix, char *err, size_t errlen)
{
    outfile of;
    FILE *f;
    png_structp png = NULL;
    png_infop info = NULL;
    struct png_err pe = {""};
    int y, ctype;

    if (outfile_open(&of, &f, path, err, errlen) != 0)
        return -1;
    png = png_create_write_struct(PNG_LIBPNG_VER_STRING, &pe, on_png_error,
                                  on_png_warning);
    if (png)
        info = png_create_info_struct(png);
    if (!png || !info) {
        snprintf(err, errlen, "cannot write '%s': out of memory", path);
        goto out_fail;
    }
    if (setjmp(png_jmpbuf(png))) {
        snprintf(err, errlen, "cannot write '%s': libpng: %s", path, pe.msg);
        goto out_fail;
    }
    png_init_io(png, f);
    /* level 0: stored deflate blocks, nothing to gain from a filter.
     * Else the Up filter: measured against None, Sub, Paeth and all
     * five on rendered frames (brainsmall and its 4x copy at 512^2 and
     * 1024^2, CPU time of the encode, level 1): as fast as Sub and
     * 9-15 % smaller; Paeth 20 % slower; Z_RLE 8 % faster but 25 %
     * larger (README, "PNG frames") */
    png_set_compression_level(png, png_level);
    png_set_filter(png, 0, png_level ? PNG_FILTER_UP : PNG_FILTER_NONE);
    ctype = channels == 4   ? PNG_COLOR_TYPE_RGBA
            : channels == 3 ? PNG_COLOR_TYPE_RGB
                            : PNG_COLOR_TYPE_GRAY;
    png_set_IHDR(png, info, (png_uint_32)w, (png_uint_32)h, 8, ctype,
                 PNG_INTERLACE_NONE, PNG_COMPRESSION_TYPE_DEFAULT,
                 PNG_FILTER_TYPE_DEFAULT);
    png_write_info(png, info);
    for (y = 0; y < h; y++)
        png_write_row(png, pix + (size_t)y * (size_t)w * (size_t)channels);
    png_write_end(png, info);
    png_destroy_write_struct(&png, &info);
    return outfile_commit(&of, f, err, errlen);

out_fail:
    png_destroy_write_struct(&png, &info);
    outfile_abort(&of, f);
    return -1;
}

int png_out_write(const char *path, int w, int h, const float *rgba,
                  const float bg[3], int keep_alpha, char *err, size_t errlen)
{
    size_t npix = (size_t)w * (size_t)h, i;
    int ch = keep_alpha ? 4 : 3, rc;
    unsigned char *pix;

    if (w < 1 || h < 1) {
        snprintf(err, errlen, "cannot write '%s': image size %dx%d", path, w,
                 h);
        return -1;
    }
    pix = malloc(npix * (size_t)ch);
    if (!pix) {
        snprintf(err, errlen, "cannot write '%s': out of memory", path);
        return -1;
    }
    if (keep_alpha) {
        for (i = 0; i < npix; i++) {
            const float *p = rgba + 4 * i;
            float a = p[3];
            float inv = a > 1e-7f ? 1.0f / a : 0.0f;
            pix[4 * i + 0] = to8(p[0] * inv);
            pix[4 * i + 1] = to8(p[1] * inv);
            pix[4 * i + 2] = to8(p[2] * inv);
            pix[4 * i + 3] = to8(a);
        }
    } else {
        png_out_to_rgb8(pix, rgba, npix, bg);
    }
    rc = write_rows(path, w, h, ch, pix, err, errlen);
    free(pix);
    return rc;
}

int png_out_write_grey(const char *path, int w, int h, const float *v,
                       char *err, size_t errlen)
{
    size_t npix = (size_t)w * (size_t)h, i;
    unsigned char *pix;
    int rc;

    if (w < 1 || h < 1) {
        snprintf(err, errlen, "cannot write '%s': image size %dx%d", path, w,
                 h);
        return -1;
    }
    pix = malloc(npix);
    if (!pix) {
        snprintf(err, errlen, "cannot write '%s': out of memory", path);
        return -1;
    }
    for (i = 0; i < npix; i++)
        pix[i] = to8(v[i]);
    rc = write_rows(path, w, h, 1, pix, err, errlen);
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
