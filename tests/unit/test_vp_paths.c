/*
 * test_vp_paths.c: the three render paths (classified RLE, min-max
 * octree, brute force) give the same final image within 1/255 per channel
 * on the same scene, for several views (axis-aligned, 45 degrees,
 * negative axes, oblique), quality settings, and a transfer-function
 * change between frames on the same context.  All paths classify each
 * voxel with the same functions, so they should in fact agree to float
 * rounding; 1/255 is the product requirement.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "tap.h"
#include "vp.h"

/* rotate about axis 'x', 'y' or 'z' (m = R * m) */
#define rot(m, axis, deg) vp_view_rotate((m), (axis) - 'x', (deg))

#define W 80
#define H 64

int main(void)
{
    size_t dim[3] = { 37, 29, 33 }, n = 37 * 29 * 33;
    uint16_t *vol = malloc(n * sizeof *vol);
    float *volf;
    float *img[3];
    vp_context *ctx[3];
    vp_brick b;
    static const struct { char ax[2]; double deg[2]; int spv; float sc; }
    views[] = {
        { { 'y', 'x' }, { 0, 0 }, 1, 1 },       /* axis aligned, +z */
        { { 'y', 'x' }, { 180, 0 }, 1, 1 },     /* looking along +z */
        { { 'y', 'x' }, { 45, 0 }, 1, 1 },      /* principal-axis switch */
        { { 'x', 'y' }, { -90, 0 }, 1, 1 },     /* along -y */
        { { 'y', 'x' }, { 130, -15 }, 2, 1 },
        { { 'z', 'y' }, { 30, 70 }, 1, 2.5f },
        { { 'x', 'z' }, { 45, 45 }, 4, 1.5f },
        { { 'y', 'z' }, { -60, 10 }, 2, 0.5f },   /* coarser than voxels */
    };
    memset(&b, 0, sizeof b);
    for (int d = 0; d < 3; d++)
        b.dim[d] = b.hi[d] = b.ghi[d] = dim[d];
    for (size_t z = 0; z < dim[2]; z++)
        for (size_t y = 0; y < dim[1]; y++)
            for (size_t x = 0; x < dim[0]; x++) {
                double fx = x / 36.0 - .5, fy = y / 28.0 - .5;
                double fz = z / 32.0 - .5;
                double r = sqrt(fx * fx + fy * fy + fz * fz);
                double v = 40000 * exp(-r * r * 12) +
                           9000 * (1 + sin(fx * 20) * cos(fz * 15));
                vol[(z * dim[1] + y) * dim[0] + x] =
                    (uint16_t)(v > 65535 ? 65535 : v);
            }
    for (int m = 0; m < 3; m++) {
        ctx[m] = vp_context_new();
        img[m] = malloc((size_t)W * H * 4 * sizeof(float));
    }
    /* the same data as uint16 and as float32 (same values) */
    volf = malloc(n * sizeof *volf);
    for (size_t i = 0; i < n; i++)
        volf[i] = vol[i];
    for (int ty = 0; ty < 2; ty++) {
        for (int m = 0; m < 3; m++)
            vp_volume_set(ctx[m], &b, ty ? VP_TYPE_FLOAT32 : VP_TYPE_UINT16,
                          ty ? (const void *)volf : (const void *)vol);
        for (size_t v = 0; v < sizeof views / sizeof views[0]; v++)
            for (int tf = 0; tf < 2; tf++) {
                vp_params p;
                double md = 0;
                int rc = 0;
                vp_params_default(&p);
                p.width = W;
                p.height = H;
                p.opacity_scalar.n = 3;
                p.opacity_scalar.x[0] = tf ? 15000 : 8000;
                p.opacity_scalar.y[0] = 0;
                p.opacity_scalar.x[1] = 25000; p.opacity_scalar.y[1] = 0.2f;
                p.opacity_scalar.x[2] = 60000; p.opacity_scalar.y[2] = 0.9f;
                p.opacity_gradient.n = 2;
                p.opacity_gradient.x[0] = 0;    p.opacity_gradient.y[0] = 0.1f;
                p.opacity_gradient.x[1] = 3000; p.opacity_gradient.y[1] = 1;
                p.color.n = 2;
                p.color.x[0] = 0;     p.color.rgb[0][0] = 1;
                p.color.x[1] = 65535; p.color.rgb[1][2] = 1;
                p.shading = 1;
                p.ambient = 0.15f;
                p.specular = 0.4f;
                p.two_sided = tf;
                p.depthcue = 1;
                p.dc_front = 1.2f;
                p.dc_density = 0.8f;
                p.min_opacity = 0.02f;
                p.max_ray_opacity = 0.97f;
                p.slices_per_voxel = views[v].spv;
                p.image_scale = views[v].sc;
                rot(p.view, views[v].ax[0], views[v].deg[0]);
                rot(p.view, views[v].ax[1], views[v].deg[1]);
                for (int m = 0; m < 3 && !rc; m++) {
                    p.mode = m;
                    rc = vp_params_set(ctx[m], &p);
                    if (!rc)
                        rc = vp_render(ctx[m], img[m]);
                    if (rc)
                        tap_diag("mode %d: %s", m, vp_error(ctx[m]));
                }
                for (size_t i = 0; !rc && i < (size_t)W * H * 4; i++)
                    for (int m = 1; m < 3; m++) {
                        double d = fabs(img[m][i] - img[0][i]);
                        if (d > md)
                            md = d;
                    }
                {
                    double asum = 0;
                    for (size_t i = 3; !rc && i < (size_t)W * H * 4; i += 4)
                        asum += img[0][i];
                    tap_ok(asum > 10.0, "view %zu tf %d: image not empty "
                           "(alpha sum %.1f)", v, tf, asum);
                }
                tap_ok(!rc && md <= 1.0 / 255,
                       "%s view %c%g %c%g spv %d scale %g tf %d: classified, "
                       "octree, brute agree, max diff %.2g <= 1/255",
                       ty ? "float32" : "uint16", views[v].ax[0],
                       views[v].deg[0], views[v].ax[1], views[v].deg[1],
                       views[v].spv, (double)views[v].sc, tf, md);
            }
    }
    free(volf);
    /* errors: a refused parameter set names the field and keeps the
     * previous parameters (the next frame is unchanged); the next call
     * that succeeds clears the message */
    {
        vp_params p, bad;
        int rc;
        double md = 0;
        vp_params_default(&p);
        p.opacity_scalar.n = 2;
        p.opacity_scalar.x[0] = 5000;
        p.opacity_scalar.y[0] = 0;
        p.opacity_scalar.x[1] = 50000;
        p.opacity_scalar.y[1] = 0.5f;
        p.width = W;
        p.height = H;
        bad = p;
        bad.opacity_scalar.x[1] = 4000;     /* out of order */
        rc = vp_volume_set(ctx[0], &b, VP_TYPE_UINT16, vol) ||
             vp_params_set(ctx[0], &p) || vp_render(ctx[0], img[0]);
        tap_ok(!rc && !*vp_error(ctx[0]), "good scene renders, no error");
        rc = vp_params_set(ctx[0], &bad);
        tap_ok(rc == VP_ERR_BAD_VALUE &&
               strstr(vp_error(ctx[0]), "'opacity_scalar' point 1") &&
               strstr(vp_error(ctx[0]), "increasing"),
               "ramp out of order refused: %s", vp_error(ctx[0]));
        rc = vp_render(ctx[0], img[1]);
        for (size_t i = 0; i < (size_t)W * H * 4; i++)
            md = fmax(md, fabs(img[1][i] - img[0][i]));
        tap_ok(!rc && md == 0 && !*vp_error(ctx[0]),
               "the next frame renders with the previous parameters "
               "(max diff %g) and clears the error", md);
        {
            /* the brute path counts the same non-empty voxels */
            vp_stats s0, s2;
            vp_params q = p;
            q.mode = VP_MODE_BRUTE;
            vp_stats_get(ctx[0], &s0);
            rc = vp_volume_set(ctx[2], &b, VP_TYPE_UINT16, vol) ||
                 vp_params_set(ctx[2], &q) || vp_render(ctx[2], img[2]);
            vp_stats_get(ctx[2], &s2);
            tap_ok(!rc && s0.nonempty_voxels > 0 &&
                   s2.nonempty_voxels == s0.nonempty_voxels,
                   "non-empty voxels: brute %zu, classified %zu",
                   s2.nonempty_voxels, s0.nonempty_voxels);
        }
    }
    for (int m = 0; m < 3; m++) {
        vp_context_free(ctx[m]);
        free(img[m]);
    }
    free(vol);
    return tap_done();
}
