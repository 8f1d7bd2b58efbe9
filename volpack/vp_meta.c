/*
 * vp_meta.c: the MetaImage reader behind vp_volfile_open() (vp.h): .mha
 * (header and voxels in one file, ElementDataFile = LOCAL) and .mhd (the
 * voxels in the file ElementDataFile names, relative to the header).
 * The format is ITK's MetaIO (Kitware, "MetaIO" documentation and
 * metaImage.cxx): text lines "Key = Value" ending with ElementDataFile.
 *
 * Our own reader: Debian has no MetaIO library outside ITK, and the
 * header is a few text fields.  What we read: ObjectType, NDims (3),
 * DimSize, ElementType (MET_CHAR, MET_UCHAR, MET_SHORT, MET_USHORT,
 * MET_INT, MET_UINT, MET_LONG, MET_ULONG (32-bit in MetaIO), MET_FLOAT,
 * MET_DOUBLE), ElementNumberOfChannels (1), ElementSpacing (else
 * ElementSize), BinaryDataByteOrderMSB / ElementByteOrderMSB,
 * HeaderSize, CompressedData (a zlib stream, RFC 1950, not gzip),
 * CompressedDataSize, TransformMatrix (= Orientation = Rotation: nine
 * numbers, the elements 3a..3a+2 being the world direction of index
 * axis a, as ITK's MetaImageIO reads them), Offset (= Position =
 * Origin).  MetaIO defines no value rescale (ElementMin/ElementMax are
 * display hints), so the values are the stored ones.  The world of
 * MetaIO/ITK is LPS; AnatomicalOrientation is checked for form only (ITK
 * itself takes the axes from TransformMatrix).  Other keys (Comment,
 * CenterOfRotation, ...) do not change where the voxels are or lie.
 */
#include "vp_io_internal.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <unistd.h>

#define META_HEADER_MAX (1u << 20)

/* Header values as text until checked. */
typedef struct meta_hdr {
    char ndims[64], dimsize[256], etype[64], channels[64];
    char spacing[512], esize[512], msb[64], hsize[64];
    char compressed[64], csize[64], matrix[1024], offset[512];
    char anat[64], otype[64], datafile[1024], binary[64];
    uint64_t data_start;        /* byte after the ElementDataFile line */
} meta_hdr;

/* Parse up to max numbers from s into v; returns the count, or -1 when
 * a token is not a finite number. */
static int meta_numbers(const char *s, double *v, int max)
{
    int n = 0;

    for (;;) {
        char *end;
        double x;

        while (*s == ' ' || *s == '\t')
            s++;
        if (!*s)
            return n;
        x = strtod(s, &end);
        if (end == s || !isfinite(x) || (*end && *end != ' ' &&
                                         *end != '\t'))
            return -1;
        if (n == max)
            return max + 1;
        v[n++] = x;
        s = end;
    }
}

static int meta_bool(const char *s, int *v)
{
    if (strcasecmp(s, "true") == 0 || strcmp(s, "1") == 0) {
        *v = 1;
        return 0;
    }
    if (strcasecmp(s, "false") == 0 || strcmp(s, "0") == 0) {
        *v = 0;
        return 0;
    }
    return -1;
}

/* Read the header lines of buf[0..len) into h. */
static int meta_parse(meta_hdr *h, char *buf, size_t len, const char *p,
                      char *err, size_t errlen)
{
    static const struct { const char *key; size_t off, cap; } keys[] = {
#define K(name, field) { name, offsetof(meta_hdr, field), \
                         sizeof(((meta_hdr *)0)->field) }
        K("NDims", ndims), K("DimSize", dimsize),
        K("ElementType", etype), K("ElementNumberOfChannels", channels),
        K("ElementSpacing", spacing), K("ElementSize", esize),
        K("BinaryDataByteOrderMSB", msb), K("ElementByteOrderMSB", msb),
        K("HeaderSize", hsize), K("CompressedData", compressed),
        K("CompressedDataSize", csize), K("TransformMatrix", matrix),
        K("Orientation", matrix), K("Rotation", matrix),
        K("Offset", offset), K("Position", offset), K("Origin", offset),
        K("AnatomicalOrientation", anat), K("ObjectType", otype),
        K("BinaryData", binary), K("ElementDataFile", datafile),
#undef K
    };
    size_t pos = 0;
    int lineno = 0;

    memset(h, 0, sizeof *h);
    while (pos < len) {
        char *line = buf + pos, *nl = memchr(line, '\n', len - pos);
        char *eq, *key, *val;
        size_t i, n;

        lineno++;
        if (!nl)
            nl = buf + len;
        *nl = '\0';
        pos = (size_t)(nl - buf) + 1;
        n = strlen(line);
        while (n > 0 && (line[n - 1] == '\r' || line[n - 1] == ' ' ||
                         line[n - 1] == '\t'))
            line[--n] = '\0';
        if (n == 0)
            continue;
        eq = strchr(line, '=');
        if (!eq)
            return vpio_fail(err, errlen, VP_ERR_FORMAT,
                             "'%s': header line %d is '%.40s' (expected "
                             "'Key = Value')", p, lineno, line);
        *eq = '\0';
        key = line;
        while (*key == ' ' || *key == '\t')
            key++;
        for (n = strlen(key); n > 0 && (key[n - 1] == ' ' ||
                                        key[n - 1] == '\t');)
            key[--n] = '\0';
        val = eq + 1;
        while (*val == ' ' || *val == '\t')
            val++;
        for (i = 0; i < sizeof keys / sizeof keys[0]; i++)
            if (strcasecmp(key, keys[i].key) == 0)
                break;
        if (i < sizeof keys / sizeof keys[0]) {
            char *dst = (char *)h + keys[i].off;
            if (dst[0])
                return vpio_fail(err, errlen, VP_ERR_FORMAT,
                                 "'%s': field '%s' given twice (line %d; "
                                 "expected once)", p, key, lineno);
            if (strlen(val) >= keys[i].cap)
                return vpio_fail(err, errlen, VP_ERR_FORMAT,
                                 "'%s': field '%s' is too long (%zu bytes, "
                                 "expected at most %zu)", p, key,
                                 strlen(val), keys[i].cap - 1);
            if (!val[0])
                return vpio_fail(err, errlen, VP_ERR_FORMAT,
                                 "'%s': field '%s' is empty (line %d)", p,
                                 key, lineno);
            memcpy(dst, val, strlen(val) + 1);
        }
        if (strcasecmp(key, "ElementDataFile") == 0) {
            /* the last field: the voxels follow in a .mha */
            h->data_start = pos > len ? len : pos;
            return 0;
        }
    }
    return vpio_fail(err, errlen, VP_ERR_FORMAT,
                     "'%s': missing field 'ElementDataFile' (expected it "
                     "as the last header line, LOCAL or a file name)", p);
}

static int meta_ftype(const char *s)
{
    static const struct { const char *name; int t; } types[] = {
        {"MET_CHAR", VP_FTYPE_INT8}, {"MET_UCHAR", VP_FTYPE_UINT8},
        {"MET_SHORT", VP_FTYPE_INT16}, {"MET_USHORT", VP_FTYPE_UINT16},
        {"MET_INT", VP_FTYPE_INT32}, {"MET_UINT", VP_FTYPE_UINT32},
        {"MET_LONG", VP_FTYPE_INT32}, {"MET_ULONG", VP_FTYPE_UINT32},
        {"MET_FLOAT", VP_FTYPE_FLOAT32}, {"MET_DOUBLE", VP_FTYPE_FLOAT64},
    };
    size_t i;

    for (i = 0; i < sizeof types / sizeof types[0]; i++)
        if (strcasecmp(s, types[i].name) == 0)
            return types[i].t;
    return VP_FTYPE_NONE;
}

/* The layout fields: dims, type, byte order. */
static int meta_layout(vp_volfile *vf, const meta_hdr *h, char *err,
                       size_t errlen)
{
    const char *p = vf->path;
    double v[8];
    int n, i, b;

    if (h->otype[0] && strcasecmp(h->otype, "Image") != 0)
        return vpio_fail(err, errlen, VP_ERR_FORMAT,
                         "'%s': field 'ObjectType' is '%s' (expected "
                         "Image)", p, h->otype);
    if (!h->ndims[0])
        return vpio_fail(err, errlen, VP_ERR_FORMAT,
                         "'%s': missing field 'NDims' (expected 3)", p);
    if (meta_numbers(h->ndims, v, 1) != 1 || v[0] != 3)
        return vpio_fail(err, errlen, VP_ERR_FORMAT,
                         "'%s': field 'NDims' is '%s' (expected 3)", p,
                         h->ndims);
    if (!h->dimsize[0])
        return vpio_fail(err, errlen, VP_ERR_FORMAT,
                         "'%s': missing field 'DimSize' (expected 3 sizes)",
                         p);
    n = meta_numbers(h->dimsize, v, 3);
    if (n != 3)
        return vpio_fail(err, errlen, VP_ERR_FORMAT,
                         "'%s': field 'DimSize' is '%s' (expected 3 sizes, "
                         "one per NDims = 3)", p, h->dimsize);
    for (i = 0; i < 3; i++) {
        if (v[i] != floor(v[i]) || v[i] < 1 || v[i] > VP_MAX_DIM)
            return vpio_fail(err, errlen, VP_ERR_FORMAT,
                             "'%s': field 'DimSize' is '%s' (expected "
                             "1..%d per axis)", p, h->dimsize, VP_MAX_DIM);
        vf->dim[i] = (size_t)v[i];
    }
    if (!h->etype[0])
        return vpio_fail(err, errlen, VP_ERR_FORMAT,
                         "'%s': missing field 'ElementType' (expected "
                         "MET_UCHAR, MET_SHORT, MET_FLOAT, ...)", p);
    vf->file_type = meta_ftype(h->etype);
    if (vf->file_type == VP_FTYPE_NONE)
        return vpio_fail(err, errlen, VP_ERR_FORMAT,
                         "'%s': field 'ElementType' is '%s' (expected a "
                         "scalar type: MET_CHAR, MET_UCHAR, MET_SHORT, "
                         "MET_USHORT, MET_INT, MET_UINT, MET_LONG, "
                         "MET_ULONG, MET_FLOAT or MET_DOUBLE)", p, h->etype);
    if (h->channels[0] && (meta_numbers(h->channels, v, 1) != 1 ||
                           v[0] != 1))
        return vpio_fail(err, errlen, VP_ERR_FORMAT,
                         "'%s': field 'ElementNumberOfChannels' is '%s' "
                         "(expected 1, a scalar volume)", p, h->channels);
    if (h->binary[0] && (meta_bool(h->binary, &b) != 0 || !b))
        return vpio_fail(err, errlen, VP_ERR_FORMAT,
                         "'%s': field 'BinaryData' is '%s' (expected True; "
                         "text data is not supported)", p, h->binary);
    vf->big_endian = 0;
    if (h->msb[0] && meta_bool(h->msb, &vf->big_endian) != 0)
        return vpio_fail(err, errlen, VP_ERR_FORMAT,
                         "'%s': field 'BinaryDataByteOrderMSB' is '%s' "
                         "(expected True or False)", p, h->msb);
    vf->slope = 1.0;
    vf->inter = 0.0;
    vf->type = vf->file_type <= VP_FTYPE_FLOAT32 ? vf->file_type
                                                : VP_TYPE_FLOAT32;
    return 0;
}

/* The index-to-world transform (MetaIO world: LPS, millimetres). */
static int meta_geom(vp_volfile *vf, const meta_hdr *h, char *err,
                     size_t errlen)
{
    const char *p = vf->path, *sf = h->spacing[0] ? "ElementSpacing"
                                                  : "ElementSize";
    const char *st = h->spacing[0] ? h->spacing : h->esize;
    double sp[3] = {1, 1, 1}, m[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
    double org[3] = {0, 0, 0}, col[3][3];
    int a, c;

    if (st[0]) {
        if (meta_numbers(st, sp, 3) != 3)
            return vpio_fail(err, errlen, VP_ERR_FORMAT,
                             "'%s': field '%s' is '%s' (expected 3 numbers, "
                             "one per NDims = 3)", p, sf, st);
        for (a = 0; a < 3; a++)
            if (!(sp[a] > 0))
                return vpio_fail(err, errlen, VP_ERR_FORMAT,
                                 "'%s': field '%s' is '%s': axis %d spacing "
                                 "%g (expected a finite number > 0)", p, sf,
                                 st, a, sp[a]);
    }
    if (h->matrix[0] && meta_numbers(h->matrix, m, 9) != 9)
        return vpio_fail(err, errlen, VP_ERR_FORMAT,
                         "'%s': field 'TransformMatrix' is '%s' (expected 9 "
                         "finite numbers)", p, h->matrix);
    if (h->offset[0] && meta_numbers(h->offset, org, 3) != 3)
        return vpio_fail(err, errlen, VP_ERR_FORMAT,
                         "'%s': field 'Offset' is '%s' (expected 3 finite "
                         "numbers)", p, h->offset);
    if (h->anat[0]) {
        /* three letters, one of R/L, A/P, I/S each */
        int seen[3] = {0, 0, 0}, ok = strlen(h->anat) == 3;
        for (a = 0; ok && a < 3; a++) {
            const char *q = strchr("RLAPIS", h->anat[a] & ~0x20);
            int pair = q && h->anat[a] ? (int)(q - "RLAPIS") / 2 : -1;
            ok = pair >= 0 && !seen[pair];
            if (ok)
                seen[pair] = 1;
        }
        if (!ok)
            return vpio_fail(err, errlen, VP_ERR_FORMAT,
                             "'%s': field 'AnatomicalOrientation' is '%s' "
                             "(expected 3 letters, one of R/L, A/P, I/S "
                             "each, e.g. RAI)", p, h->anat);
    }
    for (a = 0; a < 3; a++) {
        /* the matrix must hold unit vectors; the spacing scales them */
        double len = sqrt(m[3 * a] * m[3 * a] + m[3 * a + 1] * m[3 * a + 1] +
                          m[3 * a + 2] * m[3 * a + 2]);
        if (!(fabs(len - 1) < 1e-3))
            return vpio_fail(err, errlen, VP_ERR_FORMAT,
                             "'%s': field 'TransformMatrix' is '%s': axis %d "
                             "direction has length %g (expected unit "
                             "direction vectors)", p, h->matrix, a, len);
        for (c = 0; c < 3; c++)
            col[a][c] = m[3 * a + c] / len * sp[a];
    }
    return vpio_geom_set(vf, col, org,
                         h->matrix[0] || h->offset[0] || h->anat[0]
                             ? VP_SPACE_LPS : VP_SPACE_NONE,
                         p, h->matrix[0] ? "TransformMatrix" : sf, err,
                         errlen);
}

int vpio_meta_open(vp_volfile *vf, int fd, uint64_t fsize, char *err,
                   size_t errlen)
{
    const char *p = vf->path;
    size_t got = 0;
    char *buf;
    meta_hdr h;
    int rc, comp = 0, local, dfd;
    uint64_t dsize, nbytes, off;
    double hs = 0, cs = -1;

    if ((rc = vpio_read_head(fd, fsize, META_HEADER_MAX, &buf, &got, p, err,
                             errlen)))
        return rc;
    rc = meta_parse(&h, buf, got, p, err, errlen);
    free(buf);
    if (rc == 0)
        rc = meta_layout(vf, &h, err, errlen);
    if (rc == 0)
        rc = meta_geom(vf, &h, err, errlen);
    if (rc)
        return rc;
    if (h.compressed[0] && meta_bool(h.compressed, &comp) != 0)
        return vpio_fail(err, errlen, VP_ERR_FORMAT,
                         "'%s': field 'CompressedData' is '%s' (expected "
                         "True or False)", p, h.compressed);
    if (h.hsize[0] && (meta_numbers(h.hsize, &hs, 1) != 1 ||
                       hs != floor(hs) || hs < -1 || (comp && hs != 0)))
        return vpio_fail(err, errlen, VP_ERR_FORMAT,
                         "'%s': field 'HeaderSize' is '%s' (expected a byte "
                         "count >= 0, or -1 for data at the end; 0 with "
                         "compressed data)", p, h.hsize);
    if (h.csize[0] && (!comp || meta_numbers(h.csize, &cs, 1) != 1 ||
                       cs != floor(cs) || cs < 1))
        return vpio_fail(err, errlen, VP_ERR_FORMAT,
                         "'%s': field 'CompressedDataSize' is '%s' (expected "
                         "a byte count > 0, with CompressedData = True)", p,
                         h.csize);
    if (strcmp(h.datafile, "LIST") == 0 || strncmp(h.datafile, "LIST ", 5) == 0
        || strchr(h.datafile, '%'))
        return vpio_fail(err, errlen, VP_ERR_FORMAT,
                         "'%s': field 'ElementDataFile' is '%s' (expected "
                         "LOCAL or one file name; lists of slice files are "
                         "not supported)", p, h.datafile);
    local = strcasecmp(h.datafile, "LOCAL") == 0;
    if (local)
        rc = vpio_make_abs(vf->datapath, sizeof vf->datapath, p, p, err,
                           errlen);
    else
        rc = vpio_data_path(vf->datapath, sizeof vf->datapath, p, h.datafile,
                            "ElementDataFile", err, errlen);
    if (rc)
        return rc;
    if (local) {
        dfd = fd;
        dsize = fsize;
        off = h.data_start;
    } else {
        dfd = vpio_open_rd(vf->datapath, &dsize, err, errlen, p);
        if (dfd < 0)
            return dfd;
        off = 0;
    }
    nbytes = vpio_data_bytes(vf->dim, vf->file_type);
    rc = 0;
    if (comp) {
        uint64_t avail = dsize > off ? dsize - off : 0;
        vf->gzip = VP_ZIP_ZLIB;
        vf->zoffset = 0;
        if (avail < 8)
            rc = vpio_fail(err, errlen, VP_ERR_IO,
                           "'%s': file is truncated at %llu bytes (expected "
                           "zlib data after byte %llu)", vf->datapath,
                           (vpio_ull)dsize, (vpio_ull)off);
        else if (cs >= 0 && (uint64_t)cs != avail)
            rc = vpio_fail(err, errlen, VP_ERR_FORMAT,
                           "'%s': field 'CompressedDataSize' is %.0f (the "
                           "file holds %llu compressed bytes after byte "
                           "%llu)", p, cs, (vpio_ull)avail, (vpio_ull)off);
    } else {
        vf->gzip = VP_ZIP_NONE;
        if (hs == -1)
            off = dsize >= nbytes ? dsize - nbytes : 0;
        else
            off += (uint64_t)hs;
        if (dsize < off + nbytes)
            rc = vpio_fail(err, errlen, VP_ERR_IO,
                           "'%s': file is truncated at %llu bytes (expected "
                           "%llu header bytes + %zux%zux%zu %s = %llu bytes)",
                           vf->datapath, (vpio_ull)dsize, (vpio_ull)off,
                           vf->dim[0], vf->dim[1], vf->dim[2],
                           vp_ftype_name(vf->file_type),
                           (vpio_ull)(off + nbytes));
    }
    if (dfd != fd)
        close(dfd);
    if (rc)
        return rc;
    vf->offset = off;
    vf->format = VP_FMT_META;
    return 0;
}
