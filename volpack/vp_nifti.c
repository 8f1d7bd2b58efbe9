/*
 * vp_nifti.c: the NIfTI-1 and NIfTI-2 reader behind vp_volfile_open()
 * (vp.h).  Files: .nii (header and voxels), .nii.gz (the whole file one
 * gzip stream), .hdr with .img (or .img.gz), also reached by naming the
 * .img.  The definition: nifti1.h / nifti2.h of the NIfTI Data Format
 * Working Group (https://nifti.nimh.nih.gov), as shipped with niftilib.
 *
 * Division of labour with niftilib (Debian libnifti2-dev):
 *  - the library gives the header layouts (struct nifti_1_header,
 *    nifti_2_header), their byte swapping (swap_nifti_header), the
 *    quaternion-to-matrix formula of the qform (nifti_quatern_to_dmat44)
 *    and the names of datatype and intent codes for messages;
 *  - we read the header bytes ourselves and check every field we use,
 *    because nifti_image_read() answers a bad file with NULL and text on
 *    stderr, and its header conversion silently replaces a zero or NaN
 *    pixdim and a non-positive dim by 1; we need one message naming the
 *    file and the field, and no output from library code;
 *  - the voxels are read by vp_io.c's brick reader (each PE reads only
 *    its brick of an uncompressed file), so nothing here loads data.
 *
 * Orientation: sform when sform_code > 0, else qform when qform_code > 0,
 * else pixdim only (no orientation, VP_SPACE_NONE), the precedence of the
 * NIfTI-1 definition's methods 3, 2 and 1.  NIfTI world coordinates are
 * RAS+; vp_volfile is LPS, so world x and y are negated.  Spatial units
 * (xyzt_units) are converted to millimetres.  scl_slope != 0 rescales the
 * data (value = scl_slope * stored + scl_inter); 0 means no rescale.
 */
#include "vp_io_internal.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>
#include <zlib.h>

#include <nifti2_io.h>

/* The fields we use, whatever the version, in host byte order. */
typedef struct nii_hdr {
    int ver;                    /* 1 or 2 */
    int swapped;                /* stored in the other byte order */
    int onefile;                /* magic n+1/n+2: voxels in the same file */
    int64_t dim[8];
    double pixdim[8];
    int datatype, bitpix, intent;
    double vox_offset;
    double slope, inter;
    int qform_code, sform_code, xyzt_units;
    double quat[6];             /* quatern_b, c, d, qoffset_x, y, z */
    double srow[3][4];
} nii_hdr;

/* Read up to n bytes of the start of path, inflating when it is gzip
 * (zlib's gz* functions read plain files as they are).  *got: bytes. */
static int nii_read_start(const char *path, void *buf, size_t n,
                          size_t *got, int *gz, char *err, size_t errlen)
{
    uint64_t size;
    int fd = vpio_open_rd(path, &size, err, errlen, NULL), r;
    gzFile f;

    if (fd < 0)                 /* the one open helper: regular files only */
        return fd;
    f = gzdopen(fd, "rb");      /* gzclose closes fd */
    if (!f) {
        close(fd);
        return vpio_fail(err, errlen, VP_ERR_NOMEM, "cannot read '%s': out "
                         "of memory", path);
    }
    r = gzread(f, buf, (unsigned)n);
    *gz = !gzdirect(f);
    if (r < 0) {
        int e;
        const char *m = gzerror(f, &e);
        vpio_fail(err, errlen, VP_ERR_IO, "cannot read the header of "
                  "'%s': %s", path, e == Z_ERRNO ? strerror(errno) : m);
        gzclose(f);
        return VP_ERR_IO;
    }
    gzclose(f);
    *got = (size_t)r;
    return 0;
}

/* The fields we use, from a NIfTI-1 or NIfTI-2 header struct x (same
 * names, different widths) into h. */
#define COPY_FIELDS(h, x)                                               \
    do {                                                                \
        int i_;                                                         \
        (h)->onefile = (x).magic[1] == '+';                             \
        for (i_ = 0; i_ < 8; i_++) {                                    \
            (h)->dim[i_] = (x).dim[i_];                                 \
            (h)->pixdim[i_] = (x).pixdim[i_];                           \
        }                                                               \
        (h)->datatype = (x).datatype;                                   \
        (h)->bitpix = (x).bitpix;                                       \
        (h)->intent = (x).intent_code;                                  \
        (h)->vox_offset = (double)(x).vox_offset;                       \
        (h)->slope = (x).scl_slope;                                     \
        (h)->inter = (x).scl_inter;                                     \
        (h)->qform_code = (x).qform_code;                               \
        (h)->sform_code = (x).sform_code;                               \
        (h)->xyzt_units = (x).xyzt_units;                               \
        (h)->quat[0] = (x).quatern_b;                                   \
        (h)->quat[1] = (x).quatern_c;                                   \
        (h)->quat[2] = (x).quatern_d;                                   \
        (h)->quat[3] = (x).qoffset_x;                                   \
        (h)->quat[4] = (x).qoffset_y;                                   \
        (h)->quat[5] = (x).qoffset_z;                                   \
        for (i_ = 0; i_ < 4; i_++) {                                    \
            (h)->srow[0][i_] = (x).srow_x[i_];                          \
            (h)->srow[1][i_] = (x).srow_y[i_];                          \
            (h)->srow[2][i_] = (x).srow_z[i_];                          \
        }                                                               \
    } while (0)

/* Decode the header bytes b[0..n) into h. */
static int nii_parse(nii_hdr *h, unsigned char *b, size_t n, const char *p,
                     char *err, size_t errlen)
{
    int32_t sz;

    memset(h, 0, sizeof *h);
    if (n < 4)
        return vpio_fail(err, errlen, VP_ERR_FORMAT,
                         "'%s': header is truncated at %zu bytes (expected "
                         "348 for NIfTI-1 or 540 for NIfTI-2)", p, n);
    memcpy(&sz, b, 4);
    if (sz != 348 && sz != 540) {
        int32_t s2 = (int32_t)__builtin_bswap32((uint32_t)sz);
        if (s2 != 348 && s2 != 540)
            return vpio_fail(err, errlen, VP_ERR_FORMAT,
                             "'%s': field 'sizeof_hdr' is %d (expected 348 "
                             "for NIfTI-1 or 540 for NIfTI-2)", p, (int)sz);
        h->swapped = 1;
        sz = s2;
    }
    h->ver = sz == 348 ? 1 : 2;
    if (n < (size_t)sz)
        return vpio_fail(err, errlen, VP_ERR_FORMAT,
                         "'%s': header is truncated at %zu bytes (expected "
                         "the %d-byte NIfTI-%d header)", p, n, (int)sz,
                         h->ver);
    if (h->ver == 1) {
        nifti_1_header x;

        memcpy(&x, b, sizeof x);
        if (h->swapped)
            swap_nifti_header(&x, 1);
        if (memcmp(x.magic, "n+1", 4) != 0 && memcmp(x.magic, "ni1", 4) != 0)
            return vpio_fail(err, errlen, VP_ERR_FORMAT,
                             "'%s': field 'magic' is '%.3s' (expected 'n+1' "
                             "or 'ni1'; Analyze 7.5 headers are not "
                             "supported)", p, x.magic);
        COPY_FIELDS(h, x);
    } else {
        nifti_2_header x;

        memcpy(&x, b, sizeof x);
        if (h->swapped)
            swap_nifti_header(&x, 2);
        if ((memcmp(x.magic, "n+2", 4) != 0 &&
             memcmp(x.magic, "ni2", 4) != 0) ||
            memcmp(x.magic + 4, "\r\n\032\n", 4) != 0)
            return vpio_fail(err, errlen, VP_ERR_FORMAT,
                             "'%s': field 'magic' is '%.3s' (expected 'n+2' "
                             "or 'ni2' followed by \\r\\n\\032\\n)", p,
                             x.magic);
        COPY_FIELDS(h, x);
    }
    return 0;
}

/* Our stored type for a NIfTI datatype code, or VP_FTYPE_NONE. */
static int nii_ftype(int dt)
{
    switch (dt) {
    case DT_INT8: return VP_FTYPE_INT8;
    case DT_UINT8: return VP_FTYPE_UINT8;
    case DT_INT16: return VP_FTYPE_INT16;
    case DT_UINT16: return VP_FTYPE_UINT16;
    case DT_INT32: return VP_FTYPE_INT32;
    case DT_UINT32: return VP_FTYPE_UINT32;
    case DT_FLOAT32: return VP_FTYPE_FLOAT32;
    case DT_FLOAT64: return VP_FTYPE_FLOAT64;
    default: return VP_FTYPE_NONE;
    }
}

/* Intents that hold one scalar per voxel: none, the statistics (their
 * parameters only say how to read the value), estimates, labels and
 * dimensionless values.  Vectors, matrices, point sets, RGB and the like
 * are not a scalar field. */
static int nii_intent_ok(int ic)
{
    return ic == NIFTI_INTENT_NONE ||
           (ic >= NIFTI_FIRST_STATCODE && ic <= NIFTI_LAST_STATCODE) ||
           ic == NIFTI_INTENT_ESTIMATE || ic == NIFTI_INTENT_LABEL ||
           ic == NIFTI_INTENT_NEURONAME || ic == NIFTI_INTENT_DIMLESS;
}

/* Check the fields that say what the voxels are and fill vf's layout. */
static int nii_layout(vp_volfile *vf, const nii_hdr *h, char *err,
                      size_t errlen)
{
    const char *p = vf->path;
    int i, nd = (int)h->dim[0];

    if (h->dim[0] < 3 || h->dim[0] > 7)
        return vpio_fail(err, errlen, VP_ERR_FORMAT,
                         "'%s': field 'dim[0]' is %lld (expected 3, a "
                         "volume; 4..7 only with the extra dims 1)", p,
                         (long long)h->dim[0]);
    for (i = 4; i <= nd; i++)
        if (h->dim[i] != 1)
            return vpio_fail(err, errlen, VP_ERR_FORMAT,
                             "'%s': field 'dim[%d]' is %lld with dim[0] = "
                             "%d (expected 1: one 3D volume, not a time "
                             "series or vector field)", p, i,
                             (long long)h->dim[i], nd);
    for (i = 1; i <= 3; i++)
        if (h->dim[i] < 1 || h->dim[i] > VP_MAX_DIM)
            return vpio_fail(err, errlen, VP_ERR_FORMAT,
                             "'%s': field 'dim[%d]' is %lld (expected "
                             "1..%d)", p, i, (long long)h->dim[i],
                             VP_MAX_DIM);
    vf->file_type = nii_ftype(h->datatype);
    if (vf->file_type == VP_FTYPE_NONE)
        return vpio_fail(err, errlen, VP_ERR_FORMAT,
                         "'%s': field 'datatype' is %d (%s) (expected a "
                         "scalar type: INT8, UINT8, INT16, UINT16, INT32, "
                         "UINT32, FLOAT32 or FLOAT64)", p, h->datatype,
                         nifti_datatype_string(h->datatype));
    if (h->bitpix != 8 * (int)vp_ftype_size(vf->file_type))
        return vpio_fail(err, errlen, VP_ERR_FORMAT,
                         "'%s': field 'bitpix' is %d (expected %d for "
                         "datatype %s)", p, h->bitpix,
                         8 * (int)vp_ftype_size(vf->file_type),
                         nifti_datatype_string(h->datatype));
    if (!nii_intent_ok(h->intent))
        return vpio_fail(err, errlen, VP_ERR_FORMAT,
                         "'%s': field 'intent_code' is %d (%s) (expected a "
                         "scalar per voxel: none, a statistic, estimate, "
                         "label, neuroname or dimless)", p, h->intent,
                         nifti_intent_string(h->intent));
    for (i = 1; i <= 3; i++)
        if (!isfinite(h->pixdim[i]) || h->pixdim[i] <= 0)
            return vpio_fail(err, errlen, VP_ERR_FORMAT,
                             "'%s': field 'pixdim[%d]' is %g (expected a "
                             "finite voxel spacing > 0)", p, i,
                             h->pixdim[i]);
    if (!isfinite(h->vox_offset) || h->vox_offset < 0 ||
        h->vox_offset != floor(h->vox_offset) || h->vox_offset > 1e15 ||
        (h->onefile && h->vox_offset < (h->ver == 1 ? 348 : 540)))
        return vpio_fail(err, errlen, VP_ERR_FORMAT,
                         "'%s': field 'vox_offset' is %g (expected a whole "
                         "number of bytes%s)", p, h->vox_offset,
                         h->onefile ? (h->ver == 1 ? ", at least 348"
                                                   : ", at least 540") : "");
    vf->slope = 1.0;
    vf->inter = 0.0;
    if (h->slope != 0) {
        if (!isfinite(h->slope) || !isfinite(h->inter))
            return vpio_fail(err, errlen, VP_ERR_FORMAT,
                             "'%s': fields 'scl_slope', 'scl_inter' are %g, "
                             "%g (expected finite numbers, or scl_slope 0 "
                             "for no rescale)", p, h->slope, h->inter);
        vf->slope = h->slope;
        vf->inter = h->inter;
    }
    for (i = 0; i < 3; i++)
        vf->dim[i] = (size_t)h->dim[i + 1];
#if defined(__BYTE_ORDER__) && __BYTE_ORDER__ == __ORDER_BIG_ENDIAN__
    vf->big_endian = !h->swapped;
#else
    vf->big_endian = h->swapped;
#endif
    return 0;
}

/* The index-to-world transform, in LPS millimetres. */
static int nii_geom(vp_volfile *vf, const nii_hdr *h, char *err,
                    size_t errlen)
{
    double col[3][3], org[3], mm = 1.0;
    const char *field;
    int a, c, space = VP_SPACE_LPS;

    switch (XYZT_TO_SPACE(h->xyzt_units)) {
    case NIFTI_UNITS_METER: mm = 1000.0; break;
    case NIFTI_UNITS_MICRON: mm = 0.001; break;
    default: break;             /* mm, or unknown: taken as mm */
    }
    if (h->sform_code > 0) {
        field = "srow_x/srow_y/srow_z (sform)";
        for (a = 0; a < 3; a++) {
            for (c = 0; c < 3; c++)
                col[a][c] = h->srow[c][a];
        }
        for (c = 0; c < 3; c++)
            org[c] = h->srow[c][3];
    } else if (h->qform_code > 0) {
        nifti_dmat44 m;
        double qq;

        field = "quatern_b/c/d (qform)";
        for (c = 0; c < 6; c++)
            if (!isfinite(h->quat[c]))
                return vpio_fail(err, errlen, VP_ERR_FORMAT,
                                 "'%s': qform fields quatern_b/c/d, "
                                 "qoffset_x/y/z are %g %g %g %g %g %g "
                                 "(expected finite numbers)", vf->path,
                                 h->quat[0], h->quat[1], h->quat[2],
                                 h->quat[3], h->quat[4], h->quat[5]);
        qq = h->quat[0] * h->quat[0] + h->quat[1] * h->quat[1] +
             h->quat[2] * h->quat[2];
        if (qq > 1.0 + 1e-5)
            return vpio_fail(err, errlen, VP_ERR_FORMAT,
                             "'%s': fields 'quatern_b/c/d' are %g %g %g, "
                             "b^2+c^2+d^2 = %g (expected at most 1, a unit "
                             "quaternion)", vf->path, h->quat[0], h->quat[1],
                             h->quat[2], qq);
        m = nifti_quatern_to_dmat44(h->quat[0], h->quat[1], h->quat[2],
                                    h->quat[3], h->quat[4], h->quat[5],
                                    h->pixdim[1], h->pixdim[2], h->pixdim[3],
                                    h->pixdim[0] < 0 ? -1.0 : 1.0);
        for (a = 0; a < 3; a++)
            for (c = 0; c < 3; c++)
                col[a][c] = m.m[c][a];
        for (c = 0; c < 3; c++)
            org[c] = m.m[c][3];
    } else {
        /* method 1: spacing only, axes without patient meaning */
        field = "pixdim";
        space = VP_SPACE_NONE;
        for (a = 0; a < 3; a++)
            for (c = 0; c < 3; c++)
                col[a][c] = a == c ? h->pixdim[a + 1] : 0.0;
        org[0] = org[1] = org[2] = 0.0;
    }
    for (c = 0; c < 3; c++) {
        /* RAS+ to LPS: negate world x and y (patient spaces only) */
        double f = (space == VP_SPACE_LPS && c < 2) ? -mm : mm;
        org[c] = org[c] * f + 0.0;      /* + 0.0: no negative zeros */
        for (a = 0; a < 3; a++)
            col[a][c] = col[a][c] * f + 0.0;
    }
    return vpio_geom_set(vf, col, org, space, vf->path, field, err, errlen);
}

/* Name of the partner of a .hdr/.img path with the other extension, and
 * ".gz" added (gz = 1) or not. */
static int nii_partner(char *dst, size_t len, const char *path,
                       const char *ext, int gz)
{
    const char *e = vpio_ends_with(path, ".gz") ? path + strlen(path) - 3
                                               : path + strlen(path);
    int n = snprintf(dst, len, "%.*s%s%s", (int)(e - path - 4), path, ext,
                     gz ? ".gz" : "");
    return n < 0 || (size_t)n >= len ? -1 : 0;
}

int vpio_nifti_open(vp_volfile *vf, int fd, uint64_t fsize, char *err,
                    size_t errlen)
{
    const char *p = vf->path;
    unsigned char buf[540];
    char hdr[1024], img[1024];
    nii_hdr h;
    size_t got = 0;
    int gz = 0, rc, pair, dfd = -1, dgz;
    uint64_t dsize, nbytes, off;

    (void)fd;
    pair = vpio_ends_with(p, ".hdr") || vpio_ends_with(p, ".hdr.gz") ||
           vpio_ends_with(p, ".img") || vpio_ends_with(p, ".img.gz");
    snprintf(hdr, sizeof hdr, "%s", p);
    if (vpio_ends_with(p, ".img") || vpio_ends_with(p, ".img.gz")) {
        /* named by its image: the header is beside it */
        if (nii_partner(hdr, sizeof hdr, p, ".hdr", 0) != 0)
            return vpio_fail(err, errlen, VP_ERR_BAD_VALUE,
                             "'%s': path too long", p);
        if (access(hdr, F_OK) != 0 &&
            (nii_partner(hdr, sizeof hdr, p, ".hdr", 1) != 0 ||
             access(hdr, F_OK) != 0))
            return vpio_fail(err, errlen, VP_ERR_IO,
                             "'%s': no header file '%.*s.hdr' beside it "
                             "(expected the .hdr of this NIfTI pair)", p,
                             (int)(strlen(p) - (vpio_ends_with(p, ".gz")
                                                ? 7 : 4)), p);
    }
    rc = nii_read_start(hdr, buf, sizeof buf, &got, &gz, err, errlen);
    if (rc)
        return rc;
    rc = nii_parse(&h, buf, got, hdr, err, errlen);
    if (rc)
        return rc;
    if (h.onefile && pair)
        return vpio_fail(err, errlen, VP_ERR_FORMAT,
                         "'%s': field 'magic' is 'n+%d' (a single .nii "
                         "file) in a .hdr/.img pair (expected 'ni%d')", hdr,
                         h.ver, h.ver);
    if (!h.onefile && !pair)
        return vpio_fail(err, errlen, VP_ERR_FORMAT,
                         "'%s': field 'magic' is 'ni%d' (a .hdr/.img pair) "
                         "in a single file (expected 'n+%d', or name the "
                         ".hdr)", hdr, h.ver, h.ver);
    rc = nii_layout(vf, &h, err, errlen);
    if (rc == 0)
        rc = nii_geom(vf, &h, err, errlen);
    if (rc)
        return rc;
    vf->type = (vf->slope == 1.0 && vf->inter == 0.0 &&
                vf->file_type <= VP_FTYPE_FLOAT32) ? vf->file_type
                                                   : VP_TYPE_FLOAT32;
    nbytes = vpio_data_bytes(vf->dim, vf->file_type);

    /* where the voxels are */
    if (!pair) {
        snprintf(img, sizeof img, "%s", p);
        dgz = gz;
    } else {
        int tries, t;

        /* .img, else .img.gz (the other way round for a .hdr.gz) */
        tries = vpio_ends_with(hdr, ".gz") ? 1 : 0;
        for (t = 0; t < 2; t++) {
            if (nii_partner(img, sizeof img, hdr, ".img", (tries + t) % 2))
                return vpio_fail(err, errlen, VP_ERR_BAD_VALUE,
                                 "'%s': path too long", hdr);
            if (access(img, F_OK) == 0)
                break;
        }
        if (t == 2) {
            nii_partner(img, sizeof img, hdr, ".img", 0);
            return vpio_fail(err, errlen, VP_ERR_IO,
                             "cannot open data file '%s' named by '%s': %s "
                             "(expected the .img or .img.gz of the pair)",
                             img, hdr, strerror(ENOENT));
        }
        dgz = -1;
    }
    rc = vpio_make_abs(vf->datapath, sizeof vf->datapath, img, p, err,
                       errlen);
    if (rc)
        return rc;
    dfd = vpio_open_rd(img, &dsize, err, errlen, pair ? hdr : NULL);
    if (dfd < 0)
        return dfd;
    if (dgz < 0) {
        unsigned char mg[2] = { 0, 0 };
        size_t g2 = 0;
        vpio_pread_full(dfd, mg, 2, 0, &g2);
        dgz = g2 == 2 && mg[0] == 0x1f && mg[1] == 0x8b;
    }
    off = (uint64_t)h.vox_offset;
    if (dgz) {
        /* the stream holds the header too (.nii.gz): the voxels start
         * vox_offset inflated bytes in */
        vf->gzip = VP_ZIP_GZIP;
        vf->offset = 0;
        vf->zoffset = off;
        rc = vpio_check_gzip(dfd, 0, dsize, off + nbytes, img,
                             pair ? "voxels" : "header and voxels", err,
                             errlen);
    } else {
        vf->gzip = VP_ZIP_NONE;
        vf->offset = off;
        if (dsize < off + nbytes)
            rc = vpio_fail(err, errlen, VP_ERR_IO,
                           "'%s': file is truncated at %llu bytes (expected "
                           "vox_offset %llu + %zux%zux%zu %s = %llu bytes)",
                           img, (vpio_ull)dsize, (vpio_ull)off, vf->dim[0],
                           vf->dim[1], vf->dim[2],
                           vp_ftype_name(vf->file_type),
                           (vpio_ull)(off + nbytes));
    }
    close(dfd);
    (void)fsize;
    if (rc)
        return rc;
    vf->format = VP_FMT_NIFTI;
    return 0;
}
