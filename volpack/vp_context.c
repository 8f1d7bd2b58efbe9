/*
 * vp_context.c: the renderer context (shear-warp, Lacroute & Levoy 1994):
 * creation, the parameters (checked and their changes mapped to the
 * derived data they invalidate through the settings table of
 * vp_settings.c), the volume, errors and statistics.
 */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "vp_internal.h"

/* Record the first error of a call sequence; returns code. */
/* Record an error.  The first error of a call wins: a failure deep in
 * the pipeline names the cause, and whatever the callers add on the way
 * out does not overwrite it (each public call starts with vp__begin). */
int vp__fail(vp_context *ctx, int code, const char *fmt, ...)
{
    va_list ap;
    if (ctx->err)
        return code;
    ctx->err = code;
    va_start(ap, fmt);
    vsnprintf(ctx->msg, sizeof ctx->msg, fmt, ap);
    va_end(ap);
    return code;
}

double vp__now_ms(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec * 1e3 + ts.tv_nsec * 1e-6;
}

/* Grow *ptr to hold want elements of elem bytes; returns the (possibly
 * moved) block or NULL on no memory (the old block is then freed).  A
 * new block gets half again what is asked, from the first on: buffers
 * that follow the view's frame width grow a few pixels a view over an
 * orbit, and each new block is paid for by first touches of its pages
 * (about 20 us a page on the machines measured; the intermediate image
 * itself reserves its largest frame instead, vp_view.max_px). */
void vp__nz_min_bytes(vp_context *ctx, size_t bytes)
{
    ctx->nz_min_bytes = bytes;
}

void vp__skip_off(vp_context *ctx, int off)
{
    ctx->skip_off = off;
}

void *vp__grow(void *ptr, size_t *cap, size_t want, size_t elem)
{
    void *np;
    if (want <= *cap && ptr)
        return ptr;
    if (want == 0)
        want = 1;
    if (want < (size_t)-1 / 2)
        want += want / 2;
    if (want > (size_t)-1 / elem) {
        free(ptr);
        *cap = 0;
        return NULL;
    }
    np = realloc(ptr, want * elem);
    if (!np) {
        free(ptr);
        *cap = 0;
        return NULL;
    }
    *cap = want;
    return np;
}

size_t vp__tsize(int type)
{
    switch (type) {
    case VP_TYPE_UINT8: return 1;
    case VP_TYPE_UINT16: return 2;
    case VP_TYPE_FLOAT32: return 4;
    default: return 0;
    }
}

static void xform_identity(vp_context *ctx)
{
    memset(ctx->xf, 0, sizeof ctx->xf);
    memset(ctx->gw, 0, sizeof ctx->gw);
    for (int a = 0; a < 3; a++) {
        ctx->xf[a * 4 + a] = 1.0;
        ctx->gw[a][a] = 1.0;
    }
    ctx->xf_ident = ctx->gw_ident = 1;
}

vp_context *vp_context_new(void)
{
    vp_context *ctx = calloc(1, sizeof *ctx);
    if (!ctx)
        return NULL;
    ctx->nz_min_bytes = VP_NZ_MIN_BYTES;
    vp_params_default(&ctx->p);
    ctx->slice[0].k = ctx->slice[1].k = -1;
    xform_identity(ctx);
    return ctx;
}

static void slice_free(vp_slice *s)
{
    free(s->px);
    free(s->sx0);
    free(s->sx1);
    free(s->nz);
    memset(s, 0, sizeof *s);
    s->k = -1;
}

void vp_context_free(vp_context *ctx)
{
    if (!ctx)
        return;
    vp__rle_free(ctx);
    vp__pool_destroy(&ctx->pool);
    vp__octree_free(ctx);
    vp__post_free(ctx);
    vp__grad_free(ctx);
    slice_free(&ctx->slice[0]);
    slice_free(&ctx->slice[1]);
    free(ctx->op_s);
    free(ctx->gq_sq);
    free(ctx->ctab);
    free(ctx->sh_nrm);
    free(ctx->sh_diff);
    free(ctx->sh_spec);
    free(ctx->sh_comb);
    free(ctx->sh_comb1);
    free(ctx->dc_a);
    free(ctx->dc_b);
    free(ctx->interm);
    free(ctx->band);
    free(ctx->scratch);
    free(ctx->scratch_fi);
    free(ctx->opq);
    free(ctx->ref_vox);
    free(ctx);
}

const char *vp_error(const vp_context *ctx)
{
    return ctx ? ctx->msg : "no context";
}

int vp_errcode(const vp_context *ctx)
{
    return ctx ? ctx->err : VP_ERR_STATE;
}

/* ---- volume ---- */

int vp_volume_set(vp_context *ctx, const vp_brick *b, int type,
                  const void *voxels)
{
    vp__begin(ctx);
    static const char ax[3] = { 'x', 'y', 'z' };
    size_t n = 1, sdim[3];
    double m[12] = { 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0 };
    if (!b || !voxels)
        return vp__fail(ctx, VP_ERR_BAD_VALUE,
                        "vp_volume_set: null brick or voxels");
    if (vp__tsize(type) == 0)
        return vp__fail(ctx, VP_ERR_BAD_VALUE,
                        "vp_volume_set: bad value for 'type': %d "
                        "(expected uint8, uint16 or float32)", type);
    for (int d = 0; d < 3; d++) {
        if (b->dim[d] < 1 || b->dim[d] > VP_MAX_DIM)
            return vp__fail(ctx, VP_ERR_BAD_VALUE,
                            "vp_volume_set: bad value for 'dim.%c': %zu "
                            "(expected 1..%d)", ax[d], b->dim[d],
                            VP_MAX_DIM);
        if (!(b->glo[d] <= b->lo[d] && b->lo[d] < b->hi[d] &&
              b->hi[d] <= b->ghi[d] && b->ghi[d] <= b->dim[d]))
            return vp__fail(ctx, VP_ERR_BAD_VALUE,
                            "vp_volume_set: bad brick along %c: owned "
                            "[%zu,%zu) stored [%zu,%zu) dim %zu (expected "
                            "glo <= lo < hi <= ghi <= dim)", ax[d],
                            b->lo[d], b->hi[d], b->glo[d], b->ghi[d],
                            b->dim[d]);
        sdim[d] = b->ghi[d] - b->glo[d];
        n *= sdim[d];
    }
    if (type == VP_TYPE_FLOAT32) {
        const float *f = voxels;
        float lo = INFINITY, hi = -INFINITY;
        for (size_t i = 0; i < n; i++) {
            if (!isfinite(f[i])) {
                size_t x = i % sdim[0];
                size_t y = (i / sdim[0]) % sdim[1];
                size_t z = i / sdim[0] / sdim[1];
                return vp__fail(ctx, VP_ERR_DATA,
                                "vp_volume_set: voxel (%zu,%zu,%zu) is %s "
                                "(expected a finite float)",
                                x + b->glo[0], y + b->glo[1], z + b->glo[2],
                                isnan(f[i]) ? "NaN" : "Inf");
            }
            if (f[i] < lo) lo = f[i];
            if (f[i] > hi) hi = f[i];
        }
        ctx->vmin = lo;
        ctx->vmax = hi;
    } else {
        ctx->vmin = 0.0f;
        ctx->vmax = type == VP_TYPE_UINT8 ? 255.0f : 65535.0f;
    }
    ctx->have_volume = 1;
    ctx->src_brick = *b;
    memcpy(ctx->own_lo, b->lo, sizeof ctx->own_lo);
    memcpy(ctx->own_hi, b->hi, sizeof ctx->own_hi);
    ctx->src_type = type;
    ctx->src_voxels = voxels;
    memcpy(ctx->src_xf, m, sizeof m);
    ctx->ref_k[0] = ctx->ref_k[1] = ctx->ref_k[2] = 1;
    vp__volume_use(ctx, b, type, voxels, m);
    return VP_OK;
}

/* xf, gw and their identity flags from m (checked: finite, nonsingular) */
/* The linear part l of the 3x4 index-to-world matrix m, and its
 * determinant. */
static double linear_part(const double m[12], double l[3][3])
{
    for (int r = 0; r < 3; r++)
        for (int c = 0; c < 3; c++)
            l[r][c] = m[r * 4 + c];
    return l[0][0] * (l[1][1] * l[2][2] - l[1][2] * l[2][1]) -
           l[0][1] * (l[1][0] * l[2][2] - l[1][2] * l[2][0]) +
           l[0][2] * (l[1][0] * l[2][1] - l[1][1] * l[2][0]);
}

static void xform_apply(vp_context *ctx, const double m[12])
{
    double l[3][3], det;
    int ident = 1;
    for (int i = 0; i < 12; i++)
        if (m[i] != ((i % 5 == 0) ? 1.0 : 0.0))
            ident = 0;
    det = linear_part(m, l);
    memcpy(ctx->xf, m, sizeof ctx->xf);
    ctx->xf_ident = ident;
    /* world gradient = inverse transpose of l times the index gradient:
     * gw[r][c] = inv(l)[c][r] = cofactor(l)[r][c] / det */
    ctx->gw[0][0] = (l[1][1] * l[2][2] - l[1][2] * l[2][1]) / det;
    ctx->gw[0][1] = -(l[1][0] * l[2][2] - l[1][2] * l[2][0]) / det;
    ctx->gw[0][2] = (l[1][0] * l[2][1] - l[1][1] * l[2][0]) / det;
    ctx->gw[1][0] = -(l[0][1] * l[2][2] - l[0][2] * l[2][1]) / det;
    ctx->gw[1][1] = (l[0][0] * l[2][2] - l[0][2] * l[2][0]) / det;
    ctx->gw[1][2] = -(l[0][0] * l[2][1] - l[0][1] * l[2][0]) / det;
    ctx->gw[2][0] = (l[0][1] * l[1][2] - l[0][2] * l[1][1]) / det;
    ctx->gw[2][1] = -(l[0][0] * l[1][2] - l[0][2] * l[1][0]) / det;
    ctx->gw[2][2] = (l[0][0] * l[1][1] - l[0][1] * l[1][0]) / det;
    ctx->gw_ident = ident;
}

void vp__volume_use(vp_context *ctx, const vp_brick *b, int type,
                    const void *voxels, const double m[12])
{
    ctx->brick = *b;
    ctx->type = type;
    ctx->voxels = voxels;
    for (int d = 0; d < 3; d++)
        ctx->sdim[d] = b->ghi[d] - b->glo[d];
    xform_apply(ctx, m);
    vp__needbox(ctx);
    /* everything derived from the voxels and their transform is stale */
    vp__rle_free(ctx);
    vp__octree_free(ctx);
    vp__post_free(ctx);
    vp__grad_free(ctx);
    ctx->tf_valid = 0;
    ctx->rle_valid = 0;
    ctx->view_valid = 0;
    ctx->shade_valid = 0;
    ctx->slice[0].k = ctx->slice[1].k = -1;
}

int vp_brick_own(vp_context *ctx, const size_t lo[3], const size_t hi[3])
{
    vp__begin(ctx);
    static const char ax[3] = { 'x', 'y', 'z' };
    const vp_brick *b = &ctx->src_brick;
    if (!ctx->have_volume)
        return vp__fail(ctx, VP_ERR_STATE, "vp_brick_own: no volume set");
    for (int d = 0; d < 3; d++)
        if (!(b->lo[d] <= lo[d] && lo[d] < hi[d] && hi[d] <= b->hi[d]))
            return vp__fail(ctx, VP_ERR_BAD_VALUE,
                            "vp_brick_own: bad box along %c: [%zu,%zu) "
                            "(expected a non-empty part of the owned "
                            "[%zu,%zu))", ax[d], lo[d], hi[d], b->lo[d],
                            b->hi[d]);
    memcpy(ctx->own_lo, lo, sizeof ctx->own_lo);
    memcpy(ctx->own_hi, hi, sizeof ctx->own_hi);
    return VP_OK;
}

int vp_volume_xform_set(vp_context *ctx, const double m[12])
{
    vp__begin(ctx);
    double l[3][3], det;
    if (!ctx->have_volume)
        return vp__fail(ctx, VP_ERR_STATE,
                        "vp_volume_xform_set: no volume set (call "
                        "vp_volume_set first)");
    if (!m)
        return vp__fail(ctx, VP_ERR_BAD_VALUE,
                        "vp_volume_xform_set: null matrix");
    for (int i = 0; i < 12; i++) {
        if (!isfinite(m[i]) || fabs(m[i]) > 1e12)
            return vp__fail(ctx, VP_ERR_BAD_VALUE,
                            "vp_volume_xform_set: bad value for 'm[%d][%d]':"
                            " %g (expected finite, |m| <= 1e12)", i / 4,
                            i % 4, m[i]);
    }
    det = linear_part(m, l);
    {
        /* singular relative to the columns' lengths */
        double n = 1.0;
        for (int c = 0; c < 3; c++)
            n *= sqrt(l[0][c] * l[0][c] + l[1][c] * l[1][c] +
                      l[2][c] * l[2][c]);
        if (!(fabs(det) > 1e-9 * n))
            return vp__fail(ctx, VP_ERR_BAD_VALUE,
                            "vp_volume_xform_set: singular linear part "
                            "(determinant %g; expected three independent "
                            "axis vectors)", det);
    }
    memcpy(ctx->src_xf, m, sizeof ctx->src_xf);
    /* the caller's volume until vp__refine_update finds it coarse */
    ctx->ref_k[0] = ctx->ref_k[1] = ctx->ref_k[2] = 1;
    vp__volume_use(ctx, &ctx->src_brick, ctx->src_type, ctx->src_voxels,
                   m);
    return VP_OK;
}

/* ---- parameters ---- */

int vp_params_set(vp_context *ctx, const vp_params *p)
{
    vp__begin(ctx);
    const vp_params *o = &ctx->p;
    const vp_setting *set;
    size_t n, i;
    unsigned stages = ~0u;
    char why[256];
    int rc;
    if (!p)
        return vp__fail(ctx, VP_ERR_BAD_VALUE, "vp_params_set: null params");
    if ((rc = vp_params_check(p, why, sizeof why)))
        return vp__fail(ctx, rc, "%s", why);
    if (ctx->have_params) {
        /* the stages the changed settings touch (the table says which) */
        set = vp_settings(&n);
        stages = 0;
        for (i = 0; i < n; i++)
            if (memcmp((const char *)o + set[i].offset,
                       (const char *)p + set[i].offset, set[i].size) != 0)
                stages |= set[i].stages;
        /* the gradient levels are set on the gradient ramp's points */
        if (o->opacity_gradient.n != p->opacity_gradient.n ||
            memcmp(o->opacity_gradient.x, p->opacity_gradient.x,
                   sizeof p->opacity_gradient.x[0] *
                   (size_t)p->opacity_gradient.n)) {
            vp__octree_free(ctx);
            vp__grad_free(ctx);
        }
    }
    if (stages & VP_STAGE_CLASSIFY) {
        ctx->tf_valid = 0;
        ctx->rle_valid = 0;
        ctx->oct.open_valid = 0;
    }
    if (stages & VP_STAGE_SHADE)
        ctx->shade_valid = 0;
    if (stages & VP_STAGE_VIEW)
        ctx->view_valid = 0;
    ctx->p = *p;
    ctx->have_params = 1;
    ctx->fx = vp_params_effects(p);
    ctx->need_norm = (ctx->fx & VP_FX_SHADING) != 0;
    ctx->need_grad = (ctx->fx & (VP_FX_GRADIENT_OPACITY | VP_FX_SHADING))
        != 0;
    ctx->slice[0].k = ctx->slice[1].k = -1;
    return VP_OK;
}

void vp_stats_get(const vp_context *ctx, vp_stats *st)
{
    if (!ctx || !st)
        return;
    *st = ctx->st;
}

int vp_count_nonempty(vp_context *ctx, const size_t lo[3], const size_t hi[3],
                      size_t *count)
{
    vp__begin(ctx);
    const vp_brick *b = &ctx->brick;
    size_t l[3], h[3], n = 0;
    int rc;
    vp_cvox cv;
    *count = 0;
    if (!ctx->have_volume)
        return vp__fail(ctx, VP_ERR_STATE,
                        "vp_count_nonempty: no volume set");
    if ((rc = vp__refine_update(ctx)) || (rc = vp__tf_update(ctx)))
        return rc;
    for (int d = 0; d < 3; d++) {
        size_t k = (size_t)ctx->ref_k[d];
        l[d] = lo[d] * k < b->glo[d] ? b->glo[d] : lo[d] * k;
        h[d] = hi[d] * k > b->ghi[d] ? b->ghi[d] : hi[d] * k;
        if (l[d] >= h[d])
            return VP_OK;
    }
    for (size_t z = l[2]; z < h[2]; z++)
        for (size_t y = l[1]; y < h[1]; y++)
            for (size_t x = l[0]; x < h[0]; x++)
                n += (size_t)vp__classify(ctx, x, y, z, &cv);
    *count = n;
    return VP_OK;
}
