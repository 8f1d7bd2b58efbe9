/*
 * test_shade.c: the per-view shading tables (vp_shade.c, built four codes
 * at a time in float with a polynomial power) against the Phong terms
 * computed here in double with pow(), for every normal code (turned
 * toward the viewer, the two sides blended at the silhouette): white and
 * coloured lights, one and two lights, one- and two-sided, shininess 1
 * to 1000, several views.  The bound, 1e-4 per table entry (entries are
 * added to colours 0..1 and quantised to 1/255 = 3.9e-3, so 1/39 of a
 * step), is what float arithmetic allows: the float n.h carries about
 * 6e-8 relative error, which (n.h)^1000 multiplies by 1000 (measured
 * here: 8e-7 at shininess 10, 1e-5 at 200, 6.5e-5 at 1000).  Also
 * prints the time of one table build (not asserted).
 */
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "clock.h"
#include "tap.h"
#include "vp.h"
#include "vp_internal.h"

static void unit(double v[3])
{
    double l = sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
    if (l > 0)
        for (int k = 0; k < 3; k++)
            v[k] /= l;
}

/* The Phong terms of one code, in double (the formulas vp_shade.c
 * states: normal to eye space, unit, toward +z; per light and side the
 * diffuse n.l and specular (n.h)^shininess with h halfway to +z). */
static void side_terms(const vp_params *p, const double ne[3], double w,
                       double dif[3], double spe[3])
{
    for (int l = 0; l < p->nlights; l++)
        for (int side = 0; side < (p->two_sided ? 2 : 1); side++) {
            double ld[3], h[3], nl, nh, sp = 0;
            for (int k = 0; k < 3; k++)
                ld[k] = (side ? -1.0 : 1.0) * p->lights[l].dir[k];
            unit(ld);
            h[0] = ld[0], h[1] = ld[1], h[2] = ld[2] + 1;
            unit(h);
            nl = ne[0] * ld[0] + ne[1] * ld[1] + ne[2] * ld[2];
            nh = ne[0] * h[0] + ne[1] * h[1] + ne[2] * h[2];
            if (nl < 0)
                nl = 0;
            if (nh > 0 && p->specular > 0)
                sp = pow(nh, p->shininess);
            for (int c = 0; c < 3; c++) {
                dif[c] += w * p->lights[l].rgb[c] * p->diffuse * nl;
                spe[c] += w * p->lights[l].rgb[c] * p->specular * sp;
            }
        }
}

/* ... of the normal turned toward the viewer, blended with the other
 * side within 1/VP_NGRID of the silhouette (weight 1/2 + z NGRID/2). */
static void ref_terms(const vp_context *ctx, unsigned code, double dif[3],
                      double spe[3])
{
    double no[3], ne[3], nb[3], w;
    for (int c = 0; c < 3; c++)
        dif[c] = spe[c] = 0;
    if (code == VP_NZERO)
        return;
    vp__normal_decode(code, no);
    for (int r = 0; r < 3; r++)
        ne[r] = ctx->v.eye_n[r][0] * no[0] + ctx->v.eye_n[r][1] * no[1] +
                ctx->v.eye_n[r][2] * no[2];
    unit(ne);
    for (int r = 0; r < 3; r++)
        nb[r] = -ne[r];
    w = 0.5 + ne[2] * (VP_NGRID / 2.0);
    w = w < 0 ? 0 : w > 1 ? 1 : w;
    if (w > 0)
        side_terms(&ctx->p, ne, w, dif, spe);
    if (w < 1)
        side_terms(&ctx->p, nb, 1 - w, dif, spe);
}

int main(void)
{
    static const float shin[] = { 1, 3.5f, 10, 50, 200, 1000 };
    size_t dim[3] = { 12, 10, 8 }, n = 12 * 10 * 8;
    unsigned char *vol = malloc(n);
    float *out = malloc(32 * 32 * 4 * sizeof(float));
    vp_context *ctx = vp_context_new();
    vp_brick b;
    double worst = 0, build_ms = 1e30;

    for (size_t i = 0; i < n; i++)
        vol[i] = (unsigned char)((i * 37) % 251);
    memset(&b, 0, sizeof b);
    for (int d = 0; d < 3; d++)
        b.dim[d] = b.hi[d] = b.ghi[d] = dim[d];
    tap_ok(ctx && vol && out && vp_volume_set(ctx, &b, VP_TYPE_UINT8, vol)
           == 0, "context and a small volume");
    for (int cfg = 0; cfg < 4; cfg++)
        for (size_t si = 0; si < sizeof shin / sizeof shin[0]; si++) {
            vp_params p;
            double md = 0;
            vp_params_default(&p);
            p.width = p.height = 32;
            p.opacity_scalar.n = 2;
            p.opacity_scalar.x[0] = 0, p.opacity_scalar.y[0] = 0;
            p.opacity_scalar.x[1] = 255, p.opacity_scalar.y[1] = 1;
            p.shading = 1;
            p.ambient = 0.1f;
            p.diffuse = 0.6f;
            p.specular = 0.5f;
            p.shininess = shin[si];
            p.two_sided = cfg & 1;
            p.nlights = 1 + (cfg >> 1);
            p.lights[0].dir[0] = 0.3f, p.lights[0].dir[1] = 0.3f;
            p.lights[0].dir[2] = 1;
            p.lights[0].rgb[0] = p.lights[0].rgb[1] = 1;
            p.lights[0].rgb[2] = 1;
            p.lights[1].dir[0] = -1, p.lights[1].dir[1] = 0.2f;
            p.lights[1].dir[2] = 0.4f;
            p.lights[1].rgb[0] = 1, p.lights[1].rgb[1] = 0.8f;
            p.lights[1].rgb[2] = 0.6f;
            vp_view_identity(p.view);
            vp_view_rotate(p.view, 1, 17.0 + 40 * cfg + 7 * (double)si);
            vp_view_rotate(p.view, 0, -23);
            if (vp_params_set(ctx, &p) || vp_render(ctx, out)) {
                tap_ok(0, "render: %s", vp_error(ctx));
                continue;
            }
            for (unsigned code = 0; code < VP_NCODES; code++) {
                double dif[3], spe[3];
                ref_terms(ctx, code, dif, spe);
                for (int c = 0; c < 3; c++) {
                    double e1 = fabs(dif[c] - ctx->sh_diff[code * 3 + c]);
                    double e2 = fabs(spe[c] - ctx->sh_spec[code * 3 + c]);
                    if (e1 > md)
                        md = e1;
                    if (e2 > md)
                        md = e2;
                }
            }
            if (md > worst)
                worst = md;
            tap_ok(md < 1e-4, "%s, %d light(s), shininess %g: largest table "
                   "difference %.2e (bound 1e-4)",
                   p.two_sided ? "two-sided" : "one-sided", p.nlights,
                   (double)p.shininess, md);
        }
    tap_diag("largest difference over all cases: %.2e", worst);
    for (int k = 0; k < 20; k++) {
        double t0 = clk_mono_ms();
        ctx->shade_valid = 0;
        vp__shade_update(ctx);
        t0 = clk_mono_ms() - t0;
        if (t0 < build_ms)
            build_ms = t0;
    }
    tap_diag("one table build (2 lights, two-sided): %.3f ms (fastest of 20)",
             build_ms);
    vp_context_free(ctx);
    free(vol);
    free(out);
    return tap_done();
}
