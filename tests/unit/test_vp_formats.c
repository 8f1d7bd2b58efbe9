/*
 * test_vp_formats.c: unit tests for the scanner formats and types behind
 * vp_volfile_open() (volpack/vp_nifti.c, vp_meta.c, the NRRD geometry and
 * the type conversion in vp_io.c).
 *
 * Every file is written here byte by byte at the offsets of the format
 * definitions (NIfTI-1/-2 header tables, MetaIO keys, NRRD fields), in
 * both byte orders, without the library the reader uses, so the reader
 * is checked against an independent writer.  Values: each stored type
 * holds its extremes and random values; the reader must deliver exactly
 * (float)(slope * v + inter) computed in double (bit for bit), or the
 * native value for uint8/uint16/float32.  Geometry is checked against
 * closed forms (permutation sforms, a 90-degree quaternion with qfac -1,
 * RAS -> LPS), bad headers against the exact message text, and a real
 * MRI volume from Debian's mricron-data against its known header.
 */
#include "vp.h"
#include "tap.h"

#include <errno.h>
#include <float.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>
#include <zlib.h>

#define CH2 "/usr/share/mricron/templates/ch2.nii.gz"
#define CH2BETTER "/usr/share/mricron/templates/ch2better.nii.gz"

static const char *tmpdir;   /* tap_tmpdir's, removed at exit */
static char errbuf[1024];
static const size_t D[3] = {5, 4, 3};
#define NV 60

static const char *tpath(const char *name)
{
    static char buf[8][512];
    static int k;

    k = (k + 1) % 8;
    snprintf(buf[k], sizeof buf[k], "%s/%s", tmpdir, name);
    return buf[k];
}

static uint64_t rng = 0x243f6a8885a308d3ull;

static uint32_t rnd(void)
{
    rng ^= rng >> 12;
    rng ^= rng << 25;
    rng ^= rng >> 27;
    return (uint32_t)((rng * 0x2545f4914f6cdd1dull) >> 32);
}

/* ---- byte writers ---- */

static void put(unsigned char *p, const void *v, size_t n, int be)
{
    const unsigned char *s = v;
    uint16_t probe = 1;
    int host_be = *(unsigned char *)&probe == 0;
    size_t k;

    for (k = 0; k < n; k++)
        p[k] = be == host_be ? s[k] : s[n - 1 - k];
}
static void put16(unsigned char *p, int v, int be)
{
    int16_t x = (int16_t)v;
    put(p, &x, 2, be);
}
static void put32(unsigned char *p, int32_t v, int be) { put(p, &v, 4, be); }
static void put64(unsigned char *p, int64_t v, int be) { put(p, &v, 8, be); }
static void putf(unsigned char *p, double v, int be)
{
    float x = (float)v;
    put(p, &x, 4, be);
}
static void putd(unsigned char *p, double v, int be) { put(p, &v, 8, be); }

/* Stored values of type t (their extremes first), as doubles. */
static void make_values(int t, double v[NV])
{
    int i;

    for (i = 0; i < NV; i++) {
        double r = rnd() / 4294967296.0;
        switch (t) {
        case VP_FTYPE_INT8: v[i] = i == 0 ? -128 : i == 1 ? 127 :
                                   floor(r * 256) - 128; break;
        case VP_FTYPE_UINT8: v[i] = i == 0 ? 0 : i == 1 ? 255 :
                                    floor(r * 256); break;
        case VP_FTYPE_INT16: v[i] = i == 0 ? -32768 : i == 1 ? 32767 :
                                    i == 2 ? -1024 : floor(r * 65536) - 32768;
            break;
        case VP_FTYPE_UINT16: v[i] = i == 0 ? 0 : i == 1 ? 65535 :
                                     floor(r * 65536); break;
        case VP_FTYPE_INT32: v[i] = i == 0 ? -2147483648.0 :
                                    i == 1 ? 2147483647.0 :
                                    i == 2 ? 16777217 :
                                    floor(r * 4294967296.0) - 2147483648.0;
            break;
        case VP_FTYPE_UINT32: v[i] = i == 0 ? 0 : i == 1 ? 4294967295.0 :
                                     floor(r * 4294967296.0); break;
        case VP_FTYPE_FLOAT32: v[i] = (float)(r * 2e4 - 1e4); break;
        default: v[i] = i == 0 ? -3e38 : i == 1 ? 1e-300 : r * 2e6 - 1e6;
            break;
        }
    }
}

static void store(unsigned char *p, int t, double v, int be)
{
    switch (t) {
    case VP_FTYPE_INT8: case VP_FTYPE_UINT8:
        p[0] = (unsigned char)(int)(t == VP_FTYPE_INT8 ? (int8_t)v
                                                        : (uint8_t)v);
        break;
    case VP_FTYPE_INT16: put16(p, (int)v, be); break;
    case VP_FTYPE_UINT16: { uint16_t x = (uint16_t)v; put(p, &x, 2, be);
        break; }
    case VP_FTYPE_INT32: put32(p, (int32_t)v, be); break;
    case VP_FTYPE_UINT32: { uint32_t x = (uint32_t)v; put(p, &x, 4, be);
        break; }
    case VP_FTYPE_FLOAT32: putf(p, v, be); break;
    default: putd(p, v, be); break;
    }
}

static size_t data_of(unsigned char *out, int t, const double v[NV], int be)
{
    size_t ts = vp_ftype_size(t), i;

    for (i = 0; i < NV; i++)
        store(out + i * ts, t, v[i], be);
    return NV * ts;
}

static int write_file(const char *path, const void *a, size_t na,
                      const void *b, size_t nb, int gz)
{
    if (gz) {
        gzFile g = gzopen(path, "wb6");
        int ok;
        if (!g)
            return -1;
        ok = gzwrite(g, a, (unsigned)na) == (int)na &&
             (nb == 0 || gzwrite(g, b, (unsigned)nb) == (int)nb);
        return gzclose(g) == Z_OK && ok ? 0 : -1;
    } else {
        FILE *f = fopen(path, "wb");
        int ok;
        if (!f)
            return -1;
        ok = fwrite(a, 1, na, f) == na && (nb == 0 ||
                                           fwrite(b, 1, nb, f) == nb);
        return fclose(f) == 0 && ok ? 0 : -1;
    }
}

/* ---- NIfTI headers by offset (nifti1.h / nifti2.h tables) ---- */

typedef struct nii_spec {
    int ver, be, datatype, bitpix;
    long long dim[8];
    double pixdim[8];
    double vox_offset, slope, inter;
    int qform, sform, units, intent;
    double quat[6];
    double srow[3][4];
    const char *magic;          /* "n+1", "ni1", "n+2", ... */
} nii_spec;

static int nifti_dt(int t)
{
    switch (t) {
    case VP_FTYPE_INT8: return 256;
    case VP_FTYPE_UINT8: return 2;
    case VP_FTYPE_INT16: return 4;
    case VP_FTYPE_UINT16: return 512;
    case VP_FTYPE_INT32: return 8;
    case VP_FTYPE_UINT32: return 768;
    case VP_FTYPE_FLOAT32: return 16;
    default: return 64;
    }
}

static void nii_default(nii_spec *s, int ver, int t, int be)
{
    int i;

    memset(s, 0, sizeof *s);
    s->ver = ver;
    s->be = be;
    s->datatype = nifti_dt(t);
    s->bitpix = 8 * (int)vp_ftype_size(t);
    s->dim[0] = 3;
    for (i = 1; i <= 3; i++)
        s->dim[i] = (long long)D[i - 1];
    for (i = 4; i < 8; i++)
        s->dim[i] = 1;
    for (i = 0; i < 8; i++)
        s->pixdim[i] = 1;
    s->vox_offset = ver == 1 ? 352 : 544;
    s->magic = ver == 1 ? "n+1" : "n+2";
    s->units = 2;               /* mm */
}

/* The header bytes of s into h (352 or 544 bytes: header plus the
 * 4-byte extension flag); returns the count. */
static size_t nii_bytes(unsigned char *h, const nii_spec *s)
{
    int i, be = s->be;

    memset(h, 0, 544);
    if (s->ver == 1) {
        put32(h, 348, be);
        for (i = 0; i < 8; i++) {
            put16(h + 40 + 2 * i, (int)s->dim[i], be);
            putf(h + 76 + 4 * i, s->pixdim[i], be);
        }
        put16(h + 68, s->intent, be);
        put16(h + 70, s->datatype, be);
        put16(h + 72, s->bitpix, be);
        putf(h + 108, s->vox_offset, be);
        putf(h + 112, s->slope, be);
        putf(h + 116, s->inter, be);
        h[123] = (unsigned char)s->units;
        put16(h + 252, s->qform, be);
        put16(h + 254, s->sform, be);
        for (i = 0; i < 6; i++)
            putf(h + 256 + 4 * i, s->quat[i], be);
        for (i = 0; i < 4; i++) {
            putf(h + 280 + 4 * i, s->srow[0][i], be);
            putf(h + 296 + 4 * i, s->srow[1][i], be);
            putf(h + 312 + 4 * i, s->srow[2][i], be);
        }
        memcpy(h + 344, s->magic, 4);
        return 352;
    }
    put32(h, 540, be);
    memcpy(h + 4, s->magic, 4);
    memcpy(h + 8, "\r\n\032\n", 4);
    put16(h + 12, s->datatype, be);
    put16(h + 14, s->bitpix, be);
    for (i = 0; i < 8; i++) {
        put64(h + 16 + 8 * i, s->dim[i], be);
        putd(h + 104 + 8 * i, s->pixdim[i], be);
    }
    put64(h + 168, (int64_t)s->vox_offset, be);
    putd(h + 176, s->slope, be);
    putd(h + 184, s->inter, be);
    put32(h + 344, s->qform, be);
    put32(h + 348, s->sform, be);
    for (i = 0; i < 6; i++)
        putd(h + 352 + 8 * i, s->quat[i], be);
    for (i = 0; i < 4; i++) {
        putd(h + 400 + 8 * i, s->srow[0][i], be);
        putd(h + 432 + 8 * i, s->srow[1][i], be);
        putd(h + 464 + 8 * i, s->srow[2][i], be);
    }
    put32(h + 500, s->units, be);
    put32(h + 504, s->intent, be);
    return 544;
}

/* Write a single-file NIfTI (.nii or .nii.gz by name). */
static int write_nii(const char *path, const nii_spec *s, const void *data,
                     size_t n)
{
    unsigned char h[544];
    size_t hn = nii_bytes(h, s);
    size_t len = strlen(path);

    return write_file(path, h, hn, data, n,
                      len > 3 && strcmp(path + len - 3, ".gz") == 0);
}

/* ---- reading back ---- */

static float *read_f32(const vp_volfile *vf, int *rc)
{
    size_t lo[3] = {0, 0, 0}, i;
    size_t n = vf->dim[0] * vf->dim[1] * vf->dim[2];
    unsigned char *raw = malloc(n * 4 + 1);
    float *out = malloc(n * sizeof *out);

    *rc = vp_volfile_read(vf, lo, vf->dim, raw, errbuf, sizeof errbuf);
    if (*rc || !out) {
        free(raw);
        free(out);
        return NULL;
    }
    for (i = 0; i < n; i++) {
        if (vf->type == VP_TYPE_UINT8)
            out[i] = raw[i];
        else if (vf->type == VP_TYPE_UINT16) {
            uint16_t v;
            memcpy(&v, raw + 2 * i, 2);
            out[i] = v;
        } else
            memcpy(&out[i], raw + 4 * i, 4);
    }
    free(raw);
    return out;
}

/* vf delivers exactly the expected values, and a sub-box reads the same
 * voxels as the whole. */
static int check_values(const vp_volfile *vf, int t, const double v[NV],
                        double slope, double inter, const char *what)
{
    int rc, ok = 1;
    size_t i;
    float *got = read_f32(vf, &rc);
    size_t lo[3] = {1, 1, 1}, hi[3] = {4, 3, 3};
    unsigned char box[64 * 4];

    if (!got) {
        tap_diag("%s: %s", what, errbuf);
        return 0;
    }
    for (i = 0; i < NV && ok; i++) {
        float want = (float)(slope * v[i] + inter);
        if (memcmp(&got[i], &want, 4) != 0) {
            tap_diag("%s: voxel %zu is %.9g (expected %.9g from %.17g)", what,
                     i, (double)got[i], (double)want, v[i]);
            ok = 0;
        }
    }
    if (ok && vp_volfile_read(vf, lo, hi, box, errbuf, sizeof errbuf) == 0) {
        size_t x, y, z, k = 0, ts = vp_type_size(vf->type);
        for (z = 1; z < 3; z++)
            for (y = 1; y < 3; y++)
                for (x = 1; x < 4; x++, k++) {
                    float f;
                    size_t j = (z * D[1] + y) * D[0] + x;
                    if (ts == 1) f = box[k];
                    else if (ts == 2) { uint16_t u; memcpy(&u, box + 2 * k, 2);
                        f = u; }
                    else memcpy(&f, box + 4 * k, 4);
                    if (f != got[j])
                        ok = 0;
                }
        if (!ok)
            tap_diag("%s: the box [1,4)x[1,3)x[1,3) differs", what);
    } else if (ok) {
        tap_diag("%s: box: %s", what, errbuf);
        ok = 0;
    }
    free(got);
    (void)t;
    return ok;
}

static int delivered(int t, double slope, double inter)
{
    if (slope == 1 && inter == 0 && (t == VP_FTYPE_UINT8 ||
                                     t == VP_FTYPE_UINT16 ||
                                     t == VP_FTYPE_FLOAT32))
        return t;
    return VP_TYPE_FLOAT32;
}

/* ---- tests ---- */

static const char *nrrd_names[VP_FTYPE_COUNT][3] = {
    [VP_FTYPE_INT8] = {"signed char", "int8", "int8_t"},
    [VP_FTYPE_UINT8] = {"uchar", "unsigned char", "uint8_t"},
    [VP_FTYPE_INT16] = {"short", "signed short int", "int16_t"},
    [VP_FTYPE_UINT16] = {"ushort", "unsigned short int", "uint16"},
    [VP_FTYPE_INT32] = {"int", "signed int", "int32_t"},
    [VP_FTYPE_UINT32] = {"uint", "unsigned int", "uint32_t"},
    [VP_FTYPE_FLOAT32] = {"float", "float", "float"},
    [VP_FTYPE_FLOAT64] = {"double", "double", "double"},
};

static const char *meta_names[VP_FTYPE_COUNT] = {
    [VP_FTYPE_INT8] = "MET_CHAR", [VP_FTYPE_UINT8] = "MET_UCHAR",
    [VP_FTYPE_INT16] = "MET_SHORT", [VP_FTYPE_UINT16] = "MET_USHORT",
    [VP_FTYPE_INT32] = "MET_INT", [VP_FTYPE_UINT32] = "MET_UINT",
    [VP_FTYPE_FLOAT32] = "MET_FLOAT", [VP_FTYPE_FLOAT64] = "MET_DOUBLE",
};

/* Every stored type in both byte orders in every format. */
static void test_types_formats(void)
{
    static unsigned char data[NV * 8], z[NV * 8 + 64];
    int t, be, f;
    enum { F_RAW, F_NRRD, F_NRRDGZ, F_NII1, F_NII2, F_NIIGZ, F_PAIR,
           F_PAIRGZ, F_MHA, F_MHD, F_MHAZ, F_COUNT };
    static const char *fname[F_COUNT] = {
        "raw", "nrrd", "nrrd gzip", "nii (NIfTI-1)", "nii (NIfTI-2)",
        "nii.gz", "hdr/img", "hdr/img.gz", "mha", "mhd+raw", "mha zlib"};

    for (f = 0; f < F_COUNT; f++) {
        int ok = 1, n = 0;
        for (t = 1; t < VP_FTYPE_COUNT; t++)
            for (be = 0; be < 2; be++) {
                double v[NV];
                size_t nb;
                vp_volfile vf;
                char name[64], hdr[1024], what[128];
                int rc = -1;

                make_values(t, v);
                nb = data_of(data, t, v, be);
                snprintf(what, sizeof what, "%s %s %s", fname[f],
                         vp_ftype_name(t), be ? "BE" : "LE");
                if (f == F_RAW) {
                    snprintf(name, sizeof name, "v%d%d.raw", t, be);
                    write_file(tpath(name), "SKIP", 4, data, nb, 0);
                    rc = vp_volfile_raw(&vf, tpath(name), D, t, be, 4,
                                        errbuf, sizeof errbuf);
                } else if (f == F_NRRD || f == F_NRRDGZ) {
                    snprintf(name, sizeof name, "v%d%d%d.nrrd", t, be, f);
                    snprintf(hdr, sizeof hdr, "NRRD0004\ntype: %s\n"
                             "dimension: 3\nsizes: 5 4 3\nendian: %s\n"
                             "encoding: %s\n\n", nrrd_names[t][n++ % 3],
                             be ? "big" : "little",
                             f == F_NRRDGZ ? "gzip" : "raw");
                    if (f == F_NRRDGZ) {
                        char dn[80];
                        /* detached: the header names the gzip file */
                        snprintf(dn, sizeof dn, "%s.gz", name);
                        write_file(tpath(dn), data, nb, NULL, 0, 1);
                        snprintf(hdr + strlen(hdr) - 1, 200,
                                 "data file: %s\n", dn);
                        snprintf(name, sizeof name, "v%d%d%d.nhdr", t, be,
                                 f);
                        write_file(tpath(name), hdr, strlen(hdr), NULL, 0,
                                   0);
                    } else {
                        write_file(tpath(name), hdr, strlen(hdr), data, nb,
                                   0);
                    }
                    rc = vp_volfile_open(&vf, tpath(name), errbuf,
                                         sizeof errbuf);
                } else if (f == F_NII1 || f == F_NII2 || f == F_NIIGZ) {
                    nii_spec s;
                    nii_default(&s, f == F_NII2 ? 2 : 1, t, be);
                    snprintf(name, sizeof name, "v%d%d%d.nii%s", t, be, f,
                             f == F_NIIGZ ? ".gz" : "");
                    write_nii(tpath(name), &s, data, nb);
                    rc = vp_volfile_open(&vf, tpath(name), errbuf,
                                         sizeof errbuf);
                } else if (f == F_PAIR || f == F_PAIRGZ) {
                    nii_spec s;
                    unsigned char h[544];
                    char img[64];
                    nii_default(&s, 1, t, be);
                    s.magic = "ni1";
                    s.vox_offset = 0;
                    snprintf(name, sizeof name, "p%d%d%d.hdr", t, be, f);
                    snprintf(img, sizeof img, "p%d%d%d.img%s", t, be, f,
                             f == F_PAIRGZ ? ".gz" : "");
                    write_file(tpath(name), h, nii_bytes(h, &s) - 4, NULL,
                               0, 0);
                    write_file(tpath(img), data, nb, NULL, 0,
                               f == F_PAIRGZ);
                    /* named by the header, and by the image */
                    rc = vp_volfile_open(&vf, tpath(img), errbuf,
                                         sizeof errbuf);
                    if (rc == 0)
                        rc = vp_volfile_open(&vf, tpath(name), errbuf,
                                             sizeof errbuf);
                } else {
                    int local = f != F_MHD;
                    uLongf zn = sizeof z;
                    const void *payload = data;
                    size_t pn = nb;
                    if (f == F_MHAZ) {
                        compress2(z, &zn, data, nb, 6);
                        payload = z;
                        pn = zn;
                    }
                    snprintf(name, sizeof name, "m%d%d%d.%s", t, be, f,
                             local ? "mha" : "mhd");
                    snprintf(hdr, sizeof hdr, "ObjectType = Image\nNDims = 3\n"
                             "DimSize = 5 4 3\nElementType = %s\n"
                             "BinaryDataByteOrderMSB = %s\n%s"
                             "ElementDataFile = %s\n", meta_names[t],
                             be ? "True" : "False",
                             f == F_MHAZ ? "CompressedData = True\n" : "",
                             local ? "LOCAL" : "m.raw");
                    if (f == F_MHAZ)
                        snprintf(hdr + strlen(hdr), 100,
                                 "%s", ""), (void)0;
                    if (local) {
                        write_file(tpath(name), hdr, strlen(hdr), payload,
                                   pn, 0);
                    } else {
                        write_file(tpath(name), hdr, strlen(hdr), NULL, 0,
                                   0);
                        write_file(tpath("m.raw"), payload, pn, NULL, 0, 0);
                    }
                    rc = vp_volfile_open(&vf, tpath(name), errbuf,
                                         sizeof errbuf);
                }
                if (rc) {
                    tap_diag("%s: open: %s", what, errbuf);
                    ok = 0;
                    continue;
                }
                if (vf.file_type != t || vf.type != delivered(t, 1, 0)) {
                    tap_diag("%s: file_type %d type %d", what, vf.file_type,
                             vf.type);
                    ok = 0;
                }
                if (!check_values(&vf, t, v, 1, 0, what))
                    ok = 0;
            }
        tap_ok(ok, "%s: every stored type (int8 .. float64), both byte "
               "orders, delivers the stored values exactly", fname[f]);
    }
}

/* NIfTI scl_slope/scl_inter: applied, and slope 0 means none. */
static void test_rescale(void)
{
    static unsigned char data[NV * 8];
    double v[NV];
    nii_spec s;
    vp_volfile vf;
    int rc;

    make_values(VP_FTYPE_INT16, v);
    data_of(data, VP_FTYPE_INT16, v, 1);
    nii_default(&s, 1, VP_FTYPE_INT16, 1);
    s.slope = 0.5;
    s.inter = -1024;
    write_nii(tpath("scl.nii"), &s, data, NV * 2);
    rc = vp_volfile_open(&vf, tpath("scl.nii"), errbuf, sizeof errbuf);
    tap_ok(rc == 0 && vf.slope == 0.5 && vf.inter == -1024 &&
           vf.type == VP_TYPE_FLOAT32 &&
           check_values(&vf, VP_FTYPE_INT16, v, 0.5, -1024, "scl int16"),
           "NIfTI int16 with scl_slope 0.5, scl_inter -1024: float32 "
           "0.5 v - 1024 exactly");

    make_values(VP_FTYPE_UINT8, v);
    data_of(data, VP_FTYPE_UINT8, v, 0);
    nii_default(&s, 2, VP_FTYPE_UINT8, 0);
    s.slope = 0;
    s.inter = 99;
    write_nii(tpath("scl0.nii"), &s, data, NV);
    rc = vp_volfile_open(&vf, tpath("scl0.nii"), errbuf, sizeof errbuf);
    tap_ok(rc == 0 && vf.type == VP_TYPE_UINT8 && vf.slope == 1 &&
           vf.inter == 0 && check_values(&vf, 1, v, 1, 0, "scl0"),
           "NIfTI-2 uint8 with scl_slope 0: no rescale, delivered uint8");
    s.slope = 2;
    s.inter = 0;
    write_nii(tpath("scl2.nii"), &s, data, NV);
    rc = vp_volfile_open(&vf, tpath("scl2.nii"), errbuf, sizeof errbuf);
    tap_ok(rc == 0 && vf.type == VP_TYPE_FLOAT32 &&
           check_values(&vf, 1, v, 2, 0, "scl2"),
           "NIfTI uint8 with scl_slope 2: float32 2 v");

    /* float64 outside the float range, and rounding of int32 */
    {
        double big[NV];
        int i;
        for (i = 0; i < NV; i++)
            big[i] = i == 17 ? 1e39 : i;
        data_of(data, VP_FTYPE_FLOAT64, big, 0);
        nii_default(&s, 1, VP_FTYPE_FLOAT64, 0);
        write_nii(tpath("f64big.nii"), &s, data, NV * 8);
        rc = vp_volfile_open(&vf, tpath("f64big.nii"), errbuf,
                             sizeof errbuf);
        if (rc == 0) {
            float out[NV];
            size_t lo[3] = {0, 0, 0};
            rc = vp_volfile_read(&vf, lo, vf.dim, out, errbuf,
                                 sizeof errbuf);
        }
        tap_ok(rc == VP_ERR_DATA && strstr(errbuf, "voxel (2,3,0) is 1e+39")
               && strstr(errbuf, "float32 range"),
               "float64 beyond the float range refused naming the voxel: "
               "%s", errbuf);
        for (i = 0; i < NV; i++)
            big[i] = i == 5 ? NAN : i;
        data_of(data, VP_FTYPE_FLOAT64, big, 1);
        nii_default(&s, 1, VP_FTYPE_FLOAT64, 1);
        write_nii(tpath("f64nan.nii"), &s, data, NV * 8);
        rc = vp_volfile_open(&vf, tpath("f64nan.nii"), errbuf,
                             sizeof errbuf);
        if (rc == 0) {
            float out[NV];
            size_t lo[3] = {0, 0, 0};
            rc = vp_volfile_read(&vf, lo, vf.dim, out, errbuf,
                                 sizeof errbuf);
        }
        tap_ok(rc == VP_ERR_DATA && strstr(errbuf, "voxel (0,1,0) is nan"),
               "float64 NaN refused naming the voxel: %s", errbuf);
    }
}

static int near(double a, double b) { return fabs(a - b) < 1e-5; }

static int geom_is(const vp_volfile *vf, const double sp[3],
                   const double dir[3][3], const double org[3], int space)
{
    int a, c, ok = vf->space == space;

    for (a = 0; a < 3; a++) {
        ok = ok && near(vf->spacing[a], sp[a]) && near(vf->origin[a], org[a]);
        for (c = 0; c < 3; c++)
            ok = ok && near(vf->dir[a][c], dir[a][c]);
    }
    if (!ok)
        tap_diag("got spacing %g %g %g, dirs (%g,%g,%g) (%g,%g,%g) "
                 "(%g,%g,%g), origin %g %g %g, space %d", vf->spacing[0],
                 vf->spacing[1], vf->spacing[2], vf->dir[0][0],
                 vf->dir[0][1], vf->dir[0][2], vf->dir[1][0], vf->dir[1][1],
                 vf->dir[1][2], vf->dir[2][0], vf->dir[2][1], vf->dir[2][2],
                 vf->origin[0], vf->origin[1], vf->origin[2], vf->space);
    return ok;
}

static void test_geometry(void)
{
    static unsigned char data[NV];
    nii_spec s;
    vp_volfile vf;
    int rc, ver;

    memset(data, 7, sizeof data);
    for (ver = 1; ver <= 2; ver++) {
        /* sform: index i -> world -z (2 mm), j -> x (1.5), k -> y (3);
         * RAS -> LPS negates x and y */
        static const double sp[3] = {2, 1.5, 3};
        static const double dir[3][3] = {{0, 0, -1}, {-1, 0, 0},
                                         {0, -1, 0}};
        static const double org[3] = {-10, 20, 5};
        nii_default(&s, ver, VP_FTYPE_UINT8, ver == 2);
        s.sform = 2;
        s.qform = 1;            /* ignored: sform wins */
        s.quat[2] = 1;
        s.pixdim[1] = 2, s.pixdim[2] = 1.5, s.pixdim[3] = 3;
        s.srow[0][1] = 1.5, s.srow[0][3] = 10;
        s.srow[1][2] = 3, s.srow[1][3] = -20;
        s.srow[2][0] = -2, s.srow[2][3] = 5;
        write_nii(tpath("sform.nii"), &s, data, NV);
        rc = vp_volfile_open(&vf, tpath("sform.nii"), errbuf, sizeof errbuf);
        tap_ok(rc == 0 && geom_is(&vf, sp, dir, org, VP_SPACE_LPS),
               "NIfTI-%d sform (a permutation) wins over qform, RAS -> LPS",
               ver);
    }
    {
        /* qform: 90 degrees about z (b = c = 0, d = sin 45), qfac -1:
         * i -> +y, j -> -x, k -> -z in RAS; in LPS i -> -y, j -> +x */
        static const double sp[3] = {1, 2, 4};
        static const double dir[3][3] = {{0, -1, 0}, {1, 0, 0}, {0, 0, -1}};
        static const double org[3] = {-1, -2, 3};
        nii_default(&s, 1, VP_FTYPE_UINT8, 0);
        s.qform = 1;
        s.pixdim[0] = -1;
        s.pixdim[1] = 1, s.pixdim[2] = 2, s.pixdim[3] = 4;
        s.quat[2] = sqrt(0.5);
        s.quat[3] = 1, s.quat[4] = 2, s.quat[5] = 3;
        write_nii(tpath("qform.nii"), &s, data, NV);
        rc = vp_volfile_open(&vf, tpath("qform.nii"), errbuf, sizeof errbuf);
        tap_ok(rc == 0 && geom_is(&vf, sp, dir, org, VP_SPACE_LPS),
               "NIfTI qform: 90-degree quaternion with qfac -1, RAS -> LPS");
    }
    {
        static const double sp[3] = {2000, 500, 1000};
        static const double dir[3][3] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
        static const double org[3] = {0, 0, 0};
        nii_default(&s, 2, VP_FTYPE_UINT8, 1);
        s.pixdim[1] = 2, s.pixdim[2] = 0.5, s.pixdim[3] = 1;
        s.units = 1;            /* metres */
        write_nii(tpath("pix.nii"), &s, data, NV);
        rc = vp_volfile_open(&vf, tpath("pix.nii"), errbuf, sizeof errbuf);
        tap_ok(rc == 0 && geom_is(&vf, sp, dir, org, VP_SPACE_NONE),
               "NIfTI without qform/sform: pixdim only, no orientation, "
               "metres -> mm");
    }
    {
        static const double sp[3] = {2, 3, 4};
        static const double dir[3][3] = {{1, 0, 0}, {0, 1, 0}, {0, 0, -1}};
        static const double org[3] = {-1, -2, 3};
        const char *h = "NRRD0005\ntype: uchar\ndimension: 3\n"
                        "sizes: 5 4 3\nspace: RAS\nencoding: raw\n"
                        "space directions: (-2,0,0) (0,-3,0) (0,0,-4)\n"
                        "space origin: (1,2,3)\n\n";
        write_file(tpath("ras.nrrd"), h, strlen(h), data, NV, 0);
        rc = vp_volfile_open(&vf, tpath("ras.nrrd"), errbuf, sizeof errbuf);
        tap_ok(rc == 0 && geom_is(&vf, sp, dir, org, VP_SPACE_LPS),
               "NRRD space RAS: directions and origin negated in x, y");
    }
    {
        static const double sp[3] = {2, 3, 4};
        static const double dir[3][3] = {{0, 1, 0}, {-1, 0, 0}, {0, 0, 1}};
        static const double org[3] = {1, 2, 3};
        const char *h = "ObjectType = Image\nNDims = 3\nDimSize = 5 4 3\n"
                        "ElementSpacing = 2 3 4\n"
                        "TransformMatrix = 0 1 0 -1 0 0 0 0 1\n"
                        "Offset = 1 2 3\nAnatomicalOrientation = RAI\n"
                        "ElementType = MET_UCHAR\nElementDataFile = LOCAL\n";
        write_file(tpath("tm.mha"), h, strlen(h), data, NV, 0);
        rc = vp_volfile_open(&vf, tpath("tm.mha"), errbuf, sizeof errbuf);
        tap_ok(rc == 0 && geom_is(&vf, sp, dir, org, VP_SPACE_LPS),
               "MetaImage TransformMatrix elements 3a..3a+2 are axis a's "
               "direction (ITK order), Offset the origin, LPS");
    }
}

/* One bad file: the open fails with code and message parts. */
static void expect_bad(const char *name, int want, const char *s1,
                       const char *s2)
{
    vp_volfile vf;
    int rc = vp_volfile_open(&vf, tpath(name), errbuf, sizeof errbuf);
    /* one message naming the file (and, in s1/s2, the field and value) */
    int ok = rc == want && strstr(errbuf, name) && strstr(errbuf, s1) &&
             (!s2 || strstr(errbuf, s2)) && !strchr(errbuf, '\n');

    tap_ok(ok, "%s refused: %s", name, errbuf);
    if (!ok)
        tap_diag("rc %d (want %d)", rc, want);
}

static void bad_nii(const char *name, const nii_spec *s, size_t ndata)
{
    static unsigned char data[NV * 8];
    write_nii(tpath(name), s, data, ndata);
}

static void test_bad_nifti(void)
{
    nii_spec s;
    unsigned char h[544];

    nii_default(&s, 1, VP_FTYPE_INT16, 0);
    write_file(tpath("short.nii"), "\x5c\x01\0\0abc", 7, NULL, 0, 0);
    expect_bad("short.nii", VP_ERR_FORMAT, "short.nii': header is truncated "
               "at 7 bytes", "348-byte NIfTI-1 header");
    nii_bytes(h, &s);
    write_file(tpath("trunch.nii.gz"), h, 200, NULL, 0, 1);
    expect_bad("trunch.nii.gz", VP_ERR_FORMAT, "header is truncated at 200",
               NULL);
    bad_nii("truncd.nii", &s, NV * 2 - 1);
    expect_bad("truncd.nii", VP_ERR_IO, "truncd.nii': file is truncated at "
               "471 bytes", "vox_offset 352 + 5x4x3 int16 = 472 bytes");
    {
        /* a .nii.gz cut short: the gzip trailer is gone */
        char cmd[1200];
        bad_nii("cut.nii.gz", &s, NV * 2);
        snprintf(cmd, sizeof cmd, "%s", tpath("cut.nii.gz"));
        if (truncate(cmd, 60) != 0)
            tap_diag("truncate: %s", strerror(errno));
        expect_bad("cut.nii.gz", VP_ERR_IO, "cut.nii.gz': gzip data "
                   "inflates to", "truncated?");
    }
    s.dim[0] = 4, s.dim[4] = 2;
    bad_nii("dim4.nii", &s, NV * 4);
    expect_bad("dim4.nii", VP_ERR_FORMAT, "field 'dim[4]' is 2 with dim[0] "
               "= 4", "one 3D volume");
    s.dim[4] = 1;
    bad_nii("dim4ok.nii", &s, NV * 2);
    {
        vp_volfile vf;
        tap_ok(vp_volfile_open(&vf, tpath("dim4ok.nii"), errbuf,
                               sizeof errbuf) == 0 && vf.dim[2] == 3,
               "dim[0] = 4 with dim[4] = 1 is one volume (%s)",
               vf.path[0] ? "ok" : errbuf);
    }
    s.dim[0] = 2;
    bad_nii("dim2.nii", &s, NV * 2);
    expect_bad("dim2.nii", VP_ERR_FORMAT, "field 'dim[0]' is 2", "expected 3");
    s.dim[0] = 3;
    s.dim[2] = 0;
    bad_nii("dim0.nii", &s, NV * 2);
    expect_bad("dim0.nii", VP_ERR_FORMAT, "field 'dim[2]' is 0", "1..4096");
    s.dim[2] = 4;
    s.intent = 1007;
    bad_nii("vector.nii", &s, NV * 2);
    expect_bad("vector.nii", VP_ERR_FORMAT, "field 'intent_code' is 1007",
               "scalar per voxel");
    s.intent = 3;               /* a t statistic: one scalar per voxel */
    bad_nii("ttest.nii", &s, NV * 2);
    {
        vp_volfile vf;
        tap_ok(vp_volfile_open(&vf, tpath("ttest.nii"), errbuf,
                               sizeof errbuf) == 0,
               "a statistic intent (TTEST) is one scalar per voxel: read");
    }
    s.intent = 0;
    s.datatype = 32, s.bitpix = 64;
    bad_nii("complex.nii", &s, NV * 8);
    expect_bad("complex.nii", VP_ERR_FORMAT, "field 'datatype' is 32",
               "expected a scalar type");
    s.datatype = 128, s.bitpix = 24;
    bad_nii("rgb.nii", &s, NV * 3);
    expect_bad("rgb.nii", VP_ERR_FORMAT, "field 'datatype' is 128", NULL);
    s.datatype = 4, s.bitpix = 8;
    bad_nii("bitpix.nii", &s, NV * 2);
    expect_bad("bitpix.nii", VP_ERR_FORMAT, "field 'bitpix' is 8",
               "expected 16");
    s.bitpix = 16;
    s.pixdim[2] = 0;
    bad_nii("pix0.nii", &s, NV * 2);
    expect_bad("pix0.nii", VP_ERR_FORMAT, "field 'pixdim[2]' is 0",
               "spacing > 0");
    s.pixdim[2] = -1;
    bad_nii("pixneg.nii", &s, NV * 2);
    expect_bad("pixneg.nii", VP_ERR_FORMAT, "field 'pixdim[2]' is -1", NULL);
    s.pixdim[2] = NAN;
    bad_nii("pixnan.nii", &s, NV * 2);
    expect_bad("pixnan.nii", VP_ERR_FORMAT, "field 'pixdim[2]' is nan", NULL);
    s.pixdim[2] = 1;
    s.sform = 1;
    s.srow[0][0] = 1, s.srow[1][0] = 1, s.srow[2][2] = 1;
    bad_nii("singular.nii", &s, NV * 2);
    expect_bad("singular.nii", VP_ERR_FORMAT, "field 'srow_x/srow_y/srow_z "
               "(sform)'", "axis 1 vector (0,0,0) has length 0");
    s.srow[1][1] = 1, s.srow[0][0] = 1, s.srow[1][0] = 1;
    s.srow[0][1] = 1;           /* axes 0 and 1 parallel */
    bad_nii("parallel.nii", &s, NV * 2);
    expect_bad("parallel.nii", VP_ERR_FORMAT, "are singular", NULL);
    s.srow[0][0] = INFINITY;
    bad_nii("inf.nii", &s, NV * 2);
    expect_bad("inf.nii", VP_ERR_FORMAT, "is not finite", NULL);
    s.sform = 0;
    s.qform = 1;
    s.quat[0] = 0.9, s.quat[1] = 0.9;
    bad_nii("quat.nii", &s, NV * 2);
    expect_bad("quat.nii", VP_ERR_FORMAT, "fields 'quatern_b/c/d' are 0.9 "
               "0.9 0", "unit quaternion");
    s.qform = 0;
    s.slope = NAN;
    bad_nii("sclnan.nii", &s, NV * 2);
    expect_bad("sclnan.nii", VP_ERR_FORMAT, "'scl_slope', 'scl_inter' are "
               "nan", NULL);
    s.slope = 0;
    s.vox_offset = 100;
    bad_nii("voxoff.nii", &s, NV * 2);
    expect_bad("voxoff.nii", VP_ERR_FORMAT, "field 'vox_offset' is 100",
               "at least 348");
    s.vox_offset = 352;
    s.magic = "n+9";
    bad_nii("magic.nii", &s, NV * 2);
    expect_bad("magic.nii", VP_ERR_FORMAT, "field 'magic' is 'n+9'", NULL);
    memset(h, 0, sizeof h);
    write_file(tpath("zero.nii"), h, sizeof h, NULL, 0, 0);
    expect_bad("zero.nii", VP_ERR_FORMAT, "field 'sizeof_hdr' is 0",
               "348 for NIfTI-1 or 540");
    s.magic = "ni1";
    s.vox_offset = 0;
    write_file(tpath("lone.hdr"), h, nii_bytes(h, &s), NULL, 0, 0);
    expect_bad("lone.hdr", VP_ERR_IO, "cannot open data file", "lone.img");
}

static void test_bad_nrrd_geom(void)
{
    static unsigned char data[NV];
    static const struct { const char *name, *fields, *s1, *s2; } c[] = {
        {"sp2.nrrd", "spacings: 1 1\n", "field 'spacings' is '1 1'",
         "3 numbers"},
        {"sp0.nrrd", "spacings: 1 0 1\n", "axis 1 spacing 0",
         "finite number > 0"},
        {"spneg.nrrd", "spacings: 1 1 -2\n", "axis 2 spacing -2", NULL},
        {"spnan.nrrd", "spacings: nan 1 1\n", "axis 0 spacing nan", NULL},
        {"dir2.nrrd", "space: LPS\nspace directions: (1,0,0) (0,1,0)\n",
         "field 'space directions'", "axis 2"},
        {"dirsing.nrrd", "space: LPS\nspace directions: (1,0,0) (2,0,0) "
         "(0,0,1)\n", "are singular", NULL},
        {"dirnone.nrrd", "space: LPS\nspace directions: (1,0,0) none "
         "(0,0,1)\n", "axis 1", NULL},
        {"dirinf.nrrd", "space: LPS\nspace directions: (1,0,0) (0,inf,0) "
         "(0,0,1)\n", "axis 1", NULL},
        {"both.nrrd", "spacings: 1 1 1\nspace: LPS\nspace directions: "
         "(1,0,0) (0,1,0) (0,0,1)\n", "'spacings' and 'space directions' "
         "both given", NULL},
        {"space.nrrd", "space: up-down-sideways\nspace directions: (1,0,0) "
         "(0,1,0) (0,0,1)\n", "field 'space' is 'up-down-sideways'", NULL},
        {"orig.nrrd", "space: LPS\nspace directions: (1,0,0) (0,1,0) "
         "(0,0,1)\nspace origin: (1,2)\n", "field 'space origin' is '(1,2)'",
         NULL},
    };
    size_t i;

    for (i = 0; i < sizeof c / sizeof c[0]; i++) {
        char h[512];
        snprintf(h, sizeof h, "NRRD0005\ntype: uchar\ndimension: 3\n"
                 "sizes: 5 4 3\nencoding: raw\n%s\n", c[i].fields);
        write_file(tpath(c[i].name), h, strlen(h), data, NV, 0);
        expect_bad(c[i].name, VP_ERR_FORMAT, c[i].s1, c[i].s2);
    }
}

static void test_bad_meta(void)
{
    static unsigned char data[NV * 2];
    static const struct { const char *name, *fields, *s1, *s2; int rc; } c[] = {
        {"nd2.mha", "NDims = 2\nDimSize = 5 4\n", "field 'NDims' is '2'",
         "expected 3", VP_ERR_FORMAT},
        {"ds2.mha", "NDims = 3\nDimSize = 5 4\n", "field 'DimSize' is '5 4'",
         "3 sizes", VP_ERR_FORMAT},
        {"es0.mha", "NDims = 3\nDimSize = 5 4 3\nElementSpacing = 1 0 1\n",
         "field 'ElementSpacing' is '1 0 1': axis 1 spacing 0", NULL,
         VP_ERR_FORMAT},
        {"es2.mha", "NDims = 3\nDimSize = 5 4 3\nElementSpacing = 1 1\n",
         "field 'ElementSpacing' is '1 1'", "3 numbers", VP_ERR_FORMAT},
        {"tm.mha", "NDims = 3\nDimSize = 5 4 3\nTransformMatrix = 1 0 0 1 0 0 "
         "0 0 1\n", "are singular", NULL, VP_ERR_FORMAT},
        {"tm8.mha", "NDims = 3\nDimSize = 5 4 3\nTransformMatrix = 1 0 0 0 1 "
         "0 0 0\n", "field 'TransformMatrix'", "9 finite", VP_ERR_FORMAT},
        {"et.mha", "NDims = 3\nDimSize = 5 4 3\nElementType = MET_FLOAT_ARRAY"
         "\n", "field 'ElementType' is 'MET_FLOAT_ARRAY'", NULL,
         VP_ERR_FORMAT},
        {"ch.mha", "NDims = 3\nDimSize = 5 4 3\nElementNumberOfChannels = 3\n",
         "field 'ElementNumberOfChannels' is '3'", NULL, VP_ERR_FORMAT},
        {"list.mhd", "NDims = 3\nDimSize = 5 4 3\nElementType = MET_UCHAR\n"
         "ElementDataFile = LIST\n", "field 'ElementDataFile' is 'LIST'",
         NULL, VP_ERR_FORMAT},
        {"nofile.mhd", "NDims = 3\nDimSize = 5 4 3\nElementType = MET_UCHAR\n"
         "ElementDataFile = gone.raw\n", "cannot open data file", "gone.raw",
         VP_ERR_IO},
        {"csize.mha", "NDims = 3\nDimSize = 5 4 3\nElementType = MET_UCHAR\n"
         "CompressedData = True\nCompressedDataSize = 5\n",
         "field 'CompressedDataSize' is 5", NULL, VP_ERR_FORMAT},
        {"trunc.mha", "NDims = 3\nDimSize = 5 4 9\n", "file is truncated",
         NULL, VP_ERR_IO},
        {"nodf.mha", "NDims = 3\nDimSize = 5 4 3\n", "missing field "
         "'ElementDataFile'", NULL, VP_ERR_FORMAT},
    };
    size_t i;

    for (i = 0; i < sizeof c / sizeof c[0]; i++) {
        char h[512];
        int has_df = strstr(c[i].fields, "ElementDataFile") != NULL;
        if (strcmp(c[i].name, "nodf.mha") == 0)
            snprintf(h, sizeof h, "ObjectType = Image\n%s"
                     "ElementType = MET_UCHAR\n", c[i].fields);
        else
            snprintf(h, sizeof h, "ObjectType = Image\n%s%s%s",
                     c[i].fields, strstr(c[i].fields, "ElementType") ? ""
                     : "ElementType = MET_UCHAR\n",
                     has_df ? "" : "ElementDataFile = LOCAL\n");
        if (strcmp(c[i].name, "csize.mha") == 0) {
            unsigned char z[256];
            uLongf zn = sizeof z;
            compress2(z, &zn, data, NV, 6);
            write_file(tpath(c[i].name), h, strlen(h), z, zn, 0);
        } else {
            write_file(tpath(c[i].name), h, strlen(h), data, NV, 0);
        }
        expect_bad(c[i].name, c[i].rc, c[i].s1, c[i].s2);
    }
}

/* A real MRI volume: Debian's mricron-data, the Colin 27 template. */
static void test_real(void)
{
    vp_volfile vf;
    int rc;

    if (access(CH2, R_OK) != 0) {
        tap_skip_one("mricron-data is not installed (" CH2 ")",
                     "real NIfTI volume");
        tap_skip_one("mricron-data is not installed", "real NIfTI 0.5 mm");
        return;
    }
    rc = vp_volfile_open(&vf, CH2, errbuf, sizeof errbuf);
    {
        static const double sp[3] = {1, 1, 1};
        static const double dir[3][3] = {{-1, 0, 0}, {0, -1, 0}, {0, 0, 1}};
        static const double org[3] = {90, 125, -71};
        /* its sform (MNI, code 4): srow_x (1,0,0,-90), srow_y
         * (0,1,0,-125), srow_z (0,0,1,-71) */
        tap_ok(rc == 0 && vf.dim[0] == 181 && vf.dim[1] == 217 &&
               vf.dim[2] == 181 && vf.file_type == VP_FTYPE_UINT8 &&
               vf.gzip == VP_ZIP_GZIP && vf.zoffset == 352 &&
               geom_is(&vf, sp, dir, org, VP_SPACE_LPS),
               "ch2.nii.gz: 181x217x181 uint8 at 1 mm, sform in LPS (%s)",
               rc ? errbuf : "ok");
    }
    if (rc == 0) {
        /* a slab from the middle reads (each PE's brick of a .nii.gz) */
        size_t lo[3] = {0, 0, 90}, hi[3] = {181, 217, 91}, i, nz = 0;
        unsigned char *b = malloc(181 * 217);
        rc = b ? vp_volfile_read(&vf, lo, hi, b, errbuf, sizeof errbuf)
               : VP_ERR_NOMEM;
        for (i = 0; rc == 0 && i < 181 * 217; i++)
            nz += b[i] > 60;
        tap_ok(rc == 0 && nz > 5000, "ch2.nii.gz slice 90 holds the head "
               "(%zu voxels > 60)", nz);
        free(b);
    }
    rc = vp_volfile_open(&vf, CH2BETTER, errbuf, sizeof errbuf);
    tap_ok(rc == 0 && vf.dim[0] == 301 && vf.dim[1] == 370 &&
           vf.dim[2] == 316 && near(vf.spacing[0], 0.5) &&
           near(vf.spacing[2], 0.5) && vf.space == VP_SPACE_LPS,
           "ch2better.nii.gz: 301x370x316 at 0.5 mm, LPS (%s)",
           rc ? errbuf : "ok");
}

/* The resampler's NRRD carries the transform: write and read back. */
static void test_write_geom(void)
{
    static unsigned char data[NV];
    vp_volfile g, vf;
    int rc;
    static const double sp[3] = {0.5, 2, 3};
    static const double dir[3][3] = {{0, 1, 0}, {-1, 0, 0}, {0, 0, 1}};
    static const double org[3] = {4, -5, 6};

    memset(&g, 0, sizeof g);
    memcpy(g.spacing, sp, sizeof sp);
    memcpy(g.dir, dir, sizeof dir);
    memcpy(g.origin, org, sizeof org);
    g.space = VP_SPACE_LPS;
    rc = vp_nrrd_write_geom(tpath("g.nrrd"), data, VP_TYPE_UINT8, D, &g, 0,
                            errbuf, sizeof errbuf);
    if (rc == 0)
        rc = vp_volfile_open(&vf, tpath("g.nrrd"), errbuf, sizeof errbuf);
    tap_ok(rc == 0 && geom_is(&vf, sp, dir, org, VP_SPACE_LPS),
           "vp_nrrd_write_geom: spacing, directions, origin, LPS read back");
}

int main(void)
{
    if (!(tmpdir = tap_tmpdir("test_vp_formats")))
        return tap_done();
    test_types_formats();
    test_rescale();
    test_geometry();
    test_bad_nifti();
    test_bad_nrrd_geom();
    test_bad_meta();
    test_real();
    test_write_geom();
    return tap_done();
}
