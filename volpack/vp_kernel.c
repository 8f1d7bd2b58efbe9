/*
 * vp_kernel.c: the compositing row kernels (Lacroute & Levoy 1994,
 * section 4: resample a slice into the sheared intermediate image and
 * composite it front to back with "over").  One kernel per kind of
 * plane, chosen once per plane by vp__kernel_choose:
 *
 *   unit_c   colour, unit image scale, between two slices
 *   unit_c1  colour, unit image scale, one slice (one pixel a register)
 *   unit_g   grey (luminance, alpha), unit scale, between two slices
 *   unit_g1  grey, unit scale, one slice (four pixels at a time)
 *   scaled   any colour kind, image scale other than 1 (sample positions
 *            and weights along a tabulated once per plane)
 *   post     post-classified: interpolate, classify, shade, composite
 *
 * Each takes the plane (vp_plane: what is the same for every row) and
 * one row (vp_row: the cells it samples, the slice rows and the pixel
 * row), composites the samples of that row's non-opaque pixels, sets
 * the opaque bits of pixels that reach max_ray_opacity and reports the
 * pixels it wrote.  The SSE2 kernels do the same operations in the same
 * order as the scalar ones, so every choice gives the same image.
 */
#include <math.h>

#include "vp_internal.h"
#ifdef __SSE2__
#include <emmintrin.h>
#endif

/* Opacity correction ratio a' / a for the plane's sample spacing, linear
 * in the table. */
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

/* Unit scale: pixel a samples the cell whose global corner is a - oai +
 * ib, so the cells [x0, x1) are pixels [l0, l1); *off is the first
 * pixel's voxel offset (floats) in the padded slice rows.  0 when the
 * row has no pixel in the frame. */
static inline int unit_span(const vp_plane *pl, const vp_row *r, long *l0,
                            long *l1, long *off)
{
    *l0 = r->x0 + pl->oai - pl->ib;
    *l1 = r->x1 + pl->oai - pl->ib;
    if (*l0 < 0) *l0 = 0;
    if (*l1 > pl->w) *l1 = pl->w;
    if (*l0 >= *l1)
        return 0;
    *off = (*l0 - pl->oai + pl->ib - pl->i0 + 1) * pl->vs;
    return 1;
}

/* The pixels to visit among [a0 + q, a0 + q + 64) of a unit-scale row
 * whose pixel a0 has its cell at padded voxel v0 (bit 0 = pixel a0 + q):
 * those not opaque whose cell (voxels v, v + 1 of slice rows j, j + 1)
 * holds some opacity above 0, below n. */
static inline uint64_t unit_work(const vp_plane *pl, const vp_row *r,
                                 long a0, long v0, long q, long n)
{
    size_t nw = pl->nzw;
    uint64_t m = !r->n00 ? ~(uint64_t)0 :
                 vp__bits64(r->n00, v0 + q, nw) |
                 vp__bits64(r->n00, v0 + q + 1, nw) |
                 vp__bits64(r->n01, v0 + q, nw) |
                 vp__bits64(r->n01, v0 + q + 1, nw);
    m &= ~vp__bits64(r->ob, a0 + q, pl->ctx->opq_wpr);
    if (n - q < 64)
        m &= ((uint64_t)1 << (n - q)) - 1;
    return m;
}

/* Colour pixels [a0, a0 + n) of the row at P, voxel rows r00, r01 (and
 * r10, r11 weighted t when two) from the pixel's cell corner on. */
static inline __attribute__((always_inline)) void
unit_c_loop(const vp_plane *pl, vp_row *row, float *P, long a0, long n,
            const float *r00, const float *r01, const float *r10,
            const float *r11, const float *dca, const int two)
{
    const float w00 = pl->w00, w10 = pl->w10, w01 = pl->w01, w11 = pl->w11;
    const float t = pl->t, t0w = 1.0f - t, maxop = pl->maxop, dcb = row->dcb;
    const float *opc = pl->opc;
    uint64_t *ob = row->ob;
    long t0 = row->ta0, t1 = row->ta1;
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
                if (two) {
                    r10 += 4 * d;
                    r11 += 4 * d;
                }
                q = nq;
            }
            goto next;
        }
        c3 = w00 * r00[3] + w10 * r00[7] + w01 * r01[3] + w11 * r01[7];
        if (two) {
            float d3 = w00 * r10[3] + w10 * r10[7] + w01 * r11[3] +
                       w11 * r11[7];
            c3 = t0w * c3 + t * d3;
        }
        if (!(c3 > 0.0f))
            goto next;
        c0 = w00 * r00[0] + w10 * r00[4] + w01 * r01[0] + w11 * r01[4];
        if (two)
            c0 = t0w * c0 + t * (w00 * r10[0] + w10 * r10[4] +
                                 w01 * r11[0] + w11 * r11[4]);
        c1 = w00 * r00[1] + w10 * r00[5] + w01 * r01[1] + w11 * r01[5];
        c2 = w00 * r00[2] + w10 * r00[6] + w01 * r01[2] + w11 * r01[6];
        if (two) {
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
        if (t0 < 0)
            t0 = a0 + q;
        t1 = a0 + q + 1;
    next:
        if (two) {
            r10 += 4;
            r11 += 4;
        }
    }
    row->ta0 = t0;
    row->ta1 = t1;
}

/* The same for grey frames: slices and pixels are (luminance, alpha). */
static inline __attribute__((always_inline)) void
unit_g_loop(const vp_plane *pl, vp_row *row, float *P, long a0, long n,
            const float *r00, const float *r01, const float *r10,
            const float *r11, const float *dca, const int two)
{
    const float w00 = pl->w00, w10 = pl->w10, w01 = pl->w01, w11 = pl->w11;
    const float t = pl->t, t0w = 1.0f - t, maxop = pl->maxop, dcb = row->dcb;
    const float *opc = pl->opc;
    uint64_t *ob = row->ob;
    long t0 = row->ta0, t1 = row->ta1;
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
                if (two) {
                    r10 += 2 * d;
                    r11 += 2 * d;
                }
                q = nq;
            }
            goto next;
        }
        c1 = w00 * r00[1] + w10 * r00[3] + w01 * r01[1] + w11 * r01[3];
        if (two)
            c1 = t0w * c1 + t * (w00 * r10[1] + w10 * r10[3] +
                                 w01 * r11[1] + w11 * r11[3]);
        if (!(c1 > 0.0f))
            goto next;
        c0 = w00 * r00[0] + w10 * r00[2] + w01 * r01[0] + w11 * r01[2];
        if (two)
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
        if (t0 < 0)
            t0 = a0 + q;
        t1 = a0 + q + 1;
    next:
        if (two) {
            r10 += 2;
            r11 += 2;
        }
    }
    row->ta0 = t0;
    row->ta1 = t1;
}

static void unit_c(const vp_plane *pl, vp_row *r)
{
    long l0, l1, off;
    if (unit_span(pl, r, &l0, &l1, &off))
        unit_c_loop(pl, r, &r->im[l0 * 4], l0, l1 - l0, r->r00 + off,
                    r->r01 + off, r->r10 + off, r->r11 + off,
                    pl->dca ? pl->dca + l0 : NULL, 1);
}

static void unit_g(const vp_plane *pl, vp_row *r)
{
    long l0, l1, off;
    if (unit_span(pl, r, &l0, &l1, &off))
        unit_g_loop(pl, r, &r->im[l0 * 2], l0, l1 - l0, r->r00 + off,
                    r->r01 + off, r->r10 + off, r->r11 + off,
                    pl->dca ? pl->dca + l0 : NULL, 1);
}

#ifdef __SSE2__
/* unit_c for one slice: one pixel (r, g, b, a) per SSE2 register; the
 * same operations in the same order as the scalar loop (depth cue on the
 * colour lanes only), so the result is identical. */
static void unit_c1(const vp_plane *pl, vp_row *row)
{
    const __m128 vw00 = _mm_set1_ps(pl->w00), vw10 = _mm_set1_ps(pl->w10);
    const __m128 vw01 = _mm_set1_ps(pl->w01), vw11 = _mm_set1_ps(pl->w11);
    const float *opc = pl->opc, *dca, *r00, *r01;
    const float maxop = pl->maxop, dcb = row->dcb;
    uint64_t *ob = row->ob;
    long l0, l1, off, n, a0, t0 = row->ta0, t1 = row->ta1;
    float *P;
    if (!unit_span(pl, row, &l0, &l1, &off))
        return;
    n = l1 - l0;
    a0 = l0;
    P = &row->im[l0 * 4];
    r00 = row->r00 + off;
    r01 = row->r01 + off;
    dca = pl->dca ? pl->dca + l0 : NULL;
    for (long base = 0; base < n; base += 64)
    for (uint64_t work = unit_work(pl, row, a0, off / 4, base, n); work;) {
        long q = base + __builtin_ctzll(work);
        const float *s0, *s1;
        float *pp, c3, R, cr, dcf = 1.0f;
        __m128 c, m, pv;
        work &= work - 1;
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
        if (t0 < 0)
            t0 = a0 + q;
        t1 = a0 + q + 1;
    }
    row->ta0 = t0;
    row->ta1 = t1;
}

/* unit_g for one slice, four pixels at a time with SSE2; the same
 * operations in the same order as the scalar loop, so the result is
 * identical. */
static void unit_g1(const vp_plane *pl, vp_row *row)
{
    const __m128 vw00 = _mm_set1_ps(pl->w00), vw10 = _mm_set1_ps(pl->w10);
    const __m128 vw01 = _mm_set1_ps(pl->w01), vw11 = _mm_set1_ps(pl->w11);
    const __m128 vmax = _mm_set1_ps(pl->maxop), zero = _mm_setzero_ps();
    const __m128 one = _mm_set1_ps(1.0f), lev = _mm_set1_ps(VP_OCLEVELS);
    const __m128 vdcb = _mm_set1_ps(row->dcb);
    const float *opc = pl->opc, *dca, *r00, *r01;
    uint64_t *ob = row->ob;
    long l0, l1, off, n, a0, q = 0;
    float *P;
    if (!unit_span(pl, row, &l0, &l1, &off))
        return;
    n = l1 - l0;
    a0 = l0;
    P = &row->im[l0 * 2];
    r00 = row->r00 + off;
    r01 = row->r01 + off;
    dca = pl->dca ? pl->dca + l0 : NULL;
    uint64_t work = 0;      /* pixels to visit from wq on (bit 0 = wq) */
    long wq = 0;
    while (q < n) {
        float *pp;
        const float *s0, *s1;
        __m128 p01, p23, pl_, pa, a0v, b0v, a1v, b1v, c1, c0, act, x, fx, R;
        __m128 cr, na, nl;
        __m128i iv;
        int m, ii[4], g;
        if (!work) {
            wq = q;
            work = unit_work(pl, row, a0, off / 2, q, n);
            if (!work) {
                q += 64;
                continue;
            }
        }
        /* four pixels from the next one to visit (lanes with nothing to
         * composite stay as they are) */
        q = wq + __builtin_ctzll(work);
        if (q + 4 > n)
            break;
        g = (int)(q - wq) + 4;
        work = g >= 64 ? 0 : work & (~(uint64_t)0 << g);
        pp = P + 2 * q;
        s0 = r00 + 2 * q;
        s1 = r01 + 2 * q;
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
        pl_ = _mm_shuffle_ps(p01, p23, _MM_SHUFFLE(2, 0, 2, 0));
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
        nl = _mm_add_ps(pl_, _mm_mul_ps(cr, c0));
        na = _mm_or_ps(_mm_and_ps(act, na), _mm_andnot_ps(act, pa));
        nl = _mm_or_ps(_mm_and_ps(act, nl), _mm_andnot_ps(act, pl_));
        _mm_storeu_ps(pp, _mm_unpacklo_ps(nl, na));
        _mm_storeu_ps(pp + 4, _mm_unpackhi_ps(nl, na));
        if (row->ta0 < 0)
            row->ta0 = a0 + q + __builtin_ctz((unsigned)m);
        row->ta1 = a0 + q + 32 - __builtin_clz((unsigned)m);
        /* the lanes that became opaque, into the bitmap without a branch
         * per lane */
        vp__opq_or4(ob, a0 + q, (unsigned)_mm_movemask_ps(
                        _mm_and_ps(act, _mm_cmpge_ps(na, vmax))));
        q += 4;
    }
    if (q < n)
        unit_g_loop(pl, row, P + 2 * q, a0 + q, n - q, r00 + 2 * q,
                    r01 + 2 * q, NULL, NULL, dca ? dca + q : NULL, 0);
}
#else
static void unit_c1(const vp_plane *pl, vp_row *r)
{
    long l0, l1, off;
    if (unit_span(pl, r, &l0, &l1, &off))
        unit_c_loop(pl, r, &r->im[l0 * 4], l0, l1 - l0, r->r00 + off,
                    r->r01 + off, NULL, NULL,
                    pl->dca ? pl->dca + l0 : NULL, 0);
}

static void unit_g1(const vp_plane *pl, vp_row *r)
{
    long l0, l1, off;
    if (unit_span(pl, r, &l0, &l1, &off))
        unit_g_loop(pl, r, &r->im[l0 * 2], l0, l1 - l0, r->r00 + off,
                    r->r01 + off, NULL, NULL,
                    pl->dca ? pl->dca + l0 : NULL, 0);
}
#endif

/* Any image scale: pixel a samples the cell with global corner fi[a] at
 * weight fw[a] along a (tabulated per plane); vs floats a pixel, alpha
 * last. */
static void scaled(const vp_plane *pl, vp_row *r)
{
    const vp_context *ctx = pl->ctx;
    const vp_view *v = &ctx->v;
    const float *r00 = r->r00, *r01 = r->r01, *r10 = r->r10, *r11 = r->r11;
    const float *dca = pl->dca, *fw = pl->fw;
    const long *fia = pl->fi;
    float wy = r->wy, wy0 = 1.0f - wy, tw = pl->t, tw0 = 1.0f - tw;
    float maxop = pl->maxop, dcb = r->dcb, *row = r->im;
    long x0 = r->x0, x1 = r->x1, i0 = pl->i0, w = pl->w, a_lo, a_hi;
    int vs = pl->vs;
    double s = v->sa, si = pl->si;
    a_lo = (long)floor(s * ((double)x0 - si) + v->oa) - 1;
    a_hi = (long)ceil(s * ((double)x1 - si) + v->oa) + 1;
    if (a_lo < 0) a_lo = 0;
    if (a_hi > w) a_hi = w;
    for (long a = a_lo; a < a_hi; a++) {
        long fi = fia[a], li;
        float wx, wx0, c[4], R, *P = &row[a * vs];
        if (fi < x0 || fi >= x1)
            continue;
        if (P[vs - 1] >= maxop)
            continue;
        wx = fw[a];
        wx0 = 1.0f - wx;
        li = (fi - i0 + 1) * vs;
        {
            float w00 = wx0 * wy0, w10 = wx * wy0;
            float w01 = wx0 * wy, w11 = wx * wy;
            for (int q = 0; q < vs; q++)
                c[q] = w00 * r00[li + q] + w10 * r00[li + vs + q] +
                       w01 * r01[li + q] + w11 * r01[li + vs + q];
            if (r10)
                for (int q = 0; q < vs; q++)
                    c[q] = tw0 * c[q] +
                           tw * (w00 * r10[li + q] + w10 * r10[li + vs + q] +
                                 w01 * r11[li + q] + w11 * r11[li + vs + q]);
        }
        if (!(c[vs - 1] > 0.0f))
            continue;
        R = opc_ratio(pl->opc, c[vs - 1]);
        {
            float tr = 1.0f - P[vs - 1];
            float cr = R * tr;
            P[vs - 1] += cr * c[vs - 1];
            if (dca)
                cr *= dcb * dca[a];
            for (int q = 0; q < vs - 1; q++)
                P[q] += cr * c[q];
            if (P[vs - 1] >= maxop)
                vp__opq_set(r->ob, a);
        }
        if (r->ta0 < 0)
            r->ta0 = a;
        r->ta1 = a + 1;
    }
}

/* Post-classified samples of the row: pixels whose cells have global
 * corners [x0, x1) and whose sample lies in the volume's box [-0.5,
 * dim - 0.5] (the reference's); the slice voxels hold (scalar,
 * gradient), clamped to the edge beyond the volume; each sample
 * interpolates them (bilinear in the slice, linear between slices with
 * weight t), then is classified (ramps at the interpolated scalar and
 * gradient magnitude), shaded (Phong at the exact normal of the
 * interpolated gradient) and composited.  Works at any image scale: the
 * cell of pixel a is floor(xa[a] + si). */
static void post(const vp_plane *pl, vp_row *r)
{
    const vp_context *ctx = pl->ctx;
    const vp_view *v = &ctx->v;
    const vp_params *p = &ctx->p;
    const vp_post_light *pk = &pl->post;
    const float *r00 = r->r00, *r01 = r->r01, *r10 = r->r10, *r11 = r->r11;
    long w = v->w, i0 = pl->i0, x0 = r->x0, x1 = r->x1, a_lo, a_hi;
    double s = v->sa, si = pl->si, di = (double)ctx->brick.dim[v->perm[0]];
    double geps = pk->geps;
    float wy = r->wy, t = pl->t, dcb = r->dcb;
    float wy0 = 1.0f - wy, t0w = 1.0f - t, minop = p->min_opacity;
    float maxop = p->max_ray_opacity, *row = r->im;
    uint64_t *ob = r->ob;
    /* only inside the volume's cell box: a cell reaching the zero pad
     * would interpolate the scalar toward 0 and draw false surfaces at
     * the faces */
    double jpos = (r->b - v->ob) * pl->inv_sb + pl->sj;
    if (!(jpos >= -0.5 && jpos <= (double)ctx->brick.dim[v->perm[1]] - 0.5))
        return;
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
            for (int k = 0; k < 3; k++)
                ne[k] = -(v->eye_n[k][0] * c[1] + v->eye_n[k][1] * c[2] +
                          v->eye_n[k][2] * c[3]);
            len = sqrt(ne[0] * ne[0] + ne[1] * ne[1] + ne[2] * ne[2]);
            if (lw > 0.0 && len > 0.0 && isfinite(len)) {
                if (lw > 1.0)
                    lw = 1.0;
                for (int l = 0; l < p->nlights; l++) {
                    double nl = (ne[0] * pk->lt[l][0] + ne[1] * pk->lt[l][1] +
                                 ne[2] * pk->lt[l][2]) / len;
                    double nh = (ne[0] * pk->hv[l][0] + ne[1] * pk->hv[l][1] +
                                 ne[2] * pk->hv[l][2]) / len;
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
        R = opc_ratio(pl->opc, al);
        cr = R * (1.0f - P[3]);
        P[3] += cr * al;
        if (pl->dca)
            cr *= dcb * pl->dca[a];
        P[0] += cr * col[0];
        P[1] += cr * col[1];
        P[2] += cr * col[2];
        if (P[3] >= maxop)
            vp__opq_set(ob, a);
        if (r->ta0 < 0)
            r->ta0 = a;
        r->ta1 = a + 1;
    }
}

/* The post kernel's lights: unit light and halfway vectors (eye space,
 * viewer at +z), and the gradient below which normals fade
 * (vp__fade_gradient). */
static void post_light(const vp_context *ctx, vp_post_light *pk)
{
    const vp_params *p = &ctx->p;
    pk->geps = vp__fade_gradient(ctx);
    for (int l = 0; l < p->nlights; l++) {
        double ll = 0, hl = 0;
        for (int q = 0; q < 3; q++) {
            pk->lt[l][q] = p->lights[l].dir[q];
            ll += pk->lt[l][q] * pk->lt[l][q];
        }
        ll = ll > 0 ? 1.0 / sqrt(ll) : 0.0;
        for (int q = 0; q < 3; q++) {
            pk->lt[l][q] *= ll;
            pk->hv[l][q] = pk->lt[l][q] + (q == 2);
            hl += pk->hv[l][q] * pk->hv[l][q];
        }
        hl = hl > 0 ? 1.0 / sqrt(hl) : 0.0;
        for (int q = 0; q < 3; q++)
            pk->hv[l][q] *= hl;
    }
}

void vp__kernel_choose(const vp_context *ctx, vp_plane *pl, int unit,
                       int two)
{
    if (ctx->p.mode == VP_MODE_POST) {
        post_light(ctx, &pl->post);
        pl->kernel = post;
    } else if (!unit) {
        pl->kernel = scaled;
    } else if (ctx->grey) {
        pl->kernel = two ? unit_g : unit_g1;
    } else {
        pl->kernel = two ? unit_c : unit_c1;
    }
}
