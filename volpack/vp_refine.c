/*
 * vp_refine.c: refining the coarse axes of an anisotropic volume before
 * pre-classification (the max_anisotropy setting, vp.h).
 *
 * The classified, octree and brute paths classify each voxel and then
 * interpolate opacity.  Along an axis with 4 mm voxels against 1 mm
 * ones the interpolated opacity spreads up to 2 mm beyond the surface at
 * both ends of that axis (between a voxel below an opacity ramp's foot
 * and one above it), so a coarse copy of a volume grows a faint shell
 * the original does not have.  Refining that axis by k, i.e. linearly
 * interpolating the DATA to k samples per voxel and classifying those,
 * narrows the spread to 2/k mm; the post path interpolates the data
 * already and is never refined.
 *
 * Sample m (m = 0 .. n k - 1) of a refined axis sits at the caller's
 * index (m + 0.5) / k - 0.5, so the refined grid covers exactly the same
 * box [-0.5, n - 0.5] with spacing / k, and the framing, which depends
 * only on that box, does not move.  A brick owning voxels [lo, hi) owns
 * refined samples [lo k, hi k) and stores [glo k, ghi k): each sample
 * interpolates the two nearest stored voxels, clamped to the stored box.
 * With a ghost border of at least 1 voxel (VP_GHOST is 2) every refined
 * sample a brick's render reads, and its central differences, lies
 * between stored voxels, so bricks get exactly the whole volume's
 * values and stay seamless; at the volume's faces the clamp is the
 * volume's own.  The refined copy is float32 whatever the caller's
 * type: rounding it to an integer type would quantise the gradients
 * (a slope of 1 unit a voxel becomes steps of 0 and 1 over k samples),
 * and the classification treats float data exactly (the opacity ramp
 * evaluated at the value, colour in VP_CLEVELS bins over the colour
 * ramp).  The cost: 4 k bytes per caller's voxel (vp.h).
 */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "vp_internal.h"

/* The refinement factor per axis the parameters ask for: at most
 * VP_REFINE_MAX, and no more than VP_MAX_DIM samples along an axis. */
static void factors(const vp_context *ctx, int k[3])
{
    double len[3], lmin;
    double r = ctx->p.max_anisotropy;
    for (int d = 0; d < 3; d++) {
        const double *m = ctx->src_xf;
        len[d] = sqrt(m[d] * m[d] + m[4 + d] * m[4 + d] +
                      m[8 + d] * m[8 + d]);
        k[d] = 1;
    }
    if (r <= 0 || ctx->p.mode == VP_MODE_POST)
        return;
    lmin = fmin(len[0], fmin(len[1], len[2]));
    for (int d = 0; d < 3; d++) {
        double ratio = len[d] / lmin;
        /* a relative tolerance (R is a float): spacings 4 and 1 are a
         * ratio of 4 */
        if (ratio > r * (1.0 + 1e-6))
            k[d] = (int)fmin(ceil(ratio / r - 1e-6), VP_REFINE_MAX);
        while (k[d] > 1 && ctx->src_brick.dim[d] * (size_t)k[d] > VP_MAX_DIM)
            k[d]--;
    }
}

/* Source positions of the refined samples [rlo, rhi) of one axis: the
 * two stored voxels (local indices) and the weight of the second. */
static int axis_table(size_t rlo, size_t rhi, int k, size_t glo,
                      size_t ghi, size_t **i0, float **f)
{
    size_t n = rhi - rlo, top = ghi - glo - 1;
    *i0 = malloc((2 * n + 1) * sizeof **i0);
    *f = malloc((n + 1) * sizeof **f);
    if (!*i0 || !*f)
        return -1;
    for (size_t m = 0; m < n; m++) {
        double p = ((double)(rlo + m) + 0.5) / k - 0.5 - (double)glo;
        double fl = floor(p);
        size_t a, b;
        float w = (float)(p - fl);
        if (k == 1) {
            a = b = m;
            w = 0.0f;
        } else if (fl < 0) {
            a = b = 0;
            w = 0.0f;
        } else {
            a = (size_t)fl;
            b = a + 1;
            if (a >= top) {
                a = b = top;
                w = 0.0f;
            }
        }
        (*i0)[2 * m] = a;
        (*i0)[2 * m + 1] = b;
        (*f)[m] = w;
    }
    return 0;
}

static float src_at(const vp_context *ctx, size_t i)
{
    switch (ctx->src_type) {
    case VP_TYPE_UINT8: return ((const uint8_t *)ctx->src_voxels)[i];
    case VP_TYPE_UINT16: return ((const uint16_t *)ctx->src_voxels)[i];
    default: return ((const float *)ctx->src_voxels)[i];
    }
}

/* Fill ctx->ref_vox (stored box rb) from the caller's voxels. */
static int fill(vp_context *ctx, const vp_brick *rb, const int k[3])
{
    const vp_brick *sb = &ctx->src_brick;
    size_t *ix[3] = { NULL, NULL, NULL }, sx, sxy, n[3], o = 0;
    float *out = ctx->ref_vox;
    float *fw[3] = { NULL, NULL, NULL };
    int rc = 0;
    for (int d = 0; d < 3; d++) {
        n[d] = rb->ghi[d] - rb->glo[d];
        if (axis_table(rb->glo[d], rb->ghi[d], k[d], sb->glo[d],
                       sb->ghi[d], &ix[d], &fw[d]))
            rc = -1;
    }
    sx = sb->ghi[0] - sb->glo[0];
    sxy = sx * (sb->ghi[1] - sb->glo[1]);
    for (size_t z = 0; rc == 0 && z < n[2]; z++) {
        size_t z0 = ix[2][2 * z] * sxy, z1 = ix[2][2 * z + 1] * sxy;
        float wz = fw[2][z];
        for (size_t y = 0; y < n[1]; y++) {
            size_t y0 = ix[1][2 * y] * sx, y1 = ix[1][2 * y + 1] * sx;
            float wy = fw[1][y];
            for (size_t x = 0; x < n[0]; x++, o++) {
                size_t x0 = ix[0][2 * x], x1 = ix[0][2 * x + 1];
                float wx = fw[0][x], c[4];
                size_t row[4] = { z0 + y0, z0 + y1, z1 + y0, z1 + y1 };
                for (int q = 0; q < 4; q++) {
                    float a = src_at(ctx, row[q] + x0);
                    c[q] = a + wx * (src_at(ctx, row[q] + x1) - a);
                }
                c[0] += wy * (c[1] - c[0]);
                c[2] += wy * (c[3] - c[2]);
                out[o] = c[0] + wz * (c[2] - c[0]);
            }
        }
    }
    for (int d = 0; d < 3; d++) {
        free(ix[d]);
        free(fw[d]);
    }
    return rc;
}

int vp__refine_update(vp_context *ctx)
{
    const vp_brick *sb = &ctx->src_brick;
    vp_brick rb;
    double m[12];
    size_t bytes;
    int k[3];
    if (!ctx->have_volume || !ctx->have_params)
        return VP_OK;
    factors(ctx, k);
    if (memcmp(k, ctx->ref_k, sizeof k) == 0)
        return VP_OK;
    ctx->ref_k[0] = ctx->ref_k[1] = ctx->ref_k[2] = 1;
    vp__volume_use(ctx, sb, ctx->src_type, ctx->src_voxels, ctx->src_xf);
    if (k[0] == 1 && k[1] == 1 && k[2] == 1)
        return VP_OK;
    bytes = sizeof(float);
    memcpy(m, ctx->src_xf, sizeof m);
    for (int d = 0; d < 3; d++) {
        size_t kd = (size_t)k[d];
        rb.dim[d] = sb->dim[d] * kd;
        rb.lo[d] = sb->lo[d] * kd;
        rb.hi[d] = sb->hi[d] * kd;
        rb.glo[d] = sb->glo[d] * kd;
        rb.ghi[d] = sb->ghi[d] * kd;
        bytes *= rb.ghi[d] - rb.glo[d];
        /* column d / k; voxel 0 moves to the caller's index
         * 0.5 / k - 0.5 along d */
        for (int r = 0; r < 3; r++) {
            m[r * 4 + 3] += ctx->src_xf[r * 4 + d] * (0.5 / k[d] - 0.5);
            m[r * 4 + d] /= k[d];
        }
    }
    /* exactly the size (a copy of the volume: no room to grow) */
    if (bytes > ctx->ref_cap) {
        free(ctx->ref_vox);
        ctx->ref_vox = malloc(bytes);
        ctx->ref_cap = ctx->ref_vox ? bytes : 0;
    }
    if (!ctx->ref_vox || fill(ctx, &rb, k))
        return vp__fail(ctx, VP_ERR_NOMEM, "no memory for the volume "
                        "refined by %d x %d x %d (%zu bytes; "
                        "'max_anisotropy' 0 turns refinement off)", k[0],
                        k[1], k[2], bytes);
    vp__volume_use(ctx, &rb, VP_TYPE_FLOAT32, ctx->ref_vox, m);
    memcpy(ctx->ref_k, k, sizeof k);
    return VP_OK;
}
