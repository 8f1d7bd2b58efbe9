/*
 * test_vp_io.c: unit tests for the volume readers (volpack/vp_io.c) and
 * the generators, resampler and NRRD writer (volpack/vp_gen.c).
 *
 * Every file is generated at test time in a private directory under
 * /tmp: NRRD (attached and detached, raw and gzip, little and big
 * endian, uint8/uint16/float), .den (both byte orders), raw (with skip),
 * and one broken file per kind of bad input, whose error code and
 * message text are checked.  Values read must equal the values written
 * bit for bit (no tolerance: reading is a copy plus a byte swap).  The
 * generators are compared with their closed forms.
 */
#include "vp.h"
#include "tap.h"

#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>
#include <zlib.h>

#define BRAINSMALL "/usr/share/doc/libvolpack1-dev/examples/brainsmall.den"

static const char *tmpdir;   /* tap_tmpdir's, removed at exit */
static char errbuf[1024];

/* ---- helpers ---- */

static const char *tpath(const char *name)
{
    static char buf[8][512];
    static int k;

    k = (k + 1) % 8;
    snprintf(buf[k], sizeof buf[k], "%s/%s", tmpdir, name);
    return buf[k];
}

static uint64_t rng_state = 0x9e3779b97f4a7c15ull;

static uint32_t rnd(void)
{
    /* xorshift64*: reproducible across runs */
    rng_state ^= rng_state >> 12;
    rng_state ^= rng_state << 25;
    rng_state ^= rng_state >> 27;
    return (uint32_t)((rng_state * 0x2545f4914f6cdd1dull) >> 32);
}

static size_t nvox(const size_t d[3])
{
    return d[0] * d[1] * d[2];
}

/* Random voxels of the given type (floats finite, in [-1000, 1000]). */
static void *random_volume(int type, const size_t d[3])
{
    size_t n = nvox(d), i, ts = vp_type_size(type);
    unsigned char *p = malloc(n * ts);

    if (!p)
        return NULL;
    for (i = 0; i < n; i++) {
        if (type == VP_TYPE_UINT8) {
            p[i] = (unsigned char)rnd();
        } else if (type == VP_TYPE_UINT16) {
            uint16_t v = (uint16_t)rnd();
            memcpy(p + 2 * i, &v, 2);
        } else {
            float v = (float)((double)rnd() / 4294967296.0 * 2000.0 - 1000.0);
            memcpy(p + 4 * i, &v, 4);
        }
    }
    return p;
}

/* Copy of host-order voxels in the given byte order. */
static unsigned char *stored_bytes(const void *v, int type, size_t n, int be)
{
    size_t ts = vp_type_size(type), i, k;
    const unsigned char *s = v;
    unsigned char *p = malloc(n * ts);
    int host_be = 0;
    uint16_t probe = 1;

    if (!p)
        return NULL;
    memcpy(&host_be, &probe, 1);
    host_be = (host_be & 0xff) == 0;
    for (i = 0; i < n; i++)
        for (k = 0; k < ts; k++)
            p[i * ts + k] = (ts == 1 || be == host_be)
                                ? s[i * ts + k] : s[i * ts + ts - 1 - k];
    return p;
}

static int write_bytes(const char *path, const void *a, size_t na,
                       const void *b, size_t nb)
{
    FILE *f = fopen(path, "wb");
    int ok;

    if (!f)
        return -1;
    ok = fwrite(a, 1, na, f) == na && (nb == 0 || fwrite(b, 1, nb, f) == nb);
    return fclose(f) == 0 && ok ? 0 : -1;
}

/* Header text then data, the data gzip-compressed when gz. */
static int write_header_data(const char *path, const char *hdr,
                             const void *data, size_t n, int gz)
{
    int fd;
    gzFile g;
    const unsigned char *p = data;

    if (!gz)
        return write_bytes(path, hdr, strlen(hdr), data, n);
    fd = open(path, O_WRONLY | O_CREAT | O_TRUNC, 0644);
    if (fd < 0)
        return -1;
    if (write(fd, hdr, strlen(hdr)) != (ssize_t)strlen(hdr)) {
        close(fd);
        return -1;
    }
    g = gzdopen(fd, "wb");
    if (!g)
        return -1;
    while (n > 0) {
        unsigned step = n > (1u << 20) ? 1u << 20 : (unsigned)n;
        if (gzwrite(g, p, step) != (int)step) {
            gzclose(g);
            return -1;
        }
        p += step;
        n -= step;
    }
    return gzclose(g) == Z_OK ? 0 : -1;
}

static const char *nrrd_type_name(int type)
{
    return type == VP_TYPE_UINT8 ? "uchar"
           : type == VP_TYPE_UINT16 ? "unsigned short" : "float";
}

/* A NRRD file with attached header in the given order and encoding. */
static int make_nrrd(const char *path, const void *vox, int type,
                     const size_t d[3], int be, int gz)
{
    char hdr[512];
    unsigned char *st = stored_bytes(vox, type, nvox(d), be);
    int rc;

    if (!st)
        return -1;
    snprintf(hdr, sizeof hdr,
             "NRRD0004\n# test file\ntype: %s\ndimension: 3\n"
             "sizes: %zu %zu %zu\nspacings: 1.5 2 0.5\nendian: %s\n"
             "encoding: %s\nkinds: domain domain domain\n"
             "space: left-posterior-superior\nspace origin: (0,0,0)\n"
             "content: a:=b test\nmykey:=my: value\n\n",
             nrrd_type_name(type), d[0], d[1], d[2], be ? "big" : "little",
             gz ? "gzip" : "raw");
    rc = write_header_data(path, hdr, st, nvox(d) * vp_type_size(type), gz);
    free(st);
    return rc;
}

/* A .den file: header in the given byte order, uint8 voxels. */
static int make_den(const char *path, const uint8_t *vox, const int ml[3],
                    long length, int be, size_t keep_voxels)
{
    unsigned char h[62];
    short f[28];
    int i;

    memset(f, 0, sizeof f);
    f[0] = 1;                           /* version */
    for (i = 0; i < 3; i++) {
        f[1 + 3 + i] = (short)(ml[i] - 1);     /* orig_max */
        f[1 + 6 + i] = (short)ml[i];           /* orig_len */
        f[1 + 12 + i] = (short)(ml[i] - 1);    /* extr_max */
        f[1 + 15 + i] = (short)ml[i];          /* extr_len */
        f[1 + 21 + i] = (short)(ml[i] - 1);    /* map_max */
        f[1 + 24 + i] = (short)ml[i];          /* map_len */
    }
    for (i = 0; i < 28; i++) {
        uint16_t v = (uint16_t)f[i];
        h[2 * i] = (unsigned char)(be ? v >> 8 : v & 0xff);
        h[2 * i + 1] = (unsigned char)(be ? v & 0xff : v >> 8);
    }
    /* byte 56: warps, 58: length */
    h[56] = be ? 0 : 3;
    h[57] = be ? 3 : 0;
    for (i = 0; i < 4; i++) {
        uint32_t v = (uint32_t)length;
        int sh = be ? 8 * (3 - i) : 8 * i;
        h[58 + i] = (unsigned char)(v >> sh);
    }
    return write_bytes(path, h, sizeof h, vox, keep_voxels);
}

/* The sub-box [lo,hi) of a full volume, x fastest. */
static void *extract_box(const void *full, const size_t d[3], size_t ts,
                         const size_t lo[3], const size_t hi[3])
{
    size_t bx = hi[0] - lo[0], y, z;
    unsigned char *out = malloc((hi[0] - lo[0]) * (hi[1] - lo[1]) *
                                (hi[2] - lo[2]) * ts + 1);
    unsigned char *o = out;

    if (!out)
        return NULL;
    for (z = lo[2]; z < hi[2]; z++)
        for (y = lo[1]; y < hi[1]; y++) {
            memcpy(o, (const unsigned char *)full +
                   ((z * d[1] + y) * d[0] + lo[0]) * ts, bx * ts);
            o += bx * ts;
        }
    return out;
}

/* Read the whole volume; NULL on error (errbuf says why). */
static void *read_all(const vp_volfile *vf, int *rc)
{
    size_t lo[3] = { 0, 0, 0 };
    void *p = malloc(nvox(vf->dim) * vp_type_size(vf->type) + 1);

    *rc = p ? vp_volfile_read(vf, lo, vf->dim, p, errbuf, sizeof errbuf)
            : VP_ERR_NOMEM;
    if (*rc) {
        free(p);
        return NULL;
    }
    return p;
}

/* Compare random sub-box reads with the same part of the reference. */
static int check_boxes(const vp_volfile *vf, const void *ref, int nbox)
{
    size_t ts = vp_type_size(vf->type);
    int b, bad = 0;

    for (b = 0; b < nbox && !bad; b++) {
        size_t lo[3], hi[3], n;
        int k, rc;
        void *want, *got;

        for (k = 0; k < 3; k++) {
            size_t a = rnd() % vf->dim[k], c = rnd() % vf->dim[k];
            if (b % 5 == 1) {           /* whole rows / slices sometimes */
                a = 0;
                c = vf->dim[k] - 1;
            }
            lo[k] = a < c ? a : c;
            hi[k] = (a < c ? c : a) + 1;
        }
        if (b % 7 == 3) {               /* whole x rows: one run per z */
            lo[0] = 0;
            hi[0] = vf->dim[0];
        }
        n = (hi[0] - lo[0]) * (hi[1] - lo[1]) * (hi[2] - lo[2]);
        want = extract_box(ref, vf->dim, ts, lo, hi);
        got = malloc(n * ts + 1);
        rc = vp_volfile_read(vf, lo, hi, got, errbuf, sizeof errbuf);
        if (rc != 0 || memcmp(want, got, n * ts) != 0) {
            tap_diag("box [%zu,%zu)x[%zu,%zu)x[%zu,%zu): rc %d %s", lo[0],
                     hi[0], lo[1], hi[1], lo[2], hi[2], rc,
                     rc ? errbuf : "data differs");
            bad = 1;
        }
        free(want);
        free(got);
    }
    return !bad;
}

static void cut_file(const char *path, off_t size)
{
    if (truncate(path, size) != 0)
        tap_diag("truncate %s: %s", path, strerror(errno));
}

static int has(const char *hay, const char *needle)
{
    return strstr(hay, needle) != NULL;
}

/* The error check every bad-input test makes. */
static void expect_err(int rc, int want_rc, const char *name,
                       const char *sub1, const char *sub2)
{
    int ok = rc == want_rc && has(errbuf, sub1) && (!sub2 || has(errbuf, sub2));

    tap_ok(ok, "%s: rc %d, message names %s%s%s", name, rc, sub1,
           sub2 ? " and " : "", sub2 ? sub2 : "");
    if (!ok)
        tap_diag("got rc %d (want %d), message: %s", rc, want_rc, errbuf);
}

/* ---- tests ---- */

static void test_types(void)
{
    tap_ok(vp_type_size(VP_TYPE_UINT8) == 1 &&
           vp_type_size(VP_TYPE_UINT16) == 2 &&
           vp_type_size(VP_TYPE_FLOAT32) == 4 &&
           vp_type_size(VP_TYPE_NONE) == 0 && vp_type_size(99) == 0,
           "vp_type_size: 1, 2, 4, and 0 for invalid types");
    tap_ok(strcmp(vp_type_name(VP_TYPE_UINT8), "uint8") == 0 &&
           strcmp(vp_type_name(VP_TYPE_UINT16), "uint16") == 0 &&
           strcmp(vp_type_name(VP_TYPE_FLOAT32), "float32") == 0 &&
           strcmp(vp_type_name(-4), "none") == 0,
           "vp_type_name: uint8, uint16, float32, none");
}

/* Every type x both byte orders x both encodings, attached header. */
static void test_nrrd_roundtrip(void)
{
    static const int types[3] = { VP_TYPE_UINT8, VP_TYPE_UINT16,
                                  VP_TYPE_FLOAT32 };
    size_t d[3] = { 37, 23, 19 };
    int t, be, gz;

    for (t = 0; t < 3; t++) {
        void *vox = random_volume(types[t], d);
        for (be = 0; be < 2; be++)
            for (gz = 0; gz < 2; gz++) {
                char name[64];
                vp_volfile vf;
                void *got;
                int rc, ok;

                snprintf(name, sizeof name, "rt_%d_%d_%d.nrrd", t, be, gz);
                if (make_nrrd(tpath(name), vox, types[t], d, be, gz) != 0) {
                    tap_ok(0, "write %s", name);
                    continue;
                }
                rc = vp_volfile_open(&vf, tpath(name), errbuf,
                                     sizeof errbuf);
                ok = rc == 0 && vf.format == VP_FMT_NRRD &&
                     vf.type == types[t] && vf.big_endian == be &&
                     vf.gzip == gz && vf.dim[0] == d[0] &&
                     vf.dim[1] == d[1] && vf.dim[2] == d[2] &&
                     vf.spacing[0] == 1.5 && vf.spacing[1] == 2 &&
                     vf.spacing[2] == 0.5;
                got = ok ? read_all(&vf, &rc) : NULL;
                ok = ok && got &&
                     memcmp(got, vox, nvox(d) * vp_type_size(types[t])) == 0;
                tap_ok(ok, "nrrd %s %s-endian %s: header and voxels round "
                       "trip", vp_type_name(types[t]), be ? "big" : "little",
                       gz ? "gzip" : "raw");
                if (!ok)
                    tap_diag("rc %d: %s", rc, errbuf);
                free(got);
            }
        /* our own writer, both encodings */
        for (gz = 0; gz < 2; gz++) {
            char name[64];
            vp_volfile vf;
            void *got = NULL;
            int rc;
            struct stat st;
            char tmpname[600];

            snprintf(name, sizeof name, "w_%d_%d.nrrd", t, gz);
            rc = vp_nrrd_write(tpath(name), vox, types[t], d, gz, errbuf,
                               sizeof errbuf);
            snprintf(tmpname, sizeof tmpname, "%s.tmp.%ld", tpath(name),
                     (long)getpid());
            if (rc == 0)
                rc = vp_volfile_open(&vf, tpath(name), errbuf,
                                     sizeof errbuf);
            if (rc == 0)
                got = read_all(&vf, &rc);
            tap_ok(rc == 0 && got && vf.gzip == gz && vf.type == types[t] &&
                   memcmp(got, vox, nvox(d) * vp_type_size(types[t])) == 0 &&
                   stat(tmpname, &st) != 0,
                   "vp_nrrd_write %s %s: read back equal, no temp file left",
                   vp_type_name(types[t]), gz ? "gzip" : "raw");
            if (rc)
                tap_diag("rc %d: %s", rc, errbuf);
            free(got);
        }
        free(vox);
    }
}

/* Detached headers: relative data file, line skip, byte skip, -1, gzip. */
static void test_nhdr(void)
{
    size_t d[3] = { 19, 13, 11 };
    void *vox = random_volume(VP_TYPE_UINT16, d);
    size_t nb = nvox(d) * 2;
    unsigned char *be = stored_bytes(vox, VP_TYPE_UINT16, nvox(d), 1);
    char hdr[512];
    const char *pre = "line one\nline two\n";
    unsigned char *buf = malloc(nb + 64);
    vp_volfile vf;
    void *got;
    int rc;

    mkdir(tpath("sub"), 0755);
    /* data in a subdirectory, named relative to the header */
    write_bytes(tpath("sub/vol.raw"), be, nb, NULL, 0);
    snprintf(hdr, sizeof hdr, "NRRD0005\ntype: uint16\ndimension: 3\n"
             "sizes: %zu %zu %zu\nendian: big\nencoding: raw\n"
             "space directions: (2,0,0) (0,3,4) (0,0,1)\n"
             "data file: sub/vol.raw\n", d[0], d[1], d[2]);
    write_bytes(tpath("det.nhdr"), hdr, strlen(hdr), NULL, 0);
    rc = vp_volfile_open(&vf, tpath("det.nhdr"), errbuf, sizeof errbuf);
    got = rc == 0 ? read_all(&vf, &rc) : NULL;
    tap_ok(rc == 0 && got && memcmp(got, vox, nb) == 0 &&
           strcmp(vf.datapath, tpath("sub/vol.raw")) == 0 &&
           vf.spacing[0] == 2 && vf.spacing[1] == 5 && vf.spacing[2] == 1,
           ".nhdr detached, data file relative to the header's directory, "
           "spacing from space directions");
    if (rc)
        tap_diag("%s", errbuf);
    free(got);

    /* line skip then byte skip */
    memcpy(buf, pre, strlen(pre));
    memcpy(buf + strlen(pre), "XYZ", 3);
    write_bytes(tpath("skip.raw"), buf, strlen(pre) + 3, be, nb);
    snprintf(hdr, sizeof hdr, "NRRD0004\ntype: ushort\ndimension: 3\n"
             "sizes: %zu %zu %zu\nendian: big\nencoding: raw\n"
             "datafile: skip.raw\nlineskip: 2\nbyte skip: 3\n",
             d[0], d[1], d[2]);
    write_bytes(tpath("skip.nhdr"), hdr, strlen(hdr), NULL, 0);
    rc = vp_volfile_open(&vf, tpath("skip.nhdr"), errbuf, sizeof errbuf);
    got = rc == 0 ? read_all(&vf, &rc) : NULL;
    tap_ok(rc == 0 && got && memcmp(got, vox, nb) == 0 &&
           vf.offset == strlen(pre) + 3,
           ".nhdr with 'line skip: 2' and 'byte skip: 3' (offset %llu)",
           (unsigned long long)vf.offset);
    if (rc)
        tap_diag("%s", errbuf);
    free(got);

    /* byte skip -1: the data is the end of the file */
    snprintf(hdr, sizeof hdr, "NRRD0004\ntype: ushort\ndimension: 3\n"
             "sizes: %zu %zu %zu\nendian: big\nencoding: raw\n"
             "data file: ./skip.raw\nbyte skip: -1\n", d[0], d[1], d[2]);
    write_bytes(tpath("tail.nhdr"), hdr, strlen(hdr), NULL, 0);
    rc = vp_volfile_open(&vf, tpath("tail.nhdr"), errbuf, sizeof errbuf);
    got = rc == 0 ? read_all(&vf, &rc) : NULL;
    tap_ok(rc == 0 && got && memcmp(got, vox, nb) == 0,
           ".nhdr with 'byte skip: -1' reads the last bytes of the file");
    if (rc)
        tap_diag("%s", errbuf);
    free(got);

    /* detached gzip, CRLF line ends */
    write_header_data(tpath("vol.raw.gz"), "", be, nb, 1);
    snprintf(hdr, sizeof hdr, "NRRD0004\r\ntype: uint16\r\ndimension: 3\r\n"
             "sizes: %zu %zu %zu\r\nendian: big\r\nencoding: gz\r\n"
             "data file: vol.raw.gz\r\n", d[0], d[1], d[2]);
    write_bytes(tpath("gz.nhdr"), hdr, strlen(hdr), NULL, 0);
    rc = vp_volfile_open(&vf, tpath("gz.nhdr"), errbuf, sizeof errbuf);
    got = rc == 0 ? read_all(&vf, &rc) : NULL;
    tap_ok(rc == 0 && got && vf.gzip && memcmp(got, vox, nb) == 0,
           ".nhdr detached gzip data with CRLF header lines");
    if (rc)
        tap_diag("%s", errbuf);
    if (rc == 0)
        tap_ok(check_boxes(&vf, vox, 40),
               "detached gzip: 40 random sub-boxes equal the full read");
    else
        tap_skip_one("open failed", "detached gzip sub-boxes");
    free(got);
    free(buf);
    free(be);
    free(vox);
}

/* A relative name: path stays as given, datapath becomes absolute and
 * still works after a change of directory (PVM tasks start in $HOME). */
static void test_relative(void)
{
    char here[4096];
    vp_volfile vf, vf2;
    size_t lo[3] = { 0, 0, 0 };
    unsigned char *a = NULL, *b = NULL;
    int rc = -1, rc2 = -1;

    if (!getcwd(here, sizeof here) || chdir(tmpdir) != 0) {
        tap_skip_one("cannot change directory", "relative paths");
        return;
    }
    rc = vp_volfile_open(&vf, "le.den", errbuf, sizeof errbuf);
    if (rc == 0)
        rc = vp_volfile_open(&vf2, "./det.nhdr", errbuf, sizeof errbuf);
    if (chdir("/") != 0)
        tap_diag("chdir /: %s", strerror(errno));
    if (rc == 0) {
        a = malloc(nvox(vf.dim));
        b = malloc(nvox(vf2.dim) * 2);
        rc = vp_volfile_read(&vf, lo, vf.dim, a, errbuf, sizeof errbuf);
        rc2 = vp_volfile_read(&vf2, lo, vf2.dim, b, errbuf, sizeof errbuf);
    }
    tap_ok(rc == 0 && rc2 == 0 && strcmp(vf.path, "le.den") == 0 &&
           strcmp(vf.datapath, tpath("le.den")) == 0 &&
           strcmp(vf2.datapath, tpath("sub/vol.raw")) == 0,
           "relative names: path kept, datapath absolute, readable from "
           "another directory ('%s', '%s')", rc ? "" : vf.datapath,
           rc ? "" : vf2.datapath);
    if (rc || rc2)
        tap_diag("%s", errbuf);
    if (chdir(here) != 0)
        tap_diag("chdir back: %s", strerror(errno));
    free(a);
    free(b);
}

static void test_raw(void)
{
    size_t d[3] = { 21, 17, 9 };
    int t, be;
    static const int types[3] = { VP_TYPE_UINT8, VP_TYPE_UINT16,
                                  VP_TYPE_FLOAT32 };

    for (t = 0; t < 3; t++)
        for (be = 0; be < 2; be++) {
            void *vox = random_volume(types[t], d);
            unsigned char *st = stored_bytes(vox, types[t], nvox(d), be);
            char name[64];
            vp_volfile vf;
            void *got = NULL;
            int rc;

            snprintf(name, sizeof name, "raw_%d_%d.raw", t, be);
            write_bytes(tpath(name), "HEADER--17bytes--", 17, st,
                        nvox(d) * vp_type_size(types[t]));
            rc = vp_volfile_raw(&vf, tpath(name), d, types[t], be, 17,
                                errbuf, sizeof errbuf);
            if (rc == 0)
                got = read_all(&vf, &rc);
            tap_ok(rc == 0 && got && vf.format == VP_FMT_RAW &&
                   vf.offset == 17 &&
                   memcmp(got, vox, nvox(d) * vp_type_size(types[t])) == 0,
                   "raw %s %s-endian with a 17-byte skip", 
                   vp_type_name(types[t]), be ? "big" : "little");
            if (rc)
                tap_diag("%s", errbuf);
            free(got);
            free(st);
            free(vox);
        }
}

static void test_den(void)
{
    int ml[3] = { 23, 14, 9 };
    size_t d[3] = { 23, 14, 9 };
    uint8_t *vox = random_volume(VP_TYPE_UINT8, d);
    int be;

    for (be = 0; be < 2; be++) {
        vp_volfile vf;
        void *got = NULL;
        int rc;
        const char *p = tpath(be ? "be.den" : "le.den");

        make_den(p, vox, ml, (long)nvox(d), be, nvox(d));
        rc = vp_volfile_open(&vf, p, errbuf, sizeof errbuf);
        if (rc == 0)
            got = read_all(&vf, &rc);
        tap_ok(rc == 0 && got && vf.format == VP_FMT_DEN &&
               vf.type == VP_TYPE_UINT8 && vf.dim[0] == 23 &&
               vf.dim[1] == 14 && vf.dim[2] == 9 && vf.offset == 62 &&
               memcmp(got, vox, nvox(d)) == 0,
               ".den with a %s-endian header (version %s)",
               be ? "big" : "little", be ? "0x0100" : "1");
        if (rc)
            tap_diag("%s", errbuf);
        if (rc == 0 && be == 0)
            tap_ok(check_boxes(&vf, vox, 40),
                   ".den: 40 random sub-boxes equal the full read");
        free(got);
    }
    free(vox);
}

static void test_brainsmall(void)
{
    vp_volfile vf;
    FILE *f;
    unsigned char *ref, *got;
    size_t n = 128 * 128 * 84;
    int rc;

    if (access(BRAINSMALL, R_OK) != 0) {
        tap_skip_one("no " BRAINSMALL, "brainsmall.den header");
        return;
    }
    rc = vp_volfile_open(&vf, BRAINSMALL, errbuf, sizeof errbuf);
    tap_ok(rc == 0 && vf.format == VP_FMT_DEN && vf.dim[0] == 128 &&
           vf.dim[1] == 128 && vf.dim[2] == 84 && vf.offset == 62,
           "brainsmall.den: 128x128x84 uint8 at offset 62");
    if (rc) {
        tap_diag("%s", errbuf);
        return;
    }
    /* independent reference: the bytes after the 62-byte header */
    ref = malloc(n);
    f = fopen(BRAINSMALL, "rb");
    rc = !f || fseek(f, 62, SEEK_SET) != 0 || fread(ref, 1, n, f) != n;
    if (f)
        fclose(f);
    got = read_all(&vf, &rc);
    tap_ok(got && memcmp(got, ref, n) == 0,
           "brainsmall.den: voxels equal the file bytes after the header");
    if (got)
        tap_ok(check_boxes(&vf, ref, 40),
               "brainsmall.den: 40 random sub-boxes equal the full read");
    free(got);
    free(ref);
}

/* Sub-box reads on layouts that take each path of the raw reader: rows
 * farther apart than a page (one pread per row), rows bridged through
 * a scratch buffer, whole rows and whole slices. */
static void test_boxes(void)
{
    size_t dw[3] = { 3000, 5, 4 };       /* pitch 3000..12000 bytes */
    size_t dn[3] = { 33, 29, 17 };
    int t;
    static const int types[3] = { VP_TYPE_UINT8, VP_TYPE_UINT16,
                                  VP_TYPE_FLOAT32 };

    for (t = 0; t < 3; t++) {
        void *vox = random_volume(types[t], dw);
        unsigned char *st = stored_bytes(vox, types[t], nvox(dw), 1);
        vp_volfile vf;
        int rc;

        write_bytes(tpath("wide.raw"), "", 0, st,
                    nvox(dw) * vp_type_size(types[t]));
        rc = vp_volfile_raw(&vf, tpath("wide.raw"), dw, types[t], 1, 0,
                            errbuf, sizeof errbuf);
        tap_ok(rc == 0 && check_boxes(&vf, vox, 60),
               "raw %s 3000x5x4 big-endian: 60 random sub-boxes equal the "
               "full volume", vp_type_name(types[t]));
        free(st);
        free(vox);
    }
    for (t = 0; t < 3; t++) {
        void *vox = random_volume(types[t], dn);
        int gz;

        for (gz = 0; gz < 2; gz++) {
            vp_volfile vf;
            int rc;

            make_nrrd(tpath("box.nrrd"), vox, types[t], dn, t == 1, gz);
            rc = vp_volfile_open(&vf, tpath("box.nrrd"), errbuf,
                                 sizeof errbuf);
            tap_ok(rc == 0 && check_boxes(&vf, vox, 60),
                   "nrrd %s %s 33x29x17: 60 random sub-boxes equal the "
                   "full volume", vp_type_name(types[t]),
                   gz ? "gzip" : "raw");
        }
        free(vox);
    }
}

/* Bytes this process has read through read/pread so far (Linux
 * /proc/self/io 'rchar'), or -1 when unknown. */
static long long bytes_read_so_far(void)
{
    FILE *f = fopen("/proc/self/io", "r");
    char line[128];
    long long v = -1;

    if (!f)
        return -1;
    while (fgets(line, sizeof line, f))
        if (sscanf(line, "rchar: %lld", &v) == 1)
            break;
    fclose(f);
    return v;
}

/* Volumes over 2^32 bytes: a sparse 2048x2048x1024 uint8 file (4 GiB),
 * with marker voxels near the end. */
static void test_large(void)
{
    size_t d[3] = { 2048, 2048, 1024 };
    uint64_t total = (uint64_t)d[0] * d[1] * d[2];
    const char *p = tpath("big.raw");
    const char *hp = tpath("big.nrrd");
    const char *hdr = "NRRD0004\ntype: uint8\ndimension: 3\n"
                      "sizes: 2048 2048 1024\nencoding: raw\n\n";
    uint64_t hl = strlen(hdr);
    size_t lo[3] = { 2040, 2046, 1022 }, hi[3] = { 2048, 2048, 1024 };
    unsigned char box[8 * 2 * 2], one = 0;
    int fd, rc, ok;
    long long before, after;
    vp_volfile vf;

    fd = open(p, O_RDWR | O_CREAT | O_TRUNC, 0644);
    if (fd < 0 || ftruncate(fd, (off_t)total) != 0) {
        tap_skip_one("cannot make a 4 GiB sparse file", "volume > 2^32 B");
        if (fd >= 0)
            close(fd);
        return;
    }
    one = 77;       /* voxel (2047, 2047, 1023): the very last byte */
    ok = pwrite(fd, &one, 1, (off_t)(total - 1)) == 1;
    one = 55;       /* voxel (2041, 2046, 1022) */
    ok = ok && pwrite(fd, &one, 1,
                      (off_t)(((uint64_t)1022 * 2048 + 2046) * 2048 +
                              2041)) == 1;
    close(fd);
    rc = vp_volfile_raw(&vf, p, d, VP_TYPE_UINT8, 0, 0, errbuf,
                        sizeof errbuf);
    before = bytes_read_so_far();
    if (rc == 0)
        rc = vp_volfile_read(&vf, lo, hi, box, errbuf, sizeof errbuf);
    after = bytes_read_so_far();
    tap_ok(ok && rc == 0 && box[31] == 77 && box[1] == 55 && box[0] == 0,
           "raw 2048x2048x1024 (4 GiB): box at the end reads the markers "
           "at offsets beyond 2^32");
    if (rc)
        tap_diag("%s", errbuf);
    /* 8x2x2 voxels: two rows per slice 2040 bytes apart, bridged into
     * one pread of 2056 bytes per slice; allow 64 KiB of slack */
    if (before >= 0 && after >= 0)
        tap_ok(rc == 0 && after - before < 65536,
               "reading an 8x2x2 box of a 4 GiB raw file reads %lld bytes "
               "(expected < 64 KiB)", after - before);
    else
        tap_skip_one("no /proc/self/io", "bytes read for a small box");

    fd = open(hp, O_RDWR | O_CREAT | O_TRUNC, 0644);
    ok = fd >= 0 && write(fd, hdr, hl) == (ssize_t)hl &&
         ftruncate(fd, (off_t)(hl + total)) == 0;
    one = 99;
    ok = ok && pwrite(fd, &one, 1, (off_t)(hl + total - 1)) == 1;
    if (fd >= 0)
        close(fd);
    rc = vp_volfile_open(&vf, hp, errbuf, sizeof errbuf);
    if (rc == 0)
        rc = vp_volfile_read(&vf, lo, hi, box, errbuf, sizeof errbuf);
    tap_ok(ok && rc == 0 && vf.offset == hl && box[31] == 99,
           "nrrd 2048x2048x1024 attached: last voxel read past 2^32");
    if (rc)
        tap_diag("%s", errbuf);
    unlink(p);
    unlink(hp);
}

/* ---- bad input ---- */

static void test_bad_den(void)
{
    int ml[3] = { 128, 128, 84 };
    size_t n = 128 * 128 * 84;
    uint8_t *vox = calloc(n, 1);
    vp_volfile vf;
    int rc, bad[3];

    make_den(tpath("short.den"), vox, ml, (long)n, 0, 0);
    cut_file(tpath("short.den"), 30);
    rc = vp_volfile_open(&vf, tpath("short.den"), errbuf, sizeof errbuf);
    expect_err(rc, VP_ERR_IO, ".den shorter than its header",
               "short.den': file is truncated at 30 bytes", "62-byte .den "
               "header");

    make_den(tpath("trunc.den"), vox, ml, (long)n, 0, n - 100);
    rc = vp_volfile_open(&vf, tpath("trunc.den"), errbuf, sizeof errbuf);
    expect_err(rc, VP_ERR_IO, ".den with truncated voxels",
               "trunc.den': file is truncated at 1376218 bytes",
               "128x128x84 voxels = 1376318 bytes");

    make_den(tpath("len.den"), vox, ml, 1000, 0, n);
    rc = vp_volfile_open(&vf, tpath("len.den"), errbuf, sizeof errbuf);
    expect_err(rc, VP_ERR_FORMAT, ".den 'length' disagrees with map_len",
               "len.den': field 'length' is 1000",
               "128x128x84 = 1376256");

    bad[0] = 0; bad[1] = 128; bad[2] = 84;
    make_den(tpath("head.den"), vox, bad, 0, 0, n);
    rc = vp_volfile_open(&vf, tpath("head.den"), errbuf, sizeof errbuf);
    expect_err(rc, VP_ERR_FORMAT, ".den map_len 0",
               "head.den': field 'map_len' is 0x128x84 (expected 1..4096 "
               "per axis)", NULL);

    bad[0] = 5000; bad[1] = 2; bad[2] = 2;
    make_den(tpath("huge.den"), vox, bad, 20000, 1, 0);
    rc = vp_volfile_open(&vf, tpath("huge.den"), errbuf, sizeof errbuf);
    expect_err(rc, VP_ERR_FORMAT, ".den map_len over 4096 (big-endian)",
               "huge.den': field 'map_len' is 5000x2x2", "1..4096");

    make_den(tpath("ver.den"), vox, ml, (long)n, 0, n);
    {
        int fd = open(tpath("ver.den"), O_WRONLY);
        unsigned char v[2] = { 7, 0 };
        if (fd >= 0) {
            if (pwrite(fd, v, 2, 0) != 2)
                tap_diag("pwrite failed");
            close(fd);
        }
    }
    rc = vp_volfile_open(&vf, tpath("ver.den"), errbuf, sizeof errbuf);
    expect_err(rc, VP_ERR_FORMAT, ".den bad version",
               "ver.den': field 'version' is 7", "expected 1");
    free(vox);
}

/* Write a NRRD header (attached, 4x3x2 voxels of whatever follows). */
static int nrrd_text(const char *name, const char *hdr, size_t nbytes)
{
    unsigned char *z = calloc(nbytes + 1, 1);
    int rc = write_bytes(tpath(name), hdr, strlen(hdr), z, nbytes);

    free(z);
    return rc;
}

static void test_bad_nrrd(void)
{
    vp_volfile vf;
    int rc;

#define OPEN(name) vp_volfile_open(&vf, tpath(name), errbuf, sizeof errbuf)
    nrrd_text("sz0.nrrd", "NRRD0004\ntype: uint8\ndimension: 3\n"
              "sizes: 4 0 2\nencoding: raw\n\n", 24);
    rc = OPEN("sz0.nrrd");
    expect_err(rc, VP_ERR_FORMAT, "nrrd sizes with a 0",
               "sz0.nrrd': field 'sizes' is 4x0x2", "(expected 1..4096 per "
               "axis)");

    nrrd_text("szbig.nrrd", "NRRD0004\ntype: uint8\ndimension: 3\n"
              "sizes: 4 3 4097\nencoding: raw\n\n", 24);
    rc = OPEN("szbig.nrrd");
    expect_err(rc, VP_ERR_FORMAT, "nrrd size over 4096",
               "szbig.nrrd': field 'sizes' is 4x3x4097", "1..4096");

    nrrd_text("nosz.nrrd", "NRRD0004\ntype: uint8\ndimension: 3\n"
              "encoding: raw\n\n", 24);
    rc = OPEN("nosz.nrrd");
    expect_err(rc, VP_ERR_FORMAT, "nrrd without sizes",
               "nosz.nrrd': missing field 'sizes'", NULL);

    nrrd_text("sz2.nrrd", "NRRD0004\ntype: uint8\ndimension: 3\n"
              "sizes: 4 3\nencoding: raw\n\n", 24);
    rc = OPEN("sz2.nrrd");
    expect_err(rc, VP_ERR_FORMAT, "nrrd with 2 sizes for dimension 3",
               "sz2.nrrd': field 'sizes' is '4 3'", "expected 3 sizes");

    nrrd_text("dim4.nrrd", "NRRD0004\ntype: uint8\ndimension: 4\n"
              "sizes: 4 3 2 1\nencoding: raw\n\n", 24);
    rc = OPEN("dim4.nrrd");
    expect_err(rc, VP_ERR_FORMAT, "nrrd dimension 4",
               "dim4.nrrd': field 'dimension' is 4 (expected 3)", NULL);

    nrrd_text("long.nrrd", "NRRD0004\ntype: longlong\ndimension: 3\n"
              "sizes: 4 3 2\nendian: little\nencoding: raw\n\n", 192);
    rc = OPEN("long.nrrd");
    expect_err(rc, VP_ERR_FORMAT, "nrrd unsupported type",
               "long.nrrd': field 'type' is 'longlong'",
               "expected int8, uint8, int16, uint16, int32, uint32, float "
               "or double");

    nrrd_text("hex.nrrd", "NRRD0004\ntype: uint8\ndimension: 3\n"
              "sizes: 4 3 2\nencoding: hex\n\n", 48);
    rc = OPEN("hex.nrrd");
    expect_err(rc, VP_ERR_FORMAT, "nrrd unsupported encoding",
               "hex.nrrd': field 'encoding' is 'hex'",
               "expected raw or gzip");

    nrrd_text("mid.nrrd", "NRRD0004\ntype: uint16\ndimension: 3\n"
              "sizes: 4 3 2\nendian: middle\nencoding: raw\n\n", 48);
    rc = OPEN("mid.nrrd");
    expect_err(rc, VP_ERR_FORMAT, "nrrd bad endian",
               "mid.nrrd': field 'endian' is 'middle'",
               "expected little or big");

    nrrd_text("noend.nrrd", "NRRD0004\ntype: float\ndimension: 3\n"
              "sizes: 4 3 2\nencoding: raw\n\n", 96);
    rc = OPEN("noend.nrrd");
    expect_err(rc, VP_ERR_FORMAT, "nrrd float without endian",
               "noend.nrrd': missing field 'endian'", NULL);

    nrrd_text("magic.nrrd", "NRRD0009\ntype: uint8\ndimension: 3\n"
              "sizes: 4 3 2\nencoding: raw\n\n", 24);
    rc = OPEN("magic.nrrd");
    expect_err(rc, VP_ERR_FORMAT, "nrrd unknown magic",
               "magic.nrrd': bad magic 'NRRD0009'", NULL);

    nrrd_text("trunc.nrrd", "NRRD0004\ntype: uint16\ndimension: 3\n"
              "sizes: 4 3 2\nendian: big\nencoding: raw\n\n", 47);
    rc = OPEN("trunc.nrrd");
    expect_err(rc, VP_ERR_IO, "nrrd raw data one byte short",
               "trunc.nrrd': file is truncated", "4x3x2 uint16");

    nrrd_text("list.nhdr", "NRRD0004\ntype: uint8\ndimension: 3\n"
              "sizes: 4 3 2\nencoding: raw\ndata file: LIST\na.raw\n", 0);
    rc = OPEN("list.nhdr");
    expect_err(rc, VP_ERR_FORMAT, "nhdr with a list of data files",
               "list.nhdr': field 'data file' is 'LIST'", NULL);

    nrrd_text("gone.nhdr", "NRRD0004\ntype: uint8\ndimension: 3\n"
              "sizes: 4 3 2\nencoding: raw\ndata file: gone.raw\n", 0);
    rc = OPEN("gone.nhdr");
    expect_err(rc, VP_ERR_IO, "nhdr whose data file is missing",
               "cannot open data file '", "gone.raw' named by '");
    tap_ok(has(errbuf, "gone.nhdr'") && has(errbuf, strerror(ENOENT)),
           "missing data file message names the header and the errno text");

    nrrd_text("nodata.nhdr", "NRRD0004\ntype: uint8\ndimension: 3\n"
              "sizes: 4 3 2\nencoding: raw", 0);
    rc = OPEN("nodata.nhdr");
    expect_err(rc, VP_ERR_FORMAT, "nhdr without 'data file'",
               "nodata.nhdr': missing field 'data file'", NULL);

    nrrd_text("junk.nrrd", "NRRD0004\ntype: uint8\nthis is junk\n\n", 0);
    rc = OPEN("junk.nrrd");
    expect_err(rc, VP_ERR_FORMAT, "nrrd header line without ': '",
               "junk.nrrd': header line 3 is 'this is junk'", NULL);

    nrrd_text("twice.nrrd", "NRRD0004\ntype: uint8\ntype: uint8\n"
              "dimension: 3\nsizes: 4 3 2\nencoding: raw\n\n", 24);
    rc = OPEN("twice.nrrd");
    expect_err(rc, VP_ERR_FORMAT, "nrrd field given twice",
               "twice.nrrd': field 'type' appears twice", NULL);
#undef OPEN
}

static void test_bad_gzip(void)
{
    size_t d[3] = { 40, 30, 20 };
    void *vox = random_volume(VP_TYPE_FLOAT32, d);
    const char *p = tpath("gzbad.nrrd");
    vp_volfile vf;
    struct stat st;
    void *got;
    int rc;

    /* cut the file: the trailer's length no longer matches */
    make_nrrd(p, vox, VP_TYPE_FLOAT32, d, 0, 1);
    stat(p, &st);
    cut_file(p, st.st_size - 1000);
    rc = vp_volfile_open(&vf, p, errbuf, sizeof errbuf);
    expect_err(rc, VP_ERR_IO, "truncated gzip nrrd at open",
               "gzbad.nrrd': gzip data inflates to", "expected 96000");

    /* file cut after it was opened: the stream ends early while reading */
    make_nrrd(p, vox, VP_TYPE_FLOAT32, d, 0, 1);
    rc = vp_volfile_open(&vf, p, errbuf, sizeof errbuf);
    stat(p, &st);
    cut_file(p, st.st_size / 2);
    got = rc == 0 ? read_all(&vf, &rc) : NULL;
    expect_err(rc, VP_ERR_IO, "gzip stream ending early during a read",
               "gzbad.nrrd': gzip data ends after", "expected 96000");
    free(got);

    /* a flipped bit in the compressed data: the CRC check catches it even
     * where the data are stored blocks */
    make_nrrd(p, vox, VP_TYPE_FLOAT32, d, 0, 1);
    rc = vp_volfile_open(&vf, p, errbuf, sizeof errbuf);
    stat(p, &st);
    {
        int fd = open(p, O_RDWR);
        unsigned char c;
        off_t at = st.st_size - 2000;
        if (fd >= 0 && pread(fd, &c, 1, at) == 1) {
            c ^= 0x10;
            if (pwrite(fd, &c, 1, at) != 1)
                tap_diag("pwrite failed");
        }
        if (fd >= 0)
            close(fd);
    }
    got = rc == 0 ? read_all(&vf, &rc) : NULL;
    expect_err(rc, VP_ERR_IO, "corrupt gzip data", "gzbad.nrrd': gzip data",
               "corrupt");
    free(got);

    /* not gzip at all */
    nrrd_text("notgz.nrrd", "NRRD0004\ntype: uint8\ndimension: 3\n"
              "sizes: 4 3 2\nencoding: gzip\n\n", 24);
    rc = vp_volfile_open(&vf, tpath("notgz.nrrd"), errbuf, sizeof errbuf);
    expect_err(rc, VP_ERR_FORMAT, "gzip encoding without gzip data",
               "notgz.nrrd': data at byte", "expected gzip magic 1f 8b");
    free(vox);
}

static void test_bad_raw(void)
{
    size_t d[3] = { 10, 10, 10 }, d0[3] = { 10, 0, 10 };
    size_t dbig[3] = { 10, 4097, 10 };
    unsigned char *z = calloc(2000, 1);
    vp_volfile vf;
    int rc;

    write_bytes(tpath("r.raw"), z, 1999, NULL, 0);
    rc = vp_volfile_raw(&vf, tpath("r.raw"), d, VP_TYPE_UINT16, 0, 0,
                        errbuf, sizeof errbuf);
    expect_err(rc, VP_ERR_IO, "raw file one byte short",
               "r.raw': file is truncated at 1999 bytes",
               "10x10x10 uint16 = 2000 bytes");
    rc = vp_volfile_raw(&vf, tpath("r.raw"), d, VP_TYPE_UINT8, 0, 1000,
                        errbuf, sizeof errbuf);
    expect_err(rc, VP_ERR_IO, "raw file too short for skip + data",
               "r.raw': file is truncated", "1000-byte skip");
    rc = vp_volfile_raw(&vf, tpath("r.raw"), d0, VP_TYPE_UINT8, 0, 0,
                        errbuf, sizeof errbuf);
    expect_err(rc, VP_ERR_BAD_VALUE, "raw dims with a 0",
               "r.raw': raw dims are 10x0x10", "1..4096 per axis");
    rc = vp_volfile_raw(&vf, tpath("r.raw"), dbig, VP_TYPE_UINT8, 0, 0,
                        errbuf, sizeof errbuf);
    expect_err(rc, VP_ERR_BAD_VALUE, "raw dims over 4096",
               "r.raw': raw dims are 10x4097x10", NULL);
    rc = vp_volfile_raw(&vf, tpath("r.raw"), d, 99, 0, 0, errbuf,
                        sizeof errbuf);
    expect_err(rc, VP_ERR_BAD_VALUE, "raw unknown type",
               "r.raw': raw type is 99", "a stored type, enum vp_ftype");
    rc = vp_volfile_raw(&vf, tpath("r.raw"), d, VP_TYPE_UINT8, 2, 0,
                        errbuf, sizeof errbuf);
    expect_err(rc, VP_ERR_BAD_VALUE, "raw bad endian",
               "r.raw': raw endian is 2", "0 = little or 1 = big");

    rc = vp_volfile_open(&vf, tpath("nonexistent.den"), errbuf,
                         sizeof errbuf);
    expect_err(rc, VP_ERR_IO, "missing file",
               "cannot open volume '", "nonexistent.den': No such file");
    rc = vp_volfile_raw(&vf, tpath("nonexistent.raw"), d, VP_TYPE_UINT8, 0,
                        0, errbuf, sizeof errbuf);
    expect_err(rc, VP_ERR_IO, "missing raw file",
               "nonexistent.raw': No such file", NULL);
    rc = vp_volfile_open(&vf, tpath("sub"), errbuf, sizeof errbuf);
    expect_err(rc, VP_ERR_IO, "a directory", "sub': Is a directory", NULL);

    write_bytes(tpath("what.vol"), "hello world, not a volume", 25, NULL, 0);
    rc = vp_volfile_open(&vf, tpath("what.vol"), errbuf, sizeof errbuf);
    expect_err(rc, VP_ERR_FORMAT, "unknown format",
               "what.vol': unknown volume format", NULL);

    /* read-time checks */
    write_bytes(tpath("r2.raw"), z, 2000, NULL, 0);
    rc = vp_volfile_raw(&vf, tpath("r2.raw"), d, VP_TYPE_UINT16, 0, 0,
                        errbuf, sizeof errbuf);
    if (rc == 0) {
        size_t lo[3] = { 0, 0, 0 }, hi[3] = { 10, 11, 10 };
        unsigned short buf[1100];

        rc = vp_volfile_read(&vf, lo, hi, buf, errbuf, sizeof errbuf);
        expect_err(rc, VP_ERR_BAD_VALUE, "box outside the volume",
                   "r2.raw': box [0,10)x[0,11)x[0,10) is outside",
                   "10x10x10");
        hi[1] = 10;
        cut_file(tpath("r2.raw"), 1500);
        rc = vp_volfile_read(&vf, lo, hi, buf, errbuf, sizeof errbuf);
        expect_err(rc, VP_ERR_IO, "raw file truncated after open",
                   "r2.raw': file is truncated at byte 1500",
                   "up to byte 2000");
    } else {
        tap_skip_one("raw open failed", "box outside the volume");
        tap_skip_one("raw open failed", "raw file truncated after open");
    }
    free(z);
}

static void test_bad_float(void)
{
    size_t d[3] = { 8, 7, 6 }, n = 8 * 7 * 6;
    float *v = random_volume(VP_TYPE_FLOAT32, d);
    vp_volfile vf;
    void *got;
    int rc;
    size_t at = (5 * 7 + 4) * 8 + 3;        /* voxel (3,4,5) */

    v[at] = NAN;
    make_nrrd(tpath("nan.nrrd"), v, VP_TYPE_FLOAT32, d, 1, 0);
    rc = vp_volfile_open(&vf, tpath("nan.nrrd"), errbuf, sizeof errbuf);
    got = rc == 0 ? read_all(&vf, &rc) : NULL;
    expect_err(rc, VP_ERR_DATA, "NaN in float nrrd",
               "nan.nrrd': voxel (3,4,5) is nan", "expected a finite float");
    free(got);
    if (vp_volfile_open(&vf, tpath("nan.nrrd"), errbuf, sizeof errbuf) == 0) {
        size_t lo[3] = { 0, 0, 0 }, hi[3] = { 8, 7, 5 };
        float buf[8 * 7 * 5];
        rc = vp_volfile_read(&vf, lo, hi, buf, errbuf, sizeof errbuf);
        tap_ok(rc == 0, "a box without the NaN voxel reads fine");
    }

    v[at] = 1;
    v[n - 1] = INFINITY;
    make_nrrd(tpath("inf.nrrd"), v, VP_TYPE_FLOAT32, d, 0, 1);
    rc = vp_volfile_open(&vf, tpath("inf.nrrd"), errbuf, sizeof errbuf);
    got = rc == 0 ? read_all(&vf, &rc) : NULL;
    expect_err(rc, VP_ERR_DATA, "Inf in gzip float nrrd",
               "inf.nrrd': voxel (7,6,5) is inf", NULL);
    free(got);

    v[n - 1] = 0;
    v[0] = -INFINITY;
    {
        unsigned char *st = stored_bytes(v, VP_TYPE_FLOAT32, n, 1);
        write_bytes(tpath("minf.raw"), st, n * 4, NULL, 0);
        free(st);
    }
    rc = vp_volfile_raw(&vf, tpath("minf.raw"), d, VP_TYPE_FLOAT32, 1, 0,
                        errbuf, sizeof errbuf);
    got = rc == 0 ? read_all(&vf, &rc) : NULL;
    expect_err(rc, VP_ERR_DATA, "-Inf in big-endian raw float",
               "minf.raw': voxel (0,0,0) is -inf", NULL);
    free(got);
    free(v);
}

/* ---- generators ---- */

static double ml_ref(double x, double y, double z)
{
    const double pi = 3.14159265358979323846, a = 0.25, fm = 6;
    double r = sqrt(x * x + y * y);

    return (1 - sin(pi * z / 2) + a * (1 + cos(2 * pi * fm *
                                                cos(pi * r / 2)))) /
           (2 * (1 + a));
}

static void test_gen(void)
{
    size_t d[3] = { 33, 33, 33 }, dml[3] = { 41, 41, 41 };
    uint8_t *u8 = malloc(nvox(dml));
    float *f = malloc(nvox(dml) * 4);
    uint16_t *u16 = malloc(nvox(dml) * 2);
    int rc, ok;
    double maxerr = 0;
    size_t i;

    /* sphere: centre 16, radius 0.4*33 = 13.2 voxels */
    rc = vp_gen_volume(u8, VP_TYPE_UINT8, d, VP_GEN_SPHERE, errbuf,
                       sizeof errbuf);
#define AT(p, x, y, z) (p)[((size_t)(z) * 33 + (y)) * 33 + (x)]
    tap_ok(rc == 0 && AT(u8, 16, 16, 16) == 200 && AT(u8, 29, 16, 16) == 200
           && AT(u8, 30, 16, 16) == 0 && AT(u8, 16, 3, 16) == 200 &&
           AT(u8, 16, 16, 2) == 0 && AT(u8, 0, 0, 0) == 0,
           "sphere uint8: 200 at the centre and at distance 13, 0 at 14 "
           "and in the corner");
    rc = vp_gen_volume(f, VP_TYPE_FLOAT32, d, VP_GEN_SPHERE, errbuf,
                       sizeof errbuf);
    tap_ok(rc == 0 && AT(f, 16, 16, 16) == 1.0f && AT(f, 25, 25, 16) == 1.0f
           && AT(f, 26, 26, 16) == 0.0f,
           "sphere float: 1.0 inside (d 12.7), 0 outside (d 14.1)");
#undef AT

    /* Marschner-Lobb at known points, then against the closed form */
    rc = vp_gen_volume(f, VP_TYPE_FLOAT32, dml, VP_GEN_MARSCHNER_LOBB,
                       errbuf, sizeof errbuf);
#define AT(p, x, y, z) (p)[((size_t)(z) * 41 + (y)) * 41 + (x)]
    tap_ok(rc == 0 && fabs(AT(f, 20, 20, 20) - 0.6) < 1e-6 &&
           fabs(AT(f, 20, 20, 40) - 0.2) < 1e-6 &&
           fabs(AT(f, 20, 20, 0) - 1.0) < 1e-6 &&
           fabs(AT(f, 40, 20, 20) - 0.6) < 1e-6,
           "marschner-lobb: 0.6 at the origin, 0.2 at z=1, 1.0 at z=-1, "
           "0.6 at x=1 (float rounding, 1e-6)");
    for (i = 0; i < nvox(dml); i++) {
        size_t x = i % 41, y = i / 41 % 41, z = i / (41 * 41);
        double e = fabs(f[i] - ml_ref(-1 + x / 20.0, -1 + y / 20.0,
                                      -1 + z / 20.0));
        if (e > maxerr)
            maxerr = e;
    }
    tap_ok(maxerr < 1e-6, "marschner-lobb float 41^3 equals the closed form "
           "(max error %.2g < 1e-6, float rounding)", maxerr);
    rc = vp_gen_volume(u8, VP_TYPE_UINT8, dml, VP_GEN_MARSCHNER_LOBB,
                       errbuf, sizeof errbuf);
    tap_ok(rc == 0 && AT(u8, 20, 20, 20) == 153 && AT(u8, 20, 20, 0) == 255
           && AT(u8, 20, 20, 40) == 51,
           "marschner-lobb uint8: 0.6, 1.0, 0.2 map to 153, 255, 51");
#undef AT

    /* ramp along z */
    {
        size_t dr[3] = { 3, 2, 256 }, dr3[3] = { 2, 2, 3 };
        rc = vp_gen_volume(u8, VP_TYPE_UINT8, dr, VP_GEN_RAMP, errbuf,
                           sizeof errbuf);
        ok = rc == 0;
        for (i = 0; i < nvox(dr) && ok; i++)
            ok = u8[i] == i / 6;
        tap_ok(ok, "ramp uint8 over 256 slices: voxel value equals z");
        rc = vp_gen_volume(u16, VP_TYPE_UINT16, dr3, VP_GEN_RAMP, errbuf,
                           sizeof errbuf);
        tap_ok(rc == 0 && u16[0] == 0 && u16[4] == 32768 &&
               u16[8] == 65535 && u16[11] == 65535,
               "ramp uint16 over 3 slices: 0, 32768, 65535");
    }

    /* phantom: inside the skull is bright, the corners are empty */
    rc = vp_gen_volume(u8, VP_TYPE_UINT8, dml, VP_GEN_PHANTOM, errbuf,
                       sizeof errbuf);
    {
        size_t nz = 0;
        for (i = 0; i < nvox(dml); i++)
            nz += u8[i] != 0;
        tap_ok(rc == 0 && u8[0] == 0 && u8[nvox(dml) - 1] == 0 &&
               u8[(20 * 41 + 20) * 41 + 20] > 0 && nz > nvox(dml) / 5,
               "phantom: empty corners, non-zero centre, %zu non-zero "
               "voxels", nz);
    }

    rc = vp_gen_volume(u8, VP_TYPE_UINT8, d, 17, errbuf, sizeof errbuf);
    expect_err(rc, VP_ERR_BAD_VALUE, "generator with a bad kind",
               "vp_gen_volume: 'kind' is 17", "expected 1..4");
    {
        size_t d0[3] = { 0, 4, 4 };
        rc = vp_gen_volume(u8, VP_TYPE_UINT8, d0, VP_GEN_SPHERE, errbuf,
                           sizeof errbuf);
        expect_err(rc, VP_ERR_BAD_VALUE, "generator with a 0 dim",
                   "'dim' is 0x4x4", "1..4096");
    }
    free(u8);
    free(f);
    free(u16);
}

static void test_resample(void)
{
    size_t di[3] = { 7, 5, 4 };
    size_t dsz[3][3] = { { 17, 11, 9 }, { 3, 2, 2 }, { 7, 5, 4 } };
    float *in = malloc(nvox(di) * 4);
    uint16_t *in16 = malloc(nvox(di) * 2);
    size_t i;
    int s, rc;

    /* f = 2x + 3y + 5z + 1 in input voxel coordinates: trilinear
     * interpolation reproduces it exactly inside the volume, and at the
     * clamped position outside */
    for (i = 0; i < nvox(di); i++) {
        size_t x = i % 7, y = i / 7 % 5, z = i / 35;
        in[i] = (float)(2.0 * x + 3.0 * y + 5.0 * z + 1);
        in16[i] = (uint16_t)(1000 * x + 700 * y + 3000 * z + 5);
    }
    for (s = 0; s < 3; s++) {
        size_t *od = dsz[s];
        float *out = malloc(nvox(od) * 4);
        uint16_t *out16 = malloc(nvox(od) * 2);
        double maxe = 0, maxe16 = 0;

        rc = vp_volume_resample(out, od, in, di, VP_TYPE_FLOAT32, errbuf,
                                sizeof errbuf);
        if (!rc)
            rc = vp_volume_resample(out16, od, in16, di, VP_TYPE_UINT16,
                                    errbuf, sizeof errbuf);
        for (i = 0; i < nvox(od) && !rc; i++) {
            double p[3];
            size_t o[3] = { i % od[0], i / od[0] % od[1], i / (od[0] * od[1]) };
            int k;
            double want, want16;

            for (k = 0; k < 3; k++) {
                p[k] = (o[k] + 0.5) * (double)di[k] / (double)od[k] - 0.5;
                if (p[k] < 0)
                    p[k] = 0;
                if (p[k] > di[k] - 1.0)
                    p[k] = di[k] - 1.0;
            }
            want = 2 * p[0] + 3 * p[1] + 5 * p[2] + 1;
            want16 = 1000 * p[0] + 700 * p[1] + 3000 * p[2] + 5;
            if (fabs(out[i] - want) > maxe)
                maxe = fabs(out[i] - want);
            if (fabs(out16[i] - want16) > maxe16)
                maxe16 = fabs(out16[i] - want16);
        }
        /* float: single-precision weights, values < 40: 1e-4; uint16:
         * rounding to the nearest integer plus float error: 0.51 */
        tap_ok(rc == 0 && maxe < 1e-4 && maxe16 < 0.51,
               "resample linear ramp 7x5x4 -> %zux%zux%zu exact (max error "
               "float %.2g, uint16 %.2g)", od[0], od[1], od[2], maxe,
               maxe16);
        if (rc)
            tap_diag("%s", errbuf);
        free(out);
        free(out16);
    }

    if (access(BRAINSMALL, R_OK) == 0) {
        vp_volfile vf;
        uint8_t *b = NULL, *b2 = NULL, *same = NULL;
        size_t d2[3] = { 256, 256, 168 };

        rc = vp_volfile_open(&vf, BRAINSMALL, errbuf, sizeof errbuf);
        if (rc == 0)
            b = read_all(&vf, &rc);
        if (b) {
            same = malloc(nvox(vf.dim));
            b2 = malloc(nvox(d2));
            rc = vp_volume_resample(same, vf.dim, b, vf.dim, VP_TYPE_UINT8,
                                    errbuf, sizeof errbuf);
            tap_ok(rc == 0 && memcmp(same, b, nvox(vf.dim)) == 0,
                   "resample brainsmall to its own size is the identity");
            rc = vp_volume_resample(b2, d2, b, vf.dim, VP_TYPE_UINT8,
                                    errbuf, sizeof errbuf);
            /* every output voxel o sits at input (o + 0.5) / 2 - 0.5
             * (clamped): compare with the trilinear mix of its input
             * neighbours computed here in double (uint8 rounding plus
             * float weights: 0.51) */
            if (rc == 0) {
                double maxe = 0;
                size_t x, y, z, k = 0;
                for (z = 0; z < 168; z++)
                    for (y = 0; y < 256; y++)
                        for (x = 0; x < 256; x++, k++) {
                            double p[3] = { (x + 0.5) / 2 - 0.5,
                                            (y + 0.5) / 2 - 0.5,
                                            (z + 0.5) / 2 - 0.5 };
                            size_t q0[3], q1[3];
                            double fr[3], want = 0;
                            int a, c, e, m;
                            for (m = 0; m < 3; m++) {
                                double top = m == 2 ? 83 : 127;
                                if (p[m] < 0)
                                    p[m] = 0;
                                if (p[m] > top)
                                    p[m] = top;
                                q0[m] = (size_t)p[m];
                                q1[m] = q0[m] + 1 > (size_t)top ? q0[m]
                                                                : q0[m] + 1;
                                fr[m] = p[m] - q0[m];
                            }
                            for (e = 0; e < 2; e++)
                                for (c = 0; c < 2; c++)
                                    for (a = 0; a < 2; a++)
                                        want += (a ? fr[0] : 1 - fr[0]) *
                                                (c ? fr[1] : 1 - fr[1]) *
                                                (e ? fr[2] : 1 - fr[2]) *
                                                b[((e ? q1[2] : q0[2]) * 128 +
                                                   (c ? q1[1] : q0[1])) * 128 +
                                                  (a ? q1[0] : q0[0])];
                            if (fabs(b2[k] - want) > maxe)
                                maxe = fabs(b2[k] - want);
                        }
                tap_ok(maxe <= 0.51, "resample brainsmall 2x to 256x256x168 "
                       "equals trilinear interpolation at voxel centres "
                       "(max error %.3f <= 0.51)", maxe);
            } else {
                tap_ok(0, "resample brainsmall 2x: %s", errbuf);
            }
        } else {
            tap_skip_one("brainsmall read failed", "resample brainsmall");
        }
        free(b);
        free(b2);
        free(same);
    } else {
        tap_skip_one("no " BRAINSMALL, "resample brainsmall");
    }

    {
        size_t d0[3] = { 4, 4, 4 }, dbad[3] = { 4, 5000, 4 };
        float o[64];
        rc = vp_volume_resample(o, dbad, in, di, VP_TYPE_FLOAT32, errbuf,
                                sizeof errbuf);
        expect_err(rc, VP_ERR_BAD_VALUE, "resample to a dim over 4096",
                   "vp_volume_resample: 'odim' is 4x5000x4", NULL);
        rc = vp_volume_resample(o, d0, in, di, 0, errbuf, sizeof errbuf);
        expect_err(rc, VP_ERR_BAD_VALUE, "resample with a bad type",
                   "vp_volume_resample: 'type' is 0", NULL);
    }
    {
        size_t d1[3] = { 2, 2, 2 };
        uint8_t vv[8] = { 0 };
        rc = vp_nrrd_write(tpath("nodir/x.nrrd"), vv, VP_TYPE_UINT8, d1, 0,
                           errbuf, sizeof errbuf);
        expect_err(rc, VP_ERR_IO, "nrrd write into a missing directory",
                   "cannot create '", "nodir/x.nrrd.tmp.");
    }
    free(in);
    free(in16);
}

int main(void)
{
    if (!(tmpdir = tap_tmpdir("test_vp_io")))
        return tap_done();
    test_types();
    test_nrrd_roundtrip();
    test_nhdr();
    test_raw();
    test_den();
    test_relative();
    test_brainsmall();
    test_boxes();
    test_large();
    test_bad_den();
    test_bad_nrrd();
    test_bad_gzip();
    test_bad_raw();
    test_bad_float();
    test_gen();
    test_resample();
    return tap_done();
}
