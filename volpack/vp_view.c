/*
 * vp_view.c: factoring the viewing transformation into a shear of the
 * volume slices and a 2D warp (Lacroute & Levoy 1994, section 3, the
 * parallel-projection case).  The factorisation works in object (index)
 * space with view * framing * xf, the volume's index-to-world transform
 * (VolPack's model matrix), so any affine volume-to-world map is a shear
 * and a warp.  The factored view depends only on the global volume dims,
 * the transform and the view parameters, so every brick of a frame gets
 * the same intermediate frame.
 */
#include <math.h>
#include <string.h>

#include "vp_internal.h"

static int inv3(const double m[3][3], double r[3][3])
{
    double det = m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1]) -
                 m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0]) +
                 m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0]);
    if (!(fabs(det) > 1e-300))
        return -1;
    r[0][0] = (m[1][1] * m[2][2] - m[1][2] * m[2][1]) / det;
    r[0][1] = (m[0][2] * m[2][1] - m[0][1] * m[2][2]) / det;
    r[0][2] = (m[0][1] * m[1][2] - m[0][2] * m[1][1]) / det;
    r[1][0] = (m[1][2] * m[2][0] - m[1][0] * m[2][2]) / det;
    r[1][1] = (m[0][0] * m[2][2] - m[0][2] * m[2][0]) / det;
    r[1][2] = (m[0][2] * m[1][0] - m[0][0] * m[1][2]) / det;
    r[2][0] = (m[1][0] * m[2][1] - m[1][1] * m[2][0]) / det;
    r[2][1] = (m[0][1] * m[2][0] - m[0][0] * m[2][1]) / det;
    r[2][2] = (m[0][0] * m[1][1] - m[0][1] * m[1][0]) / det;
    return 0;
}

/* Sheared pixels per voxel along perm i and j (object axes pm[0] and
 * pm[1]): image_scale along the finer of the two in-slice axes, more
 * along the coarser one, by their world spacing ratio (at most 16): a
 * slice with 4 mm voxels one way and 1 mm the other gets 4 pixels a voxel
 * the coarse way, so the intermediate image resolves world lengths alike
 * on both axes; image_scale for equal spacings. */
static void view_scales(const vp_context *ctx, const int pm[3], double *sa,
                        double *sb)
{
    double len[2], lmin, r[2], s = ctx->p.image_scale;
    for (int q = 0; q < 2; q++) {
        int k = pm[q];
        len[q] = sqrt(ctx->xf[k] * ctx->xf[k] +
                      ctx->xf[4 + k] * ctx->xf[4 + k] +
                      ctx->xf[8 + k] * ctx->xf[8 + k]);
    }
    lmin = len[0] < len[1] ? len[0] : len[1];
    for (int q = 0; q < 2; q++) {
        r[q] = len[q] / lmin;
        if (r[q] > 16.0)
            r[q] = 16.0;
    }
    *sa = ctx->xf_ident || len[0] == len[1] ? s : s * r[0];
    *sb = ctx->xf_ident || len[0] == len[1] ? s : s * r[1];
}

/* The sheared frame of principal axis pm[2] at shears shi, shj and
 * scales sa, sb: the offsets oa, ob of sheared (a, b) and the size
 * fw x fh (unchecked).  Samples lie at i in [-1, ni), k in [0, nk-1], or
 * with several slices per voxel in [-0.5, nk - 0.5] (the sample planes
 * cover the whole box, see vp__composite). */
static void view_frame(const vp_context *ctx, const int pm[3], double shi,
                       double shj, double sa, double sb, double *oa,
                       double *ob, double *fw, double *fh)
{
    const size_t *dim = ctx->brick.dim;
    double ext[2][2];
    for (int q = 0; q < 2; q++) {
        double sh = q == 0 ? shi : shj;
        double klo = ctx->p.slices_per_voxel > 1 ? -0.5 : 0.0;
        double khi = (double)dim[pm[2]] - 1.0 - klo;
        double n = (double)dim[pm[q]], s0 = sh * klo, s1 = sh * khi;
        ext[q][0] = -1.0 - (s0 > s1 ? s0 : s1);
        ext[q][1] = n - (s0 < s1 ? s0 : s1);
    }
    *oa = -floor(sa * ext[0][0]);
    *ob = -floor(sb * ext[1][0]);
    *fw = ceil(sa * ext[0][1] + *oa) + 1.0;
    *fh = ceil(sb * ext[1][1] + *ob) + 1.0;
}

/* The most pixels the frame takes over every view direction at the
 * current scale (vp_view.max_px).  The principal axis is the ray's
 * largest component, so |shi| and |shj| are at most 1, and the frame's
 * width grows with |shi| (ceil(sa e1) - floor(sa e0) + 1, each term
 * monotone), its height with |shj|: the largest frame of an axis is at
 * shear +-1 (the two signs round apart by up to a pixel). */
static size_t view_max_px(const vp_context *ctx)
{
    double most = 0.0;
    for (int c = 0; c < 3; c++) {
        int pm[3] = {(c + 1) % 3, (c + 2) % 3, c};
        double sa, sb, oa, ob, fw, fh, w = 0.0, h = 0.0;
        view_scales(ctx, pm, &sa, &sb);
        for (int sg = -1; sg <= 1; sg += 2) {
            view_frame(ctx, pm, sg, sg, sa, sb, &oa, &ob, &fw, &fh);
            w = fw > w ? fw : w;
            h = fh > h ? fh : h;
        }
        most = w * h > most ? w * h : most;
    }
    return most < (double)VP_INTERM_MAX_PX ? (size_t)most
                                           : (size_t)VP_INTERM_MAX_PX;
}

/* Factor the current view; fills ctx->v.  Errors: VP_ERR_STATE,
 * VP_ERR_BAD_VALUE (singular view, intermediate frame too large). */
int vp__view_update(vp_context *ctx)
{
    vp_view *v = &ctx->v;
    const vp_params *p = &ctx->p;
    const size_t *dim = ctx->brick.dim;
    double maxd, L[3][3], Li[3][3], d[3], S, s;
    int c, pm[3];
    if (!ctx->have_volume || !ctx->have_params)
        return vp__fail(ctx, VP_ERR_STATE,
                        "volume or parameters not set before rendering");
    /* the first stage of every render: settle the volume in use */
    if (vp__refine_update(ctx))
        return ctx->err;
    if (ctx->view_valid)
        return VP_OK;
    memset(v, 0, sizeof *v);
    S = p->width < p->height ? p->width : p->height;
    /* object -> world: the volume's transform xf (VolPack's model
     * matrix); framing: centred on the world position of voxel
     * (dim-1)/2, the largest extent of the cell box along a world axis
     * spans 1 (VolPack's); world -> eye: the view matrix; eye -> image:
     * zoom, shift, rows top first.  With the identity xf this is the
     * volume scaled by 1 / max(dim). */
    maxd = 0.0;
    for (int r = 0; r < 3; r++) {
        double e = 0.0;
        for (int k = 0; k < 3; k++)
            e += fabs(ctx->xf[r * 4 + k]) * (double)dim[k];
        if (e > maxd)
            maxd = e;
    }
    for (int r = 0; r < 3; r++)
        for (int k = 0; k < 3; k++) {
            double t = 0.0;
            for (int q = 0; q < 3; q++)
                t += p->view[r * 4 + q] * ctx->xf[q * 4 + k];
            L[r][k] = t / maxd;
        }
    {
        double e[3][4];
        for (int r = 0; r < 3; r++) {
            double t = p->view[r * 4 + 3];
            for (int k = 0; k < 3; k++) {
                e[r][k] = L[r][k];
                t -= L[r][k] * ((double)dim[k] - 1.0) * 0.5;
            }
            e[r][3] = t;
        }
        for (int k = 0; k < 4; k++) {
            v->A[0][k] = e[0][k] * p->zoom * S;
            v->A[1][k] = -e[1][k] * p->zoom * S;
            v->A[2][k] = e[2][k];
        }
        v->A[0][3] += p->width * 0.5 + p->tx * p->width;
        v->A[1][3] += p->height * 0.5 - p->ty * p->width;
    }
    if (inv3(L, Li))
        return vp__fail(ctx, VP_ERR_BAD_VALUE, "singular view matrix");
    /* normals are world-space (ctx->gw): eye normal = inverse transpose
     * of the framed world -> eye map */
    {
        double W[3][3], Wi[3][3];
        for (int r = 0; r < 3; r++)
            for (int k = 0; k < 3; k++)
                W[r][k] = p->view[r * 4 + k] / maxd;
        if (inv3(W, Wi))
            return vp__fail(ctx, VP_ERR_BAD_VALUE, "singular view matrix");
        for (int r = 0; r < 3; r++)
            for (int k = 0; k < 3; k++)
                v->eye_n[r][k] = Wi[k][r];
    }
    /* ray direction in object space: no change of U and V, away from the
     * viewer (eye z decreasing) */
    d[0] = v->A[0][1] * v->A[1][2] - v->A[0][2] * v->A[1][1];
    d[1] = v->A[0][2] * v->A[1][0] - v->A[0][0] * v->A[1][2];
    d[2] = v->A[0][0] * v->A[1][1] - v->A[0][1] * v->A[1][0];
    if (v->A[2][0] * d[0] + v->A[2][1] * d[1] + v->A[2][2] * d[2] > 0)
        for (int k = 0; k < 3; k++)
            d[k] = -d[k];
    c = 2;
    if (fabs(d[0]) > fabs(d[c]) ) c = 0;
    if (fabs(d[1]) > fabs(d[c])) c = 1;
    pm[0] = (c + 1) % 3;
    pm[1] = (c + 2) % 3;
    pm[2] = c;
    v->axis = c;
    memcpy(v->perm, pm, sizeof pm);
    v->kdir = d[c] > 0 ? 1 : -1;
    v->shi = d[pm[0]] / d[c];
    v->shj = d[pm[1]] / d[c];
    if (ctx->xf_ident) {
        v->spacing = sqrt(1.0 + v->shi * v->shi + v->shj * v->shj);
    } else {
        /* world length of one k step along the ray */
        double st[3], w2 = 0.0;
        st[pm[0]] = v->shi;
        st[pm[1]] = v->shj;
        st[pm[2]] = 1.0;
        for (int r = 0; r < 3; r++) {
            double t = 0.0;
            for (int k = 0; k < 3; k++)
                t += ctx->xf[r * 4 + k] * st[k];
            w2 += t * t;
        }
        v->spacing = sqrt(w2);
    }
    {
        double l = sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
        for (int k = 0; k < 3; k++)
            v->toward[k] = -d[k] / l;
    }
    view_scales(ctx, pm, &v->sa, &v->sb);
    v->scale = v->sa;
    s = p->image_scale;
    {
        double fw, fh;
        view_frame(ctx, pm, v->shi, v->shj, v->sa, v->sb, &v->oa, &v->ob,
                   &fw, &fh);
        if (fw * fh > (double)VP_INTERM_MAX_PX || fw > 65536 ||
            fh > 65536)
            return vp__fail(ctx, VP_ERR_BAD_VALUE,
                            "intermediate image %.0fx%.0f too large (lower "
                            "'image_scale' %g)", fw, fh, s);
        v->w = (int)fw;
        v->h = (int)fh;
    }
    v->max_px = view_max_px(ctx);
    if (v->max_px < (size_t)v->w * (size_t)v->h)
        v->max_px = (size_t)v->w * (size_t)v->h;
    /* warp: sheared (a, b) -> image (U, V) is affine; invert it */
    {
        double m00 = v->A[0][pm[0]] / v->sa, m01 = v->A[0][pm[1]] / v->sb;
        double m10 = v->A[1][pm[0]] / v->sa, m11 = v->A[1][pm[1]] / v->sb;
        double t0 = v->A[0][3] - m00 * v->oa - m01 * v->ob;
        double t1 = v->A[1][3] - m10 * v->oa - m11 * v->ob;
        double det = m00 * m11 - m01 * m10;
        if (!(fabs(det) > 1e-300))
            return vp__fail(ctx, VP_ERR_BAD_VALUE, "degenerate warp");
        v->wa[0][0] = m11 / det;
        v->wa[0][1] = -m01 / det;
        v->wa[1][0] = -m10 / det;
        v->wa[1][1] = m00 / det;
        v->wa[0][2] = -(v->wa[0][0] * t0 + v->wa[0][1] * t1);
        v->wa[1][2] = -(v->wa[1][0] * t0 + v->wa[1][1] * t1);
    }
    /* depth for depth cueing: 0 at eye z = +0.5 (the front of the unit
     * world cube), 1 at eye z = -0.5; measured against VolPack's default
     * clipping planes (brainsmall, identity view: VolPack's fog factor
     * there implies depth 0.32 at the surface, this gives 0.30, while
     * (1 - z) / 2 gives 0.40); affine in (a, b, k) */
    {
        const double *z = v->A[2];
        double ez0 = z[3] - z[pm[0]] * v->oa / v->sa -
                     z[pm[1]] * v->ob / v->sb;
        v->dep[0] = 0.5 - ez0;
        v->dep[1] = -z[pm[0]] / v->sa;
        v->dep[2] = -z[pm[1]] / v->sb;
        v->dep[3] = -(z[pm[0]] * v->shi + z[pm[1]] * v->shj + z[pm[2]]);
    }
    ctx->view_valid = 1;
    return VP_OK;
}

int vp_view_toward(vp_context *ctx, double d[3])
{
    vp__begin(ctx);
    int rc = vp__view_update(ctx);
    double l = 0.0;
    if (rc)
        return rc;
    /* in the caller's index space: k steps along a refined axis are
     * one of its voxels */
    for (int k = 0; k < 3; k++) {
        d[k] = ctx->v.toward[k] / ctx->ref_k[k];
        l += d[k] * d[k];
    }
    for (int k = 0; k < 3; k++)
        d[k] /= sqrt(l);
    return VP_OK;
}

int vp_interm_size(vp_context *ctx, int *w, int *h)
{
    vp__begin(ctx);
    int rc = vp__view_update(ctx);
    if (rc)
        return rc;
    *w = ctx->v.w;
    *h = ctx->v.h;
    return VP_OK;
}
