/*
 * test_post.c: the post-classified path (VP_MODE_POST) against the
 * reference ray caster (tests/ref: trilinear, post-classified, double).
 *
 * Shear-warp pre-classifies: it classifies and shades voxels, then
 * interpolates colours, so its quality knobs (slices per voxel, image
 * scale) converge to its own limit, not to the reference; the
 * Marschner-Lobb signal with a narrow opacity tent shows it most.  The
 * post-classified path interpolates the scalar and its gradient and
 * classifies every sample, as the reference does, so with the knobs up
 * its error against the reference must fall well below the
 * pre-classified path's at the same knobs, and fall as the knobs go up.
 * Accelerations are off on both sides (min opacity 0, max ray opacity
 * 1) so that only the sampling model differs.
 */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "ref.h"
#include "tap.h"
#include "vp.h"

#define N 41
#define IMG 96

static void ml_params(vp_params *p, int shading)
{
    static const float x[5] = { 0, 100, 127, 155, 255 };
    static const float y[5] = { 0, 0, 0.9f, 0, 0 };
    vp_params_default(p);
    p->opacity_scalar.n = 5;
    for (int i = 0; i < 5; i++) {
        p->opacity_scalar.x[i] = x[i];
        p->opacity_scalar.y[i] = y[i];
    }
    p->shading = shading;
    p->ambient = 0.15f;
    p->diffuse = 0.6f;
    p->specular = 0.3f;
    p->shininess = 20;
    p->nlights = 1;
    p->lights[0].dir[0] = 0.4f;
    p->lights[0].dir[1] = 0.5f;
    p->lights[0].dir[2] = 1.0f;
    p->lights[0].rgb[0] = p->lights[0].rgb[1] = p->lights[0].rgb[2] = 1;
    p->min_opacity = 0;
    p->max_ray_opacity = 1;
    vp_view_identity(p->view);
    vp_view_rotate(p->view, 1, 30);
    vp_view_rotate(p->view, 0, -25);
    p->width = p->height = IMG;
}

static double ours_rmse(const uint8_t *vol, const size_t dim[3],
                        const double *ref, int shading, int mode, int spv,
                        float scale, double *ms)
{
    vp_context *ctx = vp_context_new();
    vp_brick b;
    vp_params p;
    float *img = malloc(sizeof(float) * IMG * IMG * 4);
    double rmse = 1e9;
    memset(&b, 0, sizeof b);
    for (int d = 0; d < 3; d++)
        b.dim[d] = b.hi[d] = b.ghi[d] = dim[d];
    ml_params(&p, shading);
    p.mode = mode;
    p.slices_per_voxel = spv;
    p.image_scale = scale;
    if (img && !vp_volume_set(ctx, &b, VP_TYPE_UINT8, vol) &&
        !vp_params_set(ctx, &p) && !vp_render(ctx, img)) {
        vp_stats st;
        vp_stats_get(ctx, &st);
        *ms = st.composite_ms + st.warp_ms;
        ref_image_compare(img, ref, (size_t)IMG * IMG, &rmse, NULL, NULL);
    } else {
        tap_diag("render failed: %s", vp_error(ctx));
    }
    free(img);
    vp_context_free(ctx);
    return rmse;
}

int main(void)
{
    size_t dim[3] = { N, N, N };
    uint8_t *vol = malloc(N * N * N);
    double *ref = malloc(sizeof(double) * IMG * IMG * 4);
    static const struct { int spv; float scale; } knob[3] = {
        { 1, 1.0f }, { 4, 2.0f }, { 4, 4.0f }
    };
    char err[256];
    if (!vol || !ref ||
        vp_gen_volume(vol, VP_TYPE_UINT8, dim, VP_GEN_MARSCHNER_LOBB, err,
                      sizeof err)) {
        tap_ok(0, "set up the Marschner-Lobb volume: %s", err);
        return tap_done();
    }
    for (int shading = 0; shading < 2; shading++) {
        const char *sc = shading ? "shaded" : "unshaded";
        double pre[3], post[3], ms_pre[3], ms_post[3];
        vp_params p;
        ml_params(&p, shading);
        if (ref_render(ref, &p, vol, VP_TYPE_UINT8, dim, 0.25, err,
                       sizeof err)) {
            tap_ok(0, "reference render: %s", err);
            continue;
        }
        for (int q = 0; q < 3; q++) {
            pre[q] = ours_rmse(vol, dim, ref, shading, VP_MODE_CLASSIFIED,
                               knob[q].spv, knob[q].scale, &ms_pre[q]);
            post[q] = ours_rmse(vol, dim, ref, shading, VP_MODE_POST,
                                knob[q].spv, knob[q].scale, &ms_post[q]);
            tap_diag("%s, quality %d %g: RMSE vs reference pre-classified "
                     "%.4f (%.1f ms), post-classified %.4f (%.1f ms)", sc,
                     knob[q].spv, (double)knob[q].scale, pre[q], ms_pre[q],
                     post[q], ms_post[q]);
        }
        /* measured 2026-12-13: unshaded pre 0.087 / 0.082 / 0.081, post
         * 0.053 / 0.016 / 0.009; shaded pre 0.143 / 0.144 / 0.145, post
         * 0.080 / 0.047 / 0.043 (the shaded floor: interpolated
         * central-difference normals in 1.4-degree codes against the
         * reference's exact gradient).  Bounds keep a margin; the shape
         * is the test: post converges, pre stalls. */
        tap_ok(post[2] < post[1] && post[1] < post[0],
               "%s: post-classified RMSE falls as the knobs go up: %.4f > "
               "%.4f > %.4f", sc, post[0], post[1], post[2]);
        tap_ok(pre[2] > 0.7 * pre[1],
               "%s: pre-classified RMSE stalls: %.4f at 4 2, %.4f at 4 4",
               sc, pre[1], pre[2]);
        tap_ok(post[2] < (shading ? 0.5 : 0.25) * pre[2],
               "%s, quality 4 4: post-classified RMSE %.4f < %s the "
               "pre-classified %.4f", sc, post[2],
               shading ? "half" : "a quarter of", pre[2]);
        tap_ok(post[2] < (shading ? 0.06 : 0.015),
               "%s, quality 4 4: post-classified RMSE %.4f < %.3f", sc,
               post[2], shading ? 0.06 : 0.015);
    }
    free(vol);
    free(ref);
    return tap_done();
}
