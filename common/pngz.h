/*
 * pngz.h: the zlib stream (RFC 1950) of a PNG's filtered rows, by our
 * own deflate (RFC 1951) encoder specialised for rendered frames, in
 * the way fpng specialises one: matches are looked for at only two
 * distances, the previous pixel (runs of equal pixels, and of zeros
 * after the Up filter) and the row above (a filter byte and a run that
 * repeats the row before, as the background does), with no hash table
 * and no search; each block of tokens gets Huffman codes of its own
 * (dynamic blocks), or is stored when that is smaller.  Any inflater
 * reads the stream (test_pngz checks it against zlib's and libdeflate's
 * on random and rendered images).  Called by png_out.c only; library
 * code, it neither prints nor exits.
 */
#ifndef PNGZ_H
#define PNGZ_H

#include <stddef.h>

/* The encoder's state (its token buffer), kept across frames. */
typedef struct pngz pngz;

/* A new state, or NULL when out of memory; pngz_free(NULL) is a no-op. */
pngz *pngz_new(void);
void pngz_free(pngz *z);

/* The largest stream pngz_compress writes for n input bytes. */
size_t pngz_bound(size_t n);

/* Compress in[0..n) (rows of stride bytes: a filter byte and the row,
 * bpp bytes a pixel, 1 <= bpp <= stride) into out as a zlib stream.
 * Returns its length, or 0 when cap is below pngz_bound(n) or the
 * arguments are out of range. */
size_t pngz_compress(pngz *z, unsigned char *out, size_t cap,
                     const unsigned char *in, size_t n, size_t bpp,
                     size_t stride);

#endif
