/*
 * vp_render.c: the render entry points, which run the pipeline in order
 * (Lacroute & Levoy 1994): factor the view (vp_view.c), update the
 * classification tables (vp_classify.c), build what the mode composites
 * from -- the classified run-length copies (vp_encode.c) or the min-max
 * octree (vp_octree.c) --, the per-view shading tables (vp_shade.c),
 * composite the slices (vp_composite.c, its row kernels in vp_kernel.c)
 * and warp the intermediate image to the final one (vp_warp.c).
 */
#include <string.h>

#include "vp_internal.h"

/* Build what the current mode needs, shade, and composite. */
int vp_render_interm(vp_context *ctx, vp_interm *out)
{
    vp__begin(ctx);
    int rc;
    double t0;
    vp_stats *st = &ctx->st;
    if (!ctx->have_volume || !ctx->have_params)
        return vp__fail(ctx, VP_ERR_STATE,
                        "vp_render_interm: call vp_volume_set and "
                        "vp_params_set first");
    st->classify_ms = st->shade_ms = st->composite_ms = st->warp_ms = 0;
    st->rebuilt = 0;
    st->shaded_voxels = 0;
    st->effects = ctx->fx;
    if (ctx->p.mode != VP_MODE_CLASSIFIED)
        st->nonempty_voxels = 0;    /* the brute fill counts its own */
    if ((rc = vp__view_update(ctx)) || (rc = vp__tf_update(ctx)))
        return rc;
    t0 = vp__now_ms();
    if (ctx->p.mode == VP_MODE_CLASSIFIED) {
        if ((rc = vp__rle_build(ctx)))
            return rc;
    } else if (ctx->p.mode == VP_MODE_OCTREE) {
        if ((rc = vp__octree_build(ctx)) || (rc = vp__octree_open(ctx)))
            return rc;
    }
    st->classify_ms = vp__now_ms() - t0;
    if ((rc = vp__shade_update(ctx)))
        return rc;
    t0 = vp__now_ms();
    if ((rc = vp__composite(ctx)))
        return rc;
    st->composite_ms = vp__now_ms() - t0;
    if (ctx->p.mode == VP_MODE_CLASSIFIED) {
        const vp_rle *r = &ctx->rle[ctx->v.axis];
        size_t bytes = 0, cvox = 0;     /* voxels over the copies */
        for (int a = 0; a < 3; a++)
            if (ctx->rle[a].built) {
                cvox += ctx->rle[a].nvox;
                bytes += ctx->rle[a].npal * sizeof(float) +
                         ctx->rle[a].nvox * ((ctx->rle[a].vq ? 2 : 4) +
                                             (ctx->rle[a].vn ? 2 : 0) +
                                             (ctx->rle[a].vc ? 2 : 0)) +
                         ctx->rle[a].nruns * sizeof(uint16_t) +
                         ctx->rle[a].nk * (2 * sizeof(size_t) +
                                           (ctx->rle[a].nj + 1) * 2 *
                                               sizeof(uint32_t));
            }
        st->classified_bytes = bytes;
        st->nonempty_voxels = r->nvox;
        st->bytes_per_voxel = cvox ? (double)bytes / (double)cvox : 0;
    }
    out->w = ctx->iw;
    out->h = ctx->ih;
    out->x0 = ctx->bx0;
    out->y0 = ctx->by0;
    out->x1 = ctx->bx1;
    out->y1 = ctx->by1;
    out->rgba = ctx->interm;
    out->max_px = ctx->v.max_px;
    return VP_OK;
}

/* vp_render_interm leaving a grey frame in (luminance, alpha) pairs. */
static int render_keep(vp_context *ctx, vp_interm *out)
{
    int rc;
    ctx->keep_grey = 1;
    rc = vp_render_interm(ctx, out);
    ctx->keep_grey = 0;
    return rc;
}

int vp_render_interm_keep(vp_context *ctx, vp_interm *out)
{
    vp__begin(ctx);
    int rc = render_keep(ctx, out);
    if (rc == VP_OK)
        out->rgba = NULL;
    return rc;
}

int vp_interm_copy(vp_context *ctx, float *dst, int w, int h)
{
    vp__begin(ctx);
    const float *im = ctx->interm;
    size_t W = (size_t)w, vs = (size_t)ctx->interm_vs;
    int x0 = ctx->bx0, x1 = ctx->bx1, y0 = ctx->by0, y1 = ctx->by1;
    if (!im || w != ctx->iw || h != ctx->ih || !dst)
        return vp__fail(ctx, VP_ERR_BAD_VALUE,
                        "vp_interm_copy: %dx%d image (expected the %dx%d "
                        "of the last render)", w, h, ctx->iw, ctx->ih);
    if (x0 >= x1)
        y0 = y1 = 0;
    /* rows above and below the box, then each box row: zero, the box's
     * pixels, zero */
    memset(dst, 0, (size_t)y0 * W * 4 * sizeof(float));
    for (size_t y = (size_t)y0; y < (size_t)y1; y++) {
        float *d = dst + y * W * 4;
        const float *s = im + y * W * vs;
        memset(d, 0, (size_t)x0 * 4 * sizeof(float));
        if (vs == 4) {
            memcpy(d + (size_t)x0 * 4, s + (size_t)x0 * 4,
                   (size_t)(x1 - x0) * 4 * sizeof(float));
        } else {
            for (size_t x = (size_t)x0; x < (size_t)x1; x++) {
                d[4 * x] = d[4 * x + 1] = d[4 * x + 2] = s[2 * x];
                d[4 * x + 3] = s[2 * x + 1];
            }
        }
        memset(d + (size_t)x1 * 4, 0, (W - (size_t)x1) * 4 * sizeof(float));
    }
    memset(dst + (size_t)y1 * W * 4, 0,
           (size_t)(h - y1) * W * 4 * sizeof(float));
    return VP_OK;
}

/* Render straight to the final image; a grey frame's intermediate image
 * is warped from its (luminance, alpha) form, without expanding it. */
int vp_render(vp_context *ctx, float *out)
{
    vp__begin(ctx);
    vp_interm im;
    int rc = render_keep(ctx, &im);
    if (rc)
        return rc;
    return vp_warp(ctx, im.rgba, im.w, im.h, out);
}

int vp_render_bands(vp_context *ctx, int rows, vp_band_fn band, void *arg)
{
    vp__begin(ctx);
    vp_interm im;
    int rc;
    if (rows < 1 || !band)
        return vp__fail(ctx, VP_ERR_BAD_VALUE,
                        "vp_render_bands: %d rows a band (expected >= 1 and "
                        "a band function)", rows);
    /* the warp reads grey pairs as they are */
    if ((rc = render_keep(ctx, &im)))
        return rc;
    return vp_warp_bands(ctx, im.rgba, im.w, im.h, rows, band, arg);
}
