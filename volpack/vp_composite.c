/*
 * vp_composite.c: compositing the volume slices into the intermediate
 * image in sheared space (Lacroute & Levoy 1994, section 4), shared by
 * the three render paths.
 *
 * Each path fills a dense shaded slice (premultiplied RGBA per voxel, with
 * the nonempty span of every row); the compositor walks the intermediate
 * image rows a slice touches, and for each pixel not yet opaque takes the
 * bilinear sample of the slice's 2x2 voxel cell (trilinear between two
 * slices when slices_per_voxel > 1), corrects its opacity for the sample
 * spacing (a' = 1 - (1 - a)^spacing, colour scaled alike), applies depth
 * cueing and composites it front to back ("over", float, premultiplied).
 * Transparent rows and spans are skipped; so are pixels that reached
 * max_ray_opacity (early ray termination): a bitmap of opaque pixels
 * (ctx->opq, 1 bit a pixel) finds the next non-opaque one with a count of
 * trailing zeros (Lacroute's opaque-pixel skipping, without the pointer
 * chasing of skip links), and at unit image scale the fills do not shade
 * voxels that only opaque pixels would read.  When every colour and light
 * is grey, slices and the intermediate image hold (luminance, alpha)
 * pairs and are expanded to RGBA at the end (vp_render skips that and
 * warps the pairs); the pair loop for one slice per voxel is SSE2, four
 * pixels at a time.  The ring slices are left zeroed after a frame, so
 * the next frame clears only what it shades.
 */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "vp_internal.h"
#ifdef __SSE2__
#include <emmintrin.h>
#endif

/* Size the ring slices for the need-box and clear the spans. */
static int slices_prepare(vp_context *ctx)
{
    size_t pw = vp__nb_perm(ctx, 0) + 2, ph = vp__nb_perm(ctx, 1) + 2;
    size_t want = pw * ph * 4;
    for (int r = 0; r < 2; r++) {
        vp_slice *s = &ctx->slice[r];
        if (want > s->px_cap || !s->px) {
            free(s->px);
            s->px = calloc(want, sizeof(float));
            s->px_cap = s->px ? want : 0;
        } else if (!ctx->slices_clean) {
            memset(s->px, 0, want * sizeof(float));
        }
        if (ph > s->rows_cap || !s->sx0) {
            free(s->sx0);
            free(s->sx1);
            s->sx0 = malloc(ph * sizeof(int));
            s->sx1 = malloc(ph * sizeof(int));
            s->rows_cap = ph;
        }
        if (!s->px || !s->sx0 || !s->sx1) {
            s->px_cap = s->rows_cap = 0;
            return vp__fail(ctx, VP_ERR_NOMEM,
                            "no memory for slice buffers (%zux%zu)", pw, ph);
        }
        for (size_t j = 0; j < ph; j++) {
            s->sx0[j] = 1;
            s->sx1[j] = 0;
        }
        s->k = -1;
        s->any = 0;
    }
    ctx->slices_clean = 0;
    return VP_OK;
}

/* Zero the nonempty spans of a slice before it is refilled. */
static void slice_clear(vp_context *ctx, vp_slice *s)
{
    size_t pw = vp__nb_perm(ctx, 0) + 2, ph = vp__nb_perm(ctx, 1) + 2;
    if (s->any)
        for (size_t j = 0; j < ph; j++) {
            if (s->sx0[j] < s->sx1[j])
                memset(&s->px[(j * pw + (size_t)s->sx0[j]) * ctx->vst], 0,
                       (size_t)(s->sx1[j] - s->sx0[j]) * ctx->vst *
                       sizeof(float));
            s->sx0[j] = 1;
            s->sx1[j] = 0;
        }
    s->any = 0;
    s->k = -1;
}

/* Brute-force path: classify and shade every voxel of slice k (global
 * perm k) of the need-box. */
void vp__brute_fill(vp_context *ctx, int k, vp_slice *s)
{
    const int *pm = ctx->v.perm;
    size_t ni = vp__nb_perm(ctx, 0), nj = vp__nb_perm(ctx, 1);
    size_t i0 = vp__nb_lo_perm(ctx, 0), j0 = vp__nb_lo_perm(ctx, 1);
    size_t pw = ni + 2, o[3];
    vp_cvox cv;
    o[pm[2]] = (size_t)k;
    for (size_t jj = 0; jj < nj; jj++) {
        int x0 = -1, x1 = -1;
        o[pm[1]] = j0 + jj;
        for (size_t ii = 0; ii < ni; ii++) {
            o[pm[0]] = i0 + ii;
            if (!vp__classify(ctx, o[0], o[1], o[2], &cv))
                continue;
            vp__shade_fast(ctx, &cv,
                           &s->px[((jj + 1) * pw + ii + 1) * ctx->vst]);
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

/* The largest value of ramp r over [lo, hi]: at an end or a breakpoint. */
static float ramp_max(const vp_ramp *r, float lo, float hi)
{
    float m = vp_ramp_eval(r, lo), e = vp_ramp_eval(r, hi);
    if (e > m)
        m = e;
    for (int i = 0; i < r->n; i++)
        if (r->x[i] > lo && r->x[i] < hi && r->y[i] > m)
            m = r->y[i];
    return m;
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
        a = mn <= mx ? ramp_max(&ctx->p.opacity_scalar, mn - eps, mx + eps)
                     : 0.0f;
        /* a sample's opacity is the scalar term times the gradient term
         * (gradient magnitudes in [0, gm]) */
        if (a > ctx->p.min_opacity && ctx->p.opacity_gradient.n > 0)
            a *= ramp_max(&ctx->p.opacity_gradient, 0.0f, gm);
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

/* Get the shaded slice k into the ring, keeping slice keep if held. */
static vp_slice *slice_get(vp_context *ctx, int k, int keep)
{
    vp_slice *s;
    for (int r = 0; r < 2; r++)
        if (ctx->slice[r].k == k)
            return &ctx->slice[r];
    s = ctx->slice[0].k == keep && keep >= 0 ? &ctx->slice[1]
                                              : &ctx->slice[0];
    slice_clear(ctx, s);
    switch (ctx->p.mode) {
    case VP_MODE_CLASSIFIED: vp__rle_fill(ctx, k, s); break;
    case VP_MODE_OCTREE: vp__octree_fill(ctx, k, s); break;
    case VP_MODE_POST: vp__post_fill(ctx, k, s); break;
    default: vp__brute_fill(ctx, k, s); break;
    }
    s->k = k;
    return s;
}

static inline float opc_ratio(const float *opc, float a)
{
    float x = a * VP_OCLEVELS;
    int i = (int)x;
    float f;
    if (i >= VP_OCLEVELS)
        return opc[VP_OCLEVELS];
    f = x - (float)i;
    return opc[i] + f * (opc[i + 1] - opc[i]);
}

/* Composite the samples of one intermediate row: pixels [a0, a1) whose
 * cell corners are li0 + (a - a0) (unit scale, constant weights), from
 * the voxel rows r00/r01 (and r10/r11 weighted t when given). */
static inline void row_unit(float *P, long n, const float *r00,
                            const float *r01, const float *r10,
                            const float *r11, float w00, float w10,
                            float w01, float w11, float t, const float *opc,
                            float maxop, const float *dca, float dcb,
                            long *t0, long *t1, long a0, uint64_t *ob)
{
    float t0w = 1.0f - t;
    for (long q = 0; q < n; q++, P += 4, r00 += 4, r01 += 4) {
        float c0, c1, c2, c3, R, tr, cr;
        if (P[3] >= maxop) {
            /* jump over the opaque stretch (opaque-pixel bitmap) */
            long nq = vp__opq_next(ob, a0 + q, a0 + n) - a0 - 1;
            if (nq > q) {
                long d = nq - q;
                if (nq >= n)
                    break;
                P += 4 * d;
                r00 += 4 * d;
                r01 += 4 * d;
                if (r10) {
                    r10 += 4 * d;
                    r11 += 4 * d;
                }
                q = nq;
            }
            goto next;
        }
        c3 = w00 * r00[3] + w10 * r00[7] + w01 * r01[3] + w11 * r01[7];
        if (r10) {
            float d3 = w00 * r10[3] + w10 * r10[7] + w01 * r11[3] +
                       w11 * r11[7];
            c3 = t0w * c3 + t * d3;
        }
        if (!(c3 > 0.0f))
            goto next;
        c0 = w00 * r00[0] + w10 * r00[4] + w01 * r01[0] + w11 * r01[4];
        if (r10)
            c0 = t0w * c0 + t * (w00 * r10[0] + w10 * r10[4] +
                                 w01 * r11[0] + w11 * r11[4]);
        c1 = w00 * r00[1] + w10 * r00[5] + w01 * r01[1] + w11 * r01[5];
        c2 = w00 * r00[2] + w10 * r00[6] + w01 * r01[2] + w11 * r01[6];
        if (r10) {
            c1 = t0w * c1 + t * (w00 * r10[1] + w10 * r10[5] +
                                 w01 * r11[1] + w11 * r11[5]);
            c2 = t0w * c2 + t * (w00 * r10[2] + w10 * r10[6] +
                                 w01 * r11[2] + w11 * r11[6]);
        }
        R = opc_ratio(opc, c3);
        tr = 1.0f - P[3];
        cr = R * tr;
        P[3] += cr * c3;
        if (dca)
            cr *= dcb * dca[q];
        P[0] += cr * c0;
        P[1] += cr * c1;
        P[2] += cr * c2;
        if (P[3] >= maxop)
            vp__opq_set(ob, a0 + q);
        if (*t0 < 0)
            *t0 = a0 + q;
        *t1 = a0 + q + 1;
    next:
        if (r10) {
            r10 += 4;
            r11 += 4;
        }
    }
}

/* row_unit for grey frames: slices and pixels are (luminance, alpha). */
static inline void row_unit_g(float *P, long n, const float *r00,
                              const float *r01, const float *r10,
                              const float *r11, float w00, float w10,
                              float w01, float w11, float t,
                              const float *opc, float maxop,
                              const float *dca, float dcb, long *t0,
                              long *t1, long a0, uint64_t *ob)
{
    float t0w = 1.0f - t;
    for (long q = 0; q < n; q++, P += 2, r00 += 2, r01 += 2) {
        float c0, c1, R, cr;
        if (P[1] >= maxop) {
            long nq = vp__opq_next(ob, a0 + q, a0 + n) - a0 - 1;
            if (nq > q) {
                long d = nq - q;
                if (nq >= n)
                    break;
                P += 2 * d;
                r00 += 2 * d;
                r01 += 2 * d;
                if (r10) {
                    r10 += 2 * d;
                    r11 += 2 * d;
                }
                q = nq;
            }
            goto next;
        }
        c1 = w00 * r00[1] + w10 * r00[3] + w01 * r01[1] + w11 * r01[3];
        if (r10)
            c1 = t0w * c1 + t * (w00 * r10[1] + w10 * r10[3] +
                                 w01 * r11[1] + w11 * r11[3]);
        if (!(c1 > 0.0f))
            goto next;
        c0 = w00 * r00[0] + w10 * r00[2] + w01 * r01[0] + w11 * r01[2];
        if (r10)
            c0 = t0w * c0 + t * (w00 * r10[0] + w10 * r10[2] +
                                 w01 * r11[0] + w11 * r11[2]);
        R = opc_ratio(opc, c1);
        cr = R * (1.0f - P[1]);
        P[1] += cr * c1;
        if (dca)
            cr *= dcb * dca[q];
        P[0] += cr * c0;
        if (P[1] >= maxop)
            vp__opq_set(ob, a0 + q);
        if (*t0 < 0)
            *t0 = a0 + q;
        *t1 = a0 + q + 1;
    next:
        if (r10) {
            r10 += 2;
            r11 += 2;
        }
    }
}

#ifdef __SSE2__
/* row_unit for one slice per voxel (no second slice), colour frames: one
 * pixel (r, g, b, a) per SSE2 register; the same operations in the same
 * order as the scalar loop (depth cue on the colour lanes only), so the
 * result is identical.  Pixels [a0, a0 + n). */
static void row_unit_c1(float *P, long n, const float *r00,
                        const float *r01, float w00, float w10, float w01,
                        float w11, const float *opc, float maxop,
                        const float *dca, float dcb, long *t0, long *t1,
                        long a0, uint64_t *ob)
{
    const __m128 vw00 = _mm_set1_ps(w00), vw10 = _mm_set1_ps(w10);
    const __m128 vw01 = _mm_set1_ps(w01), vw11 = _mm_set1_ps(w11);
    for (long q = 0; q < n; q++) {
        const float *s0, *s1;
        float *pp, c3, R, cr, dcf = 1.0f;
        __m128 c, m, pv;
        if (vp__opq_get(ob, a0 + q)) {
            /* jump over the opaque stretch (opaque-pixel bitmap) */
            q = vp__opq_next(ob, a0 + q, a0 + n) - a0;
            if (q >= n)
                return;
        }
        s0 = r00 + 4 * q;
        s1 = r01 + 4 * q;
        c = _mm_add_ps(_mm_add_ps(_mm_add_ps(
                _mm_mul_ps(vw00, _mm_loadu_ps(s0)),
                _mm_mul_ps(vw10, _mm_loadu_ps(s0 + 4))),
                _mm_mul_ps(vw01, _mm_loadu_ps(s1))),
                _mm_mul_ps(vw11, _mm_loadu_ps(s1 + 4)));
        c3 = _mm_cvtss_f32(_mm_shuffle_ps(c, c, _MM_SHUFFLE(3, 3, 3, 3)));
        if (!(c3 > 0.0f))
            continue;
        R = opc_ratio(opc, c3);
        pp = P + 4 * q;
        cr = R * (1.0f - pp[3]);
        if (dca)
            dcf = dcb * dca[q];
        /* colour lanes cr * dcf, alpha lane cr */
        m = _mm_set_ps(cr, cr * dcf, cr * dcf, cr * dcf);
        pv = _mm_add_ps(_mm_loadu_ps(pp), _mm_mul_ps(m, c));
        _mm_storeu_ps(pp, pv);
        if (pp[3] >= maxop)
            vp__opq_set(ob, a0 + q);
        if (*t0 < 0)
            *t0 = a0 + q;
        *t1 = a0 + q + 1;
    }
}

/* row_unit_g for one slice per voxel (no second slice), four pixels at a
 * time with SSE2; the same operations in the same order as the scalar
 * loop, so the result is identical.  Pixels [a0, a0 + n). */
static void row_unit_g1(float *P, long n, const float *r00,
                        const float *r01, float w00, float w10, float w01,
                        float w11, const float *opc, float maxop,
                        const float *dca, float dcb, long *t0, long *t1,
                        long a0, uint64_t *ob)
{
    const __m128 vw00 = _mm_set1_ps(w00), vw10 = _mm_set1_ps(w10);
    const __m128 vw01 = _mm_set1_ps(w01), vw11 = _mm_set1_ps(w11);
    const __m128 vmax = _mm_set1_ps(maxop), zero = _mm_setzero_ps();
    const __m128 one = _mm_set1_ps(1.0f), lev = _mm_set1_ps(VP_OCLEVELS);
    const __m128 vdcb = _mm_set1_ps(dcb);
    long q = 0;
    while (q + 4 <= n) {
        float *pp = P + 2 * q;
        const float *s0 = r00 + 2 * q, *s1 = r01 + 2 * q;
        __m128 p01, p23, pl, pa, a0v, b0v, a1v, b1v, c1, c0, act, x, fx, R;
        __m128 cr, na, nl;
        __m128i iv;
        int m, ii[4];
        if (vp__opq_get4(ob, a0 + q) == 15) {
            /* jump over the opaque stretch (opaque-pixel bitmap) */
            long nq = vp__opq_next(ob, a0 + q, a0 + n) - a0;
            if (nq >= n)
                return;
            q = nq > q ? nq : q + 1;
            continue;
        }
        p01 = _mm_loadu_ps(pp);
        p23 = _mm_loadu_ps(pp + 4);
        pa = _mm_shuffle_ps(p01, p23, _MM_SHUFFLE(3, 1, 3, 1));
        {
            __m128 u0 = _mm_loadu_ps(s0), u1 = _mm_loadu_ps(s0 + 4);
            __m128 v0 = _mm_loadu_ps(s0 + 2), v1 = _mm_loadu_ps(s0 + 6);
            __m128 e0 = _mm_loadu_ps(s1), e1 = _mm_loadu_ps(s1 + 4);
            __m128 f0 = _mm_loadu_ps(s1 + 2), f1 = _mm_loadu_ps(s1 + 6);
            a0v = _mm_shuffle_ps(u0, u1, _MM_SHUFFLE(3, 1, 3, 1));
            b0v = _mm_shuffle_ps(v0, v1, _MM_SHUFFLE(3, 1, 3, 1));
            a1v = _mm_shuffle_ps(e0, e1, _MM_SHUFFLE(3, 1, 3, 1));
            b1v = _mm_shuffle_ps(f0, f1, _MM_SHUFFLE(3, 1, 3, 1));
            c1 = _mm_add_ps(_mm_add_ps(_mm_add_ps(_mm_mul_ps(vw00, a0v),
                                                  _mm_mul_ps(vw10, b0v)),
                                       _mm_mul_ps(vw01, a1v)),
                            _mm_mul_ps(vw11, b1v));
            act = _mm_and_ps(_mm_cmpgt_ps(c1, zero), _mm_cmplt_ps(pa, vmax));
            m = _mm_movemask_ps(act);
            if (!m) {
                q += 4;
                continue;
            }
            a0v = _mm_shuffle_ps(u0, u1, _MM_SHUFFLE(2, 0, 2, 0));
            b0v = _mm_shuffle_ps(v0, v1, _MM_SHUFFLE(2, 0, 2, 0));
            a1v = _mm_shuffle_ps(e0, e1, _MM_SHUFFLE(2, 0, 2, 0));
            b1v = _mm_shuffle_ps(f0, f1, _MM_SHUFFLE(2, 0, 2, 0));
            c0 = _mm_add_ps(_mm_add_ps(_mm_add_ps(_mm_mul_ps(vw00, a0v),
                                                  _mm_mul_ps(vw10, b0v)),
                                       _mm_mul_ps(vw01, a1v)),
                            _mm_mul_ps(vw11, b1v));
        }
        pl = _mm_shuffle_ps(p01, p23, _MM_SHUFFLE(2, 0, 2, 0));
        /* opacity correction, linear in the table (c1 <= 1: x <= levels,
         * and opc[levels + 1] == opc[levels]) */
        x = _mm_min_ps(_mm_mul_ps(c1, lev), lev);
        iv = _mm_cvttps_epi32(x);
        fx = _mm_sub_ps(x, _mm_cvtepi32_ps(iv));
        _mm_storeu_si128((__m128i *)ii, iv);
        {
            __m128 lo = _mm_set_ps(opc[ii[3]], opc[ii[2]], opc[ii[1]],
                                   opc[ii[0]]);
            __m128 hi = _mm_set_ps(opc[ii[3] + 1], opc[ii[2] + 1],
                                   opc[ii[1] + 1], opc[ii[0] + 1]);
            R = _mm_add_ps(lo, _mm_mul_ps(fx, _mm_sub_ps(hi, lo)));
        }
        cr = _mm_mul_ps(R, _mm_sub_ps(one, pa));
        na = _mm_add_ps(pa, _mm_mul_ps(cr, c1));
        if (dca)
            cr = _mm_mul_ps(cr, _mm_mul_ps(vdcb, _mm_loadu_ps(dca + q)));
        nl = _mm_add_ps(pl, _mm_mul_ps(cr, c0));
        na = _mm_or_ps(_mm_and_ps(act, na), _mm_andnot_ps(act, pa));
        nl = _mm_or_ps(_mm_and_ps(act, nl), _mm_andnot_ps(act, pl));
        _mm_storeu_ps(pp, _mm_unpacklo_ps(nl, na));
        _mm_storeu_ps(pp + 4, _mm_unpackhi_ps(nl, na));
        if (*t0 < 0)
            *t0 = a0 + q + __builtin_ctz((unsigned)m);
        *t1 = a0 + q + 32 - __builtin_clz((unsigned)m);
        {
            /* the lanes that became opaque, into the bitmap without a
             * branch per lane */
            vp__opq_or4(ob, a0 + q, (unsigned)_mm_movemask_ps(
                            _mm_and_ps(act, _mm_cmpge_ps(na, vmax))));
        }
        q += 4;
    }
    if (q < n)
        row_unit_g(P + 2 * q, n - q, r00 + 2 * q, r01 + 2 * q, NULL, NULL,
                   w00, w10, w01, w11, 0.0f, opc, maxop,
                   dca ? dca + q : NULL, dcb, t0, t1, a0 + q, ob);
}
#endif

/* Post-classified samples of pixel row b: pixels whose cells have global
 * corners [x0, x1) and whose sample lies in the volume's box [-0.5,
 * dim - 0.5] (the reference's); the slice voxels hold (scalar,
 * gradient), clamped to the edge beyond the volume; each sample
 * interpolates them (bilinear in the slice, linear between slices with
 * weight t), then is classified (ramps at the interpolated scalar and
 * gradient magnitude), shaded (Phong at the exact normal of the
 * interpolated gradient) and composited.  Works at any
 * image scale: the cell of pixel a is floor(xa[a] + si). */
static void post_span(vp_context *ctx, float *row, long b, long x0, long x1,
                      const float *r00, const float *r01, const float *r10,
                      const float *r11, double si, float wy, float t,
                      float dcb, long *ta0, long *ta1)
{
    const vp_view *v = &ctx->v;
    const vp_params *p = &ctx->p;
    long w = v->w, i0 = (long)vp__nb_lo_perm(ctx, 0), a_lo, a_hi;
    double s = v->sa, di = (double)ctx->brick.dim[v->perm[0]];
    float wy0 = 1.0f - wy, t0w = 1.0f - t, minop = p->min_opacity;
    float maxop = p->max_ray_opacity;
    uint64_t *ob = &ctx->opq[(size_t)b * ctx->opq_wpr];
    double lt[VP_MAX_LIGHTS][3], hv[VP_MAX_LIGHTS][3];
    /* the gradient below which normals fade */
    double geps = vp__fade_gradient(ctx);
    /* unit light and halfway vectors (eye space, viewer at +z) */
    for (int l = 0; l < p->nlights; l++) {
        double ll = 0, hl = 0;
        for (int q = 0; q < 3; q++) {
            lt[l][q] = p->lights[l].dir[q];
            ll += lt[l][q] * lt[l][q];
        }
        ll = ll > 0 ? 1.0 / sqrt(ll) : 0.0;
        for (int q = 0; q < 3; q++) {
            lt[l][q] *= ll;
            hv[l][q] = lt[l][q] + (q == 2);
            hl += hv[l][q] * hv[l][q];
        }
        hl = hl > 0 ? 1.0 / sqrt(hl) : 0.0;
        for (int q = 0; q < 3; q++)
            hv[l][q] *= hl;
    }
    a_lo = (long)floor(s * ((double)x0 - si) + v->oa) - 1;
    a_hi = (long)ceil(s * ((double)x1 - si) + v->oa) + 1;
    if (a_lo < 0) a_lo = 0;
    if (a_hi > w) a_hi = w;
    for (long a = a_lo; a < a_hi; a++) {
        double xf = (a - v->oa) / s + si;
        long fi = (long)floor(xf), li;
        float wx, wx0, c[4], al, col[4], R, cr, *P = &row[a * 4];
        double m, lw;
        vp_cvox cv;
        if (fi < x0 || fi >= x1 || vp__opq_get(ob, a) || xf < -0.5 ||
            xf > di - 0.5)
            continue;
        wx = (float)(xf - (double)fi);
        wx0 = 1.0f - wx;
        li = (fi - i0 + 1) * 4;
        for (int q = 0; q < 4; q++) {
            c[q] = wx0 * wy0 * r00[li + q] + wx * wy0 * r00[li + 4 + q] +
                   wx0 * wy * r01[li + q] + wx * wy * r01[li + 4 + q];
            if (r10)
                c[q] = t0w * c[q] +
                       t * (wx0 * wy0 * r10[li + q] +
                            wx * wy0 * r10[li + 4 + q] +
                            wx0 * wy * r11[li + q] + wx * wy * r11[li + 4 + q]);
        }
        al = vp_ramp_eval(&p->opacity_scalar, c[0]);
        if (al <= minop)
            continue;
        /* in double: float squares of gradients beyond 1e19 or below
         * 1e-19 would overflow or underflow, and the image must not
         * change when the data and the transfer function are scaled */
        m = sqrt((double)c[1] * c[1] + (double)c[2] * c[2] +
                 (double)c[3] * c[3]);
        if (ctx->need_grad && p->opacity_gradient.n > 0) {
            /* the ramp itself at the interpolated world magnitude */
            al *= vp_ramp_eval(&p->opacity_gradient, (float)m);
            if (al <= minop)
                continue;
        }
        cv.a = al;
        cv.n = VP_NZERO;
        /* the colour table holds one entry per integer value: nearest */
        cv.c = (uint16_t)vp__color_index(
            ctx, ctx->type == VP_TYPE_FLOAT32 ? c[0]
                 : c[0] < 0 ? 0.0f : c[0] + 0.5f);
        if (ctx->ctab_n && cv.c >= ctx->ctab_n)
            cv.c = (uint16_t)(ctx->ctab_n - 1);
        if (p->shading) {
            /* Phong at the exact normal of the interpolated gradient (no
             * normal codes: a code's cell would switch under a rotation
             * of 1e-6 degrees wherever normals lie on a cell boundary, as
             * the axis-aligned normals of integer data do), not turned
             * toward the viewer, as the reference shades.  Below geps
             * (vp__fade_gradient) the directional terms fade to ambient
             * (no jump to a lit normal off a zero-gradient voxel). */
            const float *tc = &ctx->ctab[(size_t)cv.c * 3];
            double ne[3], len, dif[3] = { 0, 0, 0 }, spe[3] = { 0, 0, 0 };
            lw = geps > 0 ? m / geps : (double)(m > 0);
            for (int r = 0; r < 3; r++)
                ne[r] = -(v->eye_n[r][0] * c[1] + v->eye_n[r][1] * c[2] +
                          v->eye_n[r][2] * c[3]);
            len = sqrt(ne[0] * ne[0] + ne[1] * ne[1] + ne[2] * ne[2]);
            if (lw > 0.0 && len > 0.0 && isfinite(len)) {
                if (lw > 1.0)
                    lw = 1.0;
                for (int l = 0; l < p->nlights; l++) {
                    double nl = (ne[0] * lt[l][0] + ne[1] * lt[l][1] +
                                 ne[2] * lt[l][2]) / len;
                    double nh = (ne[0] * hv[l][0] + ne[1] * hv[l][1] +
                                 ne[2] * hv[l][2]) / len;
                    double sp;
                    if (p->two_sided) {
                        nl = fabs(nl);
                        nh = fabs(nh);
                    }
                    if (nl < 0)
                        nl = 0;
                    sp = nh > 0 && p->specular > 0
                        ? pow(nh, p->shininess) : 0.0;
                    for (int q = 0; q < 3; q++) {
                        dif[q] += nl * p->lights[l].rgb[q];
                        spe[q] += sp * p->lights[l].rgb[q];
                    }
                }
            } else {
                lw = 0.0;
            }
            for (int q = 0; q < 3; q++) {
                double e = p->ambient + lw * (tc[q] * p->diffuse * dif[q] +
                                              p->specular * spe[q]);
                col[q] = al * (e < 1.0 ? (float)e : 1.0f);
            }
            col[3] = al;
        } else {
            vp__shade(ctx, &cv, col);
        }
        R = opc_ratio(ctx->opc, al);
        cr = R * (1.0f - P[3]);
        P[3] += cr * al;
        if (p->depthcue)
            cr *= dcb * ctx->dc_a[a];
        P[0] += cr * col[0];
        P[1] += cr * col[1];
        P[2] += cr * col[2];
        if (P[3] >= maxop)
            vp__opq_set(ob, a);
        if (*ta0 < 0)
            *ta0 = a;
        *ta1 = a + 1;
    }
}

/* Composite one sample plane at perm depth kk of slice s0 (and s1 =
 * slice k+1 weighted t when given; kk = k + t then, while a plane beyond
 * the first or last slice takes s0 alone) into the intermediate image. */
static int plane_composite(vp_context *ctx, double kk, double t,
                           const vp_slice *s0, const vp_slice *s1)
{
    const vp_view *v = &ctx->v;
    const vp_params *p = &ctx->p;
    float *im = ctx->interm;
    int w = v->w, h = v->h;
    double s = v->sa, inv_s = 1.0 / s;       /* along a */
    double sb = v->sb, inv_sb = 1.0 / sb;    /* along b */
    double si = v->shi * kk, sj = v->shj * kk;
    long cli, chi, clj, chj;
    long i0 = (long)vp__nb_lo_perm(ctx, 0), j0 = (long)vp__nb_lo_perm(ctx, 1);
    size_t pw = vp__nb_perm(ctx, 0) + 2;
    float maxop = p->max_ray_opacity;
    float tw = (float)t, tw0 = 1.0f - tw;
    float dcz = 1.0f;
    int dc = p->depthcue, unit = s == 1.0 && sb == 1.0, vs = ctx->vst;
    long b_lo, b_hi, oai = (long)v->oa, obi = (long)v->ob;
    double ibf = floor(si), jbf = floor(sj);
    long ib = (long)ibf, jb = (long)jbf;
    float uwx = (float)(si - ibf), uwy = (float)(sj - jbf);
    vp__brick_cells(ctx, 0, &cli, &chi);
    vp__brick_cells(ctx, 1, &clj, &chj);
    if (dc)
        dcz = (float)(p->dc_front *
                      exp(-p->dc_density * (v->dep[0] + v->dep[3] * kk)));
    if (unit) {
        /* fj = b - ob + jb */
        b_lo = clj + obi - jb;
        b_hi = chj + obi - jb;
    } else {
        b_lo = (long)floor(sb * ((double)clj - sj) + v->ob) - 1;
        b_hi = (long)ceil(sb * ((double)chj - sj) + v->ob) + 1;
    }
    if (b_lo < 0) b_lo = 0;
    if (b_hi > h) b_hi = h;
    if (!unit) {
        /* the sample position along a is the same for every row of the
         * plane: tabulate cell corners and weights once */
        ctx->scratch = vp__grow(ctx->scratch, &ctx->scratch_cap, (size_t)w,
                                sizeof(float));
        ctx->scratch_fi = vp__grow(ctx->scratch_fi, &ctx->scratch_fi_cap,
                                   (size_t)w, sizeof(long));
        if (!ctx->scratch || !ctx->scratch_fi) {
            ctx->scratch_cap = ctx->scratch_fi_cap = 0;
            return vp__fail(ctx, VP_ERR_NOMEM, "no memory for sample tables");
        }
        for (long a = 0; a < w; a++) {
            double xf = (a - v->oa) * inv_s + si;
            long fi = (long)floor(xf);
            ctx->scratch_fi[a] = fi;
            ctx->scratch[a] = (float)(xf - (double)fi);
        }
    }
    for (long b = b_lo; b < b_hi; b++) {
        double jf = unit ? 0.0 : (b - v->ob) * inv_sb + sj;
        long fj = unit ? b - obi + jb : (long)floor(jf);
        long lj, x0, x1, a_lo, a_hi;
        float wy = unit ? uwy : (float)(jf - (double)fj), wy0 = 1.0f - wy;
        const float *r00, *r01, *r10 = NULL, *r11 = NULL;
        long ta0 = -1, ta1 = 0;
        int ncell, cell[2] = { 0, 0 };
        float *row;
        if (fj < clj || fj >= chj)
            continue;
        lj = fj - j0 + 1;
        /* union of the nonempty voxel spans of the rows read (local
         * padded i); a voxel span [x0, x1) touches cell corners
         * [x0 - 1, x1) */
        if (ctx->p.mode == VP_MODE_POST) {
            /* post: only cells whose voxels are all filled, in every row
             * read (the intersection of the spans); a voxel span [x0,
             * x1) holds the corners [x0, x1 - 1) */
            int lo = 0, hi = 1 << 30;
            ncell = 1;
            for (int q = 0; q < 4; q++) {
                const vp_slice *ss = q < 2 ? s0 : s1;
                if (!ss)
                    break;
                if (ss->sx0[lj + (q & 1)] > lo) lo = ss->sx0[lj + (q & 1)];
                if (ss->sx1[lj + (q & 1)] < hi) hi = ss->sx1[lj + (q & 1)];
            }
            cell[0] = lo;
            cell[1] = hi - 1;
            if (cell[0] >= cell[1])
                ncell = 0;
        } else {
            int *cb = cell;
            ncell = 0;
            for (int q = 0; q < 4; q++) {
                const vp_slice *ss = q < 2 ? s0 : s1;
                long u0, u1;
                if (!ss)
                    break;
                u0 = ss->sx0[lj + (q & 1)] - 1;
                u1 = ss->sx1[lj + (q & 1)];
                if (u0 + 1 >= u1)
                    continue;
                if (!ncell) {
                    cb[0] = (int)u0;
                    cb[1] = (int)u1;
                    ncell = 1;
                } else {
                    if (u0 < cb[0]) cb[0] = (int)u0;
                    if (u1 > cb[1]) cb[1] = (int)u1;
                }
            }
        }
        if (ncell == 0)
            continue;
        r00 = &s0->px[(size_t)lj * pw * vs];
        r01 = r00 + pw * vs;
        if (s1) {
            r10 = &s1->px[(size_t)lj * pw * vs];
            r11 = r10 + pw * vs;
        }
        row = &im[(size_t)b * w * vs];
        /* cells as global corners, owned only */
        x0 = cell[0] - 1 + i0;
        x1 = cell[1] - 1 + i0;
        if (x0 < cli) x0 = cli;
        if (x1 > chi) x1 = chi;
        if (x0 >= x1)
            continue;
        if (ctx->p.mode == VP_MODE_POST) {
            /* post-classified samples only inside the volume's cell box:
             * a cell reaching the zero pad would interpolate the scalar
             * toward 0 and draw false surfaces at the faces */
            double jpos = (b - v->ob) * inv_sb + sj;
            double dj = (double)ctx->brick.dim[v->perm[1]];
            if (jpos >= -0.5 && jpos <= dj - 0.5)
                post_span(ctx, row, b, x0, x1, r00, r01, r10, r11, si, wy,
                          tw, dc ? dcz * ctx->dc_b[b] : 1.0f, &ta0, &ta1);
        } else if (unit) {
            /* fi = a - oa + ib */
            long l0 = x0 + oai - ib, l1 = x1 + oai - ib, off;
            if (l0 < 0) l0 = 0;
            if (l1 > w) l1 = w;
            if (l0 >= l1)
                continue;
            off = (l0 - oai + ib - i0 + 1) * vs;
#ifdef __SSE2__
            if (ctx->grey && !r10)
                row_unit_g1(&row[l0 * 2], l1 - l0, r00 + off, r01 + off,
                            (1.0f - uwx) * wy0, uwx * wy0, (1.0f - uwx) * wy,
                            uwx * wy, ctx->opc, maxop,
                            dc ? &ctx->dc_a[l0] : NULL,
                            dc ? dcz * ctx->dc_b[b] : 1.0f, &ta0, &ta1, l0,
                            &ctx->opq[(size_t)b * ctx->opq_wpr]);
            else
#endif
            if (ctx->grey)
                row_unit_g(&row[l0 * 2], l1 - l0, r00 + off, r01 + off,
                           r10 ? r10 + off : NULL, r11 ? r11 + off : NULL,
                           (1.0f - uwx) * wy0, uwx * wy0, (1.0f - uwx) * wy,
                           uwx * wy, tw, ctx->opc, maxop,
                           dc ? &ctx->dc_a[l0] : NULL,
                           dc ? dcz * ctx->dc_b[b] : 1.0f, &ta0, &ta1, l0,
                           &ctx->opq[(size_t)b * ctx->opq_wpr]);
            else
#ifdef __SSE2__
            if (!r10)
                row_unit_c1(&row[l0 * 4], l1 - l0, r00 + off, r01 + off,
                            (1.0f - uwx) * wy0, uwx * wy0, (1.0f - uwx) * wy,
                            uwx * wy, ctx->opc, maxop,
                            dc ? &ctx->dc_a[l0] : NULL,
                            dc ? dcz * ctx->dc_b[b] : 1.0f, &ta0, &ta1, l0,
                            &ctx->opq[(size_t)b * ctx->opq_wpr]);
            else
#endif
                row_unit(&row[l0 * 4], l1 - l0, r00 + off, r01 + off,
                         r10 ? r10 + off : NULL, r11 ? r11 + off : NULL,
                         (1.0f - uwx) * wy0, uwx * wy0, (1.0f - uwx) * wy,
                         uwx * wy, tw, ctx->opc, maxop,
                         dc ? &ctx->dc_a[l0] : NULL,
                         dc ? dcz * ctx->dc_b[b] : 1.0f, &ta0, &ta1, l0,
                         &ctx->opq[(size_t)b * ctx->opq_wpr]);
        } else {
            float dcb = dc ? dcz * ctx->dc_b[b] : 1.0f;
            a_lo = (long)floor(s * ((double)x0 - si) + v->oa) - 1;
            a_hi = (long)ceil(s * ((double)x1 - si) + v->oa) + 1;
            if (a_lo < 0) a_lo = 0;
            if (a_hi > w) a_hi = w;
            for (long a = a_lo; a < a_hi; a++) {
                long fi = ctx->scratch_fi[a], li;
                /* vs floats per voxel and pixel, alpha last */
                float wx, wx0, c[4], R, *P = &row[a * vs];
                if (fi < x0 || fi >= x1)
                    continue;
                if (P[vs - 1] >= maxop)
                    continue;
                wx = ctx->scratch[a];
                wx0 = 1.0f - wx;
                li = (fi - i0 + 1) * vs;
                {
                    float w00 = wx0 * wy0, w10 = wx * wy0;
                    float w01 = wx0 * wy, w11 = wx * wy;
                    for (int q = 0; q < vs; q++)
                        c[q] = w00 * r00[li + q] + w10 * r00[li + vs + q] +
                               w01 * r01[li + q] + w11 * r01[li + vs + q];
                    if (s1)
                        for (int q = 0; q < vs; q++)
                            c[q] = tw0 * c[q] +
                                   tw * (w00 * r10[li + q] +
                                         w10 * r10[li + vs + q] +
                                         w01 * r11[li + q] +
                                         w11 * r11[li + vs + q]);
                }
                if (!(c[vs - 1] > 0.0f))
                    continue;
                R = opc_ratio(ctx->opc, c[vs - 1]);
                {
                    float tr = 1.0f - P[vs - 1];
                    float cr = R * tr;
                    P[vs - 1] += cr * c[vs - 1];
                    if (dc)
                        cr *= dcb * ctx->dc_a[a];
                    for (int q = 0; q < vs - 1; q++)
                        P[q] += cr * c[q];
                    if (P[vs - 1] >= maxop)
                        vp__opq_set(&ctx->opq[(size_t)b * ctx->opq_wpr], a);
                }
                if (ta0 < 0)
                    ta0 = a;
                ta1 = a + 1;
            }
        }
        if (ta0 >= 0) {
            if (ta0 < ctx->bx0) ctx->bx0 = (int)ta0;
            if (ta1 > ctx->bx1) ctx->bx1 = (int)ta1;
            if (b < ctx->by0) ctx->by0 = (int)b;
            if (b + 1 > ctx->by1) ctx->by1 = (int)b + 1;
        }
    }
    return VP_OK;
}

/* Composite the brick's slices front to back into ctx->interm. */
int vp__composite(vp_context *ctx)
{
    const vp_view *v = &ctx->v;
    int spv = ctx->p.slices_per_voxel, rc;
    long kl, kh, nkg = (long)ctx->brick.dim[v->perm[2]];
    long knb = (long)ctx->nb_hi[v->perm[2]];
    size_t n = (size_t)v->w * (size_t)v->h * 4;
    ctx->interm = vp__grow(ctx->interm, &ctx->interm_cap, n, sizeof(float));
    if (!ctx->interm)
        return vp__fail(ctx, VP_ERR_NOMEM,
                        "no memory for the %dx%d intermediate image", v->w,
                        v->h);
    /* a grey frame uses half of it until it is expanded */
    /* post-classified slices hold 4 values a voxel whatever the colour */
    ctx->vst = ctx->grey && ctx->p.mode != VP_MODE_POST ? 2 : 4;
    memset(ctx->interm, 0, n / 4 * (size_t)ctx->vst * sizeof(float));
    ctx->iw = v->w;
    ctx->ih = v->h;
    ctx->bx0 = v->w;
    ctx->by0 = v->h;
    ctx->bx1 = ctx->by1 = 0;
    if ((rc = slices_prepare(ctx)))
        return rc;
    ctx->opq_wpr = (size_t)v->w / 64 + 1;
    ctx->opq = vp__grow(ctx->opq, &ctx->opq_cap, ctx->opq_wpr * (size_t)v->h,
                        sizeof(uint64_t));
    if (!ctx->opq)
        return vp__fail(ctx, VP_ERR_NOMEM, "no memory for opaque pixels");
    memset(ctx->opq, 0, ctx->opq_wpr * (size_t)v->h * sizeof(uint64_t));
    ctx->skip_on = v->sa == 1.0 && v->sb == 1.0 && spv == 1;
    if (ctx->p.mode == VP_MODE_POST && (rc = vp__post_open(ctx)))
        return rc;
    /* Sample planes: with spv slices per voxel, nk * spv planes at perm
     * depths (m + 1/2) / spv - 1/2, so that each stands for 1/spv of the
     * box [-1/2, nk - 1/2] the reference integrates (spv = 1: the slices
     * themselves).  Slice k owns the planes in [k, k + 1) (t = kk - k,
     * between k and k + 1), slice 0 also those in front of it and the
     * last slice those behind it, which take that slice alone (the volume
     * clamped to its edge, as the reference samples). */
    vp__brick_cells(ctx, 2, &kl, &kh);
    for (long q = 0; q < kh - kl; q++) {
        long k = v->kdir > 0 ? kl + q : kh - 1 - q;
        int between = spv > 1 && k + 1 < nkg && k + 1 < knb;
        double off = spv % 2 ? 0.0 : 0.5 / spv;
        int m0 = k == 0 ? -spv : 0, m1 = spv;
        vp_slice *s0, *s1 = NULL;
        s0 = slice_get(ctx, (int)k, between ? (int)k + 1 : -1);
        if (between)
            s1 = slice_get(ctx, (int)k + 1, (int)k);
        if (!s0->any && (!s1 || !s1->any))
            continue;
        if (spv == 1)
            m0 = 0;
        for (int m = 0; m < m1 - m0; m++) {
            int mm = v->kdir > 0 ? m0 + m : m1 - 1 - m;
            double t = (double)mm / spv + off;
            if (t <= -0.5 || t >= 0.5 + (k < nkg - 1))
                continue;
            if ((rc = plane_composite(ctx, (double)k + t, t > 0 ? t : 0,
                                      s0, t > 0 && s1 ? s1 : NULL)))
                return rc;
        }
    }
    /* leave the ring slices zero, so the next frame need not clear them
     * whole (every fill writes inside its rows' spans only) */
    slice_clear(ctx, &ctx->slice[0]);
    slice_clear(ctx, &ctx->slice[1]);
    ctx->slices_clean = 1;
    if (ctx->bx0 >= ctx->bx1 || ctx->by0 >= ctx->by1)
        ctx->bx0 = ctx->by0 = ctx->bx1 = ctx->by1 = 0;
    ctx->interm_vs = ctx->vst;
    if (ctx->vst == 2 && !ctx->keep_grey) {
        /* (luminance, alpha) pairs to RGBA, in place from the end */
        float *im = ctx->interm;
        /* pixel 0 apart: gcc 12 vectorises this loop with a load of the
         * pair before pixel i (unused, but below the buffer at i = 0,
         * which memcheck reports) */
        for (size_t i = (size_t)v->w * (size_t)v->h; i-- > 1;) {
            float l = im[2 * i], al = im[2 * i + 1];
            im[4 * i] = im[4 * i + 1] = im[4 * i + 2] = l;
            im[4 * i + 3] = al;
        }
        if (v->w > 0 && v->h > 0) {
            im[3] = im[1];
            im[1] = im[2] = im[0];
        }
        ctx->interm_vs = 4;
    }
    return VP_OK;
}
