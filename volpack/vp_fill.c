/*
 * vp_fill.c: the slice sources other than the classified volume's runs
 * (vp_encode.c) and the octree (vp_octree.c): the brute-force fill, which
 * classifies and shades every voxel of a slice, and the post-classified
 * fill, which stores each voxel's scalar and gradient for the post
 * kernel (vp_kernel.c) to interpolate and classify per sample, with its
 * empty-space skipping over blocks (Lacroute & Levoy 1994 for the
 * slices; the post path follows the reference ray caster's sampling).
 * vp_composite.c calls these through slice_get, one slice at a time.
 */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "vp_internal.h"

/* Brute-force path: classify and shade every voxel of slice k (global
 * perm k) of the need-box. */
void vp__brute_fill(vp_context *ctx, int k, vp_slice *s, size_t jl,
                    size_t jh)
{
    const int *pm = ctx->v.perm;
    size_t ni = vp__nb_perm(ctx, 0), nj = vp__nb_perm(ctx, 1);
    size_t i0 = vp__nb_lo_perm(ctx, 0), j0 = vp__nb_lo_perm(ctx, 1);
    size_t pw = ni + 2, o[3];
    vp_cvox cv;
    o[pm[2]] = (size_t)k;
    if (jh > nj)
        jh = nj;
    for (size_t jj = jl; jj < jh; jj++) {
        int x0 = -1, x1 = -1;
        float *px = vp__slice_row(s, jj + 1, pw, ctx->vst);
        o[pm[1]] = j0 + jj;
        for (size_t ii = 0; ii < ni; ii++) {
            o[pm[0]] = i0 + ii;
            if (!vp__classify(ctx, o[0], o[1], o[2], &cv))
                continue;
            vp__shade_fast(ctx, &cv, &px[(ii + 1) * ctx->vst]);
            ctx->st.nonempty_voxels++;
            if (x0 < 0)
                x0 = (int)ii + 1;
            x1 = (int)ii + 2;
        }
        if (x0 >= 0) {
            s->sx0[jj + 1] = x0;
            s->sx1[jj + 1] = x1;
            s->any = 1;
        }
    }
}

/* ---- post-classified path: empty-space skipping ----
 *
 * A post-classified sample interpolates the scalar of its cell's corner
 * voxels, so it lies between their minimum and maximum; where the scalar
 * ramp stays at or below min_opacity over a block's range, no sample in
 * the block can be visible (nor where the scalar term times the
 * gradient term's maximum up to the block's longest gradient is).
 * Blocks are VP_PB^3 cells in object axes (cell
 * c, the one whose low corner is voxel c, is in block (c + 1) / VP_PB, so
 * the cells -1 half outside the volume fall in block 0); their ranges
 * cover the voxels their cells read, built once per volume, and which are
 * open is worked out per frame (a few thousand ramp maxima).  The fill
 * then computes the scalar and gradient only of voxels that an open
 * block's cells read, one span per slice row, and the compositor samples
 * only the cells whose voxels are all filled.  Whole blocks and runs go,
 * never a test per voxel. */

void vp__post_free(vp_context *ctx)
{
    free(ctx->pmm);
    free(ctx->popen);
    ctx->pmm = NULL;
    ctx->popen = NULL;
}

int vp__post_open(vp_context *ctx)
{
    const vp_brick *b = &ctx->brick;
    size_t nbl = 1;
    if (ctx->pmm && ctx->need_grad && !ctx->pmm_grad)
        vp__post_free(ctx);
    if (!ctx->pmm) {
        for (int d = 0; d < 3; d++) {
            long cl = b->lo[d] == 0 ? -1 : (long)b->lo[d];
            long ch = (long)b->hi[d];
            ctx->pb_lo[d] = (size_t)((cl + 1) / VP_PB);
            ctx->pb_n[d] = ch > cl ? (size_t)(ch / VP_PB) + 1 - ctx->pb_lo[d]
                                   : 0;
            nbl *= ctx->pb_n[d];
        }
        ctx->pmm = malloc((nbl ? nbl : 1) * 3 * sizeof(float));
        ctx->pmm_grad = ctx->need_grad;
        ctx->popen = malloc(nbl ? nbl : 1);
        if (!ctx->pmm || !ctx->popen) {
            vp__post_free(ctx);
            return vp__fail(ctx, VP_ERR_NOMEM,
                            "no memory for the post path's %zu blocks", nbl);
        }
        for (size_t q = 0; q < nbl; q++) {
            size_t bc[3] = { q % ctx->pb_n[0], q / ctx->pb_n[0] % ctx->pb_n[1],
                             q / ctx->pb_n[0] / ctx->pb_n[1] };
            size_t v0[3], v1[3];
            float mn = INFINITY, mx = -INFINITY;
            double gm = ctx->need_grad ? 0.0 : INFINITY;
            /* block g holds cells [VP_PB g - 1, VP_PB g + VP_PB - 1),
             * which read voxels [VP_PB g - 1, VP_PB g + VP_PB), clipped
             * to the need-box (the pads repeat its edge voxels) */
            for (int d = 0; d < 3; d++) {
                long g = (long)(bc[d] + ctx->pb_lo[d]);
                long a = g * VP_PB - 1, e = g * VP_PB + VP_PB;
                if (a < (long)ctx->nb_lo[d]) a = (long)ctx->nb_lo[d];
                if (e > (long)ctx->nb_hi[d]) e = (long)ctx->nb_hi[d];
                v0[d] = (size_t)a;
                v1[d] = e > a ? (size_t)e : (size_t)a;
            }
            for (size_t z = v0[2]; z < v1[2]; z++)
                for (size_t y = v0[1]; y < v1[1]; y++)
                    for (size_t x = v0[0]; x < v1[0]; x++) {
                        float f = vp__value(ctx, x, y, z);
                        if (f < mn) mn = f;
                        if (f > mx) mx = f;
                        if (ctx->need_grad) {
                            /* an interpolated gradient is no longer than
                             * the longest of its corners' */
                            double g[3], l;
                            vp__gradient_vec(ctx, x, y, z, g);
                            l = sqrt(g[0] * g[0] + g[1] * g[1] + g[2] * g[2]);
                            if (l > gm)
                                gm = l;
                        }
                    }
            ctx->pmm[3 * q] = mn;
            ctx->pmm[3 * q + 1] = mx;
            ctx->pmm[3 * q + 2] = (float)(gm * (1.0 + 1e-6));
        }
    }
    nbl = ctx->pb_n[0] * ctx->pb_n[1] * ctx->pb_n[2];
    for (size_t q = 0; q < nbl; q++) {
        float mn = ctx->pmm[3 * q], mx = ctx->pmm[3 * q + 1];
        float gm = ctx->pmm[3 * q + 2], a;
        /* widened by a little more than float rounding of the
         * interpolation can step outside the corners' range */
        float eps = (fabsf(mn) + fabsf(mx)) * 1e-6f;
        a = mn <= mx ? vp__ramp_max(&ctx->p.opacity_scalar, mn - eps, mx + eps)
                     : 0.0f;
        /* a sample's opacity is the scalar term times the gradient term
         * (gradient magnitudes in [0, gm]) */
        if (a > ctx->p.min_opacity && ctx->p.opacity_gradient.n > 0)
            a *= vp__ramp_max(&ctx->p.opacity_gradient, 0.0f, gm);
        ctx->popen[q] = a > ctx->p.min_opacity;
    }
    return VP_OK;
}

/* Is global block (bx, by, bz) open?  Outside the brick's blocks: no. */
static inline int post_block_open(const vp_context *ctx, long bx, long by,
                                  long bz)
{
    long q[3] = { bx, by, bz };
    size_t i = 0;
    for (int d = 2; d >= 0; d--) {
        long r = q[d] - (long)ctx->pb_lo[d];
        if (r < 0 || r >= (long)ctx->pb_n[d])
            return 0;
        i = i * ctx->pb_n[d] + (size_t)r;
    }
    return ctx->popen[i];
}

/* Post-classified path: the voxels of slice k of the need-box that an
 * open block's cells read, with their scalar and central-difference
 * gradient (world space), unclassified; the compositor interpolates them
 * and classifies each sample.  One span per row (padded local i), from
 * the first to the last voxel needed. */
void vp__post_fill(vp_context *ctx, int k, vp_slice *s)
{
    const int *pm = ctx->v.perm;
    size_t ni = vp__nb_perm(ctx, 0), nj = vp__nb_perm(ctx, 1);
    size_t i0 = vp__nb_lo_perm(ctx, 0), j0 = vp__nb_lo_perm(ctx, 1);
    size_t pw = ni + 2, o[3];
    long nbi = (long)ctx->pb_n[pm[0]], bi0 = (long)ctx->pb_lo[pm[0]];
    long bk[2] = { k / VP_PB, (k + 1) / VP_PB };
    o[pm[2]] = (size_t)k;
    s->any = 0;
    for (size_t jj = 0; jj < nj; jj++) {
        long gj = (long)(j0 + jj), bj[2] = { gj / VP_PB, (gj + 1) / VP_PB };
        long f = -1, l = -1, v0, v1;
        /* the first and last open block along i among the blocks whose
         * cells read this voxel row (cells j - 1, j and k - 1, k) */
        for (long bi = bi0; bi < bi0 + nbi; bi++) {
            long c[3];
            int open = 0;
            c[pm[0]] = bi;
            for (int qj = 0; qj < 2 && !open; qj++)
                for (int qk = 0; qk < 2 && !open; qk++) {
                    c[pm[1]] = bj[qj];
                    c[pm[2]] = bk[qk];
                    open = post_block_open(ctx, c[0], c[1], c[2]);
                }
            if (open) {
                if (f < 0)
                    f = bi;
                l = bi;
            }
        }
        if (f < 0)
            continue;
        /* voxels read by those blocks' cells, padded local */
        v0 = f * VP_PB - 1 - (long)i0 + 1;
        v1 = l * VP_PB + VP_PB - (long)i0 + 1;
        if (v0 < 1) v0 = 1;
        if (v1 > (long)ni + 1) v1 = (long)ni + 1;
        if (v0 >= v1)
            continue;
        o[pm[1]] = (size_t)gj;
        for (long li = v0; li < v1; li++) {
            float *px = &s->px[((jj + 1) * pw + (size_t)li) * 4];
            double g[3] = { 0, 0, 0 };
            o[pm[0]] = i0 + (size_t)li - 1;
            px[0] = vp__value(ctx, o[0], o[1], o[2]);
            if (ctx->need_grad)
                vp__gradient_vec(ctx, o[0], o[1], o[2], g);
            px[1] = (float)g[0];
            px[2] = (float)g[1];
            px[3] = (float)g[2];
        }
        /* the pad voxels repeat the edge ones (clamp to edge, as the
         * reference samples): cells half outside the volume then see the
         * edge value instead of an interpolation toward 0 */
        {
            float *r = &s->px[(jj + 1) * pw * 4];
            if (v0 == 1) {
                memcpy(r, r + 4, 4 * sizeof(float));
                v0 = 0;
            }
            if (v1 == (long)ni + 1) {
                memcpy(r + (ni + 1) * 4, r + ni * 4, 4 * sizeof(float));
                v1 = (long)ni + 2;
            }
        }
        s->sx0[jj + 1] = (int)v0;
        s->sx1[jj + 1] = (int)v1;
        s->any = 1;
    }
    if (nj > 0) {
        /* pad rows: copies of the edge rows' spans */
        for (int e = 0; e < 2; e++) {
            size_t src = e ? nj : 1, dst = e ? nj + 1 : 0;
            int a = s->sx0[src], z = s->sx1[src];
            if (a >= z)
                continue;
            memcpy(&s->px[(dst * pw + (size_t)a) * 4],
                   &s->px[(src * pw + (size_t)a) * 4],
                   (size_t)(z - a) * 4 * sizeof(float));
            s->sx0[dst] = a;
            s->sx1[dst] = z;
        }
    }
}
