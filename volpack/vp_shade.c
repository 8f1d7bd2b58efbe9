/*
 * vp_shade.c: per-view shading tables (Lacroute & Levoy 1994; the
 * lookup-table Phong shader of VolPack and of the 1995 T3D renderer).
 *
 * For every normal code the Phong equation is split into a diffuse table
 * and a specular table, so that a voxel's colour is
 *     opacity * (ambient + tf_colour(value) * diffuse[n] + specular[n])
 * (clamped to 1 per channel, as VolPack clamps its table).  Normals are
 * transformed to eye space and turned toward the viewer (VolPack with a
 * material on both sides; continuously, over a band 1/VP_NGRID wide at
 * the silhouette); two_sided makes every light shine both ways
 * (VolPack's VP_LIGHT_BOTH_SIDES).  Specular uses the halfway vector with
 * the viewer at eye +z.  Also here: the opacity correction table and the
 * depth-cue factors, which depend on the view.
 */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "vp_internal.h"

static void norm3(double v[3])
{
    double l = sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
    if (l > 0) {
        v[0] /= l;
        v[1] /= l;
        v[2] /= l;
    }
}

static void light_terms(const vp_params *p, const double n[3],
                        float dif[3], float spe[3])
{
    for (int c = 0; c < 3; c++)
        dif[c] = spe[c] = 0.0f;
    for (int l = 0; l < p->nlights; l++) {
        const vp_light *L = &p->lights[l];
        for (int side = 0; side < (p->two_sided ? 2 : 1); side++) {
            double ld[3], h[3], nl, nh, sp = 0.0;
            for (int k = 0; k < 3; k++)
                ld[k] = side ? -L->dir[k] : L->dir[k];
            norm3(ld);
            h[0] = ld[0];
            h[1] = ld[1];
            h[2] = ld[2] + 1.0;
            norm3(h);
            nl = n[0] * ld[0] + n[1] * ld[1] + n[2] * ld[2];
            nh = n[0] * h[0] + n[1] * h[1] + n[2] * h[2];
            if (nl < 0)
                nl = 0;
            if (nh > 0 && p->specular > 0)
                sp = pow(nh, p->shininess);
            for (int c = 0; c < 3; c++) {
                dif[c] += (float)(L->rgb[c] * p->diffuse * nl);
                spe[c] += (float)(L->rgb[c] * p->specular * sp);
            }
        }
    }
}

/* Rebuild the view-dependent shading data.  Errors: VP_ERR_NOMEM. */
int vp__shade_update(vp_context *ctx)
{
    const vp_params *p = &ctx->p;
    vp_view *v = &ctx->v;
    double t0 = vp__now_ms();
    if (ctx->shade_valid && ctx->comb_valid)
        return VP_OK;
    if (!ctx->shade_valid && p->shading) {
        if (!ctx->sh_diff) {
            ctx->sh_diff = malloc(VP_NCODES * 3 * sizeof(float));
            ctx->sh_spec = malloc(VP_NCODES * 3 * sizeof(float));
            if (!ctx->sh_diff || !ctx->sh_spec)
                return vp__fail(ctx, VP_ERR_NOMEM,
                                "no memory for shading tables");
        }
        for (unsigned code = 0; code < VP_NCODES; code++) {
            double no[3], ne[3];
            float *dif = &ctx->sh_diff[code * 3];
            float *spe = &ctx->sh_spec[code * 3];
            vp__normal_decode(code, no);
            if (code == VP_NZERO) {
                memset(dif, 0, 3 * sizeof(float));
                memset(spe, 0, 3 * sizeof(float));
                continue;
            }
            for (int r = 0; r < 3; r++)
                ne[r] = v->eye_n[r][0] * no[0] + v->eye_n[r][1] * no[1] +
                        v->eye_n[r][2] * no[2];
            norm3(ne);
            /* turned toward the viewer; a code whose normal lies within
             * 1/VP_NGRID of the silhouette blends the two sides, so that
             * its entry changes continuously with the view (a code on
             * the equator of an axis-aligned view would otherwise flip
             * under a rotation of 1e-6 degrees) */
            {
                double w = 0.5 + ne[2] * (VP_NGRID / 2.0), nb[3];
                float d2[3], s2[3];
                if (w >= 1.0) {
                    light_terms(p, ne, dif, spe);
                    continue;
                }
                for (int r = 0; r < 3; r++)
                    nb[r] = -ne[r];
                light_terms(p, nb, dif, spe);
                if (w <= 0.0)
                    continue;
                light_terms(p, ne, d2, s2);
                for (int c = 0; c < 3; c++) {
                    dif[c] = (float)((1.0 - w) * dif[c] + w * d2[c]);
                    spe[c] = (float)((1.0 - w) * spe[c] + w * s2[c]);
                }
            }
        }
        for (int c = 0; c < 3; c++)
            ctx->ambient[c] = p->ambient;
        ctx->st.rebuilt |= VP_BUILT_SHADE_TABLE;
    }
    if (!ctx->comb_valid || !ctx->shade_valid) {
        /* what depends on the colour table as well: one channel suffices
         * when colours and lights are all grey; a constant colour is
         * folded into a single table per normal */
        ctx->grey = ctx->ctab_grey;
        if (p->shading)
            for (int l = 0; l < p->nlights; l++)
                if (p->lights[l].rgb[0] != p->lights[l].rgb[1] ||
                    p->lights[l].rgb[0] != p->lights[l].rgb[2])
                    ctx->grey = 0;
        ctx->sh_mode = p->shading ? 2 : 0;
        if (p->shading && ctx->ctab_const) {
            const float *tc = ctx->ctab;
            if (!ctx->sh_comb)
                ctx->sh_comb = malloc(VP_NCODES * 3 * sizeof(float));
            if (!ctx->sh_comb1)
                ctx->sh_comb1 = malloc(VP_NCODES * sizeof(float));
            if (!ctx->sh_comb || !ctx->sh_comb1)
                return vp__fail(ctx, VP_ERR_NOMEM,
                                "no memory for shading tables");
            for (size_t i = 0; i < (size_t)VP_NCODES * 3; i++) {
                float col = ctx->ambient[i % 3] + tc[i % 3] * ctx->sh_diff[i] +
                            ctx->sh_spec[i];
                ctx->sh_comb[i] = col < 1.0f ? col : 1.0f;
            }
            for (size_t i = 0; i < (size_t)VP_NCODES; i++)
                ctx->sh_comb1[i] = ctx->sh_comb[i * 3];
            ctx->sh_mode = 1;
        }
        ctx->comb_valid = 1;
    }
    if (ctx->shade_valid)
        goto done;
    /* opacity correction: ratio a'/a with a' = 1 - (1 - a)^spacing */
    {
        double sp = v->spacing / p->slices_per_voxel;
        for (int i = 0; i <= VP_OCLEVELS + 1; i++) {
            double a = (double)i / VP_OCLEVELS;
            if (a > 1.0)
                a = 1.0;
            ctx->opc[i] = i == 0 ? (float)sp
                                 : (float)((1.0 - pow(1.0 - a, sp)) / a);
        }
        ctx->opc_spacing = sp;
    }
    if (p->depthcue) {
        float *na = realloc(ctx->dc_a, (size_t)v->w * sizeof(float));
        float *nb;
        if (!na)
            return vp__fail(ctx, VP_ERR_NOMEM, "no memory for depth cue");
        ctx->dc_a = na;
        nb = realloc(ctx->dc_b, (size_t)v->h * sizeof(float));
        if (!nb)
            return vp__fail(ctx, VP_ERR_NOMEM, "no memory for depth cue");
        ctx->dc_b = nb;
        for (int a = 0; a < v->w; a++)
            na[a] = (float)exp(-p->dc_density * v->dep[1] * a);
        for (int b = 0; b < v->h; b++)
            nb[b] = (float)exp(-p->dc_density * v->dep[2] * b);
        ctx->dc_aw = v->w;
        ctx->dc_bh = v->h;
    }
    ctx->shade_valid = 1;
done:
    ctx->st.shade_ms += vp__now_ms() - t0;
    return VP_OK;
}
