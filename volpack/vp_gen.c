/*
 * vp_gen.c: test volumes, trilinear resampling and a NRRD writer for the
 * shear-warp renderer (Lacroute & Levoy 1994).
 *
 * Generators: a constant ball, the Marschner & Lobb (1994) test signal
 *   rho(x,y,z) = (1 - sin(pi z / 2) + alpha (1 + rho_r(sqrt(x^2 + y^2))))
 *                / (2 (1 + alpha)),
 *   rho_r(r) = cos(2 pi f_M cos(pi r / 2)),   alpha = 0.25, f_M = 6,
 * sampled over [-1,1]^3 (voxel i at -1 + 2 i / (n - 1)), a head-like
 * phantom of nested ellipsoids, and a ramp along z.  Values in 0..1 are
 * mapped to the type's full range (255, 65535, or 1.0 for float32).
 *
 * vp_volume_resample() aligns voxel centres: output voxel o samples the
 * input at (o + 0.5) * n_in / n_out - 0.5, clamped to [0, n_in - 1].
 * vp_nrrd_write() writes a "NRRD0004" attached header that vp_io.c reads
 * back, raw or gzip (zlib), in host byte order, through PATH.tmp.PID.
 *
 * Who calls it: tests, benchmarks, master/vprender.c.  Errors go to
 * (err, errlen) as "function: what was wrong (expected ...)"; nothing
 * here prints or exits.
 */
#include "vp.h"
#include "vp_io_internal.h"

#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>
#include <zlib.h>

#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif

#define ML_ALPHA 0.25
#define ML_FM 6.0
#define GEN_CHUNK ((size_t)1 << 20)     /* bytes per write/deflate step */
#define GEN_GZIP_LEVEL 1                /* fast: test data, not archives */

static int check_type(const char *fn, int type, char *err, size_t errlen)
{
    if (vp_type_size(type) != 0)
        return 0;
    return vpio_fail(err, errlen, VP_ERR_BAD_VALUE, "%s: 'type' is %d "
                     "(expected %d..%d: uint8, uint16, float32)", fn, type,
                     VP_TYPE_UINT8, VP_TYPE_FLOAT32);
}

static int check_dims(const char *fn, const char *what, const size_t dim[3],
                      char *err, size_t errlen)
{
    int i;

    if (!dim)
        return vpio_fail(err, errlen, VP_ERR_BAD_VALUE, "%s: '%s' is NULL",
                         fn, what);
    for (i = 0; i < 3; i++)
        if (dim[i] < 1 || dim[i] > VP_MAX_DIM)
            return vpio_fail(err, errlen, VP_ERR_BAD_VALUE,
                             "%s: '%s' is %zux%zux%zu (expected 1..%d per "
                             "axis)", fn, what, dim[0], dim[1], dim[2],
                             VP_MAX_DIM);
    return 0;
}

/* Store v (0..1, clamped) at voxel index i in the type's full range. */
static void put_unit(void *out, int type, size_t i, double v)
{
    if (!(v > 0))
        v = 0;          /* also maps NaN to 0 */
    if (v > 1)
        v = 1;
    switch (type) {
    case VP_TYPE_UINT8:
        ((uint8_t *)out)[i] = (uint8_t)(v * 255.0 + 0.5);
        break;
    case VP_TYPE_UINT16:
        ((uint16_t *)out)[i] = (uint16_t)(v * 65535.0 + 0.5);
        break;
    default:
        ((float *)out)[i] = (float)v;
        break;
    }
}

/* Object coordinate of voxel i of n on [-1, 1]. */
static double unit_coord(size_t i, size_t n)
{
    return n > 1 ? -1.0 + 2.0 * (double)i / (double)(n - 1) : 0.0;
}

/* The Marschner-Lobb signal at (x, y, z) in [-1,1]^3; 0..1. */
static double ml_value(double x, double y, double z)
{
    double r = sqrt(x * x + y * y);
    double rho_r = cos(2.0 * M_PI * ML_FM * cos(M_PI * r / 2.0));

    return (1.0 - sin(M_PI * z / 2.0) + ML_ALPHA * (1.0 + rho_r)) /
           (2.0 * (1.0 + ML_ALPHA));
}

/* Phantom: ellipsoids (centre, semi-axes in [-1,1]^3 units) whose values
 * add where they overlap, in the spirit of the Shepp-Logan head. */
typedef struct gen_ellipsoid {
    double c[3];
    double a[3];
    double add;
} gen_ellipsoid;

static const gen_ellipsoid phantom_parts[] = {
    { { 0.00, 0.00, 0.00 }, { 0.76, 0.95, 0.90 }, 0.25 },   /* scalp */
    { { 0.00, 0.00, 0.00 }, { 0.72, 0.91, 0.86 }, 0.65 },   /* skull */
    { { 0.00, 0.00, 0.00 }, { 0.66, 0.85, 0.80 }, -0.55 },  /* brain */
    { { 0.00, 0.02, 0.05 }, { 0.55, 0.74, 0.66 }, 0.15 },   /* white */
    { { -0.16, 0.05, 0.10 }, { 0.09, 0.28, 0.15 }, -0.30 }, /* ventricle */
    { { 0.16, 0.05, 0.10 }, { 0.09, 0.28, 0.15 }, -0.30 },  /* ventricle */
    { { 0.28, -0.35, 0.30 }, { 0.09, 0.09, 0.09 }, 0.40 },  /* lesion */
    { { -0.30, -0.50, -0.25 }, { 0.05, 0.06, 0.05 }, 0.35 },/* lesion */
    { { 0.00, 0.60, -0.40 }, { 0.10, 0.10, 0.12 }, 0.30 },  /* sinus */
};

static double phantom_value(double x, double y, double z)
{
    size_t k;
    double v = 0;

    for (k = 0; k < sizeof phantom_parts / sizeof phantom_parts[0]; k++) {
        const gen_ellipsoid *e = &phantom_parts[k];
        double dx = (x - e->c[0]) / e->a[0];
        double dy = (y - e->c[1]) / e->a[1];
        double dz = (z - e->c[2]) / e->a[2];

        if (dx * dx + dy * dy + dz * dz <= 1.0)
            v += e->add;
    }
    return v;
}

int vp_gen_volume(void *out, int type, const size_t dim[3], int kind,
                  char *err, size_t errlen)
{
    const char *fn = "vp_gen_volume";
    size_t x, y, z, i = 0;
    int rc;

    if (!out)
        return vpio_fail(err, errlen, VP_ERR_BAD_VALUE, "%s: 'out' is NULL",
                         fn);
    if ((rc = check_type(fn, type, err, errlen)))
        return rc;
    rc = check_dims(fn, "dim", dim, err, errlen);
    if (rc)
        return rc;
    if (kind <= VP_GEN_NONE || kind >= VP_GEN_COUNT)
        return vpio_fail(err, errlen, VP_ERR_BAD_VALUE,
                         "%s: 'kind' is %d (expected %d..%d: sphere, "
                         "marschner-lobb, phantom, ramp)", fn, kind,
                         VP_GEN_NONE + 1, VP_GEN_COUNT - 1);

    if (kind == VP_GEN_SPHERE) {
        /* object space: voxel centres, ball centred in the volume */
        double c[3], r, m = (double)dim[0];
        double inside = type == VP_TYPE_FLOAT32 ? 1.0
                        : type == VP_TYPE_UINT8 ? 200.0 / 255.0
                                                : 200.0 / 65535.0;
        int k;

        for (k = 0; k < 3; k++) {
            c[k] = ((double)dim[k] - 1.0) / 2.0;
            if ((double)dim[k] < m)
                m = (double)dim[k];
        }
        r = 0.4 * m;
        for (z = 0; z < dim[2]; z++)
            for (y = 0; y < dim[1]; y++) {
                double dz = (double)z - c[2], dy = (double)y - c[1];
                double d2 = dz * dz + dy * dy;
                for (x = 0; x < dim[0]; x++, i++) {
                    double dx = (double)x - c[0];
                    put_unit(out, type, i,
                             d2 + dx * dx <= r * r ? inside : 0.0);
                }
            }
        return 0;
    }
    if (kind == VP_GEN_MARSCHNER_LOBB) {
        /* the radial term depends on (x, y) only: tabulate it once per
         * slice position instead of once per voxel */
        size_t nxy = dim[0] * dim[1];
        double *rt = malloc(nxy * sizeof *rt);

        if (rt) {
            for (y = 0; y < dim[1]; y++)
                for (x = 0; x < dim[0]; x++) {
                    double wx = unit_coord(x, dim[0]);
                    double wy = unit_coord(y, dim[1]);
                    double r = sqrt(wx * wx + wy * wy);
                    rt[y * dim[0] + x] =
                        cos(2.0 * M_PI * ML_FM * cos(M_PI * r / 2.0));
                }
            for (z = 0; z < dim[2]; z++) {
                double sz = sin(M_PI * unit_coord(z, dim[2]) / 2.0);
                size_t k;
                for (k = 0; k < nxy; k++, i++)
                    put_unit(out, type, i,
                             (1.0 - sz + ML_ALPHA * (1.0 + rt[k])) /
                             (2.0 * (1.0 + ML_ALPHA)));
            }
            free(rt);
            return 0;
        }
        /* no memory for the table: evaluate per voxel below */
    }
    for (z = 0; z < dim[2]; z++) {
        double wz = unit_coord(z, dim[2]);
        for (y = 0; y < dim[1]; y++) {
            double wy = unit_coord(y, dim[1]);
            for (x = 0; x < dim[0]; x++, i++) {
                double wx = unit_coord(x, dim[0]), v;
                if (kind == VP_GEN_MARSCHNER_LOBB)
                    v = ml_value(wx, wy, wz);
                else if (kind == VP_GEN_PHANTOM)
                    v = phantom_value(wx, wy, wz);
                else            /* ramp along z, 0 when nz = 1 */
                    v = dim[2] > 1 ? (double)z / (double)(dim[2] - 1) : 0;
                put_unit(out, type, i, v);
            }
        }
    }
    return 0;
}

/* ---- resampling ---- */

/* Per-axis sample table: output index o reads i0[o], i1[o] with weight
 * w[o] on i1. */
typedef struct rs_axis {
    size_t *i0, *i1;
    float *w;
} rs_axis;

static int rs_axis_make(rs_axis *a, size_t nin, size_t nout)
{
    size_t o;

    a->i0 = malloc(nout * sizeof *a->i0);
    a->i1 = malloc(nout * sizeof *a->i1);
    a->w = malloc(nout * sizeof *a->w);
    if (!a->i0 || !a->i1 || !a->w)
        return -1;
    for (o = 0; o < nout; o++) {
        double pos = ((double)o + 0.5) * (double)nin / (double)nout - 0.5;
        double f;
        size_t k;

        if (pos < 0)
            pos = 0;
        if (pos > (double)(nin - 1))
            pos = (double)(nin - 1);
        f = floor(pos);
        k = (size_t)f;
        a->i0[o] = k;
        a->i1[o] = k + 1 < nin ? k + 1 : k;
        a->w[o] = (float)(pos - f);
    }
    return 0;
}

static void rs_axis_free(rs_axis *a)
{
    free(a->i0);
    free(a->i1);
    free(a->w);
}

/* Load input row (voxel offset base, n voxels) as floats, weighted by w
 * and added into acc (or stored when first). */
static void rs_accum(float *acc, const void *in, int type, size_t base,
                     size_t n, float w, int first)
{
    size_t i;

    if (type == VP_TYPE_UINT8) {
        const uint8_t *p = (const uint8_t *)in + base;
        for (i = 0; i < n; i++)
            acc[i] = (first ? 0.0f : acc[i]) + w * (float)p[i];
    } else if (type == VP_TYPE_UINT16) {
        const uint16_t *p = (const uint16_t *)in + base;
        for (i = 0; i < n; i++)
            acc[i] = (first ? 0.0f : acc[i]) + w * (float)p[i];
    } else {
        const float *p = (const float *)in + base;
        for (i = 0; i < n; i++)
            acc[i] = (first ? 0.0f : acc[i]) + w * p[i];
    }
}

int vp_volume_resample(void *out, const size_t odim[3], const void *in,
                       const size_t idim[3], int type, char *err,
                       size_t errlen)
{
    const char *fn = "vp_volume_resample";
    rs_axis ax[3];
    float *row = NULL;
    size_t x, y, z, i = 0;
    int rc, k;

    if (!out || !in)
        return vpio_fail(err, errlen, VP_ERR_BAD_VALUE,
                         "%s: '%s' is NULL", fn, out ? "in" : "out");
    if ((rc = check_type(fn, type, err, errlen)))
        return rc;
    rc = check_dims(fn, "odim", odim, err, errlen);
    if (!rc)
        rc = check_dims(fn, "idim", idim, err, errlen);
    if (rc)
        return rc;
    memset(ax, 0, sizeof ax);
    for (k = 0; k < 3; k++)
        if (rs_axis_make(&ax[k], idim[k], odim[k]) != 0) {
            rc = vpio_fail(err, errlen, VP_ERR_NOMEM, "%s: out of memory",
                           fn);
            goto out_free;
        }
    row = malloc(idim[0] * sizeof *row);
    if (!row) {
        rc = vpio_fail(err, errlen, VP_ERR_NOMEM, "%s: out of memory", fn);
        goto out_free;
    }
    for (z = 0; z < odim[2]; z++) {
        size_t z0 = ax[2].i0[z], z1 = ax[2].i1[z];
        float wz = ax[2].w[z];
        for (y = 0; y < odim[1]; y++) {
            size_t y0 = ax[1].i0[y], y1 = ax[1].i1[y];
            float wy = ax[1].w[y];
            size_t nx = idim[0], ny = idim[1];

            /* bilinear in y and z over whole input rows, then linear
             * in x per output voxel */
            rs_accum(row, in, type, (z0 * ny + y0) * nx, nx,
                     (1 - wz) * (1 - wy), 1);
            rs_accum(row, in, type, (z0 * ny + y1) * nx, nx,
                     (1 - wz) * wy, 0);
            rs_accum(row, in, type, (z1 * ny + y0) * nx, nx,
                     wz * (1 - wy), 0);
            rs_accum(row, in, type, (z1 * ny + y1) * nx, nx, wz * wy, 0);
            if (type == VP_TYPE_FLOAT32) {
                float *o = (float *)out + i;
                for (x = 0; x < odim[0]; x++) {
                    float w = ax[0].w[x];
                    o[x] = (1 - w) * row[ax[0].i0[x]] + w * row[ax[0].i1[x]];
                }
            } else {
                float mx = type == VP_TYPE_UINT8 ? 255.0f : 65535.0f;
                for (x = 0; x < odim[0]; x++) {
                    float w = ax[0].w[x];
                    float v = (1 - w) * row[ax[0].i0[x]] +
                              w * row[ax[0].i1[x]] + 0.5f;
                    if (!(v > 0))
                        v = 0;
                    if (v > mx)
                        v = mx;
                    if (type == VP_TYPE_UINT8)
                        ((uint8_t *)out)[i + x] = (uint8_t)v;
                    else
                        ((uint16_t *)out)[i + x] = (uint16_t)v;
                }
            }
            i += odim[0];
        }
    }
    rc = 0;
out_free:
    free(row);
    for (k = 0; k < 3; k++)
        rs_axis_free(&ax[k]);
    return rc;
}

/* ---- NRRD writer ---- */

static int write_gzip(FILE *f, const unsigned char *p, size_t n,
                      const char *tmp, char *err, size_t errlen)
{
    z_stream zs;
    unsigned char *buf = malloc(GEN_CHUNK);
    int rc = 0, ret = Z_OK;

    if (!buf)
        return vpio_fail(err, errlen, VP_ERR_NOMEM,
                         "vp_nrrd_write: out of memory for '%s'", tmp);
    memset(&zs, 0, sizeof zs);
    if (deflateInit2(&zs, GEN_GZIP_LEVEL, Z_DEFLATED, 15 + 16, 8,
                     Z_DEFAULT_STRATEGY) != Z_OK) {
        free(buf);
        return vpio_fail(err, errlen, VP_ERR_NOMEM,
                         "vp_nrrd_write: cannot start deflating '%s'", tmp);
    }
    while (ret != Z_STREAM_END) {
        size_t step = n < GEN_CHUNK ? n : GEN_CHUNK;
        int flush = step == n ? Z_FINISH : Z_NO_FLUSH;

        zs.next_in = (unsigned char *)p;
        zs.avail_in = (uInt)step;
        do {
            size_t have;
            zs.next_out = buf;
            zs.avail_out = (uInt)GEN_CHUNK;
            ret = deflate(&zs, flush);
            if (ret == Z_STREAM_ERROR) {
                rc = vpio_fail(err, errlen, VP_ERR_IO,
                               "vp_nrrd_write: deflate failed for '%s'", tmp);
                goto out_end;
            }
            have = GEN_CHUNK - zs.avail_out;
            if (have && fwrite(buf, 1, have, f) != have) {
                rc = vpio_fail(err, errlen, VP_ERR_IO,
                               "cannot write '%s': %s", tmp, strerror(errno));
                goto out_end;
            }
        } while (zs.avail_out == 0);
        p += step;
        n -= step;
    }
out_end:
    deflateEnd(&zs);
    free(buf);
    return rc;
}

int vp_nrrd_write(const char *path, const void *voxels, int type,
                  const size_t dim[3], int gzip, char *err, size_t errlen)
{
    return vp_nrrd_write_geom(path, voxels, type, dim, NULL, gzip, err,
                              errlen);
}

int vp_nrrd_write_geom(const char *path, const void *voxels, int type,
                       const size_t dim[3], const vp_volfile *geom, int gzip,
                       char *err, size_t errlen)
{
    const char *fn = "vp_nrrd_write";
    static const char *const nrrd_names[VP_TYPE_COUNT] = {
        NULL, "uint8", "uint16", "float" };
    char tmp[1200];
    size_t ts = vp_type_size(type), nbytes;
    FILE *f;
    int rc, n, big;

    if (!path || !voxels)
        return vpio_fail(err, errlen, VP_ERR_BAD_VALUE, "%s: '%s' is NULL",
                         fn, path ? "voxels" : "path");
    if ((rc = check_type(fn, type, err, errlen)))
        return rc;
    rc = check_dims(fn, "dim", dim, err, errlen);
    if (rc)
        return rc;
    n = snprintf(tmp, sizeof tmp, "%s.tmp.%ld", path, (long)getpid());
    if (n < 0 || (size_t)n >= sizeof tmp || strlen(path) >= 1024)
        return vpio_fail(err, errlen, VP_ERR_BAD_VALUE,
                         "%s: path '%.60s...' is too long (expected at most "
                         "1023 bytes)", fn, path);
    nbytes = dim[0] * dim[1] * dim[2] * ts;
#if defined(__BYTE_ORDER__) && __BYTE_ORDER__ == __ORDER_BIG_ENDIAN__
    big = 1;
#else
    big = 0;
#endif
    f = fopen(tmp, "wb");
    if (!f)
        return vpio_fail(err, errlen, VP_ERR_IO, "cannot create '%s': %s",
                         tmp, strerror(errno));
    fprintf(f, "NRRD0004\n# written by vp_nrrd_write\ntype: %s\n"
            "dimension: 3\nsizes: %zu %zu %zu\n", nrrd_names[type], dim[0],
            dim[1], dim[2]);
    if (!geom) {
        fprintf(f, "spacings: 1 1 1\n");
    } else {
        int a;
        /* the transform as vp_io.c reads it back: space directions are
         * spacing times direction, in LPS for patient data */
        fprintf(f, geom->space == VP_SPACE_LPS
                       ? "space: left-posterior-superior\n"
                       : "space dimension: 3\n");
        fprintf(f, "space directions:");
        for (a = 0; a < 3; a++)
            fprintf(f, " (%.17g,%.17g,%.17g)",
                    geom->spacing[a] * geom->dir[a][0],
                    geom->spacing[a] * geom->dir[a][1],
                    geom->spacing[a] * geom->dir[a][2]);
        fprintf(f, "\nspace origin: (%.17g,%.17g,%.17g)\n", geom->origin[0],
                geom->origin[1], geom->origin[2]);
    }
    if (ts > 1)
        fprintf(f, "endian: %s\n", big ? "big" : "little");
    fprintf(f, "encoding: %s\n\n", gzip ? "gzip" : "raw");
    if (ferror(f))
        rc = vpio_fail(err, errlen, VP_ERR_IO, "cannot write '%s': %s", tmp,
                       strerror(errno));
    else if (gzip)
        rc = write_gzip(f, voxels, nbytes, tmp, err, errlen);
    else if (fwrite(voxels, 1, nbytes, f) != nbytes)
        rc = vpio_fail(err, errlen, VP_ERR_IO, "cannot write '%s': %s", tmp,
                       strerror(errno));
    if (fclose(f) != 0 && !rc)
        rc = vpio_fail(err, errlen, VP_ERR_IO, "cannot write '%s': %s", tmp,
                       strerror(errno));
    if (!rc && rename(tmp, path) != 0)
        rc = vpio_fail(err, errlen, VP_ERR_IO,
                       "cannot rename '%s' to '%s': %s", tmp, path,
                       strerror(errno));
    if (rc)
        unlink(tmp);
    return rc;
}
