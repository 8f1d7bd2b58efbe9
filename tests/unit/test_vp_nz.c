/*
 * test_vp_nz.c: the nonempty-cell bitmap (vp_slice.nz) is an optimisation
 * only.  The renderer sets and reads it where a padded slice is larger
 * than VP_NZ_MIN_BYTES, which the small volumes of the other tests never
 * reach; the kernels without it visit every pixel of a span and test each
 * sample's opacity.  Reference: the same context settings with the bitmap
 * forced on (vp__nz_min_bytes 0) against the default (off at this size),
 * which must give the same image bit for bit in every mode that fills
 * slices (classified, octree, brute), grey and colour, one and two slices
 * per voxel, early termination on and off, on all three principal axes
 * and for a brick with its ghost border.  A fill that forgot to set its
 * bits would lose the pixels its runs feed and fail here.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "tap.h"
#include "vp.h"
#include "vp_internal.h"

#define W 80
#define H 72

int main(void)
{
    static const double views[][2] = { { 20, -15 }, { 95, 10 }, { 10, 80 } };
    size_t dim[3] = { 45, 38, 31 }, n = 45 * 38 * 31;
    unsigned char *vol = malloc(n);
    float *img[2];
    for (int s = 0; s < 2; s++)
        img[s] = malloc((size_t)W * H * 4 * sizeof(float));
    if (!vol || !img[0] || !img[1])
        return 1;
    /* a shell, a blob and a ripple: opaque, translucent and empty cells */
    for (size_t z = 0; z < dim[2]; z++)
        for (size_t y = 0; y < dim[1]; y++)
            for (size_t x = 0; x < dim[0]; x++) {
                double fx = x / 44.0 - .5, fy = y / 37.0 - .5;
                double fz = z / 30.0 - .5, r = sqrt(fx * fx + fy * fy + fz * fz);
                double v = exp(-(r - .35) * (r - .35) * 300) +
                           0.5 * exp(-((fx - .1) * (fx - .1) + fy * fy +
                                       fz * fz) * 60) +
                           0.2 * sin(fx * 19) * cos(fy * 13 + fz * 7);
                vol[(z * dim[1] + y) * dim[0] + x] =
                    (unsigned char)(v < 0 ? 0 : v > 1 ? 255 : v * 255 + .5);
            }
    for (int brick = 0; brick < 2; brick++)
    for (int mode = 0; mode < VP_MODE_COUNT; mode++) {
        int same = 1, ok = 1, frames = 0;
        double alpha = 0;
        if (mode == VP_MODE_POST)
            continue;       /* post slices carry no bitmap */
        for (int col = 0; col < 2; col++)
        for (int spv = 1; spv <= 2; spv++)
        for (int maxop = 0; maxop < 2; maxop++) {
            vp_context *ctx[2];
            vp_brick b;
            vp_params p;
            unsigned char *box = vol;
            memset(&b, 0, sizeof b);
            for (int d = 0; d < 3; d++) {
                b.dim[d] = b.hi[d] = b.ghi[d] = dim[d];
                if (brick) {
                    b.lo[d] = dim[d] / 3;
                    b.glo[d] = b.lo[d] - VP_GHOST;
                }
            }
            if (brick) {
                size_t sx = b.ghi[0] - b.glo[0], sy = b.ghi[1] - b.glo[1];
                box = malloc(n);
                if (!box)
                    return 1;
                for (size_t z = b.glo[2]; z < b.ghi[2]; z++)
                    for (size_t y = b.glo[1]; y < b.ghi[1]; y++)
                        memcpy(&box[((z - b.glo[2]) * sy + y - b.glo[1]) * sx],
                               &vol[(z * dim[1] + y) * dim[0] + b.glo[0]],
                               sx);
            }
            vp_params_default(&p);
            p.width = W;
            p.height = H;
            p.mode = mode;
            p.slices_per_voxel = spv;
            p.max_ray_opacity = maxop ? 1.0f : 0.9f;
            p.opacity_scalar.n = 3;
            p.opacity_scalar.x[0] = 0;   p.opacity_scalar.y[0] = 0;
            p.opacity_scalar.x[1] = 60;  p.opacity_scalar.y[1] = 0;
            p.opacity_scalar.x[2] = 255; p.opacity_scalar.y[2] = 0.9f;
            p.shading = 1;
            p.ambient = 0.2f;
            p.diffuse = 0.6f;
            p.specular = 0.3f;
            p.shininess = 10;
            if (col) {
                p.lights[0].rgb[1] = 0.8f;
                p.lights[0].rgb[2] = 0.6f;
            }
            for (int s = 0; s < 2; s++) {
                ctx[s] = vp_context_new();
                if (!ctx[s] || vp_volume_set(ctx[s], &b, VP_TYPE_UINT8, box))
                    return 1;
            }
            vp__nz_min_bytes(ctx[1], 0);
            for (int v = 0; v < 3; v++) {
                vp_view_identity(p.view);
                vp_view_rotate(p.view, 1, views[v][0]);
                vp_view_rotate(p.view, 0, views[v][1]);
                for (int s = 0; s < 2; s++)
                    ok &= vp_params_set(ctx[s], &p) == 0 &&
                          vp_render(ctx[s], img[s]) == 0;
                same &= memcmp(img[0], img[1],
                               (size_t)W * H * 4 * sizeof(float)) == 0;
                for (size_t i = 3; i < (size_t)W * H * 4; i += 4)
                    alpha += img[1][i];
                frames++;
            }
            for (int s = 0; s < 2; s++)
                vp_context_free(ctx[s]);
            if (box != vol)
                free(box);
        }
        tap_ok(ok && alpha > 0.05 * W * H * frames,
               "%s mode %d: %d frames rendered, mean alpha sum %.0f of %d "
               "pixels", brick ? "brick" : "volume", mode, frames,
               alpha / frames, W * H);
        tap_ok(same, "%s mode %d: the bitmap forced on gives the image of "
               "the kernels without it, bit for bit (grey and colour, 1 and "
               "2 slices per voxel, early termination on and off, 3 axes)",
               brick ? "brick" : "volume", mode);
    }
    for (int s = 0; s < 2; s++)
        free(img[s]);
    free(vol);
    return tap_done();
}
