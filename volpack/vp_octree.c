/*
 * vp_octree.c: the min-max path (Lacroute & Levoy 1994, section 4.2;
 * VolPack's min-max octree): the unclassified volume is summarised per
 * VP_OCT_B^3 block by its scalar range and its largest gradient level,
 * computed once per volume together with every voxel's gradient level and
 * normal code.  A transfer-function change only re-tests the blocks
 * (cheap); rendering classifies the voxels of open blocks on the fly.
 * That makes this path fast when the classification changes every frame.
 * The blocks form one level of min-max tree (leaf size VP_OCT_B); the
 * voxels (value, gradient level, normal code; 8 bytes) are kept in a
 * block-major copy so that slices across the storage order stay in cache.
 */
#include <stdlib.h>
#include <string.h>

#include "vp_internal.h"

void vp__octree_free(vp_context *ctx)
{
    vp_octree *o = &ctx->oct;
    free(o->bmin);
    free(o->bmax);
    free(o->bgmax);
    free(o->bopen);
    free(o->bv);
    memset(o, 0, sizeof *o);
}

/* Per-voxel gradient data and per-block ranges over the need-box.
 * Errors: VP_ERR_NOMEM. */
int vp__octree_build(vp_context *ctx)
{
    vp_octree *o = &ctx->oct;
    size_t n[3], nblk;
    int rc;
    if (o->built && (o->has_grad || !ctx->need_grad) &&
        (ctx->nc || !ctx->need_norm))
        return VP_OK;
    vp__octree_free(ctx);
    if ((rc = vp__grad_build(ctx)))
        return rc;
    for (int d = 0; d < 3; d++) {
        n[d] = ctx->nb_hi[d] - ctx->nb_lo[d];
        o->nb[d] = (n[d] + VP_OCT_B - 1) / VP_OCT_B;
    }
    nblk = o->nb[0] * o->nb[1] * o->nb[2];
    o->bmin = malloc(nblk * sizeof(float));
    o->bmax = malloc(nblk * sizeof(float));
    o->bgmax = calloc(nblk, sizeof(uint16_t));
    o->bopen = calloc(nblk, 1);
    o->bv = malloc(nblk * VP_OCT_B * VP_OCT_B * VP_OCT_B * sizeof(vp_bvox));
    if (!o->bmin || !o->bmax || !o->bgmax || !o->bopen || !o->bv)
        goto out_nomem;
    for (size_t b = 0; b < nblk; b++) {
        o->bmin[b] = 1e38f;
        o->bmax[b] = -1e38f;
    }
    o->has_grad = ctx->gq != NULL;
    for (size_t z = 0; z < n[2]; z++)
        for (size_t y = 0; y < n[1]; y++)
            for (size_t x = 0; x < n[0]; x++) {
                size_t gx = ctx->nb_lo[0] + x, gy = ctx->nb_lo[1] + y;
                size_t gz = ctx->nb_lo[2] + z, idx = (z * n[1] + y) * n[0] + x;
                size_t b = ((z / VP_OCT_B) * o->nb[1] + y / VP_OCT_B) *
                           o->nb[0] + x / VP_OCT_B;
                float val = vp__value(ctx, gx, gy, gz);
                if (val < o->bmin[b]) o->bmin[b] = val;
                if (val > o->bmax[b]) o->bmax[b] = val;
                if (ctx->gq && ctx->gq[idx] > o->bgmax[b])
                    o->bgmax[b] = ctx->gq[idx];
                {
                    vp_bvox *bv = &o->bv[b * (VP_OCT_B * VP_OCT_B * VP_OCT_B) +
                                         ((z % VP_OCT_B) * VP_OCT_B +
                                          y % VP_OCT_B) * VP_OCT_B +
                                         x % VP_OCT_B];
                    bv->v = val;
                    bv->gq = ctx->gq ? ctx->gq[idx] : 0;
                    bv->nc = ctx->nc ? ctx->nc[idx] : (uint16_t)VP_NZERO;
                }
            }
    o->built = 1;
    o->open_valid = 0;
    ctx->st.rebuilt |= VP_BUILT_OCTREE;
    return VP_OK;
out_nomem:
    vp__octree_free(ctx);
    return vp__fail(ctx, VP_ERR_NOMEM, "no memory for the min-max octree");
}

/* Mark the blocks that may hold a voxel above min_opacity. */
int vp__octree_open(vp_context *ctx)
{
    vp_octree *o = &ctx->oct;
    size_t nblk = o->nb[0] * o->nb[1] * o->nb[2];
    float gmax_prefix[VP_GLEVELS];
    if (o->open_valid)
        return VP_OK;
    gmax_prefix[0] = ctx->op_g[0];
    for (int l = 1; l < VP_GLEVELS; l++)
        gmax_prefix[l] = ctx->op_g[l] > gmax_prefix[l - 1]
            ? ctx->op_g[l] : gmax_prefix[l - 1];
    for (size_t b = 0; b < nblk; b++) {
        float a;
        if (o->bmin[b] > o->bmax[b]) {
            o->bopen[b] = 0;
            continue;
        }
        a = vp__ramp_max(&ctx->p.opacity_scalar, o->bmin[b], o->bmax[b]);
        if (ctx->need_grad && ctx->p.opacity_gradient.n > 0)
            a *= gmax_prefix[o->bgmax[b]];
        o->bopen[b] = a > ctx->p.min_opacity;
    }
    o->open_valid = 1;
    return VP_OK;
}

/* Classify and shade the voxels of open blocks in slice k (and, with
 * opaque-pixel skipping on, only those a non-opaque pixel reads), from the blocked
 * copy. */
void vp__octree_fill(vp_context *ctx, int k, vp_slice *s, size_t jl,
                     size_t jh)
{
    const vp_octree *o = &ctx->oct;
    const int *pm = ctx->v.perm;
    size_t bstr[3], ist[3];
    size_t ni = vp__nb_perm(ctx, 0), nj = vp__nb_perm(ctx, 1);
    size_t kk = (size_t)k - ctx->nb_lo[pm[2]], pw = ni + 2;
    long i0 = (long)vp__nb_lo_perm(ctx, 0), j0 = (long)vp__nb_lo_perm(ctx, 1);
    int skip = ctx->skip_on;
    const size_t B = VP_OCT_B, B3 = VP_OCT_B * VP_OCT_B * VP_OCT_B;
    size_t inb[3] = { 1, VP_OCT_B, VP_OCT_B * VP_OCT_B };
    bstr[0] = 1;
    bstr[1] = o->nb[0];
    bstr[2] = o->nb[0] * o->nb[1];
    for (int q = 0; q < 3; q++)
        ist[q] = inb[pm[q]];    /* in-block stride of perm axis q */
    vp_vis_rows vr = { 0 };
    if (kk >= ctx->nb_hi[pm[2]] - ctx->nb_lo[pm[2]])
        return;
    if (skip)
        vp__vis_slice(ctx, (long)floor(ctx->v.shi * k),
                      (long)floor(ctx->v.shj * k), i0, &vr);
    if (jh > nj)
        jh = nj;
    for (size_t j = jl; j < jh; j++) {
        int x0 = -1, x1 = -1;
        size_t bb = (kk / B) * bstr[pm[2]] + (j / B) * bstr[pm[1]];
        size_t off_jk = (kk % B) * ist[2] + (j % B) * ist[1];
        float *px = vp__slice_row(s, j + 1, pw, ctx->vst);
        if (skip && !vp__vis_row(ctx, j0 + (long)j, &vr))
            continue;
        long nn = -1;       /* voxels [., nn) only feed opaque pixels */
        for (size_t ib = 0; ib < ni; ib += B) {
            size_t ie = ib + B < ni ? ib + B : ni, i = ib;
            size_t blk = bb + (ib / B) * bstr[pm[0]];
            const vp_bvox *base;
            if (!o->bopen[blk] || (long)ie <= nn)
                continue;
            base = &o->bv[blk * B3 + off_jk];
            while (i < ie) {
                vp_cvox cv;
                const vp_bvox *bv;
                if ((long)i < nn) {
                    i = (long)ie < nn ? ie : (size_t)nn;
                    continue;
                }
                if (skip) {
                    /* first voxel >= i a non-opaque pixel reads */
                    nn = vp__first_needed(&vr, (long)i + 1) - 1;
                    if ((long)i < nn)
                        continue;
                }
                bv = &base[(i - ib) * ist[0]];
                if (vp__classify_fast(ctx, bv->v, bv->gq, bv->nc, &cv)) {
                    vp__shade_fast(ctx, &cv, &px[(i + 1) * ctx->vst]);
                    ctx->st.shaded_voxels++;
                    if (x0 < 0)
                        x0 = (int)i + 1;
                    x1 = (int)i + 2;
                }
                i++;
            }
        }
        if (x0 >= 0) {
            s->sx0[j + 1] = x0;
            s->sx1[j + 1] = x1;
            s->any = 1;
        }
    }
}
