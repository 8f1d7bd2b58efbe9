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
 * (slices_per_voxel > 1) belong to slice k.  The voxels a brick reads
 * (its need-box) are therefore [lo, hi+1) clipped to the volume, and their
 * gradients need one more voxel on each side: a ghost border of VP_GHOST.
 */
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

/* Owned cell corners along perm axis d (0 = i, 1 = j, 2 = k slices). */
void vp__brick_cells(const vp_context *ctx, int d, long *cl, long *ch)
{
    int o = ctx->v.perm[d];
    const vp_brick *b = &ctx->brick;
    *cl = (long)b->lo[o];
    *ch = (long)b->hi[o];
    if (d < 2 && b->lo[o] == 0)
        *cl = -1;
}

/* Depth of the box centre along the front-to-back ray direction.  For two
 * boxes that share their extents on two axes (the halves of a k-d split)
 * the one in front has the smaller key; if no ray meets both, the keys may
 * be equal. */
double vp_brick_order_key(vp_context *ctx, const size_t lo[3],
                          const size_t hi[3])
{
    const vp_view *v = &ctx->v;
    double d[3], key = 0.0;
    if (vp__view_update(ctx))
        return 0.0;
    /* ray direction in object space, per unit k front to back */
    d[v->perm[0]] = v->shi * v->kdir;
    d[v->perm[1]] = v->shj * v->kdir;
    d[v->perm[2]] = v->kdir;
    for (int k = 0; k < 3; k++)
        key += d[k] * ((double)lo[k] + (double)hi[k]) * 0.5;
    return key;
}
