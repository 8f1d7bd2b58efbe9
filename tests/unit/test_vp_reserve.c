/*
 * test_vp_reserve.c: an orbit never moves the renderer's frame buffers.
 * A moved block is paid for again by first touches of its pages (about
 * 20 us a 4 KiB page on the machines measured: the 4x volume's frame 4,
 * where the intermediate image outgrew its block, took 47-57 ms against
 * 22), so the intermediate image reserves the largest frame of any view
 * direction at the current scale (vp_view.max_px), and the ring slices
 * the largest of the three axes' slices, at their first allocation.
 *
 * Reference for the bound: a brute-force sweep of view directions (every
 * 3 degrees of azimuth and elevation, plus the 45-degree diagonals where
 * the shear is largest) through vp_interm_size, which must never exceed
 * max_px and must come within a few rows of it.  Then orbits that cross
 * every principal axis, starting on the axis with the smallest slice,
 * must keep the intermediate image and both slices in the blocks of
 * their first frame: at unit and non-unit image scale, 1 and 2 slices
 * per voxel, unit and anisotropic spacing.  Before the reservation the
 * intermediate image moved on the frame where it outgrew the half again
 * vp__grow gave the first one.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "tap.h"
#include "vp.h"
#include "vp_internal.h"

#define W 96
#define H 80

int main(void)
{
    size_t dim[3] = { 50, 36, 22 }, n = 50 * 36 * 22;
    unsigned char *vol = malloc(n);
    if (!vol)
        return 1;
    /* a ball: every axis has nonempty slices */
    for (size_t z = 0; z < dim[2]; z++)
        for (size_t y = 0; y < dim[1]; y++)
            for (size_t x = 0; x < dim[0]; x++) {
                double fx = x / 49.0 - .5, fy = y / 35.0 - .5;
                double fz = z / 21.0 - .5;
                double r = sqrt(fx * fx + fy * fy + fz * fz);
                vol[(z * dim[1] + y) * dim[0] + x] =
                    (unsigned char)(r < .45 ? 200 - 300 * r : 0);
            }
    for (int aniso = 0; aniso < 2; aniso++)
    for (int spv = 1; spv <= 2; spv++)
    for (int sc = 0; sc < 2; sc++) {
        vp_context *ctx = vp_context_new();
        vp_brick b;
        vp_params p;
        vp_interm im;
        size_t most = 0, seen = 0;
        int ok = 1, moved = -1, frames = 0, axes = 0;
        float *interm = NULL, *px[2] = { NULL, NULL };
        size_t cap = 0, pcap[2] = { 0, 0 };
        /* 1 x 1 x 2.5 spacing: frames scaled per axis */
        static const double xf[12] = { 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 2.5, 0 };
        memset(&b, 0, sizeof b);
        for (int d = 0; d < 3; d++)
            b.dim[d] = b.hi[d] = b.ghi[d] = dim[d];
        if (!ctx || vp_volume_set(ctx, &b, VP_TYPE_UINT8, vol) ||
            (aniso && vp_volume_xform_set(ctx, xf)))
            return 1;
        vp_params_default(&p);
        p.width = W;
        p.height = H;
        p.slices_per_voxel = spv;
        p.image_scale = sc ? 1.7f : 1.0f;
        p.opacity_scalar.n = 2;
        p.opacity_scalar.x[0] = 0;   p.opacity_scalar.y[0] = 0;
        p.opacity_scalar.x[1] = 255; p.opacity_scalar.y[1] = 0.8f;
        /* the sweep: the largest frame over the directions against the
         * bound */
        for (int el = -90; el <= 90; el += 3)
            for (int az = 0; az < 360; az += 3) {
                int w, h;
                vp_view_identity(p.view);
                vp_view_rotate(p.view, 1, az);
                vp_view_rotate(p.view, 0, el);
                ok &= vp_params_set(ctx, &p) == 0 &&
                      vp_interm_size(ctx, &w, &h) == 0;
                if (ok && (size_t)w * (size_t)h > seen)
                    seen = (size_t)w * (size_t)h;
                if (ok && ctx->v.max_px > most)
                    most = ctx->v.max_px;
                ok &= ctx->v.max_px == most;  /* one bound for all views */
            }
        for (int c = 0; c < 3; c++)
            for (int sg = 0; sg < 4; sg++) {
                /* the diagonals: 45 degrees off axis c both ways */
                int w, h;
                vp_view_identity(p.view);
                vp_view_rotate(p.view, c == 0 ? 1 : 0, c == 2 ? 0 : 90);
                vp_view_rotate(p.view, (c + 1) % 3, sg & 1 ? 44.9 : -44.9);
                vp_view_rotate(p.view, (c + 2) % 3, sg & 2 ? 44.9 : -44.9);
                ok &= vp_params_set(ctx, &p) == 0 &&
                      vp_interm_size(ctx, &w, &h) == 0;
                if (ok && (size_t)w * (size_t)h > seen)
                    seen = (size_t)w * (size_t)h;
            }
        tap_ok(ok && seen <= most && seen * 10 >= most * 9,
               "aniso %d spv %d scale %.1f: the largest of 10872 views' "
               "frames, %zu pixels, within the bound %zu and at least 0.9 "
               "of it", aniso, spv, p.image_scale, seen, most);
        /* orbits: around y from the x axis (the smallest slice, 36 x 22),
         * then around x, 10 degrees a step */
        for (int o = 0; o < 2 && ok; o++)
            for (int f = 0; f < 36 && ok; f++) {
                int axis;
                vp_view_identity(p.view);
                if (o == 0) {
                    vp_view_rotate(p.view, 0, -15);
                    vp_view_rotate(p.view, 1, 90 + 10 * f);
                } else {
                    vp_view_rotate(p.view, 0, 10 * f);
                }
                ok &= vp_params_set(ctx, &p) == 0 &&
                      vp_render_interm(ctx, &im) == 0;
                if (!ok)
                    break;
                axis = ctx->v.axis;
                axes |= 1 << axis;
                ok &= im.max_px == most;
                if (frames == 0) {
                    interm = im.rgba;
                    cap = ctx->interm_cap;
                    for (int r = 0; r < 2; r++) {
                        px[r] = ctx->slice[r].px;
                        pcap[r] = ctx->slice[r].px_cap;
                    }
                } else if (moved < 0 &&
                           (im.rgba != interm || ctx->interm_cap != cap ||
                            ctx->slice[0].px != px[0] ||
                            ctx->slice[1].px != px[1] ||
                            ctx->slice[0].px_cap != pcap[0] ||
                            ctx->slice[1].px_cap != pcap[1])) {
                    moved = frames;
                }
                frames++;
            }
        tap_ok(ok && axes == 7 && frames == 72 && moved < 0,
               "aniso %d spv %d scale %.1f: %d orbit frames over axes "
               "mask %d keep the intermediate image and the slices in "
               "their first blocks (first move at frame %d, -1 none)",
               aniso, spv, p.image_scale, frames, axes, moved);
        vp_context_free(ctx);
    }
    free(vol);
    return tap_done();
}
