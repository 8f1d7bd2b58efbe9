/*
 * bench_png.c: speed against size of the PNG encoders we could write
 * frames with, on rendered frames.  Reads the PNG frames given (one
 * kind: the same size and channels; RGB unless some pixel has alpha
 * below 255, then RGBA), Up-filters them as png_out.c does, and in each
 * of ROUNDS rounds compresses every frame once with every encoder, the
 * encoders in a different order each round (turns), each timed by this
 * thread's CPU clock (other processes' load does not stretch it).  Every
 * stream is checked once by inflating it with libdeflate.  Prints one
 * row per encoder: the median over rounds of the mean CPU ms a frame,
 * the rounds' range, the mean compressed size and the ratio to Up-
 * filtered raw; the Up filter's own cost and the whole write of a frame
 * through png_out (to /dev/null, at the default level) come first.
 *
 *   bench_png [-r ROUNDS] FRAME.png...
 *
 * The encoders: ours (common/pngz.c), libdeflate's levels 1-9 (zlib
 * format, one compressor a level kept across frames), and zlib's level
 * 1 and 6, Z_RLE and Z_HUFFMAN_ONLY (one deflate state each, reset per
 * frame), all with the writer's state kept as png_out keeps it.
 */
#include <libdeflate.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <zlib.h>

#include "clock.h"
#include "png_out.h"
#include "pngz.h"
#include "timing.h"

enum { ENC_OURS, ENC_LIBDEFLATE, ENC_ZLIB };

struct enc {
    const char *name;
    int kind, level, strategy;
    struct libdeflate_compressor *ld;
    z_stream zs;
    double *ms;             /* per round: mean ms a frame */
    double bytes;           /* per frame, mean */
};

static pngz *ours;

static void die(const char *what)
{
    fprintf(stderr, "bench_png: %s\n", what);
    exit(1);
}

static size_t enc_run(struct enc *e, unsigned char *out, size_t cap,
                      const unsigned char *in, size_t n, size_t bpp,
                      size_t stride)
{
    switch (e->kind) {
    case ENC_OURS:
        return pngz_compress(ours, out, cap, in, n, bpp, stride);
    case ENC_LIBDEFLATE:
        return libdeflate_zlib_compress(e->ld, in, n, out, cap);
    default:
        if (deflateReset(&e->zs) != Z_OK)
            return 0;
        e->zs.next_in = (unsigned char *)in;
        e->zs.avail_in = (uInt)n;
        e->zs.next_out = out;
        e->zs.avail_out = (uInt)cap;
        if (deflate(&e->zs, Z_FINISH) != Z_STREAM_END)
            return 0;
        return cap - e->zs.avail_out;
    }
}

int main(int argc, char **argv)
{
    static const int ld_levels[] = { 1, 2, 3, 4, 6, 9 };
    struct enc enc[16];
    int nenc = 0, rounds = 9, nf, f, r, i, w = 0, h = 0, ch = 3;
    unsigned char **pix, **raw, *out, *back;
    size_t rowlen, stride, n, cap;
    double *filt_ms, *write_ms;
    struct libdeflate_decompressor *dz = libdeflate_alloc_decompressor();
    png_out *po = png_out_new();
    char err[600], name[32];
    int argi = 1;

    if (argc > 2 && strcmp(argv[1], "-r") == 0) {
        rounds = atoi(argv[2]);
        argi = 3;
    }
    nf = argc - argi;
    if (nf < 1 || rounds < 1 || rounds > 1000) {
        fprintf(stderr, "usage: bench_png [-r ROUNDS 1..1000] FRAME.png...\n");
        return 2;
    }
    ours = pngz_new();
    if (!ours || !dz || !po)
        die("out of memory");
    pix = calloc((size_t)nf, sizeof *pix);
    raw = calloc((size_t)nf, sizeof *raw);
    for (f = 0; f < nf; f++) {
        unsigned char *rgba;
        int fw, fh;
        size_t p;
        if (png_in_read(argv[argi + f], &fw, &fh, &rgba, err, sizeof err))
            die(err);
        if (f == 0) {
            w = fw;
            h = fh;
            for (p = 0; p < (size_t)w * h; p++)
                if (rgba[4 * p + 3] != 255)
                    ch = 4;
        } else if (fw != w || fh != h) {
            die("frames of different sizes");
        }
        pix[f] = malloc((size_t)w * h * ch);
        if (!pix[f])
            die("out of memory");
        for (p = 0; p < (size_t)w * h; p++)
            memcpy(pix[f] + p * ch, rgba + 4 * p, (size_t)ch);
        free(rgba);
    }
    rowlen = (size_t)w * ch;
    stride = rowlen + 1;
    n = stride * (size_t)h;
    cap = pngz_bound(n) + compressBound((uLong)n);
    out = malloc(cap);
    back = malloc(n);
    filt_ms = calloc((size_t)rounds, sizeof *filt_ms);
    write_ms = calloc((size_t)rounds, sizeof *write_ms);
    if (!out || !back || !filt_ms || !write_ms)
        die("out of memory");

    memset(enc, 0, sizeof enc);
    enc[nenc].name = "ours (pngz)";
    enc[nenc++].kind = ENC_OURS;
    for (i = 0; i < (int)(sizeof ld_levels / sizeof ld_levels[0]); i++) {
        snprintf(name, sizeof name, "libdeflate %d", ld_levels[i]);
        enc[nenc].name = strdup(name);
        enc[nenc].kind = ENC_LIBDEFLATE;
        enc[nenc].ld = libdeflate_alloc_compressor(ld_levels[i]);
        if (!enc[nenc++].ld)
            die("out of memory");
    }
    {
        static const struct { const char *name; int level, strategy; } zl[] = {
            { "zlib 1", 1, Z_DEFAULT_STRATEGY }, { "zlib 6", 6,
            Z_DEFAULT_STRATEGY }, { "zlib Z_RLE", 1, Z_RLE },
            { "zlib Z_HUFFMAN_ONLY", 1, Z_HUFFMAN_ONLY } };
        for (i = 0; i < 4; i++) {
            enc[nenc].name = zl[i].name;
            enc[nenc].kind = ENC_ZLIB;
            if (deflateInit2(&enc[nenc].zs, zl[i].level, Z_DEFLATED, 15, 8,
                             zl[i].strategy) != Z_OK)
                die("deflateInit2");
            nenc++;
        }
    }
    for (i = 0; i < nenc; i++) {
        enc[i].ms = calloc((size_t)rounds, sizeof(double));
        if (!enc[i].ms)
            die("out of memory");
    }

    for (f = 0; f < nf; f++) {      /* the Up filter, as png_out.c */
        size_t k;
        int y;
        raw[f] = malloc(n);
        if (!raw[f])
            die("out of memory");
        for (y = 0; y < h; y++) {
            unsigned char *rr = raw[f] + (size_t)y * stride;
            const unsigned char *c = pix[f] + (size_t)y * rowlen;
            rr[0] = 2;
            for (k = 0; k < rowlen; k++)
                rr[1 + k] = (unsigned char)(c[k] - (y ? c[k - rowlen] : 0));
        }
    }
    for (r = -1; r < rounds; r++) {         /* round -1 warms and checks */
        for (i = 0; i < nenc + 2; i++) {
            /* turns: this round's order starts at a different encoder */
            int e = (i + (r < 0 ? 0 : r)) % (nenc + 2);
            double c0 = clk_cpu_ms(), bytes = 0;
            for (f = 0; f < nf; f++) {
                if (e == nenc) {            /* the filter alone */
                    unsigned char *rr = out;
                    size_t k;
                    int y;
                    for (y = 0; y < h; y++, rr += stride) {
                        const unsigned char *c = pix[f] + (size_t)y * rowlen;
                        rr[0] = 2;
                        for (k = 0; k < rowlen; k++)
                            rr[1 + k] = (unsigned char)(c[k]
                                - (y ? c[k - rowlen] : 0));
                    }
                } else if (e == nenc + 1) { /* the whole write */
                    if (png_out_write8(po, "/dev/null", w, h, ch, pix[f], err,
                                       sizeof err) != 0)
                        die(err);
                } else {
                    size_t zl = enc_run(&enc[e], out, cap, raw[f], n,
                                        (size_t)ch, stride), got = 0;
                    if (zl == 0)
                        die("an encoder failed");
                    bytes += (double)zl;
                    if (r < 0 && (libdeflate_zlib_decompress(dz, out, zl,
                                  back, n, &got) != LIBDEFLATE_SUCCESS
                                  || got != n || memcmp(back, raw[f], n)))
                        die("a stream does not inflate to its input");
                }
            }
            if (r < 0) {
                if (e < nenc)
                    enc[e].bytes = bytes / nf;
                continue;
            }
            c0 = (clk_cpu_ms() - c0) / nf;
            if (e == nenc)
                filt_ms[r] = c0;
            else if (e == nenc + 1)
                write_ms[r] = c0;
            else
                enc[e].ms[r] = c0;
        }
    }

    printf("# %d frames %dx%d %s, %d rounds; Up-filtered raw %zu bytes\n",
           nf, w, h, ch == 4 ? "RGBA" : "RGB", rounds, n);
    printf("%-22s %8s %17s %10s %7s\n", "encoder", "cpu_ms", "range",
           "bytes", "ratio");
#define ROW(label, v, b) do {                                             \
        double lo = v[0], hi = v[0];                                      \
        int q;                                                            \
        for (q = 1; q < rounds; q++) {                                    \
            lo = v[q] < lo ? v[q] : lo;                                   \
            hi = v[q] > hi ? v[q] : hi;                                   \
        }                                                                 \
        printf("%-22s %8.3f %8.3f-%-8.3f %10.0f %7.4f\n", label,          \
               timing_median(v, (size_t)rounds), lo, hi, b, b / n);       \
    } while (0)
    ROW("Up filter alone", filt_ms, 0.0);
    ROW("png_out write", write_ms, 0.0);
    for (i = 0; i < nenc; i++)
        ROW(enc[i].name, enc[i].ms, enc[i].bytes);
    return 0;
}
