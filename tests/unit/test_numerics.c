/*
 * test_numerics.c: numerical properties of OUR shear-warp renderer
 * (volpack/vp.h) on every render path, each against a closed form or the
 * renderer itself under a transformation that must not change the image:
 *
 *  1. thick slices: with 1, 2 or 4 sample planes per voxel every path
 *     integrates the whole box [-1/2, n - 1/2] of a constant cube, so the
 *     centre ray's opacity is 1 - (1 - a)^L for the ray's path length L
 *     through the box (voxel units), on and off axis;
 *  2. scale invariance: a float volume and its transfer function scaled
 *     together by s in [1e-30, 1e30] give the image of s = 1 within
 *     1/255 on every path, shaded and with gradient opacity;
 *  3. continuity of the post-classified path with shading: a rotation of
 *     1e-6 degrees at axis-aligned views and at the 45-degree switches
 *     of the principal axis moves no pixel by more than 1/255;
 *  4. symmetry: a smooth shaded ball turned about y is left-right
 *     symmetric, and so must the post path's error against the reference
 *     be (left and right halves within 10 % of each other).
 */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "ref.h"
#include "tap.h"
#include "vp.h"

static const char *const mode_name[VP_MODE_COUNT] = {
    "classified", "octree", "brute", "post"
};

/* Render the whole volume; returns 0 or the error, message in msg. */
static int render(float *out, const vp_params *p, const void *vox, int type,
                  const size_t dim[3], char *msg, size_t len)
{
    vp_context *ctx = vp_context_new();
    vp_brick b;
    int rc;
    msg[0] = '\0';
    if (!ctx) {
        snprintf(msg, len, "vp_context_new failed");
        return VP_ERR_NOMEM;
    }
    memset(&b, 0, sizeof b);
    for (int a = 0; a < 3; a++)
        b.dim[a] = b.hi[a] = b.ghi[a] = dim[a];
    rc = vp_volume_set(ctx, &b, type, vox);
    if (rc == 0)
        rc = vp_params_set(ctx, p);
    if (rc == 0)
        rc = vp_render(ctx, out);
    if (rc != 0)
        snprintf(msg, len, "%s", vp_error(ctx));
    vp_context_free(ctx);
    return rc;
}

/* ---- 1. thick slices ---- */

/* A constant cube of n^3 voxels of value 200 with opacity A per voxel
 * length (ramp 0:0 100:A 255:A, so interpolation near the value changes
 * nothing), unshaded white, no cuts.  The centre pixel of an odd image
 * sees the ray through the cube centre; it leaves through the faces of
 * the axis most parallel to it, so its length is n / max |d_i| for the
 * unit ray direction d in object space, and its opacity
 * 1 - (1 - A)^(n / max |d_i|).  Before planes covered the whole box, k
 * planes per voxel lost (1 - 1/k) voxel of it: 0.011 in alpha here. */
static void test_thick(void)
{
    enum { n = 16, W = 33 };
    const size_t dim[3] = { n, n, n };
    static const struct { const char *name; double ry, rx; } views[] = {
        { "axis view", 0, 0 },
        { "y 180 (looking along -z)", 180, 0 },
        { "off axis (y 25, x 10)", 25, 10 },
        { "off axis (y -35, x -20)", -35, -20 },
    };
    const float A = 0.05f;
    uint8_t *vol = malloc(n * n * n);
    float *img = malloc(sizeof(float) * W * W * 4);
    char msg[256];
    if (!vol || !img) {
        tap_ok(0, "thick slices: out of memory");
        goto out_free;
    }
    memset(vol, 200, n * n * n);
    for (size_t vi = 0; vi < sizeof views / sizeof views[0]; vi++) {
        vp_params p;
        double dmax = 0, L, want;
        vp_params_default(&p);
        p.opacity_scalar.n = 3;
        p.opacity_scalar.x[0] = 0;
        p.opacity_scalar.y[0] = 0;
        p.opacity_scalar.x[1] = 100;
        p.opacity_scalar.y[1] = A;
        p.opacity_scalar.x[2] = 255;
        p.opacity_scalar.y[2] = A;
        p.width = p.height = W;
        vp_view_identity(p.view);
        vp_view_rotate(p.view, 1, views[vi].ry);
        vp_view_rotate(p.view, 0, views[vi].rx);
        /* the ray direction in object (= world, a cube) space is the eye
         * z axis: row 2 of the rotation */
        for (int c = 0; c < 3; c++)
            if (fabs(p.view[8 + c]) > dmax)
                dmax = fabs(p.view[8 + c]);
        L = n / dmax;
        want = -expm1(L * log1p(-(double)A));
        for (int mode = 0; mode < VP_MODE_COUNT; mode++)
            for (int spv = 1; spv <= 4; spv *= 2) {
                double got, err;
                p.mode = mode;
                p.slices_per_voxel = spv;
                if (!tap_ok(render(img, &p, vol, VP_TYPE_UINT8, dim, msg,
                                   sizeof msg) == 0,
                            "thick %s %s quality %d: renders (%s)",
                            views[vi].name, mode_name[mode], spv,
                            msg[0] ? msg : "ok"))
                    continue;
                got = img[((W / 2) * W + W / 2) * 4 + 3];
                err = fabs(got - want);
                tap_ok(err <= 2e-4, "thick %s %s quality %d: centre alpha "
                       "%.6f vs closed form %.6f (L = %.3f voxels): |diff| "
                       "%.2g <= 2e-4", views[vi].name, mode_name[mode], spv,
                       got, want, L, err);
            }
    }
out_free:
    free(vol);
    free(img);
}

/* Largest channel difference of two float images of n pixels (NaN = 1). */
static double maxdiff(const float *a, const float *b, size_t n)
{
    double m = 0;
    for (size_t i = 0; i < n * 4; i++) {
        double d = fabs((double)a[i] - b[i]);
        if (!(d == d))
            d = 1;
        if (d > m)
            m = d;
    }
    return m;
}

/* Shaded, gradient-weighted, coloured blob parameters for data scaled by
 * s: every ramp's x scales with the data (gradient ramp too: gradients
 * are data units per voxel). */
static void params_scaled(vp_params *p, double s, int mode)
{
    vp_params_default(p);
    p->opacity_scalar.n = 3;
    p->opacity_scalar.x[0] = 0;
    p->opacity_scalar.y[0] = 0;
    p->opacity_scalar.x[1] = (float)(60 * s);
    p->opacity_scalar.y[1] = 0;
    p->opacity_scalar.x[2] = (float)(255 * s);
    p->opacity_scalar.y[2] = 0.7f;
    p->opacity_gradient.n = 2;
    p->opacity_gradient.x[0] = 0;
    p->opacity_gradient.y[0] = 0.3f;
    p->opacity_gradient.x[1] = (float)(40 * s);
    p->opacity_gradient.y[1] = 1;
    p->color.n = 2;
    p->color.x[0] = 0;
    p->color.x[1] = (float)(255 * s);
    p->color.rgb[0][0] = 0.2f;
    p->color.rgb[0][1] = 0.5f;
    p->color.rgb[0][2] = 1.0f;
    p->color.rgb[1][0] = 1.0f;
    p->color.rgb[1][1] = 0.6f;
    p->color.rgb[1][2] = 0.2f;
    p->shading = 1;
    p->ambient = 0.2f;
    p->diffuse = 0.6f;
    p->specular = 0.3f;
    p->shininess = 15;
    p->nlights = 1;
    p->lights[0].dir[0] = 0.4f;
    p->lights[0].dir[1] = 0.5f;
    p->lights[0].dir[2] = 1.0f;
    p->lights[0].rgb[0] = p->lights[0].rgb[1] = p->lights[0].rgb[2] = 1;
    p->mode = mode;
    p->width = p->height = 48;
    vp_view_identity(p->view);
    vp_view_rotate(p->view, 1, 33);
    vp_view_rotate(p->view, 0, -21);
}

/* ---- 2. scale invariance ---- */

/* Two off-centre Gaussian blobs (0..255) on a 24^3 float grid, times s.
 * Before the post path took |gradient| in double, s = 1e-20 underflowed
 * its float sum of squares (ambient only, gradient opacity at 0) and
 * s = 1e20 overflowed it (inf). */
static void test_scale(void)
{
    enum { n = 24 };
    const size_t dim[3] = { n, n, n }, nv = (size_t)n * n * n;
    static const double sc[] = { 1e-30, 1e-20, 1e-10, 1e-3, 1e3, 1e10,
                                 1e20, 1e30 };
    float *base = malloc(nv * sizeof(float)), *vol = malloc(nv * sizeof(float));
    float *im1 = malloc(48 * 48 * 4 * sizeof(float));
    float *ims = malloc(48 * 48 * 4 * sizeof(float));
    char msg[256];
    if (!base || !vol || !im1 || !ims) {
        tap_ok(0, "scale invariance: out of memory");
        goto out_free;
    }
    for (size_t i = 0; i < nv; i++) {
        double x = (double)(i % n) / (n - 1), y = (double)(i / n % n) / (n - 1);
        double z = (double)(i / n / n) / (n - 1);
        double f = 230 * exp(-((x - 0.4) * (x - 0.4) + (y - 0.55) * (y - 0.55) +
                               (z - 0.45) * (z - 0.45)) / 0.04) +
                   160 * exp(-((x - 0.7) * (x - 0.7) + (y - 0.3) * (y - 0.3) +
                               (z - 0.6) * (z - 0.6)) / 0.02);
        base[i] = (float)(f > 255 ? 255 : f);
    }
    for (int mode = 0; mode < VP_MODE_COUNT; mode++) {
        vp_params p;
        double worst = 0, worst_s = 1;
        int ok = 1;
        params_scaled(&p, 1, mode);
        if (!tap_ok(render(im1, &p, base, VP_TYPE_FLOAT32, dim, msg,
                           sizeof msg) == 0,
                    "scale %s: s = 1 renders (%s)", mode_name[mode],
                    msg[0] ? msg : "ok"))
            continue;
        for (size_t k = 0; k < sizeof sc / sizeof sc[0]; k++) {
            double d;
            for (size_t i = 0; i < nv; i++)
                vol[i] = (float)(base[i] * sc[k]);
            params_scaled(&p, sc[k], mode);
            if (render(ims, &p, vol, VP_TYPE_FLOAT32, dim, msg, sizeof msg)) {
                tap_ok(0, "scale %s: s = %g renders (%s)", mode_name[mode],
                       sc[k], msg);
                ok = 0;
                continue;
            }
            d = maxdiff(im1, ims, 48 * 48);
            if (d > worst) {
                worst = d;
                worst_s = sc[k];
            }
        }
        tap_ok(ok && worst <= 1.0 / 255, "scale %s: volume and transfer "
               "function x s for s in [1e-30, 1e30] (8 values): largest "
               "channel change %.3g (at s = %g) <= 1/255", mode_name[mode],
               worst, worst_s);
    }
out_free:
    free(base);
    free(vol);
    free(im1);
    free(ims);
}

/* ---- 3. continuity of the post path ---- */

/* The voxelised constant ball of vp_gen_volume (sharp faces: normals of
 * integer data lie on the axes and diagonals, and voxels inside have no
 * gradient at all), shaded with a specular term.  Before the post path
 * shaded the exact normal, a rotation of 1e-6 degrees off an axis view
 * moved pixels by up to 17/255 (normal codes switching cells, zero
 * gradients becoming fully lit normals) and one across the 45-degree
 * switch by 177/255. */
static void ball_params(vp_params *p, int mode, double ly)
{
    vp_params_default(p);
    p->opacity_scalar.n = 4;
    p->opacity_scalar.x[0] = 0;
    p->opacity_scalar.y[0] = 0;
    p->opacity_scalar.x[1] = 100;
    p->opacity_scalar.y[1] = 0;
    p->opacity_scalar.x[2] = 130;
    p->opacity_scalar.y[2] = 0.8f;
    p->opacity_scalar.x[3] = 255;
    p->opacity_scalar.y[3] = 1;
    p->shading = 1;
    p->ambient = 0.2f;
    p->diffuse = 0.6f;
    p->specular = 0.3f;
    p->shininess = 12;
    p->nlights = 1;
    p->lights[0].dir[0] = ly == 0 ? 0.5f : 0.0f;
    p->lights[0].dir[1] = (float)(ly == 0 ? 0.3 : ly);
    p->lights[0].dir[2] = 1.0f;
    p->lights[0].rgb[0] = p->lights[0].rgb[1] = p->lights[0].rgb[2] = 1;
    p->mode = mode;
    p->width = p->height = 96;
}

static void test_continuity(void)
{
    enum { n = 40, W = 96 };
    const size_t dim[3] = { n, n, n };
    /* rotate x, then y (degrees), each also at +-1e-6 in y */
    static const struct { const char *name; double rx, ry; } views[] = {
        { "axis +z", 0, 0 }, { "axis -z", 0, 180 }, { "axis +x", 0, 90 },
        { "axis +y", 90, 0 }, { "switch y 45", 0, 45 },
        { "switch y -45", 0, -45 }, { "switch y 135", 0, 135 },
        { "switch x 45, y 45", 45, 45 }, { "generic (x 20, y 30)", 20, 30 },
    };
    uint8_t *vol = malloc(n * n * n);
    float *a = malloc(sizeof(float) * W * W * 4);
    float *b = malloc(sizeof(float) * W * W * 4);
    char msg[256];
    if (!vol || !a || !b ||
        vp_gen_volume(vol, VP_TYPE_UINT8, dim, VP_GEN_SPHERE, msg,
                      sizeof msg)) {
        tap_ok(0, "continuity: set up the ball");
        goto out_free;
    }
    for (int spv = 1; spv <= 2; spv++)
        for (size_t vi = 0; vi < sizeof views / sizeof views[0]; vi++) {
            vp_params p;
            double worst = 0;
            int ok = 1;
            ball_params(&p, VP_MODE_POST, 0);
            p.slices_per_voxel = spv;
            p.image_scale = (float)spv;
            vp_view_identity(p.view);
            vp_view_rotate(p.view, 0, views[vi].rx);
            vp_view_rotate(p.view, 1, views[vi].ry);
            ok = render(a, &p, vol, VP_TYPE_UINT8, dim, msg, sizeof msg) == 0;
            for (int sgn = -1; ok && sgn <= 1; sgn += 2) {
                vp_view_identity(p.view);
                vp_view_rotate(p.view, 0, views[vi].rx);
                vp_view_rotate(p.view, 1, views[vi].ry + sgn * 1e-6);
                ok = render(b, &p, vol, VP_TYPE_UINT8, dim, msg,
                            sizeof msg) == 0;
                if (ok && maxdiff(a, b, W * W) > worst)
                    worst = maxdiff(a, b, W * W);
            }
            tap_ok(ok && worst <= 1.0 / 255, "post + Phong, quality %d %d, "
                   "%s vs +-1e-6 degrees: largest channel change %.3g (%.2f"
                   "/255) <= 1/255%s%s", spv, spv, views[vi].name, worst,
                   worst * 255, ok ? "" : ": ", ok ? "" : msg);
        }
out_free:
    free(vol);
    free(a);
    free(b);
}

/* ---- 4. symmetry of the post path's error ---- */

/* A smooth ball (Gaussian, sigma n/5, on a float grid) lit from above the
 * view direction (light (0, 0.3, 1)) and turned about y has a left-right
 * symmetric image; the post path's RMSE against the reference (step 1/4)
 * over the left and the right half must agree within 10 %.  (The
 * voxelised ball of the continuity test is no symmetric scene once
 * turned: the voxel grid is not, and the reference's own image there is
 * 0.06 RMSE from its mirror image.)  The reference image's distance from
 * its mirror image is checked first, so that the scene is known to be
 * symmetric. */
static void test_symmetry(void)
{
    enum { n = 33, W = 80 };
    const size_t dim[3] = { n, n, n }, nv = (size_t)n * n * n;
    static const double angles[] = { 20, 30, 40, -30 };
    float *vol = malloc(nv * sizeof(float));
    float *a = malloc(sizeof(float) * W * W * 4);
    double *r = malloc(sizeof(double) * W * W * 4);
    char msg[256];
    if (!vol || !a || !r) {
        tap_ok(0, "symmetry: out of memory");
        goto out_free;
    }
    for (size_t i = 0; i < nv; i++) {
        double c = (n - 1) / 2.0, x = (double)(i % n) - c;
        double y = (double)(i / n % n) - c, z = (double)(i / n / n) - c;
        vol[i] = (float)(255 * exp(-(x * x + y * y + z * z) /
                                   (2 * (n / 5.0) * (n / 5.0))));
    }
    for (int spv = 1; spv <= 2; spv++)
        for (size_t k = 0; k < sizeof angles / sizeof angles[0]; k++) {
            vp_params p;
            double se[2] = { 0, 0 }, sm = 0, el, er, rel;
            ball_params(&p, VP_MODE_POST, 0.3);
            p.opacity_scalar.x[1] = 90;
            p.opacity_scalar.y[2] = 0.6f;
            p.opacity_scalar.y[3] = 0.6f;
            p.width = p.height = W;
            p.slices_per_voxel = spv;
            p.image_scale = (float)spv;
            vp_view_identity(p.view);
            vp_view_rotate(p.view, 1, angles[k]);
            if (!tap_ok(render(a, &p, vol, VP_TYPE_FLOAT32, dim, msg,
                               sizeof msg) == 0 &&
                        ref_render(r, &p, vol, VP_TYPE_FLOAT32, dim, 0.25, msg,
                                   sizeof msg) == 0,
                        "symmetry y %g quality %d %d: renders (%s)", angles[k],
                        spv, spv, msg[0] ? msg : "ok"))
                continue;
            for (int y = 0; y < W; y++)
                for (int x = 0; x < W; x++)
                    for (int q = 0; q < 4; q++) {
                        size_t i = ((size_t)y * W + x) * 4 + q;
                        size_t mi = ((size_t)y * W + W - 1 - x) * 4 + q;
                        double d = a[i] - r[i];
                        se[x >= W / 2] += d * d;
                        sm += (r[i] - r[mi]) * (r[i] - r[mi]);
                    }
            el = sqrt(se[0] / (W * W * 2));
            er = sqrt(se[1] / (W * W * 2));
            rel = fabs(el - er) / (el > er ? el : er);
            sm = sqrt(sm / (W * W * 4));
            tap_ok(sm <= 1e-3, "symmetry y %g: the reference image is its "
                   "own mirror image within RMSE %.2g <= 1e-3", angles[k],
                   sm);
            tap_ok(rel <= 0.10, "symmetry y %g, post quality %d %d: RMSE vs "
                   "reference left %.4f right %.4f, %.1f %% apart <= 10 %%",
                   angles[k], spv, spv, el, er, 100 * rel);
        }
out_free:
    free(vol);
    free(a);
    free(r);
}

int main(void)
{
    test_thick();
    test_scale();
    test_continuity();
    test_symmetry();
    return tap_done();
}
