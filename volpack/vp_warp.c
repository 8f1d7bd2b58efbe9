/*
 * vp_warp.c: the 2D warp of the intermediate image to the final image
 * (Lacroute & Levoy 1994, section 3: the affine part of the factored
 * view), and the "over" operator used to combine
 * bricks' intermediate images.
 */
#include <math.h>
#include <string.h>
#ifdef __SSE2__
#include <emmintrin.h>
#endif

#include "vp_internal.h"

/* Nonempty box of an intermediate image: rows/columns with alpha > 0 or
 * any colour (premultiplied colour can be nonzero only with alpha, but
 * be safe with emissive sums). */
static void interm_box(const float *im, int w, int h, int box[4])
{
    int x0 = w, x1 = 0, y0 = h, y1 = 0;
    for (int y = 0; y < h; y++) {
        const float *r = &im[(size_t)y * w * 4];
        int f = -1, l = -1;
        for (int x = 0; x < w; x++)
            if (r[x * 4 + 3] != 0.0f || r[x * 4] != 0.0f ||
                r[x * 4 + 1] != 0.0f || r[x * 4 + 2] != 0.0f) {
                f = x;
                break;
            }
        if (f < 0)
            continue;
        for (int x = w - 1; x >= f; x--)
            if (r[x * 4 + 3] != 0.0f || r[x * 4] != 0.0f ||
                r[x * 4 + 1] != 0.0f || r[x * 4 + 2] != 0.0f) {
                l = x;
                break;
            }
        if (f < x0) x0 = f;
        if (l + 1 > x1) x1 = l + 1;
        if (y < y0) y0 = y;
        y1 = y + 1;
    }
    box[0] = x0;
    box[1] = y0;
    box[2] = x1;
    box[3] = y1;
}

/* Fixed point for the warp's sample positions: 32 fraction bits, and an
 * offset keeping every position of a row positive, so that the integer
 * part is a shift and the weights come from the low bits (exact to
 * 2^-32 pixel over a row, better than float). */
#define WARP_FRAC 4294967296.0
#define WARP_OFF 1048576L

/* Warp rows [y0, y1) of the W-wide final image into out (row y at
 * out + (y - y0) W 4) from an intermediate image of vs floats per pixel
 * (4: RGBA; 2: grey (luminance, alpha), written out as RGBA) whose
 * nonempty box is box. */
static void warp_rows(const vp_view *v, const float *im, int w, int h,
                      int vs, const int box[4], int W, int y0, int y1,
                      float *restrict out)
{
    double da = v->wa[0][0], db = v->wa[1][0];
    int64_t dA = (int64_t)llround(da * WARP_FRAC);
    int64_t dB = (int64_t)llround(db * WARP_FRAC);
    for (int y = y0; y < y1; y++) {
        float *o = &out[(size_t)(y - y0) * W * 4];
        double V = y + 0.5;
        double ra = v->wa[0][1] * V + v->wa[0][2] + v->wa[0][0] * 0.5;
        double rb = v->wa[1][1] * V + v->wa[1][2] + v->wa[1][0] * 0.5;
        double xs = 0, xe = W;
        int xa, xb;
        uint64_t A, B;
        /* x range where (a, b) lies inside the box grown by one pixel:
         * a in (box0 - 1, box2), b in (box1 - 1, box3) */
        for (int q = 0; q < 2; q++) {
            double r0 = q ? rb : ra, d = q ? db : da;
            double lo = (q ? box[1] : box[0]) - 1.0, hi = q ? box[3] : box[2];
            if (d == 0.0) {
                if (!(r0 > lo && r0 < hi))
                    xe = 0;
                continue;
            }
            {
                double x0f = (lo - r0) / d, x1f = (hi - r0) / d;
                if (x0f > x1f) {
                    double tmp = x0f;
                    x0f = x1f;
                    x1f = tmp;
                }
                if (x0f - 1.0 > xs) xs = x0f - 1.0;
                if (x1f + 1.0 < xe) xe = x1f + 1.0;
            }
        }
        if (xs < 0) xs = 0;
        if (xs > W) xs = W;
        if (xe > W) xe = W;
        if (xe < xs) xe = xs;
        xa = (int)xs;
        xb = (int)ceil(xe);
        if (xb > W)
            xb = W;
        if (xa > xb)
            xa = xb;
        /* every pixel is written once: zeros outside [xa, xb) */
        memset(o, 0, (size_t)xa * 4 * sizeof(float));
        memset(&o[(size_t)xb * 4], 0, (size_t)(W - xb) * 4 * sizeof(float));
        if (xa >= xb)
            continue;
        A = (uint64_t)(int64_t)((da * xa + ra + (double)WARP_OFF) *
                                WARP_FRAC);
        B = (uint64_t)(int64_t)((db * xa + rb + (double)WARP_OFF) *
                                WARP_FRAC);
        for (int x = xa; x < xb; x++, A += (uint64_t)dA, B += (uint64_t)dB) {
            long ia = (long)(A >> 32) - WARP_OFF;
            long ib = (long)(B >> 32) - WARP_OFF;
            float wx = (float)((uint32_t)A >> 8) * (1.0f / 16777216.0f);
            float wy = (float)((uint32_t)B >> 8) * (1.0f / 16777216.0f);
            float *po = &o[x * 4];
            if ((unsigned long)ia < (unsigned long)(w - 1) &&
                (unsigned long)ib < (unsigned long)(h - 1)) {
                const float *p0 = &im[((size_t)ib * w + (size_t)ia) * vs];
                const float *p1 = p0 + (size_t)w * vs;
                float wx0 = 1.0f - wx, wy0 = 1.0f - wy;
#ifdef __SSE2__
                if (vs == 2) {
                    /* [L0 A0 L1 A1] of both rows, blended along b, then
                     * the two pixels along a */
                    __m128 r = _mm_add_ps(
                        _mm_mul_ps(_mm_set1_ps(wy0), _mm_loadu_ps(p0)),
                        _mm_mul_ps(_mm_set1_ps(wy), _mm_loadu_ps(p1)));
                    __m128 hx = _mm_add_ps(
                        _mm_mul_ps(_mm_set1_ps(wx0), r),
                        _mm_mul_ps(_mm_set1_ps(wx),
                                   _mm_movehl_ps(r, r)));
                    _mm_storeu_ps(po, _mm_shuffle_ps(hx, hx,
                                                     _MM_SHUFFLE(1, 0, 0, 0)));
                } else {
                    float w00 = wx0 * wy0, w10 = wx * wy0;
                    float w01 = wx0 * wy, w11 = wx * wy;
                    __m128 acc = _mm_mul_ps(_mm_set1_ps(w00),
                                            _mm_loadu_ps(p0));
                    acc = _mm_add_ps(acc, _mm_mul_ps(_mm_set1_ps(w10),
                                                     _mm_loadu_ps(p0 + 4)));
                    acc = _mm_add_ps(acc, _mm_mul_ps(_mm_set1_ps(w01),
                                                     _mm_loadu_ps(p1)));
                    acc = _mm_add_ps(acc, _mm_mul_ps(_mm_set1_ps(w11),
                                                     _mm_loadu_ps(p1 + 4)));
                    _mm_storeu_ps(po, acc);
                }
#else
                if (vs == 2) {
                    float l = wy0 * (wx0 * p0[0] + wx * p0[2]) +
                              wy * (wx0 * p1[0] + wx * p1[2]);
                    po[3] = wy0 * (wx0 * p0[1] + wx * p0[3]) +
                            wy * (wx0 * p1[1] + wx * p1[3]);
                    po[0] = po[1] = po[2] = l;
                } else {
                    for (int c = 0; c < 4; c++)
                        po[c] = wy0 * (wx0 * p0[c] + wx * p0[4 + c]) +
                                wy * (wx0 * p1[c] + wx * p1[4 + c]);
                }
#endif
                continue;
            }
            po[0] = po[1] = po[2] = po[3] = 0.0f;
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
                    if (xx < 0 || xx >= w)
                        continue;
                    p = &im[((size_t)yy * w + (size_t)xx) * vs];
                    if (vs == 2) {
                        po[0] += ww * p[0];
                        po[3] += ww * p[1];
                    } else {
                        for (int c = 0; c < 4; c++)
                            po[c] += ww * p[c];
                    }
                }
            }
            if (vs == 2)
                po[1] = po[2] = po[0];
        }
    }
}

/* Bilinear warp: each final pixel centre is mapped back to sheared space
 * and the intermediate image is sampled there (transparent outside).
 * Only final pixels whose footprint meets the nonempty box of the
 * intermediate image are computed; the rest are cleared.  The context's
 * own intermediate image may still be in grey (luminance, alpha) form
 * when vp_render left it so.  warp_begin checks the call, finds the box
 * (once a frame) and the floats a pixel. */
static int warp_begin(vp_context *ctx, const float *im, int w, int h,
                      const void *out, int box[4], int *vs)
{
    const vp_view *v = &ctx->v;
    int rc;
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
    *vs = 4;
    if (im == ctx->interm && ctx->iw == w && ctx->ih == h) {
        box[0] = ctx->bx0;
        box[1] = ctx->by0;
        box[2] = ctx->bx1;
        box[3] = ctx->by1;
        *vs = ctx->interm_vs;
    } else {
        interm_box(im, w, h, box);
    }
    return VP_OK;
}

/* Final rows [y0, y1) into out (row y0 first). */
static void warp_band(vp_context *ctx, const float *im, int w, int h,
                      int vs, const int box[4], int y0, int y1, float *out)
{
    int W = ctx->p.width;
    double t0 = vp__now_ms();
    if (box[0] >= box[2] || box[1] >= box[3])
        memset(out, 0, (size_t)(y1 - y0) * W * 4 * sizeof(float));
    else
        warp_rows(&ctx->v, im, w, h, vs, box, W, y0, y1, out);
    ctx->st.warp_ms += vp__now_ms() - t0;
}

int vp_warp(vp_context *ctx, const float *im, int w, int h, float *out)
{
    vp__begin(ctx);
    int box[4], vs, rc;
    double t0 = vp__now_ms();
    if ((rc = warp_begin(ctx, im, w, h, out, box, &vs)))
        return rc;
    warp_band(ctx, im, w, h, vs, box, 0, ctx->p.height, out);
    ctx->st.warp_ms = vp__now_ms() - t0;
    return VP_OK;
}

int vp_warp_bands(vp_context *ctx, const float *im, int w, int h, int rows,
                  vp_band_fn band, void *arg)
{
    vp__begin(ctx);
    int box[4], vs, rc, W = ctx->p.width, H = ctx->p.height;
    double t0 = vp__now_ms();
    if (rows < 1 || !band)
        return vp__fail(ctx, VP_ERR_BAD_VALUE,
                        "vp_warp_bands: %d rows a band (expected >= 1 and "
                        "a band function)", rows);
    if ((rc = warp_begin(ctx, im, w, h, band, box, &vs)))
        return rc;
    if (rows > H)
        rows = H;
    ctx->band = vp__grow(ctx->band, &ctx->band_cap,
                         (size_t)rows * (size_t)W * 4, sizeof(float));
    if (!ctx->band)
        return vp__fail(ctx, VP_ERR_NOMEM, "no memory for a band of %d "
                        "rows of %d pixels", rows, W);
    /* the warp's time: finding the box and warping the bands, not what
     * the band function does */
    ctx->st.warp_ms = vp__now_ms() - t0;
    for (int y0 = 0; y0 < H; y0 += rows) {
        int y1 = y0 + rows < H ? y0 + rows : H;
        warp_band(ctx, im, w, h, vs, box, y0, y1, ctx->band);
        if ((rc = band(arg, y0, y1, ctx->band)))
            return rc;
    }
    return VP_OK;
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
