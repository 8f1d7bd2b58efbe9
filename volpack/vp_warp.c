/*
 * vp_warp.c: the 2D warp of the intermediate image to the final image
 * (Lacroute & Levoy 1994, section 3: the affine part of the factored
 * view), the render entry points, and the "over" operator used to combine
 * bricks' intermediate images.
 */
#include <math.h>
#include <string.h>

#include "vp_internal.h"

/* Build what the current mode needs, shade, and composite. */
int vp_render_interm(vp_context *ctx, vp_interm *out)
{
    int rc;
    double t0;
    vp_stats *st = &ctx->st;
    if (!ctx->have_volume || !ctx->have_params)
        return vp__fail(ctx, VP_ERR_STATE,
                        "vp_render_interm: call vp_volume_set and "
                        "vp_params_set first");
    st->classify_ms = st->shade_ms = st->composite_ms = st->warp_ms = 0;
    st->rebuilt = 0;
    st->effects = ctx->fx;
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
        size_t bytes = 0;
        for (int a = 0; a < 3; a++)
            if (ctx->rle[a].built)
                bytes += ctx->rle[a].nvox * sizeof(vp_cvox) +
                         ctx->rle[a].nruns * sizeof(uint16_t) +
                         2 * (ctx->rle[a].nj * ctx->rle[a].nk + 1) *
                         sizeof(size_t);
        st->classified_bytes = bytes;
        st->nonempty_voxels = r->nvox;
        st->bytes_per_voxel = r->nvox ? (double)bytes / (double)r->nvox : 0;
    }
    out->w = ctx->iw;
    out->h = ctx->ih;
    out->x0 = ctx->bx0;
    out->y0 = ctx->by0;
    out->x1 = ctx->bx1;
    out->y1 = ctx->by1;
    out->rgba = ctx->interm;
    return VP_OK;
}

/* Bilinear warp: each final pixel centre is mapped back to sheared space
 * and the intermediate image is sampled there (transparent outside). */
int vp_warp(vp_context *ctx, const float *im, int w, int h, float *out)
{
    const vp_view *v = &ctx->v;
    int W = ctx->p.width, H = ctx->p.height, rc;
    double t0 = vp__now_ms();
    if (!ctx->have_params || !ctx->have_volume)
        return vp__fail(ctx, VP_ERR_STATE,
                        "vp_warp: call vp_volume_set and vp_params_set "
                        "first");
    if ((rc = vp__view_update(ctx)))
        return rc;
    if (w != v->w || h != v->h || !im || !out)
        return vp__fail(ctx, VP_ERR_BAD_VALUE,
                        "vp_warp: intermediate image %dx%d (expected %dx%d "
                        "for this view)", w, h, v->w, v->h);
    for (int y = 0; y < H; y++) {
        float *o = &out[(size_t)y * W * 4];
        double V = y + 0.5;
        double ra = v->wa[0][1] * V + v->wa[0][2];
        double rb = v->wa[1][1] * V + v->wa[1][2];
        double da = v->wa[0][0], db = v->wa[1][0];
        int xs = 0, xe = W;
        /* x range where (a, b) lies inside (-1, w) x (-1, h) */
        for (int q = 0; q < 2; q++) {
            double r0 = q ? rb : ra, d = q ? db : da;
            double lo = -1.0, hi = q ? h : w;
            double x0f, x1f;
            if (d == 0.0) {
                if (!(r0 > lo && r0 < hi))
                    xs = xe = 0;
                continue;
            }
            x0f = (lo - r0) / d - 0.5;
            x1f = (hi - r0) / d - 0.5;
            if (x0f > x1f) {
                double tmp = x0f;
                x0f = x1f;
                x1f = tmp;
            }
            xs = (int)fmax(xs, fmin(floor(x0f) - 1.0, (double)W));
            xe = (int)fmin(xe, fmax(ceil(x1f) + 2.0, 0.0));
        }
        if (xs < 0) xs = 0;
        if (xe > W) xe = W;
        if (xs > xe) xs = xe;
        memset(o, 0, (size_t)W * 4 * sizeof(float));
        for (int x = xs; x < xe; x++) {
            double U = x + 0.5;
            double a = da * U + ra, b = db * U + rb;
            double fa = floor(a), fb = floor(b);
            long ia = (long)fa, ib = (long)fb;
            float wx = (float)(a - fa), wy = (float)(b - fb);
            float acc[4] = { 0, 0, 0, 0 };
            if (ia < -1 || ia >= w || ib < -1 || ib >= h)
                continue;
            for (int dy = 0; dy < 2; dy++) {
                long yy = ib + dy;
                float wyy = dy ? wy : 1.0f - wy;
                if (yy < 0 || yy >= h)
                    continue;
                for (int dx = 0; dx < 2; dx++) {
                    long xx = ia + dx;
                    float ww = wyy * (dx ? wx : 1.0f - wx);
                    const float *p;
                    if (xx < 0 || xx >= w || ww == 0.0f)
                        continue;
                    p = &im[((size_t)yy * w + xx) * 4];
                    acc[0] += ww * p[0];
                    acc[1] += ww * p[1];
                    acc[2] += ww * p[2];
                    acc[3] += ww * p[3];
                }
            }
            memcpy(&o[x * 4], acc, sizeof acc);
        }
    }
    ctx->st.warp_ms = vp__now_ms() - t0;
    return VP_OK;
}

int vp_render(vp_context *ctx, float *out)
{
    vp_interm im;
    int rc = vp_render_interm(ctx, &im);
    if (rc)
        return rc;
    return vp_warp(ctx, im.rgba, im.w, im.h, out);
}

void vp_over(float *front, const float *back, int w, int x0, int y0,
             int x1, int y1)
{
    for (int y = y0; y < y1; y++) {
        float *f = &front[((size_t)y * w + x0) * 4];
        const float *b = &back[((size_t)y * w + x0) * 4];
        for (int x = x0; x < x1; x++, f += 4, b += 4) {
            float t = 1.0f - f[3];
            f[0] += t * b[0];
            f[1] += t * b[1];
            f[2] += t * b[2];
            f[3] += t * b[3];
        }
    }
}
