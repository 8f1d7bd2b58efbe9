/*
 * test_numerics.c: numerical properties of OUR shear-warp renderer
 * (volpack/vp.h) on every render path, each against a closed form or the
 * renderer itself under a transformation that must not change the image:
 *
 *  1. thick slices: with 1, 2 or 4 sample planes per voxel every path
 *     integrates the whole box [-1/2, n - 1/2] of a constant cube, so the
 *     centre ray's opacity is 1 - (1 - a)^L for the ray's path length L
 *     through the box (voxel units), on and off axis;
 */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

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

int main(void)
{
    test_thick();
    return tap_done();
}
