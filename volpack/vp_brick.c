/*
 * vp_brick.c: bricks of the global volume for the parallel renderer
 * (the object-space partition of the 1995 T3D renderer, composited by
 * binary swap, Ma et al. 1994).
 *
 * Ownership of samples (so that bricks never share or miss a sample):
 * a sample in slice k at perm position (i, j) interpolates the 2x2 voxel
 * cell whose corner is (floor i, floor j).  The brick owning the sample is
 * the one whose perm-k range holds k and whose i and j ranges hold the
 * cell corner; the cells with corner -1 (half outside the volume) belong
 * to the brick at the low face.  Samples between slices k and k+1
 * (slices_per_voxel > 1) belong to slice k, those in front of slice 0 or
 * behind the last slice (the half voxel of the box beyond them) to that
 * slice.  The voxels a brick reads
 * (its need-box) are therefore [lo, hi+1) clipped to the volume, and their
 * gradients need one more voxel on each side: a ghost border of VP_GHOST.
 */
#include <stdlib.h>

#include "vp_internal.h"

void vp__needbox(vp_context *ctx)
{
    const vp_brick *b = &ctx->brick;
    for (int d = 0; d < 3; d++) {
        size_t h = b->hi[d] + 1;
        if (h > b->ghi[d])
            h = b->ghi[d];
        ctx->nb_lo[d] = b->lo[d];
        ctx->nb_hi[d] = h;
    }
}

size_t vp__nb_perm(const vp_context *ctx, int d)
{
    int o = ctx->v.perm[d];
    return ctx->nb_hi[o] - ctx->nb_lo[o];
}

size_t vp__nb_lo_perm(const vp_context *ctx, int d)
{
    return ctx->nb_lo[ctx->v.perm[d]];
}

/* Owned cell corners along perm axis d (0 = i, 1 = j, 2 = k slices):
 * those of the box vp_brick_own set (the whole owned brick unless told),
 * in the volume in use (refined by ref_k). */
void vp__brick_cells(const vp_context *ctx, int d, long *cl, long *ch)
{
    int o = ctx->v.perm[d];
    *cl = (long)(ctx->own_lo[o] * (size_t)ctx->ref_k[o]);
    *ch = (long)(ctx->own_hi[o] * (size_t)ctx->ref_k[o]);
    if (d < 2 && ctx->own_lo[o] == 0)
        *cl = -1;
}

void vp__vis_slice(const vp_context *ctx, long ib, long jb, long i0,
                   vp_vis_rows *vr)
{
    const vp_view *v = &ctx->v;
    long cl, ch;
    /* the cell with global corner fi sits at pixel fi + oa - ib; the
     * padded-local index of voxel fi is fi - i0 + 1 */
    vr->r0 = vr->r1 = NULL;
    vr->ca = (long)v->oa - ib + i0 - 1;
    vp__brick_cells(ctx, 0, &cl, &ch);
    vr->lo = cl + (long)v->oa - ib;
    vr->hi = ch + (long)v->oa - ib;
    if (vr->lo < 0)
        vr->lo = 0;
    if (vr->hi > v->w)
        vr->hi = v->w;
    vp__brick_cells(ctx, 1, &vr->clj, &vr->chj);
    vr->rb = (long)v->ob - jb;
}

/* The front-to-back ray direction in object space, per unit perm k. */
static void ray_dir(const vp_view *v, double d[3])
{
    d[v->perm[0]] = v->shi * v->kdir;
    d[v->perm[1]] = v->shj * v->kdir;
    d[v->perm[2]] = v->kdir;
}

/* Depth of the box centre along the front-to-back ray direction.  For two
 * boxes that share their extents on two axes (the halves of a k-d split)
 * the one in front has the smaller key; if no ray meets both, the keys may
 * be equal. */
double vp_brick_order_key(vp_context *ctx, const size_t lo[3],
                          const size_t hi[3])
{
    vp__begin(ctx);
    const vp_view *v = &ctx->v;
    double d[3], key = 0.0;
    if (vp__view_update(ctx))
        return 0.0;
    ray_dir(v, d);
    /* lo, hi in the caller's index space (times ref_k in the volume in
     * use, vp_refine.c) */
    for (int k = 0; k < 3; k++)
        key += d[k] * ctx->ref_k[k] * ((double)lo[k] + (double)hi[k]) * 0.5;
    return key;
}

/* Order idx[0..n) front to back along ray direction rd (object space):
 * a cut plane x_d = c with every brick on one side splits the set; the
 * side the rays enter first goes in front.  tmp holds n ints.  Returns
 * 0, or -1 when a subset has no cut (its first two bricks in *bad). */
static int order_rec(const double rd[3], const size_t (*lo)[3],
                     const size_t (*hi)[3], int *idx, int n, int *tmp,
                     int bad[2])
{
    if (n <= 1)
        return 0;
    for (int d = 0; d < 3; d++)
        for (int q = 0; q < n; q++) {
            size_t c = lo[idx[q]][d];
            int nlow = 0, ok = 1, m = 0;
            for (int r = 0; r < n && ok; r++) {
                const int b = idx[r];
                if (hi[b][d] <= c)
                    nlow++;
                else if (lo[b][d] < c)
                    ok = 0;         /* the plane cuts brick b */
            }
            if (!ok || nlow == 0)
                continue;
            /* low side first when the rays run toward +d */
            for (int side = 0; side < 2; side++) {
                int want_low = (side == 0) == (rd[d] >= 0);
                for (int r = 0; r < n; r++)
                    if ((hi[idx[r]][d] <= c) == want_low)
                        tmp[m++] = idx[r];
            }
            for (int r = 0; r < n; r++)
                idx[r] = tmp[r];
            {
                int first = rd[d] >= 0 ? nlow : n - nlow;
                if (order_rec(rd, lo, hi, idx, first, tmp, bad))
                    return -1;
                return order_rec(rd, lo, hi, idx + first, n - first, tmp,
                                 bad);
            }
        }
    bad[0] = idx[0];
    bad[1] = idx[1];
    return -1;
}

int vp_brick_order(vp_context *ctx, int n, const size_t (*lo)[3],
                   const size_t (*hi)[3], int *order)
{
    vp__begin(ctx);
    const vp_view *v = &ctx->v;
    double rd[3];
    int *tmp, bad[2] = { 0, 0 }, rc;
    if (n < 0)
        return vp__fail(ctx, VP_ERR_BAD_VALUE, "brick count %d < 0", n);
    if (vp__view_update(ctx))
        return ctx->err;
    for (int q = 0; q < n; q++) {
        order[q] = q;
        for (int d = 0; d < 3; d++)
            if (lo[q][d] >= hi[q][d])
                return vp__fail(ctx, VP_ERR_BAD_VALUE,
                                "brick %d is empty along axis %d "
                                "([%zu, %zu))", q, d, lo[q][d], hi[q][d]);
    }
    ray_dir(v, rd);
    tmp = malloc((size_t)(n > 0 ? n : 1) * sizeof *tmp);
    if (!tmp)
        return vp__fail(ctx, VP_ERR_NOMEM, "no memory to order %d bricks", n);
    rc = order_rec(rd, lo, hi, order, n, tmp, bad);
    free(tmp);
    if (rc)
        return vp__fail(ctx, VP_ERR_BAD_VALUE,
                        "bricks %d and %d: no plane splits the set of "
                        "bricks holding them into two (overlapping bricks, "
                        "or not a k-d partition)", bad[0], bad[1]);
    return VP_OK;
}
