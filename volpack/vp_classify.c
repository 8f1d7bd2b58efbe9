/*
 * vp_classify.c: classification (Lacroute & Levoy 1994, section 4; as in
 * VolPack): opacity = scalar ramp(value) * gradient ramp(|grad|), colour
 * index from the scalar, gradients by central differences through the
 * index-to-world transform, in data units per world unit (for unit-spaced
 * 8-bit data |grad| <= 255*sqrt(3)/2 = 220.8, VolPack's 0..221 scale),
 * normals of the world gradient as octahedral codes.  Every render path calls the
 * functions here, so all paths classify a voxel identically.
 */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "vp_internal.h"

/* The ramp evaluator (vp.h). */
float vp_ramp_eval(const vp_ramp *r, float x)
{
    int i;
    if (r->n <= 0)
        return 1.0f;
    if (x <= r->x[0])
        return r->y[0];
    if (x >= r->x[r->n - 1])
        return r->y[r->n - 1];
    for (i = 1; i < r->n - 1 && x > r->x[i]; i++)
        ;
    {
        float t = (x - r->x[i - 1]) / (r->x[i] - r->x[i - 1]);
        return r->y[i - 1] + t * (r->y[i] - r->y[i - 1]);
    }
}

/* The largest value of the ramp over [lo, hi]: its ends and the
 * breakpoints inside (the empty-space tests of the octree and the post
 * path's blocks). */
float vp__ramp_max(const vp_ramp *r, float lo, float hi)
{
    float m = vp_ramp_eval(r, lo), e = vp_ramp_eval(r, hi);
    if (e > m)
        m = e;
    for (int i = 0; i < r->n; i++)
        if (r->x[i] > lo && r->x[i] < hi && r->y[i] > m)
            m = r->y[i];
    return m;
}

static void color_eval(const vp_color_ramp *r, float x, float out[3])
{
    int i;
    if (r->n <= 0) {
        out[0] = out[1] = out[2] = 1.0f;
        return;
    }
    if (x <= r->x[0] || r->n == 1) {
        memcpy(out, r->rgb[0], 3 * sizeof(float));
        return;
    }
    if (x >= r->x[r->n - 1]) {
        memcpy(out, r->rgb[r->n - 1], 3 * sizeof(float));
        return;
    }
    for (i = 1; i < r->n - 1 && x > r->x[i]; i++)
        ;
    {
        float t = (x - r->x[i - 1]) / (r->x[i] - r->x[i - 1]);
        for (int c = 0; c < 3; c++)
            out[c] = r->rgb[i - 1][c] + t * (r->rgb[i][c] - r->rgb[i - 1][c]);
    }
}

/* Rebuild the classification tables when the parameters or the volume
 * changed.  Errors: VP_ERR_STATE (no volume or params), VP_ERR_NOMEM. */
int vp__tf_update(vp_context *ctx)
{
    const vp_params *p = &ctx->p;
    size_t n;
    if (!ctx->have_volume)
        return vp__fail(ctx, VP_ERR_STATE, "no volume set (vp_volume_set)");
    if (ctx->tf_valid)
        return VP_OK;
    /* gradient quantisation on the gradient ramp's breakpoints (see
     * VP_GLEVELS); the gradient cache is rebuilt when they change */
    {
        const vp_ramp *g = &p->opacity_gradient;
        ctx->gqn = g->n >= 2 ? g->n : 0;
        memcpy(ctx->gqx, g->x, sizeof ctx->gqx);
        ctx->gql = ctx->gqn ? (VP_GLEVELS - 1) / (ctx->gqn - 1) : 1;
        for (int l = 0; l < VP_GLEVELS; l++) {
            int sg = l / ctx->gql;
            if (!ctx->gqn) {
                ctx->op_g[l] = 1.0f;
            } else if (sg >= ctx->gqn - 1) {
                ctx->op_g[l] = g->y[ctx->gqn - 1];
            } else {
                double t = (double)(l - sg * ctx->gql) / ctx->gql;
                ctx->op_g[l] = (float)(g->y[sg] +
                                       t * ((double)g->y[sg + 1] - g->y[sg]));
            }
        }
    }
    /* 8-bit data: the level of every integer squared length S of a
     * central-difference gradient (2 g per axis an integer, |2 g| <= 255),
     * sqrt(S / 4) being exactly vp__gradient's magnitude; rebuilt only
     * when the levels move */
    if (ctx->type == VP_TYPE_UINT8 &&
        (!ctx->gq_sq || ctx->gq_sq_n != ctx->gqn ||
         memcmp(ctx->gq_sq_x, ctx->gqx, sizeof ctx->gqx))) {
        if (!ctx->gq_sq)
            ctx->gq_sq = malloc(VP_GQ_SQ * sizeof *ctx->gq_sq);
        if (!ctx->gq_sq)
            return vp__fail(ctx, VP_ERR_NOMEM,
                            "no memory for the gradient level table");
        for (size_t q = 0; q < VP_GQ_SQ; q++)
            ctx->gq_sq[q] = (uint16_t)vp__gq_level(ctx, sqrt(q * 0.25));
        ctx->gq_sq_n = ctx->gqn;
        memcpy(ctx->gq_sq_x, ctx->gqx, sizeof ctx->gqx);
    }
    /* float colour table over the colour ramp's ends */
    if (p->color.n >= 2) {
        ctx->cmin = p->color.x[0];
        ctx->cmax = p->color.x[p->color.n - 1];
    } else {
        ctx->cmin = ctx->cmax = 0.0f;
    }
    free(ctx->op_s);
    ctx->op_s = NULL;
    ctx->op_s_n = 0;
    if (ctx->type != VP_TYPE_FLOAT32) {
        n = ctx->type == VP_TYPE_UINT8 ? 256 : 65536;
        ctx->op_s = malloc(n * sizeof(float));
        if (!ctx->op_s)
            return vp__fail(ctx, VP_ERR_NOMEM, "no memory for opacity table");
        for (size_t v = 0; v < n; v++)
            ctx->op_s[v] = vp_ramp_eval(&p->opacity_scalar, (float)v);
        ctx->op_s_n = n;
    } else {
        n = VP_CLEVELS;
    }
    free(ctx->ctab);
    ctx->ctab = malloc(n * 3 * sizeof(float));
    if (!ctx->ctab)
        return vp__fail(ctx, VP_ERR_NOMEM, "no memory for colour table");
    ctx->ctab_n = n;
    for (size_t v = 0; v < n; v++) {
        float x = ctx->type == VP_TYPE_FLOAT32
            ? ctx->cmin + (ctx->cmax - ctx->cmin) * (float)v /
              (float)(VP_CLEVELS - 1)
            : (float)v;
        color_eval(&p->color, x, &ctx->ctab[v * 3]);
    }
    ctx->ctab_grey = 1;
    for (size_t v = 0; v < n && ctx->ctab_grey; v++)
        if (ctx->ctab[v * 3] != ctx->ctab[v * 3 + 1] ||
            ctx->ctab[v * 3] != ctx->ctab[v * 3 + 2])
            ctx->ctab_grey = 0;
    ctx->ctab_const = 1;
    for (size_t v = 1; v < n && ctx->ctab_const; v++)
        if (memcmp(&ctx->ctab[v * 3], ctx->ctab, 3 * sizeof(float)))
            ctx->ctab_const = 0;
    ctx->tf_valid = 1;
    ctx->comb_valid = 0;
    return VP_OK;
}

/* Scalar at object (x, y, z), which must lie in the stored box. */
float vp__value(const vp_context *ctx, size_t x, size_t y, size_t z)
{
    const vp_brick *b = &ctx->brick;
    size_t i = ((z - b->glo[2]) * ctx->sdim[1] + (y - b->glo[1])) *
               ctx->sdim[0] + (x - b->glo[0]);
    switch (ctx->type) {
    case VP_TYPE_UINT8: return ((const uint8_t *)ctx->voxels)[i];
    case VP_TYPE_UINT16: return ((const uint16_t *)ctx->voxels)[i];
    default: return ((const float *)ctx->voxels)[i];
    }
}

/* Octahedral normal code: the unit sphere folded onto [-1,1]^2 and cut
 * into VP_NGRID^2 cells. */
unsigned vp__normal_encode(double nx, double ny, double nz)
{
    double s = fabs(nx) + fabs(ny) + fabs(nz), u, v;
    int iu, iv;
    if (!(s > 0))
        return VP_NZERO;
    u = nx / s;
    v = ny / s;
    if (nz < 0) {
        double tu = (1.0 - fabs(v)) * (u >= 0 ? 1.0 : -1.0);
        double tv = (1.0 - fabs(u)) * (v >= 0 ? 1.0 : -1.0);
        u = tu;
        v = tv;
    }
    iu = (int)((u * 0.5 + 0.5) * VP_NGRID);
    iv = (int)((v * 0.5 + 0.5) * VP_NGRID);
    if (iu < 0) iu = 0;
    if (iu > VP_NGRID - 1) iu = VP_NGRID - 1;
    if (iv < 0) iv = 0;
    if (iv > VP_NGRID - 1) iv = VP_NGRID - 1;
    return (unsigned)(iv * VP_NGRID + iu);
}

/* Unit normal at the centre of a code's cell; zero vector for VP_NZERO. */
void vp__normal_decode(unsigned code, double n[3])
{
    double u, v, z, len;
    if (code >= VP_NZERO) {
        n[0] = n[1] = n[2] = 0.0;
        return;
    }
    u = ((code % VP_NGRID) + 0.5) / VP_NGRID * 2.0 - 1.0;
    v = ((code / VP_NGRID) + 0.5) / VP_NGRID * 2.0 - 1.0;
    z = 1.0 - fabs(u) - fabs(v);
    if (z < 0) {
        double tu = (1.0 - fabs(v)) * (u >= 0 ? 1.0 : -1.0);
        double tv = (1.0 - fabs(u)) * (v >= 0 ? 1.0 : -1.0);
        u = tu;
        v = tv;
    }
    len = sqrt(u * u + v * v + z * z);
    n[0] = u / len;
    n[1] = v / len;
    n[2] = z / len;
}

/* Central difference along one object axis at global coordinate c, with
 * one-sided differences where the neighbour is outside the volume or the
 * stored box. */
static double diff_axis(const vp_context *ctx, int d, size_t x, size_t y,
                        size_t z)
{
    const vp_brick *b = &ctx->brick;
    size_t c[3] = { x, y, z }, lo[3] = { x, y, z }, hi[3] = { x, y, z };
    int has_lo = c[d] > b->glo[d];
    int has_hi = c[d] + 1 < b->ghi[d];
    if (has_lo)
        lo[d]--;
    if (has_hi)
        hi[d]++;
    if (!has_lo && !has_hi)
        return 0.0;
    {
        double fh = vp__value(ctx, hi[0], hi[1], hi[2]);
        double fl = vp__value(ctx, lo[0], lo[1], lo[2]);
        return (has_lo && has_hi) ? (fh - fl) * 0.5 : fh - fl;
    }
}

/* Smallest positive gap between the data values of consecutive points
 * of a ramp (n points at x) where its value (the m floats of each point
 * at y, stride m) changes, 0 if none. */
static double ramp_finest(int n, const float *x, const float *y, int m)
{
    double f = 0.0;
    for (int i = 1; i < n; i++) {
        double d = (double)x[i] - x[i - 1];
        int moves = memcmp(&y[i * m], &y[(i - 1) * m],
                           (size_t)m * sizeof *y) != 0;
        if (moves && d > 0 && (f == 0.0 || d < f))
            f = d;
    }
    return f;
}

/* The normal of a gradient is its direction only where there is one:
 * the post path fades the directional terms to ambient below a gradient
 * eps, so that a sample moving off a voxel of zero gradient does not
 * jump to a fully lit normal.  eps is a 512th of the finest data
 * interval the transfer function resolves (opacity ramp, else colour
 * ramp) per voxel of the finest axis: set by the transfer function, so
 * it scales with the data and the ramps together (the image is scale
 * invariant), and is the same in every brick, whatever one voxel holds
 * (a -9999 fill voxel used to stretch the data range and with it the
 * fade of every sample in its brick).  Only a transfer function with no
 * step at all falls back to the data range (float) or type range. */
double vp__fade_gradient(const vp_context *ctx)
{
    const vp_ramp *o = &ctx->p.opacity_scalar;
    const vp_color_ramp *c = &ctx->p.color;
    double gain = 0.0, s = ramp_finest(o->n, o->x, o->y, 1);
    if (s == 0.0)
        s = ramp_finest(c->n, c->x, &c->rgb[0][0], 3);
    if (s == 0.0)
        s = (double)ctx->vmax - ctx->vmin;
    /* per voxel of the finest axis: the largest index-to-world gradient
     * gain */
    for (int r = 0; r < 3; r++) {
        double g = sqrt(ctx->gw[r][0] * ctx->gw[r][0] +
                        ctx->gw[r][1] * ctx->gw[r][1] +
                        ctx->gw[r][2] * ctx->gw[r][2]);
        if (g > gain)
            gain = g;
    }
    return gain * s / 512.0;
}

void vp__gradient_vec(const vp_context *ctx, size_t x, size_t y, size_t z,
                      double g[3])
{
    for (int d = 0; d < 3; d++)
        g[d] = diff_axis(ctx, d, x, y, z);
    vp__grad_world(ctx, g);
}

void vp__gradient(const vp_context *ctx, size_t x, size_t y, size_t z,
                  uint16_t *gq, uint16_t *nc)
{
    double g[3], m;
    for (int d = 0; d < 3; d++)
        g[d] = diff_axis(ctx, d, x, y, z);
    vp__grad_world(ctx, g);
    m = sqrt(g[0] * g[0] + g[1] * g[1] + g[2] * g[2]);
    *gq = (uint16_t)vp__gq_level(ctx, m);
    /* normal points away from the denser side */
    *nc = (uint16_t)(m > 0 ? vp__normal_encode(-g[0], -g[1], -g[2])
                           : VP_NZERO);
}

int vp__classify_from(const vp_context *ctx, float val, unsigned gq,
                      unsigned nc, vp_cvox *cv)
{
    return vp__classify_fast(ctx, val, gq, nc, cv);
}

int vp__classify(const vp_context *ctx, size_t x, size_t y, size_t z,
                 vp_cvox *cv)
{
    float val = vp__value(ctx, x, y, z);
    uint16_t gq = 0, nc = VP_NZERO;
    if (vp__scalar_opacity(ctx, val) <= ctx->p.min_opacity)
        return 0;
    if (ctx->need_grad)
        vp__gradient(ctx, x, y, z, &gq, &nc);
    return vp__classify_from(ctx, val, gq, nc, cv);
}

void vp__grad_free(vp_context *ctx)
{
    free(ctx->gq);
    free(ctx->nc);
    ctx->gq = ctx->nc = NULL;
    ctx->grad_built = 0;
}

/* The normal code of world gradient g (nonzero: its magnitude is not 0)
 * at level q; sa >= 0 is the voxel's scalar opacity, and where it times
 * the level's gradient opacity is at most minop (the voxel is never
 * classified nonempty) the normal is not worked out. */
static inline __attribute__((always_inline)) void
grad_normal(const vp_context *ctx, const double g[3], int nonzero, float sa,
            unsigned q, float minop, uint16_t *on)
{
    if (!nonzero || (sa >= 0.0f && sa * ctx->op_g[q] <= minop))
        *on = VP_NZERO;
    else
        *on = (uint16_t)vp__normal_encode(-g[0], -g[1], -g[2]);
}

/* The level and normal code (on not NULL) of index gradient g
 * (vp__gradient's arithmetic); sa and minop as for grad_normal. */
static inline __attribute__((always_inline)) void
grad_code(const vp_context *ctx, double g[3], float sa, float minop,
          uint16_t *oq, uint16_t *on)
{
    double m;
    unsigned q;
    vp__grad_world(ctx, g);
    m = sqrt(g[0] * g[0] + g[1] * g[1] + g[2] * g[2]);
    q = vp__gq_level(ctx, m);
    *oq = (uint16_t)q;
    if (on)
        grad_normal(ctx, g, m > 0, sa, q, minop, on);
}

/* The inner voxels [xa, xb) of a row of 8-bit data (both neighbours
 * along every axis, the identity gradient transform; d at the row's
 * first voxel, the other arguments as in vp__grad_row), their levels
 * looked up by the integer squared length: GRAD_ROW's arithmetic, with
 * 2 g an integer per axis and sqrt(S / 4) exactly its magnitude. */
static void grad_row_u8(const vp_context *ctx, const uint8_t *d, size_t sy,
                        size_t sz, size_t xa, size_t xb, const float *skip,
                        const uint16_t *sq, float minop, uint16_t *oq,
                        uint16_t *on)
{
    for (size_t x = xa; x < xb; x++) {
        const uint8_t *v = &d[x];
        float sa = skip ? skip[*v] : -1.0f;
        int ix, iy, iz;
        unsigned q;
        double g[3];
        if (skip && sa <= minop) {
            oq[x] = 0;
            if (on)
                on[x] = VP_NZERO;
            continue;
        }
        ix = (int)v[1] - (int)v[-1];
        iy = (int)v[sy] - (int)v[-(ptrdiff_t)sy];
        iz = (int)v[sz] - (int)v[-(ptrdiff_t)sz];
        q = sq[ix * ix + iy * iy + iz * iz];
        oq[x] = (uint16_t)q;
        if (!on)
            continue;
        g[0] = ix * 0.5;
        g[1] = iy * 0.5;
        g[2] = iz * 0.5;
        grad_normal(ctx, g, ix | iy | iz, sa, q, minop, &on[x]);
    }
}

/* Gradient of one x row of the need-box with direct indexing; the
 * arithmetic is that of vp__gradient (same operands, same order), so the
 * cache, the classified copies and the brute-force path agree bit for
 * bit.  Voxels with both neighbours along every axis (most of a row)
 * take central differences without testing which neighbours exist, and
 * for 8-bit data with the identity gradient transform their level is
 * looked up by the integer squared length (sq, vp__tf_update). */
#define GRAD_ROW(T, xa, xb)                                                 \
    do {                                                                    \
        const T *d = (const T *)ctx->voxels;                               \
        int inner = ylo && yhi && zlo && zhi;                               \
        for (size_t x = xa; x < xb; x++) {                                  \
            size_t gx = lo0 + x, i = base + gx;                             \
            int xlo = gx > glo0, xhi = gx + 1 < ghi0;                       \
            float sa = skip ? skip[(size_t)d[i]] : -1.0f;                   \
            double g[3];                                                    \
            if (skip && sa <= minop) {                                      \
                oq[x] = 0;                                                  \
                if (on)                                                     \
                    on[x] = VP_NZERO;                                       \
                continue;                                                   \
            }                                                               \
            if (inner && xlo && xhi) {                                      \
                g[0] = ((double)d[i + 1] - (double)d[i - 1]) * 0.5;         \
                g[1] = ((double)d[i + sy] - (double)d[i - sy]) * 0.5;       \
                g[2] = ((double)d[i + sz] - (double)d[i - sz]) * 0.5;       \
                grad_code(ctx, g, sa, minop, &oq[x], on ? &on[x] : NULL);   \
                continue;                                                   \
            }                                                               \
            g[0] = (xlo && xhi) ? ((double)d[i + 1] -                       \
                                   (double)d[i - 1]) * 0.5                  \
                 : xhi ? (double)d[i + 1] - (double)d[i]                    \
                 : xlo ? (double)d[i] - (double)d[i - 1] : 0.0;             \
            g[1] = (ylo && yhi) ? ((double)d[i + sy] -                      \
                                   (double)d[i - sy]) * 0.5                 \
                 : yhi ? (double)d[i + sy] - (double)d[i]                   \
                 : ylo ? (double)d[i] - (double)d[i - sy] : 0.0;            \
            g[2] = (zlo && zhi) ? ((double)d[i + sz] -                      \
                                   (double)d[i - sz]) * 0.5                 \
                 : zhi ? (double)d[i + sz] - (double)d[i]                   \
                 : zlo ? (double)d[i] - (double)d[i - sz] : 0.0;            \
            grad_code(ctx, g, sa, minop, &oq[x], on ? &on[x] : NULL);       \
        }                                                                   \
    } while (0)

void vp__grad_row(const vp_context *ctx, size_t gy, size_t gz, uint16_t *oq,
                  uint16_t *on, int transparent_too)
{
    /* voxels whose scalar opacity fails are never classified nonempty,
     * whatever their gradient (integer types: their opacity table) */
    const float *skip = transparent_too ? NULL : ctx->op_s;
    const vp_brick *b = &ctx->brick;
    size_t sy = ctx->sdim[0], sz = ctx->sdim[0] * ctx->sdim[1];
    size_t n0 = ctx->nb_hi[0] - ctx->nb_lo[0];
    size_t base = (gz - b->glo[2]) * sz + (gy - b->glo[1]) * sy - b->glo[0];
    int ylo = gy > b->glo[1], yhi = gy + 1 < b->ghi[1];
    int zlo = gz > b->glo[2], zhi = gz + 1 < b->ghi[2];
    /* locals: the stores to oq and on could otherwise alias them */
    size_t lo0 = ctx->nb_lo[0], glo0 = b->glo[0], ghi0 = b->ghi[0];
    float minop = ctx->p.min_opacity;
    const uint16_t *sq = ctx->gw_ident ? ctx->gq_sq : NULL;
    switch (ctx->type) {
    case VP_TYPE_UINT8:
        if (sq && ylo && yhi && zlo && zhi) {
            /* the inner x [xa, xb): glo0 < lo0 + x < ghi0 - 1 */
            size_t xa = glo0 + 1 > lo0 ? glo0 + 1 - lo0 : 0;
            size_t xb = ghi0 - 1 > lo0 ? ghi0 - 1 - lo0 : 0;
            if (xb > n0)
                xb = n0;
            if (xa > xb)
                xa = xb;
            GRAD_ROW(uint8_t, 0, xa);
            grad_row_u8(ctx, (const uint8_t *)ctx->voxels + (base + lo0), sy,
                        sz, xa, xb, skip, sq, minop, oq, on);
            GRAD_ROW(uint8_t, xb, n0);
        } else {
            GRAD_ROW(uint8_t, 0, n0);
        }
        break;
    case VP_TYPE_UINT16: GRAD_ROW(uint16_t, 0, n0); break;
    default: skip = NULL; GRAD_ROW(float, 0, n0); break;
    }
}

int vp__grad_build(vp_context *ctx)
{
    size_t n[3], nv;
    int rc;
    if (!ctx->need_grad || (ctx->grad_built && (ctx->nc || !ctx->need_norm)))
        return VP_OK;
    if ((rc = vp__tf_update(ctx)))
        return rc;
    for (int d = 0; d < 3; d++)
        n[d] = ctx->nb_hi[d] - ctx->nb_lo[d];
    nv = n[0] * n[1] * n[2];
    vp__grad_free(ctx);
    /* normals only when shading asks for them */
    ctx->gq = malloc(nv * sizeof(uint16_t));
    ctx->nc = ctx->need_norm ? malloc(nv * sizeof(uint16_t)) : NULL;
    if (!ctx->gq || (ctx->need_norm && !ctx->nc)) {
        vp__grad_free(ctx);
        return vp__fail(ctx, VP_ERR_NOMEM,
                        "no memory for gradients (%zu voxels)", nv);
    }
    for (size_t z = 0; z < n[2]; z++)
        for (size_t y = 0; y < n[1]; y++) {
            size_t r = (z * n[1] + y) * n[0];
            vp__grad_row(ctx, ctx->nb_lo[1] + y, ctx->nb_lo[2] + z,
                         &ctx->gq[r], ctx->nc ? &ctx->nc[r] : NULL, 1);
        }
    ctx->grad_built = 1;
    ctx->st.rebuilt |= VP_BUILT_GRADIENT |
                       (ctx->nc ? VP_BUILT_NORMALS : 0u);
    return VP_OK;
}
