/*
 * vp_io.c: volume files for the shear-warp renderer (Lacroute & Levoy
 * 1994): the stored types, VolPack .den files, headerless raw files, the
 * choice of reader (NRRD in vp_nrrd.c, NIfTI in vp_nifti.c, MetaImage in
 * vp_meta.c), the helpers they share (vp_io_internal.h), and reading a
 * box of voxels whatever the format, with conversion to the delivered
 * type.
 *
 * vp_volfile_open() / vp_volfile_raw() read and check a header and fill
 * a plain vp_volfile that says where the voxels are; vp_volfile_read()
 * then reads any sub-brick of it, touching only the rows inside the box
 * (pread, contiguous rows merged; gzip data is inflated as a stream and
 * the bytes outside the box are discarded).  Data comes back in host
 * byte order.  Float volumes holding NaN or Inf are rejected.
 * vf->path keeps the name the user gave (for messages); vf->datapath is
 * made absolute, so the description can be sent to processes running
 * in another directory.
 *
 * Who calls it: the master (to check a volume before spawning), the
 * slaves (to read their bricks), master/vprender.c, tests, benchmarks.
 *
 * Errors: every function returns 0 or VP_ERR_* and writes one message
 * into (err, errlen) naming the file, the field, the bad value and what
 * was expected.  Nothing here prints or exits.
 */
#include "vp_io_internal.h"

#include <errno.h>
#include <fcntl.h>
#include <float.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>
#include <zlib.h>

#define DEN_HEADER_BYTES 62
#define IO_CHUNK ((size_t)1 << 30)      /* largest single pread */
#define IO_GAP_MAX ((size_t)4 << 10)    /* bridge row gaps up to a page */
#define IO_SCRATCH ((size_t)4 << 20)    /* bytes of bridged rows */
#define GZ_INBUF ((size_t)256 << 10)    /* compressed bytes per pread */
#define GZ_SKIPBUF ((size_t)256 << 10)  /* discarded inflated bytes */
#define IO_HUGE_MIN ((size_t)8 << 20)   /* outputs worth huge pages */


/* ---- small helpers ---- */

/* Format a message into (err, errlen) and return code. */
int vpio_fail(char *err, size_t errlen, int code, const char *fmt, ...)
{
    va_list ap;

    if (err && errlen) {
        va_start(ap, fmt);
        vsnprintf(err, errlen, fmt, ap);
        va_end(ap);
    }
    return code;
}

static int host_big_endian(void)
{
#if defined(__BYTE_ORDER__) && __BYTE_ORDER__ == __ORDER_BIG_ENDIAN__
    return 1;
#else
    return 0;
#endif
}

size_t vp_type_size(int type)
{
    switch (type) {
    case VP_TYPE_UINT8: return 1;
    case VP_TYPE_UINT16: return 2;
    case VP_TYPE_FLOAT32: return 4;
    default: return 0;
    }
}

const char *vp_type_name(int type)
{
    switch (type) {
    case VP_TYPE_UINT8: return "uint8";
    case VP_TYPE_UINT16: return "uint16";
    case VP_TYPE_FLOAT32: return "float32";
    default: return "none";
    }
}

size_t vp_ftype_size(int ftype)
{
    switch (ftype) {
    case VP_FTYPE_INT8: case VP_FTYPE_UINT8: return 1;
    case VP_FTYPE_INT16: case VP_FTYPE_UINT16: return 2;
    case VP_FTYPE_INT32: case VP_FTYPE_UINT32: case VP_FTYPE_FLOAT32:
        return 4;
    case VP_FTYPE_FLOAT64: return 8;
    default: return 0;
    }
}

const char *vp_ftype_name(int ftype)
{
    switch (ftype) {
    case VP_FTYPE_INT8: return "int8";
    case VP_FTYPE_UINT8: return "uint8";
    case VP_FTYPE_INT16: return "int16";
    case VP_FTYPE_UINT16: return "uint16";
    case VP_FTYPE_INT32: return "int32";
    case VP_FTYPE_UINT32: return "uint32";
    case VP_FTYPE_FLOAT32: return "float32";
    case VP_FTYPE_FLOAT64: return "float64";
    default: return "none";
    }
}

int vp_ftype_parse(const char *s)
{
    /* NRRD's names (Teem's nrrd/formatNRRD.c list, from the NRRD0005
     * definition) and ours; 64-bit integers are not supported */
    static const struct { const char *name; int t; } names[] = {
        {"int8", VP_FTYPE_INT8}, {"signed char", VP_FTYPE_INT8},
        {"int8_t", VP_FTYPE_INT8},
        {"uint8", VP_FTYPE_UINT8}, {"uchar", VP_FTYPE_UINT8},
        {"unsigned char", VP_FTYPE_UINT8}, {"uint8_t", VP_FTYPE_UINT8},
        {"int16", VP_FTYPE_INT16}, {"short", VP_FTYPE_INT16},
        {"short int", VP_FTYPE_INT16}, {"signed short", VP_FTYPE_INT16},
        {"signed short int", VP_FTYPE_INT16}, {"int16_t", VP_FTYPE_INT16},
        {"uint16", VP_FTYPE_UINT16}, {"ushort", VP_FTYPE_UINT16},
        {"unsigned short", VP_FTYPE_UINT16},
        {"unsigned short int", VP_FTYPE_UINT16},
        {"uint16_t", VP_FTYPE_UINT16},
        {"int32", VP_FTYPE_INT32}, {"int", VP_FTYPE_INT32},
        {"signed int", VP_FTYPE_INT32}, {"int32_t", VP_FTYPE_INT32},
        {"uint32", VP_FTYPE_UINT32}, {"uint", VP_FTYPE_UINT32},
        {"unsigned int", VP_FTYPE_UINT32}, {"uint32_t", VP_FTYPE_UINT32},
        {"float32", VP_FTYPE_FLOAT32}, {"float", VP_FTYPE_FLOAT32},
        {"float64", VP_FTYPE_FLOAT64}, {"double", VP_FTYPE_FLOAT64},
    };
    size_t i;

    if (!s)
        return VP_FTYPE_NONE;
    for (i = 0; i < sizeof names / sizeof names[0]; i++)
        if (strcasecmp(s, names[i].name) == 0)
            return names[i].t;
    return VP_FTYPE_NONE;
}

/* The type vp_volfile_read delivers for data stored as ftype with the
 * rescale (slope, inter). */
int vpio_delivered_type(int ftype, double slope, double inter)
{
    if (slope == 1.0 && inter == 0.0 &&
        (ftype == VP_FTYPE_UINT8 || ftype == VP_FTYPE_UINT16 ||
         ftype == VP_FTYPE_FLOAT32))
        return ftype;
    return VP_TYPE_FLOAT32;
}

int vpio_read_head(int fd, uint64_t fsize, size_t max, char **buf,
                   size_t *got, const char *path, char *err, size_t errlen)
{
    size_t cap = fsize < max ? (size_t)fsize : max;

    *got = 0;
    *buf = malloc(cap + 1);
    if (!*buf)
        return vpio_fail(err, errlen, VP_ERR_NOMEM,
                         "out of memory reading the header of '%s'", path);
    if (vpio_pread_full(fd, *buf, cap, 0, got) < 0) {
        free(*buf);
        *buf = NULL;
        return vpio_fail(err, errlen, VP_ERR_IO, "cannot read '%s': %s", path,
                         strerror(errno));
    }
    (*buf)[*got] = '\0';
    return 0;
}

/* Read n bytes at off into buf, retrying short reads and EINTR.  Returns
 * 0, or -1 with errno set, or 1 at end of file (*got says how far). */
int vpio_pread_full(int fd, void *buf, size_t n, uint64_t off, size_t *got)
{
    unsigned char *p = buf;
    size_t done = 0;

    while (done < n) {
        size_t want = n - done;
        ssize_t r;

        if (want > IO_CHUNK)
            want = IO_CHUNK;
        r = pread(fd, p + done, want, (off_t)(off + done));
        if (r < 0) {
            if (errno == EINTR)
                continue;
            if (got)
                *got = done;
            return -1;
        }
        if (r == 0) {
            if (got)
                *got = done;
            return 1;
        }
        done += (size_t)r;
    }
    if (got)
        *got = done;
    return 0;
}

/* Do n bytes from byte off lie inside a file of size bytes?  Written so
 * that no sum can wrap (a raw SKIP near 2^64, a huge byte skip). */
int vpio_span_fits(uint64_t size, uint64_t off, uint64_t n)
{
    return off <= size && n <= size - off;
}

/* Open path for reading; owner, when not NULL, is the header that named
 * it.  Every reader opens its files here, so every reader refuses what
 * is not a regular file: the open is non-blocking (a FIFO would block
 * in open() until a writer came) and fstat then names the kind.
 * Returns the descriptor or VP_ERR_IO. */
int vpio_open_rd(const char *path, uint64_t *size, char *err,
                   size_t errlen, const char *owner)
{
    struct stat st;
    const char *what = owner ? "data file" : "volume";
    int fd = open(path, O_RDONLY | O_CLOEXEC | O_NONBLOCK | O_NOCTTY), fl;
    char by[1200] = "";

    if (owner)
        snprintf(by, sizeof by, " named by '%s'", owner);
    if (fd < 0)
        return vpio_fail(err, errlen, VP_ERR_IO, "cannot open %s '%s'%s: %s",
                       what, path, by, strerror(errno));
    if (fstat(fd, &st) != 0) {
        int e = errno;
        close(fd);
        return vpio_fail(err, errlen, VP_ERR_IO, "cannot stat %s '%s'%s: %s",
                       what, path, by, strerror(e));
    }
    if (S_ISDIR(st.st_mode)) {
        close(fd);
        return vpio_fail(err, errlen, VP_ERR_IO, "cannot read %s '%s'%s: %s",
                       what, path, by, strerror(EISDIR));
    }
    if (!S_ISREG(st.st_mode)) {
        close(fd);
        return vpio_fail(err, errlen, VP_ERR_IO, "cannot read %s '%s'%s: it "
                       "is %s (expected a regular file)", what, path, by,
                       S_ISFIFO(st.st_mode)   ? "a FIFO"
                       : S_ISCHR(st.st_mode)  ? "a character device"
                       : S_ISBLK(st.st_mode)  ? "a block device"
                       : S_ISSOCK(st.st_mode) ? "a socket"
                                              : "not a regular file");
    }
    fl = fcntl(fd, F_GETFL);
    if (fl >= 0)
        fcntl(fd, F_SETFL, fl & ~O_NONBLOCK);
    *size = (uint64_t)st.st_size;
    return fd;
}

static int copy_path(char *dst, size_t dstlen, const char *src,
                     const char *field, char *err, size_t errlen)
{
    size_t n = strlen(src);

    if (n == 0)
        return vpio_fail(err, errlen, VP_ERR_BAD_VALUE,
                       "empty %s (expected a file name)", field);
    if (n >= dstlen)
        return vpio_fail(err, errlen, VP_ERR_BAD_VALUE,
                       "%s '%.60s...' is too long (%zu bytes, expected "
                       "at most %zu)", field, src, n, dstlen - 1);
    memcpy(dst, src, n + 1);
    return 0;
}

/* dst = src made absolute (relative to the working directory), so a
 * vp_volfile stays valid in a process started elsewhere (PVM tasks start
 * in $HOME).  Symbolic links are kept. */
int vpio_make_abs(char *dst, size_t dstlen, const char *src,
                    const char *owner, char *err, size_t errlen)
{
    char cwd[4096];
    int n;

    if (src[0] == '/') {
        n = snprintf(dst, dstlen, "%s", src);
    } else {
        if (!getcwd(cwd, sizeof cwd))
            return vpio_fail(err, errlen, VP_ERR_IO,
                           "'%s': cannot get the working directory: %s",
                           owner, strerror(errno));
        while (src[0] == '.' && src[1] == '/')
            src += 2;
        n = snprintf(dst, dstlen, "%s%s%s", cwd,
                     cwd[strlen(cwd) - 1] == '/' ? "" : "/", src);
    }
    if (n < 0 || (size_t)n >= dstlen)
        return vpio_fail(err, errlen, VP_ERR_BAD_VALUE,
                       "'%s': data path is too long (%d bytes, expected at "
                       "most %zu)", owner, n, dstlen - 1);
    return 0;
}

/* Bytes of voxel data, or 0 when the layout is invalid. */
uint64_t vpio_data_bytes(const size_t dim[3], int ftype)
{
    return (uint64_t)dim[0] * dim[1] * dim[2] * vp_ftype_size(ftype);
}

const char *vpio_ends_with(const char *s, const char *suffix)
{
    size_t n = strlen(s), m = strlen(suffix);

    if (n >= m && strcasecmp(s + n - m, suffix) == 0)
        return s + n - m;
    return NULL;
}

int vpio_data_path(char *dst, size_t dstlen, const char *header,
                   const char *name, const char *field, char *err,
                   size_t errlen)
{
    const char *slash = strrchr(header, '/');
    char rel[1024];
    int len;

    if (name[0] == '/' || !slash)
        len = snprintf(rel, sizeof rel, "%s", name);
    else
        len = snprintf(rel, sizeof rel, "%.*s/%s", (int)(slash - header),
                       header, name);
    if (len < 0 || (size_t)len >= sizeof rel)
        return vpio_fail(err, errlen, VP_ERR_FORMAT,
                         "'%s': field '%s' makes a path of %d bytes "
                         "(expected at most %zu)", header, field, len,
                         sizeof rel - 1);
    return vpio_make_abs(dst, dstlen, rel, header, err, errlen);
}

int vpio_geom_set(vp_volfile *vf, const double col[3][3],
                  const double origin[3], int space, const char *path,
                  const char *field, char *err, size_t errlen)
{
    double d[3][3], det;
    int a, c;

    for (a = 0; a < 3; a++) {
        double len = sqrt(col[a][0] * col[a][0] + col[a][1] * col[a][1] +
                          col[a][2] * col[a][2]);

        for (c = 0; c < 3; c++)
            if (!isfinite(col[a][c]))
                return vpio_fail(err, errlen, VP_ERR_FORMAT,
                                 "'%s': field '%s': axis %d vector "
                                 "(%g,%g,%g) is not finite (expected "
                                 "finite numbers)", path, field, a,
                                 col[a][0], col[a][1], col[a][2]);
        if (!(len > 0) || !isfinite(len))
            return vpio_fail(err, errlen, VP_ERR_FORMAT,
                             "'%s': field '%s': axis %d vector (%g,%g,%g) "
                             "has length %g (expected a spacing > 0)",
                             path, field, a, col[a][0], col[a][1],
                             col[a][2], len);
        vf->spacing[a] = len;
        for (c = 0; c < 3; c++)     /* + 0.0: no negative zeros */
            d[a][c] = vf->dir[a][c] = col[a][c] / len + 0.0;
    }
    /* the unit directions must span space: |det| is the volume of their
     * parallelepiped, 1 for orthogonal axes */
    det = d[0][0] * (d[1][1] * d[2][2] - d[1][2] * d[2][1]) -
          d[0][1] * (d[1][0] * d[2][2] - d[1][2] * d[2][0]) +
          d[0][2] * (d[1][0] * d[2][1] - d[1][1] * d[2][0]);
    if (!(fabs(det) > 1e-6))
        return vpio_fail(err, errlen, VP_ERR_FORMAT,
                         "'%s': field '%s': the axis directions (%g,%g,%g) "
                         "(%g,%g,%g) (%g,%g,%g) are singular (determinant "
                         "%g; expected 3 independent directions)", path,
                         field, d[0][0], d[0][1], d[0][2], d[1][0], d[1][1],
                         d[1][2], d[2][0], d[2][1], d[2][2], det);
    for (c = 0; c < 3; c++) {
        if (!isfinite(origin[c]))
            return vpio_fail(err, errlen, VP_ERR_FORMAT,
                             "'%s': the origin (%g,%g,%g) is not finite "
                             "(expected finite numbers)", path, origin[0],
                             origin[1], origin[2]);
        vf->origin[c] = origin[c] + 0.0;
    }
    vf->space = space;
    return 0;
}

int vpio_check_gzip(int fd, uint64_t off, uint64_t fsize, uint64_t total,
                    const char *dpath, const char *what, char *err,
                    size_t errlen)
{
    unsigned char mg[4];
    uint32_t isize;

    if (off > fsize || fsize - off < 18)     /* written not to wrap */
        return vpio_fail(err, errlen, VP_ERR_IO,
                         "'%s': file is truncated at %llu bytes (expected "
                         "gzip data after byte %llu)", dpath,
                         (vpio_ull)fsize, (vpio_ull)off);
    if (vpio_pread_full(fd, mg, 2, off, NULL) != 0)
        return vpio_fail(err, errlen, VP_ERR_IO, "cannot read '%s': %s",
                         dpath, strerror(errno ? errno : EIO));
    if (mg[0] != 0x1f || mg[1] != 0x8b)
        return vpio_fail(err, errlen, VP_ERR_FORMAT,
                         "'%s': data at byte %llu starts %02x %02x (expected "
                         "gzip magic 1f 8b)", dpath, (vpio_ull)off, mg[0],
                         mg[1]);
    if (vpio_pread_full(fd, mg, 4, fsize - 4, NULL) != 0)
        return vpio_fail(err, errlen, VP_ERR_IO, "cannot read '%s': %s",
                         dpath, strerror(errno ? errno : EIO));
    /* RFC 1952: the trailer ends with the inflated size mod 2^32 (for a
     * single-member stream, as Teem, niftilib and zlib write) */
    isize = (uint32_t)mg[0] | (uint32_t)mg[1] << 8 |
            (uint32_t)mg[2] << 16 | (uint32_t)mg[3] << 24;
    if (isize != (uint32_t)total)
        return vpio_fail(err, errlen, VP_ERR_IO,
                         "'%s': gzip data inflates to %u bytes mod 2^32 "
                         "(expected %llu for the %s); truncated?", dpath,
                         isize, (vpio_ull)total, what);
    return 0;
}

/* ---- VolPack .den ---- */

static int den_s16(const unsigned char *p, int be)
{
    unsigned v = be ? ((unsigned)p[0] << 8 | p[1])
                    : ((unsigned)p[1] << 8 | p[0]);
    return (int)(int16_t)(uint16_t)v;
}

static long den_s32(const unsigned char *p, int be)
{
    uint32_t v;

    if (be)
        v = (uint32_t)p[0] << 24 | (uint32_t)p[1] << 16 |
            (uint32_t)p[2] << 8 | p[3];
    else
        v = (uint32_t)p[3] << 24 | (uint32_t)p[2] << 16 |
            (uint32_t)p[1] << 8 | p[0];
    return (long)(int32_t)v;
}

/* The header: short version; short orig_min[3], orig_max[3], orig_len[3],
 * extr_min[3], extr_max[3], extr_len[3], map_min[3], map_max[3],
 * map_len[3]; short warps; int length; then length uint8 voxels. */
static int den_open(vp_volfile *vf, int fd, uint64_t fsize, char *err,
                    size_t errlen)
{
    unsigned char h[DEN_HEADER_BYTES];
    const char *p = vf->path;
    int version, be, ml[3], i;
    long length;
    uint64_t nvox, need;

    if (fsize < DEN_HEADER_BYTES)
        return vpio_fail(err, errlen, VP_ERR_IO,
                       "'%s': file is truncated at %llu bytes (expected "
                       "at least the %d-byte .den header)", p, (vpio_ull)fsize,
                       DEN_HEADER_BYTES);
    if (vpio_pread_full(fd, h, sizeof h, 0, NULL) != 0)
        return vpio_fail(err, errlen, VP_ERR_IO, "cannot read '%s': %s", p,
                       strerror(errno ? errno : EIO));
    version = h[0] | h[1] << 8;
    if (version == 1)
        be = 0;
    else if (version == 0x0100)
        be = 1;
    else
        return vpio_fail(err, errlen, VP_ERR_FORMAT,
                       "'%s': field 'version' is %d (expected 1, or 256 "
                       "when byte-swapped)", p, version);
    for (i = 0; i < 3; i++)
        ml[i] = den_s16(h + 50 + 2 * i, be);
    for (i = 0; i < 3; i++)
        if (ml[i] < 1 || ml[i] > VP_MAX_DIM)
            return vpio_fail(err, errlen, VP_ERR_FORMAT,
                           "'%s': field 'map_len' is %dx%dx%d (expected "
                           "1..%d per axis)", p, ml[0], ml[1], ml[2],
                           VP_MAX_DIM);
    nvox = (uint64_t)ml[0] * (uint64_t)ml[1] * (uint64_t)ml[2];
    length = den_s32(h + 58, be);
    if (length < 0 || (uint64_t)length != nvox)
        return vpio_fail(err, errlen, VP_ERR_FORMAT,
                       "'%s': field 'length' is %ld (expected the product "
                       "of map_len %dx%dx%d = %llu)", p, length, ml[0],
                       ml[1], ml[2], (vpio_ull)nvox);
    need = DEN_HEADER_BYTES + nvox;
    if (fsize < need)
        return vpio_fail(err, errlen, VP_ERR_IO,
                       "'%s': file is truncated at %llu bytes (expected "
                       "%d-byte header + %dx%dx%d voxels = %llu bytes)",
                       p, (vpio_ull)fsize, DEN_HEADER_BYTES, ml[0], ml[1], ml[2],
                       (vpio_ull)need);
    vf->format = VP_FMT_DEN;
    vf->type = vf->file_type = VP_TYPE_UINT8;
    vf->slope = 1.0;
    vf->big_endian = be;
    vf->gzip = 0;
    vf->offset = DEN_HEADER_BYTES;
    vp_volfile_geom_default(vf);
    for (i = 0; i < 3; i++)
        vf->dim[i] = (size_t)ml[i];
    return vpio_make_abs(vf->datapath, sizeof vf->datapath, vf->path, vf->path,
                    err, errlen);
}

void vp_volfile_geom_default(vp_volfile *vf)
{
    int a, b;
    for (a = 0; a < 3; a++) {
        vf->spacing[a] = 1.0;
        vf->origin[a] = 0.0;
        for (b = 0; b < 3; b++)
            vf->dir[a][b] = a == b ? 1.0 : 0.0;
    }
    vf->space = VP_SPACE_NONE;
}

int vp_volfile_open(vp_volfile *vf, const char *path, char *err,
                    size_t errlen)
{
    unsigned char magic[8] = { 0 };
    uint64_t fsize = 0;
    size_t got = 0;
    int fd, rc;

    if (!vf || !path)
        return vpio_fail(err, errlen, VP_ERR_BAD_VALUE,
                       "vp_volfile_open: NULL argument");
    memset(vf, 0, sizeof *vf);
    rc = copy_path(vf->path, sizeof vf->path, path, "volume path", err,
                   errlen);
    if (rc)
        return rc;
    fd = vpio_open_rd(path, &fsize, err, errlen, NULL);
    if (fd < 0)
        return fd;
    if (vpio_pread_full(fd, magic, sizeof magic, 0, &got) < 0) {
        rc = vpio_fail(err, errlen, VP_ERR_IO, "cannot read '%s': %s", path,
                     strerror(errno));
    } else if (got >= 4 && memcmp(magic, "NRRD", 4) == 0 &&
               !vpio_ends_with(path, ".mha") && !vpio_ends_with(path, ".mhd")) {
        rc = vpio_nrrd_open(vf, fd, fsize, err, errlen);
    } else if (vpio_ends_with(path, ".den") ||
               (got >= 2 && ((magic[0] == 1 && magic[1] == 0) ||
                             (magic[0] == 0 && magic[1] == 1)))) {
        rc = den_open(vf, fd, fsize, err, errlen);
    } else if (vpio_ends_with(path, ".nii") || vpio_ends_with(path, ".nii.gz") ||
               vpio_ends_with(path, ".hdr") || vpio_ends_with(path, ".hdr.gz") ||
               vpio_ends_with(path, ".img") || vpio_ends_with(path, ".img.gz") ||
               (got >= 2 && magic[0] == 0x1f && magic[1] == 0x8b)) {
        rc = vpio_nifti_open(vf, fd, fsize, err, errlen);
    } else if (vpio_ends_with(path, ".mha") || vpio_ends_with(path, ".mhd")) {
        rc = vpio_meta_open(vf, fd, fsize, err, errlen);
    } else if (vpio_ends_with(path, ".nrrd") || vpio_ends_with(path, ".nhdr")) {
        rc = vpio_fail(err, errlen, VP_ERR_FORMAT,
                     "'%s': bad magic '%.4s' (expected NRRD0001..NRRD0005)",
                     path, got >= 4 ? (const char *)magic : "");
    } else {
        rc = vpio_fail(err, errlen, VP_ERR_FORMAT,
                     "'%s': unknown volume format (expected .den, NRRD "
                     "(.nrrd, .nhdr), NIfTI (.nii, .nii.gz, .hdr, .img) or "
                     "MetaImage (.mha, .mhd); give headerless files a raw "
                     "layout)", path);
    }
    close(fd);
    if (rc)
        memset(vf, 0, sizeof *vf);
    return rc;
}

int vp_volfile_raw(vp_volfile *vf, const char *path, const size_t dim[3],
                   int type, int big_endian, uint64_t skip,
                   char *err, size_t errlen)
{
    uint64_t fsize, need;
    int fd, rc, i;

    if (!vf || !path || !dim)
        return vpio_fail(err, errlen, VP_ERR_BAD_VALUE,
                       "vp_volfile_raw: NULL argument");
    memset(vf, 0, sizeof *vf);
    rc = copy_path(vf->path, sizeof vf->path, path, "volume path", err,
                   errlen);
    if (rc)
        return rc;
    for (i = 0; i < 3; i++)
        if (dim[i] < 1 || dim[i] > VP_MAX_DIM)
            return vpio_fail(err, errlen, VP_ERR_BAD_VALUE,
                           "'%s': raw dims are %zux%zux%zu (expected 1..%d "
                           "per axis)", path, dim[0], dim[1], dim[2],
                           VP_MAX_DIM);
    if (vp_ftype_size(type) == 0)
        return vpio_fail(err, errlen, VP_ERR_BAD_VALUE,
                       "'%s': raw type is %d (expected %d..%d: a stored "
                       "type, enum vp_ftype)", path, type, VP_FTYPE_UINT8,
                       VP_FTYPE_COUNT - 1);
    if (big_endian != 0 && big_endian != 1)
        return vpio_fail(err, errlen, VP_ERR_BAD_VALUE,
                       "'%s': raw endian is %d (expected 0 = little or "
                       "1 = big)", path, big_endian);
    fd = vpio_open_rd(path, &fsize, err, errlen, NULL);
    if (fd < 0)
        return fd;
    close(fd);
    need = vpio_data_bytes(dim, type);
    if (!vpio_span_fits(fsize, skip, need)) {
        char total[40] = "more than 2^64";
        if (skip <= UINT64_MAX - need)
            snprintf(total, sizeof total, "%llu", (vpio_ull)(skip + need));
        return vpio_fail(err, errlen, VP_ERR_IO,
                       "'%s': file is truncated at %llu bytes (expected "
                       "%llu-byte skip + %zux%zux%zu %s = %s bytes)",
                       path, (vpio_ull)fsize, (vpio_ull)skip, dim[0], dim[1],
                       dim[2], vp_ftype_name(type), total);
    }
    rc = vpio_make_abs(vf->datapath, sizeof vf->datapath, vf->path, vf->path,
                  err, errlen);
    if (rc)
        return rc;
    vf->format = VP_FMT_RAW;
    vf->file_type = type;
    vf->slope = 1.0;
    vf->type = vpio_delivered_type(type, 1.0, 0.0);
    vf->big_endian = big_endian;
    vf->gzip = 0;
    vf->offset = skip;
    vp_volfile_geom_default(vf);
    for (i = 0; i < 3; i++)
        vf->dim[i] = dim[i];
    return 0;
}

/* ---- reading a box ---- */

/* The box [lo,hi) as a sequence of runs: a run is a set of rows that lie
 * back to back both in the file and in the output (whole x rows merge
 * across y, whole slices merge across z). */
typedef struct io_box {
    size_t nx, ny;          /* file row and slice pitch, voxels */
    size_t bx, by, bz;      /* box extent */
    size_t ts;              /* bytes per voxel */
    size_t run_rows;        /* rows per run */
    size_t row_bytes;       /* bx * ts */
} io_box;

static void box_init(io_box *b, const vp_volfile *vf, const size_t lo[3],
                     const size_t hi[3])
{
    b->nx = vf->dim[0];
    b->ny = vf->dim[1];
    b->bx = hi[0] - lo[0];
    b->by = hi[1] - lo[1];
    b->bz = hi[2] - lo[2];
    b->ts = vp_ftype_size(vf->file_type);
    b->row_bytes = b->bx * b->ts;
    if (b->bx == b->nx && b->by == b->ny)
        b->run_rows = b->by * b->bz;
    else if (b->bx == b->nx)
        b->run_rows = b->by;
    else
        b->run_rows = 1;
}

/* Byte offset, within the data, of box row r (0 .. by*bz-1). */
static uint64_t box_row_offset(const io_box *b, const size_t lo[3], size_t r)
{
    uint64_t y = lo[1] + r % b->by, z = lo[2] + r / b->by;

    return ((z * b->ny + y) * b->nx + lo[0]) * b->ts;
}

static int read_fail_short(const vp_volfile *vf, uint64_t at, uint64_t want,
                           int r, char *err, size_t errlen)
{
    if (r < 0)
        return vpio_fail(err, errlen, VP_ERR_IO, "cannot read '%s': %s",
                       vf->datapath, strerror(errno));
    return vpio_fail(err, errlen, VP_ERR_IO,
                   "'%s': file is truncated at byte %llu (expected data up "
                   "to byte %llu)", vf->datapath, (vpio_ull)at, (vpio_ull)want);
}

static int read_raw(const vp_volfile *vf, int fd, const size_t lo[3],
                    const size_t hi[3], unsigned char *out, char *err,
                    size_t errlen)
{
    io_box b;
    size_t nrows, r = 0, got;
    size_t pitch, gap;
    unsigned char *scratch = NULL;
    int rc = 0, pr;

    box_init(&b, vf, lo, hi);
    nrows = b.by * b.bz;
    pitch = b.nx * b.ts;
    gap = pitch - b.row_bytes;

    while (r < nrows && rc == 0) {
        uint64_t off = vf->offset + box_row_offset(&b, lo, r);
        size_t rows = b.run_rows, span, k;
        size_t y = r % b.by;

        if (rows > 1 || gap == 0 || gap > IO_GAP_MAX || pitch > IO_SCRATCH) {
            /* contiguous run (or rows too far apart): straight to out */
            size_t n = rows * b.row_bytes;
            pr = vpio_pread_full(fd, out + r * b.row_bytes, n, off, &got);
            if (pr)
                rc = read_fail_short(vf, off + got, off + n, pr, err,
                                     errlen);
            r += rows;
            continue;
        }
        /* short gaps: read several rows of one slice with the gaps in
         * between and copy the rows out (fewer syscalls, same pages) */
        rows = IO_SCRATCH / pitch;
        if (rows > b.by - y)
            rows = b.by - y;
        if (!scratch) {
            scratch = malloc(IO_SCRATCH);
            if (!scratch)
                return vpio_fail(err, errlen, VP_ERR_NOMEM,
                               "out of memory reading '%s'", vf->datapath);
        }
        span = (rows - 1) * pitch + b.row_bytes;
        pr = vpio_pread_full(fd, scratch, span, off, &got);
        if (pr) {
            rc = read_fail_short(vf, off + got, off + span, pr, err, errlen);
            break;
        }
        for (k = 0; k < rows; k++)
            memcpy(out + (r + k) * b.row_bytes, scratch + k * pitch,
                   b.row_bytes);
        r += rows;
    }
    free(scratch);
    return rc;
}

/* A gzip stream read forward from a file descriptor. */
typedef struct gz_in {
    int fd;
    const char *path;
    uint64_t foff;              /* next compressed byte to pread */
    uint64_t pos;               /* inflated bytes delivered so far */
    z_stream zs;
    int zinit;
    int file_end;               /* no more compressed bytes */
    int ended;                  /* zlib reported the end of the stream */
    unsigned char *ibuf;        /* GZ_INBUF compressed bytes; owned */
    unsigned char *skip;        /* GZ_SKIPBUF discard area; owned */
} gz_in;

/* Refill the compressed-input buffer when it is empty and the file has
 * more; returns 0 or VP_ERR_IO. */
static int gz_refill(gz_in *g, char *err, size_t errlen)
{
    size_t got = 0;
    int r;

    if (g->zs.avail_in != 0 || g->file_end)
        return 0;
    r = vpio_pread_full(g->fd, g->ibuf, GZ_INBUF, g->foff, &got);
    if (r < 0)
        return vpio_fail(err, errlen, VP_ERR_IO, "cannot read '%s': %s",
                       g->path, strerror(errno));
    if (r == 1)
        g->file_end = 1;
    g->foff += got;
    g->zs.next_in = g->ibuf;
    g->zs.avail_in = (uInt)got;
    return 0;
}

/* Deliver the next n inflated bytes into dst, or discard them when dst
 * is NULL. */
static int gz_take(gz_in *g, unsigned char *dst, uint64_t n, uint64_t total,
                   char *err, size_t errlen)
{
    while (n > 0) {
        size_t want;
        uInt before;
        int ret;

        if ((ret = gz_refill(g, err, errlen)) != 0)
            return ret;
        if (g->zs.avail_in == 0 && g->file_end)
            return vpio_fail(err, errlen, VP_ERR_IO,
                           "'%s': gzip data ends after %llu inflated bytes "
                           "(expected %llu); truncated?", g->path,
                           (vpio_ull)g->pos, (vpio_ull)total);
        want = n < (uint64_t)(1u << 30) ? (size_t)n : (size_t)1 << 30;
        if (!dst && want > GZ_SKIPBUF)
            want = GZ_SKIPBUF;
        g->zs.next_out = dst ? dst : g->skip;
        g->zs.avail_out = (uInt)want;
        before = g->zs.avail_out;
        ret = inflate(&g->zs, Z_NO_FLUSH);
        {
            size_t made = before - g->zs.avail_out;
            n -= made;
            g->pos += made;
            if (dst)
                dst += made;
        }
        if (ret == Z_STREAM_END) {
            /* concatenated members continue the data */
            if (n == 0)
                g->ended = 1;
            else if (inflateReset(&g->zs) != Z_OK)
                return vpio_fail(err, errlen, VP_ERR_IO,
                               "'%s': gzip data is corrupt after %llu "
                               "inflated bytes", g->path, (vpio_ull)g->pos);
            continue;
        }
        if (ret == Z_BUF_ERROR && g->zs.avail_in == 0)
            continue;           /* needs more input */
        if (ret != Z_OK)
            return vpio_fail(err, errlen, VP_ERR_IO,
                           "'%s': gzip data is corrupt after %llu inflated "
                           "bytes: %s", g->path, (vpio_ull)g->pos,
                           g->zs.msg ? g->zs.msg : zError(ret));
    }
    return 0;
}

/* After the last data byte: inflate up to the end of the stream so zlib
 * checks the CRC-32 and length in the gzip trailer. */
static int gz_finish(gz_in *g, uint64_t total, char *err, size_t errlen)
{
    while (!g->ended) {
        int ret;

        if ((ret = gz_refill(g, err, errlen)) != 0)
            return ret;
        g->zs.next_out = g->skip;
        g->zs.avail_out = (uInt)GZ_SKIPBUF;
        ret = inflate(&g->zs, Z_NO_FLUSH);
        if (g->zs.avail_out != (uInt)GZ_SKIPBUF)
            return vpio_fail(err, errlen, VP_ERR_FORMAT,
                           "'%s': gzip data is longer than %llu bytes "
                           "(expected exactly the voxels)", g->path,
                           (vpio_ull)total);
        if (ret == Z_STREAM_END)
            g->ended = 1;
        else if (ret == Z_BUF_ERROR && g->zs.avail_in == 0 && g->file_end)
            return vpio_fail(err, errlen, VP_ERR_IO,
                           "'%s': gzip data ends before its trailer "
                           "(expected CRC and length); truncated?",
                           g->path);
        else if (ret != Z_OK &&
                 !(ret == Z_BUF_ERROR && g->zs.avail_in == 0))
            return vpio_fail(err, errlen, VP_ERR_IO,
                           "'%s': gzip data is corrupt: %s", g->path,
                           g->zs.msg ? g->zs.msg : zError(ret));
    }
    return 0;
}

static int read_gzip(const vp_volfile *vf, int fd, const size_t lo[3],
                     const size_t hi[3], unsigned char *out, char *err,
                     size_t errlen)
{
    io_box b;
    gz_in g;
    size_t nrows, r, rows, pitch;
    uint64_t total;
    unsigned char *scratch = NULL;
    int rc = 0;

    box_init(&b, vf, lo, hi);
    nrows = b.by * b.bz;
    total = vf->zoffset + vpio_data_bytes(vf->dim, vf->file_type);
    memset(&g, 0, sizeof g);
    g.fd = fd;
    g.path = vf->datapath;
    g.foff = vf->offset;
    g.ibuf = malloc(GZ_INBUF);
    g.skip = malloc(GZ_SKIPBUF);
    if (!g.ibuf || !g.skip) {
        rc = vpio_fail(err, errlen, VP_ERR_NOMEM, "out of memory reading '%s'",
                     vf->datapath);
        goto out_free;
    }
    /* window bits 15: zlib (RFC 1950); + 16: gzip (RFC 1952) */
    if (inflateInit2(&g.zs, vf->gzip == VP_ZIP_ZLIB ? 15 : 15 + 16) !=
        Z_OK) {
        rc = vpio_fail(err, errlen, VP_ERR_NOMEM,
                     "cannot start inflating '%s'", vf->datapath);
        goto out_free;
    }
    g.zinit = 1;
    pitch = b.nx * b.ts;
    for (r = 0; r < nrows && rc == 0; r += rows) {
        uint64_t off = vf->zoffset + box_row_offset(&b, lo, r);
        size_t span, k;

        if (off > g.pos)
            rc = gz_take(&g, NULL, off - g.pos, total, err, errlen);
        if (rc)
            break;
        rows = b.run_rows;
        if (rows > 1 || b.row_bytes == pitch) {
            rc = gz_take(&g, out + r * b.row_bytes,
                         (uint64_t)rows * b.row_bytes, total, err, errlen);
            continue;
        }
        /* partial rows: the gaps must be inflated anyway, so inflate
         * several rows of a slice in one piece (zlib's fast path wants
         * large outputs) and copy the rows out */
        if (!scratch) {
            scratch = malloc(IO_SCRATCH);
            if (!scratch) {
                rc = vpio_fail(err, errlen, VP_ERR_NOMEM,
                             "out of memory reading '%s'", vf->datapath);
                break;
            }
        }
        rows = IO_SCRATCH / pitch;
        if (rows > b.by - r % b.by)
            rows = b.by - r % b.by;
        span = (rows - 1) * pitch + b.row_bytes;
        rc = gz_take(&g, scratch, span, total, err, errlen);
        for (k = 0; k < rows && !rc; k++)
            memcpy(out + (r + k) * b.row_bytes, scratch + k * pitch,
                   b.row_bytes);
    }
    if (!rc && g.pos == total)
        rc = gz_finish(&g, total, err, errlen);
out_free:
    if (g.zinit)
        inflateEnd(&g.zs);
    free(g.ibuf);
    free(g.skip);
    free(scratch);
    return rc;
}

static void swap_bytes(unsigned char *p, size_t n, size_t ts)
{
    size_t i;

    if (ts == 2) {
        for (i = 0; i < n; i++) {
            uint16_t v;
            memcpy(&v, p + 2 * i, 2);
            v = __builtin_bswap16(v);
            memcpy(p + 2 * i, &v, 2);
        }
    } else if (ts == 4) {
        for (i = 0; i < n; i++) {
            uint32_t v;
            memcpy(&v, p + 4 * i, 4);
            v = __builtin_bswap32(v);
            memcpy(p + 4 * i, &v, 4);
        }
    } else if (ts == 8) {
        for (i = 0; i < n; i++) {
            uint64_t v;
            memcpy(&v, p + 8 * i, 8);
            v = __builtin_bswap64(v);
            memcpy(p + 8 * i, &v, 8);
        }
    }
}

/* Index of the first NaN/Inf float in p[0..n), or n. */
static size_t first_nonfinite(const unsigned char *p, size_t n)
{
    const size_t block = 4096;
    size_t i, j;

    for (i = 0; i < n; i += block) {
        size_t e = n - i < block ? n : i + block;
        uint32_t any = 0;

        /* an IEEE single is NaN or Inf exactly when its exponent bits
         * are all ones; test a block branch-free first */
        for (j = i; j < e; j++) {
            uint32_t v;
            memcpy(&v, p + 4 * j, 4);
            any |= ((v & 0x7f800000u) == 0x7f800000u);
        }
        if (any)
            for (j = i; j < e; j++) {
                uint32_t v;
                memcpy(&v, p + 4 * j, 4);
                if ((v & 0x7f800000u) == 0x7f800000u)
                    return j;
            }
    }
    return n;
}

/* Stored voxel i of in (host byte order) as a double. */
static double stored_value(const unsigned char *in, size_t i, int ftype)
{
    switch (ftype) {
    case VP_FTYPE_INT8: return (double)(int8_t)in[i];
    case VP_FTYPE_UINT8: return (double)in[i];
    case VP_FTYPE_INT16: { int16_t v; memcpy(&v, in + 2 * i, 2);
        return v; }
    case VP_FTYPE_UINT16: { uint16_t v; memcpy(&v, in + 2 * i, 2);
        return v; }
    case VP_FTYPE_INT32: { int32_t v; memcpy(&v, in + 4 * i, 4);
        return v; }
    case VP_FTYPE_UINT32: { uint32_t v; memcpy(&v, in + 4 * i, 4);
        return v; }
    case VP_FTYPE_FLOAT32: { float v; memcpy(&v, in + 4 * i, 4);
        return v; }
    default: { double v; memcpy(&v, in + 8 * i, 8); return v; }
    }
}

/* Convert n stored voxels at in to float32 values slope * v + inter at
 * out, in order.  in may start at or after out (in place when the
 * stored type is not wider than float32: voxel i is read before voxel
 * i's 4 bytes are written, and they never overlap voxel j > i).  Refuses
 * NaN/Inf (stored or rescaled) and values beyond the float range; *bad
 * gets the index of the voxel, *badv its value. */
static int convert_f32(float *out, const unsigned char *in, size_t n,
                       int ftype, double slope, double inter, size_t *bad,
                       double *badv)
{
    size_t i;

    for (i = 0; i < n; i++) {
        double v = stored_value(in, i, ftype), r;

        if (!isfinite(v)) {
            *bad = i;
            *badv = v;
            return -1;
        }
        r = slope * v + inter;
        if (!(fabs(r) <= FLT_MAX)) {
            *bad = i;
            *badv = r;
            return -2;
        }
        out[i] = (float)r;
    }
    return 0;
}

int vp_volfile_read(const vp_volfile *vf, const size_t lo[3],
                    const size_t hi[3], void *out, char *err, size_t errlen)
{
    size_t ts, fts, nvox, bad;
    int fd, rc, i, ft;
    uint64_t fsize;
    unsigned char *raw, *tmp = NULL;
    double slope, inter;

    if (!vf || !lo || !hi || !out)
        return vpio_fail(err, errlen, VP_ERR_BAD_VALUE,
                       "vp_volfile_read: NULL argument");
    ts = vp_type_size(vf->type);
    /* a description made before file_type existed stores as delivered */
    ft = vf->file_type ? vf->file_type : vf->type;
    fts = vp_ftype_size(ft);
    slope = vf->slope == 0 && vf->inter == 0 ? 1.0 : vf->slope;
    inter = vf->inter;
    if (ts == 0 || fts == 0 || vf->format <= VP_FMT_NONE ||
        vf->format >= VP_FMT_COUNT ||
        vf->type != vpio_delivered_type(ft, slope, inter))
        return vpio_fail(err, errlen, VP_ERR_STATE,
                       "'%s': volume file is not open (type %d, stored "
                       "type %d, format %d)", vf->path, vf->type, ft,
                       vf->format);
    for (i = 0; i < 3; i++) {
        if (vf->dim[i] < 1 || vf->dim[i] > VP_MAX_DIM)
            return vpio_fail(err, errlen, VP_ERR_BAD_VALUE,
                           "'%s': dims are %zux%zux%zu (expected 1..%d per "
                           "axis)", vf->path, vf->dim[0], vf->dim[1],
                           vf->dim[2], VP_MAX_DIM);
        if (lo[i] > hi[i] || hi[i] > vf->dim[i])
            return vpio_fail(err, errlen, VP_ERR_BAD_VALUE,
                           "'%s': box [%zu,%zu)x[%zu,%zu)x[%zu,%zu) is "
                           "outside the volume (expected lo <= hi <= "
                           "%zux%zux%zu)", vf->path, lo[0], hi[0], lo[1],
                           hi[1], lo[2], hi[2], vf->dim[0], vf->dim[1],
                           vf->dim[2]);
    }
    nvox = (hi[0] - lo[0]) * (hi[1] - lo[1]) * (hi[2] - lo[2]);
    if (nvox == 0)
        return 0;
    fd = vpio_open_rd(vf->datapath, &fsize, err, errlen, NULL);
    if (fd < 0)
        return fd;
#ifdef MADV_HUGEPAGE
    if (nvox * ts >= IO_HUGE_MIN) {
        /* Every byte of out is about to be written: ask for huge pages
         * on its aligned interior, which halves the cost of first-touch
         * page faults (the larger part of reading a cached file into a
         * fresh buffer).  Only a hint; failure is harmless. */
        uintptr_t a = ((uintptr_t)out + ((uintptr_t)2 << 20) - 1) &
                      ~(((uintptr_t)2 << 20) - 1);
        uintptr_t e = ((uintptr_t)out + nvox * ts) &
                      ~(((uintptr_t)2 << 20) - 1);
        if (e > a)
            (void)madvise((void *)a, e - a, MADV_HUGEPAGE);
    }
#endif
    /* where the stored bytes go: straight into out when stored as
     * delivered; at the tail of out when narrower or as wide (converted
     * forward in place); into a scratch buffer when wider (float64) */
    if (fts <= ts) {
        raw = (unsigned char *)out + nvox * (ts - fts);
    } else {
        tmp = malloc(nvox * fts);
        if (!tmp) {
            close(fd);
            return vpio_fail(err, errlen, VP_ERR_NOMEM,
                             "out of memory reading '%s' (%zu voxels of "
                             "%s)", vf->path, nvox, vp_ftype_name(ft));
        }
        raw = tmp;
    }
    if (vf->gzip)
        rc = read_gzip(vf, fd, lo, hi, raw, err, errlen);
    else
        rc = read_raw(vf, fd, lo, hi, raw, err, errlen);
    close(fd);
    if (!rc && fts > 1 && (vf->big_endian != 0) != host_big_endian())
        swap_bytes(raw, nvox, fts);
    if (!rc && vf->type == VP_TYPE_FLOAT32 && (ft != VP_FTYPE_FLOAT32 ||
                                               slope != 1 || inter != 0)) {
        double bv = 0;
        int cr = convert_f32(out, raw, nvox, ft, slope, inter, &bad, &bv);
        if (cr) {
            size_t bx = hi[0] - lo[0], by = hi[1] - lo[1];
            rc = vpio_fail(err, errlen, VP_ERR_DATA,
                           cr == -1 ? "'%s': voxel (%zu,%zu,%zu) is %g "
                           "(expected a finite value; NaN and Inf are "
                           "rejected)" : "'%s': voxel (%zu,%zu,%zu) is %g "
                           "after rescaling (expected at most 3.4e38 in "
                           "magnitude, the float32 range)",
                           vf->path, lo[0] + bad % bx, lo[1] + bad / bx % by,
                           lo[2] + bad / (bx * by), bv);
        }
        free(tmp);
        return rc;
    }
    free(tmp);
    if (rc)
        return rc;
    if (vf->type == VP_TYPE_FLOAT32) {
        bad = first_nonfinite(out, nvox);
        if (bad < nvox) {
            size_t bx = hi[0] - lo[0], by = hi[1] - lo[1];
            float v;

            memcpy(&v, (unsigned char *)out + 4 * bad, 4);
            return vpio_fail(err, errlen, VP_ERR_DATA,
                           "'%s': voxel (%zu,%zu,%zu) is %g (expected a "
                           "finite float; NaN and Inf are rejected)",
                           vf->path, lo[0] + bad % bx,
                           lo[1] + bad / bx % by, lo[2] + bad / (bx * by),
                           (double)v);
        }
    }
    return 0;
}
