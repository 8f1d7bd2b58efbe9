/*
 * png_out.h: PNG frames in and out.  Written by our own chunk writer
 * around our own deflate encoder (pngz.h) or libdeflate (both faster
 * than libpng's zlib path, README "PNG frames"), read by libpng; png_out.c is the only file that includes
 * png.h, and libpng's setjmp stays inside each function and becomes a
 * return code.  Used by the master, the single-process renderer, the
 * reference renderer and tests.
 */
#ifndef PNG_OUT_H
#define PNG_OUT_H

#include <stddef.h>

/* A writer's state kept from frame to frame (its buffers and its
 * compressor, grown to the largest frame and reused): one per thread
 * that writes a sequence of frames.  The write functions take one, or
 * NULL for a one-off write with a state of its own. */
typedef struct png_out png_out;

/* A new state (NULL when out of memory); png_out_free(NULL) is a no-op. */
png_out *png_out_new(void);
void png_out_free(png_out *po);
/* Grow po's buffers and make its compressor for w x h frames of
 * channels channels at the current level, and touch every page of
 * them, so the first frame's write does not pay the first touches (a
 * writer calls it while the first frame renders).  Returns 0 or -1
 * (out of memory; po stays usable). */
int png_out_reserve(png_out *po, int w, int h, int channels);

/* Write a w x h premultiplied float RGBA image (rows top first, 0..1) as
 * an 8-bit PNG.  keep_alpha != 0 writes RGBA (un-premultiplied); else RGB
 * composited over bg (bg may be NULL for black).  Written through
 * outfile.h: a regular output via an exclusively created temporary file
 * in its directory and a rename (readers never see half a frame), a
 * device or FIFO in place; other kinds are refused.  Returns 0 or -1
 * with err set (naming PATH). */
int png_out_write(png_out *po, const char *path, int w, int h,
                  const float *rgba, const float bg[3], int keep_alpha,
                  char *err, size_t errlen);

/* Write w x h 8-bit pixels of 1 (grey), 3 (RGB) or 4 (RGBA, not
 * premultiplied) channels, rows top first, as png_out_write does.
 * Returns 0 or -1 with err set. */
int png_out_write8(png_out *po, const char *path, int w, int h,
                   int channels, const unsigned char *pix, char *err,
                   size_t errlen);

/* Compression level for every PNG written from now on (0..9, default
 * 1): 1 is our own deflate encoder (pngz.h), the fastest that
 * compresses; 2..9 are libdeflate's levels, smaller and slower (its
 * levels keep zlib's speed/size trade-offs); 0 stores the pixels
 * unfiltered and uncompressed, the fastest for frames that are
 * post-processed; 1..9 use the Up filter.  Call before writing starts
 * (not thread-safe).  Returns 0 or -1 for a level out of range. */
int png_out_level_set(int level);

/* Write a grey (1 channel) PNG from w*h floats 0..1, same conventions. */
int png_out_write_grey(const char *path, int w, int h, const float *v,
                       char *err, size_t errlen);

/* Read any PNG as 8-bit RGBA (w*h*4 bytes, malloc'd, caller frees).
 * Returns 0 or -1 with err set. */
int png_in_read(const char *path, int *w, int *h, unsigned char **rgba,
                char *err, size_t errlen);

/* Quantise a premultiplied float RGBA pixel array to 8-bit RGB over bg
 * (NULL: black), as png_out_write does (PE 0 sends the master what it
 * writes; tests compare what is written). */
void png_out_to_rgb8(unsigned char *out, const float *rgba, size_t npix,
                     const float bg[3]);
/* The same to 8-bit RGBA, un-premultiplied (png_out_write's keep_alpha). */
void png_out_to_rgba8(unsigned char *out, const float *rgba, size_t npix);

#endif
