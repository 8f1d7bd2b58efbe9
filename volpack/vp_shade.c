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
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#ifdef __SSE__
#include <xmmintrin.h>
#endif

#include "vp_internal.h"

/* A shading table has 16384 independent entries: four at a time (vf4,
 * vp_internal.h, and its lanes as integers). */
typedef int32_t vi4 __attribute__((vector_size(16)));

static inline vf4 vf4_of(float a)
{
    return (vf4){ a, a, a, a };
}

/* mask ? a : b per lane (mask lanes all ones or zero) */
static inline vf4 vf4_sel(vi4 mask, vf4 a, vf4 b)
{
    return (vf4)(((vi4)a & mask) | ((vi4)b & ~mask));
}

/* x^s for 0 < x <= 1 (and a little above, from rounding) and s >= 0, as
 * 2^(s log2 x): log2 of the mantissa in [sqrt 1/2, sqrt 2) by the series
 * 2/ln2 (t + t^3/3 + t^5/5 + t^7/7), t = (m-1)/(m+1), |t| <= 0.172 (exact
 * at x = 1), and 2^f for f in [0, 1) as sqrt 2 * 2^(f - 1/2) by a degree-7
 * Taylor polynomial of e^z, |z| <= 0.347.  Both truncation errors are
 * below 1e-7 relative; against pow() the table entries differ by at
 * most 2e-6 absolute over shininess 1..1000 (tests/unit/test_shade.c).
 * Results below 2^-126 become 2^-126. */
static inline vf4 pow01(vf4 x, float s)
{
    const vf4 one = vf4_of(1.0f);
    vi4 xi = (vi4)x;
    vi4 e = ((xi >> 23) & 0xff) - 127;
    vf4 m = (vf4)((xi & 0x007fffff) | 0x3f800000);
    vi4 big = (vi4)(m > vf4_of(1.41421356f));
    vf4 t, t2, l, y, f, z, p;
    vi4 n;

    m = vf4_sel(big, m * 0.5f, m);
    e = e - big;                    /* big lanes are -1 */
    t = (m - one) / (m + one);
    t2 = t * t;
    l = t * (2.88539008f + t2 * (0.961796694f + t2 * (0.577078016f
                                                      + t2 * 0.412198583f)));
    y = vf4_of(s) * (__builtin_convertvector(e, vf4) + l);
    y = vf4_sel((vi4)(y < vf4_of(-126.0f)), vf4_of(-126.0f), y);
    y = vf4_sel((vi4)(y > vf4_of(127.0f)), vf4_of(127.0f), y);
    n = __builtin_convertvector(y, vi4);        /* toward zero */
    n = n + (vi4)(__builtin_convertvector(n, vf4) > y);     /* floor */
    f = y - __builtin_convertvector(n, vf4);
    z = (f - 0.5f) * 0.693147181f;
    p = one + z * (1.0f + z * (0.5f + z * (1.0f / 6 + z * (1.0f / 24
          + z * (1.0f / 120 + z * (1.0f / 720 + z * (1.0f / 5040)))))));
    return p * 1.41421356f * (vf4)((n + 127) << 23);
}

/* x^k for a whole k >= 0 by squaring (log2 k squarings and as many
 * products: k = 10 takes 4 multiplications); about log2(k) roundings of
 * float, closer to pow() than pow01. */
static inline vf4 pow_int(vf4 x, unsigned k)
{
    vf4 r = vf4_of(1.0f);
    while (k) {
        if (k & 1u)
            r *= x;
        k >>= 1;
        if (k)
            x *= x;
    }
    return r;
}

/* One light seen from one side, prepared for the table loop. */
typedef struct shade_light {
    float l[3];                 /* unit vector toward the light */
    float h[3];                 /* unit halfway vector (viewer at +z) */
    float dif[3], spe[3];       /* light colour times diffuse, specular */
} shade_light;

static void unit3(float o[3], double x, double y, double z)
{
    double len = sqrt(x * x + y * y + z * z);
    if (len > 0) {
        x /= len;
        y /= len;
        z /= len;
    }
    o[0] = (float)x;
    o[1] = (float)y;
    o[2] = (float)z;
}

/* Object-space unit normal of every code (SoA, x then y then z), once per
 * context.  Errors: VP_ERR_NOMEM. */
static int normals_get(vp_context *ctx)
{
    float *t;
    if (ctx->sh_nrm)
        return VP_OK;
    t = malloc(3 * VP_NZERO * sizeof(float));
    if (!t)
        return vp__fail(ctx, VP_ERR_NOMEM, "no memory for shading tables");
    for (unsigned code = 0; code < VP_NZERO; code++) {
        double no[3];
        vp__normal_decode(code, no);
        t[code] = (float)no[0];
        t[VP_NZERO + code] = (float)no[1];
        t[2 * VP_NZERO + code] = (float)no[2];
    }
    ctx->sh_nrm = t;
    return VP_OK;
}

/* The diffuse and specular tables for the current view and lights: each
 * normal to eye space (eye_n), unit length, turned toward the viewer,
 * then every light (both ways when two-sided), four codes at a time in
 * float. */
static void shade_tables(vp_context *ctx)
{
    const vp_params *p = &ctx->p;
    const vp_view *v = &ctx->v;
    const float *nx = ctx->sh_nrm, *ny = nx + VP_NZERO, *nz = ny + VP_NZERO;
    shade_light L[2 * VP_MAX_LIGHTS];
    float M[9];
    int nl = 0, spec = p->specular > 0;
    /* most scenes give a whole shininess (VolPack's example: 10) */
    unsigned kint = p->shininess >= 0 && p->shininess <= 65536
                    && p->shininess == (float)(unsigned)p->shininess
                    ? (unsigned)p->shininess : 0;
    int whole = p->shininess == (float)kint;

    for (int r = 0; r < 3; r++)
        for (int c = 0; c < 3; c++)
            M[3 * r + c] = (float)v->eye_n[r][c];
    for (int l = 0; l < p->nlights; l++)
        for (int side = 0; side < (p->two_sided ? 2 : 1); side++) {
            const vp_light *pl = &p->lights[l];
            shade_light *q = &L[nl++];
            double sg = side ? -1.0 : 1.0, d[3];
            unit3(q->l, sg * pl->dir[0], sg * pl->dir[1], sg * pl->dir[2]);
            for (int k = 0; k < 3; k++)
                d[k] = q->l[k];
            unit3(q->h, d[0], d[1], d[2] + 1.0);
            for (int c = 0; c < 3; c++) {
                q->dif[c] = (float)(pl->rgb[c] * p->diffuse);
                q->spe[c] = (float)(pl->rgb[c] * p->specular);
            }
        }
    for (unsigned code = 0; code < VP_NZERO; code += 4) {
        vf4 x, y, z, a, b, c, len2, dif[3], spe[3], wp, wn;
        float lenf[4];
        vf4 inv;
        memcpy(&x, nx + code, sizeof x);
        memcpy(&y, ny + code, sizeof y);
        memcpy(&z, nz + code, sizeof z);
        a = M[0] * x + M[1] * y + M[2] * z;
        b = M[3] * x + M[4] * y + M[5] * z;
        c = M[6] * x + M[7] * y + M[8] * z;
        len2 = a * a + b * b + c * c;
#ifdef __SSE__
        (void)lenf;
        inv = vf4_of(1.0f) / (vf4)_mm_sqrt_ps((__m128)len2);
#else
        for (int k = 0; k < 4; k++)
            lenf[k] = 1.0f / sqrtf(len2[k]);
        memcpy(&inv, lenf, sizeof inv);
#endif
        a *= inv;
        b *= inv;
        c *= inv;
        /* turned toward the viewer: weight wp for the normal as it is,
         * 1 - wp for its opposite; a code within 1/VP_NGRID of the
         * silhouette blends the two, so that its entry changes
         * continuously with the view.  The opposite normal's n.l and
         * n.h are the negated ones, so each light needs one power. */
        wp = vf4_of(0.5f) + c * (VP_NGRID / 2.0f);
        wp = vf4_sel((vi4)(wp > vf4_of(1.0f)), vf4_of(1.0f), wp);
        wp = vf4_sel((vi4)(wp < vf4_of(0.0f)), vf4_of(0.0f), wp);
        wn = vf4_of(1.0f) - wp;
        for (int k = 0; k < 3; k++)
            dif[k] = spe[k] = vf4_of(0.0f);
        for (int l = 0; l < nl; l++) {
            const shade_light *q = &L[l];
            vf4 dl = a * q->l[0] + b * q->l[1] + c * q->l[2];
            vf4 dh = a * q->h[0] + b * q->h[1] + c * q->h[2];
            vi4 lpos = (vi4)(dl > vf4_of(0.0f));
            dl = vf4_sel(lpos, dl, -dl) * vf4_sel(lpos, wp, wn);
            for (int k = 0; k < 3; k++)
                dif[k] += q->dif[k] * dl;
            if (spec) {
                vi4 hpos = (vi4)(dh > vf4_of(0.0f));
                vf4 ah = vf4_sel(hpos, dh, -dh);
                vi4 hnz = (vi4)(ah > vf4_of(0.0f));
                vf4 base = vf4_sel(hnz, ah, vf4_of(1.0f));
                vf4 sp = vf4_sel(hnz, whole ? pow_int(base, kint)
                                           : pow01(base, p->shininess),
                                 vf4_of(0.0f));
                sp *= vf4_sel(hpos, wp, wn);
                for (int k = 0; k < 3; k++)
                    spe[k] += q->spe[k] * sp;
            }
        }
        for (int j = 0; j < 4; j++)
            for (int k = 0; k < 3; k++) {
                ctx->sh_diff[(code + j) * 3 + k] = dif[k][j];
                ctx->sh_spec[(code + j) * 3 + k] = spe[k][j];
            }
    }
    memset(&ctx->sh_diff[VP_NZERO * 3], 0, 3 * sizeof(float));
    memset(&ctx->sh_spec[VP_NZERO * 3], 0, 3 * sizeof(float));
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
        if (normals_get(ctx))
            return ctx->err;
        shade_tables(ctx);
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
                ctx->sh_comb = malloc((VP_NCODES * 3 + 1) * sizeof(float));
            if (!ctx->sh_comb1)
                ctx->sh_comb1 = malloc(VP_NCODES * sizeof(float));
            if (!ctx->sh_comb || !ctx->sh_comb1)
                return vp__fail(ctx, VP_ERR_NOMEM,
                                "no memory for shading tables");
            for (size_t i = 0; i < (size_t)VP_NCODES; i++)
                for (int c = 0; c < 3; c++) {
                    float col = ctx->ambient[c] + tc[c] * ctx->sh_diff[3 * i + c]
                                + ctx->sh_spec[3 * i + c];
                    ctx->sh_comb[3 * i + c] = col < 1.0f ? col : 1.0f;
                }
            ctx->sh_comb[VP_NCODES * 3] = 0.0f;
            for (size_t i = 0; i < (size_t)VP_NCODES; i++)
                ctx->sh_comb1[i] = ctx->sh_comb[i * 3];
            ctx->sh_mode = 1;
        }
        ctx->comb_valid = 1;
    }
    if (ctx->shade_valid)
        goto done;
    /* opacity correction: ratio a'/a with a' = 1 - (1 - a)^spacing, only
     * when the spacing changed (views of one axis share it often) */
    if (ctx->opc_spacing != v->spacing / p->slices_per_voxel) {
        double sp = v->spacing / p->slices_per_voxel;
        static double l1a[VP_OCLEVELS];     /* log(1 - a), a = i/LEVELS */
        static int l1a_set;
        if (!l1a_set) {     /* idempotent: threads that race write the
                               same values */
            for (int i = 1; i < VP_OCLEVELS; i++)
                l1a[i] = log1p(-(double)i / VP_OCLEVELS);
            l1a_set = 1;
        }
        ctx->opc[0] = (float)sp;
        for (int i = 1; i < VP_OCLEVELS; i++)
            ctx->opc[i] = (float)(-expm1(sp * l1a[i])
                                  / ((double)i / VP_OCLEVELS));
        ctx->opc[VP_OCLEVELS] = ctx->opc[VP_OCLEVELS + 1] = 1.0f;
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
