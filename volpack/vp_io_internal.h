/*
 * vp_io_internal.h: helpers shared by the volume file readers (vp_io.c:
 * .den, raw and reading boxes; vp_nrrd.c: NRRD; vp_nifti.c: NIfTI-1/-2;
 * vp_meta.c: MetaImage).  Not part of the public interface (vp.h).  Every function
 * returns 0 (or a descriptor) or VP_ERR_* with one message in (err,
 * errlen); nothing prints or exits.
 */
#ifndef VP_IO_INTERNAL_H
#define VP_IO_INTERNAL_H

#include "vp.h"

typedef unsigned long long vpio_ull;

/* Format a message into (err, errlen) and return code. */
int vpio_fail(char *err, size_t errlen, int code, const char *fmt, ...)
    __attribute__((format(printf, 4, 5)));
/* Read n bytes at off, retrying short reads and EINTR: 0, -1 with errno,
 * or 1 at end of file (*got says how far). */
int vpio_pread_full(int fd, void *buf, size_t n, uint64_t off, size_t *got);
/* Read the first min(fsize, max) bytes of a text header into a new
 * NUL-terminated buffer *buf (caller frees), *got bytes; 0 or VP_ERR_*
 * with err naming path. */
int vpio_read_head(int fd, uint64_t fsize, size_t max, char **buf,
                   size_t *got, const char *path, char *err, size_t errlen);
/* Open path for reading (owner: the header that named it, or NULL);
 * returns the descriptor and its size, or VP_ERR_IO. */
int vpio_open_rd(const char *path, uint64_t *size, char *err, size_t errlen,
                 const char *owner);
/* dst = src made absolute against the working directory. */
int vpio_make_abs(char *dst, size_t dstlen, const char *src,
                  const char *owner, char *err, size_t errlen);
/* dst = name, relative to the directory of header unless absolute, made
 * absolute; field names the header field for messages. */
int vpio_data_path(char *dst, size_t dstlen, const char *header,
                   const char *name, const char *field, char *err,
                   size_t errlen);
/* Pointer to the suffix in s when s ends with it (case-insensitive). */
const char *vpio_ends_with(const char *s, const char *suffix);
/* Bytes of dim[0]*dim[1]*dim[2] voxels of the stored type. */
uint64_t vpio_data_bytes(const size_t dim[3], int ftype);
/* Set vf's transform from col[a] = the world vector of one step along
 * index axis a (spacing times direction) and the origin: spacing = the
 * lengths, dir = the unit vectors.  Refuses non-finite values, zero
 * lengths and (nearly) singular matrices, naming field of file path. */
int vpio_geom_set(vp_volfile *vf, const double col[3][3],
                  const double origin[3], int space, const char *path,
                  const char *field, char *err, size_t errlen);
/* Check gzip data of fd at byte off: the magic, and that the trailer's
 * length (mod 2^32) is total inflated bytes.  dpath for messages. */
int vpio_check_gzip(int fd, uint64_t off, uint64_t fsize, uint64_t total,
                    const char *dpath, const char *what, char *err,
                    size_t errlen);

/* The type vp_volfile_read delivers for data stored as ftype with the
 * rescale (slope, inter): the stored type when the renderer has it and
 * there is no rescale, else float32. */
int vpio_delivered_type(int ftype, double slope, double inter);
/* 1 when [off, off + n) lies inside a file of size bytes (no sum wraps). */
int vpio_span_fits(uint64_t size, uint64_t off, uint64_t n);

/* The readers behind vp_volfile_open (fd: the opened path, fsize its
 * size; vf->path set, everything else zero). */
int vpio_nrrd_open(vp_volfile *vf, int fd, uint64_t fsize, char *err,
                   size_t errlen);
int vpio_nifti_open(vp_volfile *vf, int fd, uint64_t fsize, char *err,
                    size_t errlen);
int vpio_meta_open(vp_volfile *vf, int fd, uint64_t fsize, char *err,
                   size_t errlen);

#endif
