/*
 * test_vp_axes.c: the classified copies of principal axes 0 and 1 are
 * transposed from axis 2's copy when it exists (vp_encode.c,
 * derive_plane), and classified from the volume with gradients computed
 * row by row otherwise.  The reference is the other route: a context in
 * lazy mode (vp_classify_axes_set(ctx, 0)) that meets the x and y views
 * first classifies those axes from the volume; a context classifying all
 * three up front derives them.  Both must give the same image, bit for
 * bit, for every principal axis, with normals, a colour ramp and a
 * gradient ramp (every per-voxel field stored), for 8-bit, 16-bit and
 * float data, and again after a transfer-function change.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "tap.h"
#include "vp.h"

#define W 72
#define H 60

static void scene(vp_params *p, int type, int tf)
{
    float top = type == VP_TYPE_UINT8 ? 255.0f
              : type == VP_TYPE_UINT16 ? 65535.0f : 1.0f;
    vp_params_default(p);
    p->width = W;
    p->height = H;
    p->opacity_scalar.n = 3;
    p->opacity_scalar.x[0] = 0;          p->opacity_scalar.y[0] = 0;
    p->opacity_scalar.x[1] = top * (tf ? 0.5f : 0.3f);
    p->opacity_scalar.y[1] = 0.8f;
    p->opacity_scalar.x[2] = top;        p->opacity_scalar.y[2] = 1;
    p->opacity_gradient.n = 2;
    p->opacity_gradient.x[0] = 0;        p->opacity_gradient.y[0] = 0.2f;
    p->opacity_gradient.x[1] = top / 8;  p->opacity_gradient.y[1] = 1;
    p->color.n = 2;
    p->color.x[0] = 0;
    p->color.rgb[0][0] = 1; p->color.rgb[0][1] = 0.3f; p->color.rgb[0][2] = 0;
    p->color.x[1] = top;
    p->color.rgb[1][0] = 0; p->color.rgb[1][1] = 0.6f; p->color.rgb[1][2] = 1;
    p->shading = 1;
    p->ambient = 0.2f;
    p->diffuse = 0.6f;
    p->specular = 0.3f;
    p->shininess = 12;
    p->min_opacity = 0.02f;
}

/* looking along x, along y, then along z (axis 2 last, so that the lazy
 * context classifies axes 0 and 1 from the volume) */
static void view(vp_params *p, int v)
{
    vp_view_identity(p->view);
    if (v == 0)
        vp_view_rotate(p->view, 1, 80);
    else if (v == 1)
        vp_view_rotate(p->view, 0, 75);
    else
        vp_view_rotate(p->view, 1, 12);
    vp_view_rotate(p->view, 2, 7);
}

int main(void)
{
    size_t dim[3] = { 41, 33, 29 }, n = 41 * 33 * 29;
    static const int types[3] = { VP_TYPE_UINT8, VP_TYPE_UINT16,
                                  VP_TYPE_FLOAT32 };
    static const char *tname[3] = { "uint8", "uint16", "float" };
    float *img[2], *vf = malloc(n * sizeof *vf);
    void *vol = malloc(n * sizeof(float));
    vp_brick b;
    memset(&b, 0, sizeof b);
    for (int d = 0; d < 3; d++)
        b.dim[d] = b.hi[d] = b.ghi[d] = dim[d];
    for (int s = 0; s < 2; s++)
        img[s] = malloc((size_t)W * H * 4 * sizeof(float));
    if (!vf || !vol || !img[0] || !img[1])
        return 1;
    /* two blobs and a ripple, in 0..1, with empty space around */
    for (size_t z = 0; z < dim[2]; z++)
        for (size_t y = 0; y < dim[1]; y++)
            for (size_t x = 0; x < dim[0]; x++) {
                double fx = x / 40.0 - .4, fy = y / 32.0 - .5;
                double fz = z / 28.0 - .55, gx = fx - .35;
                double v = exp(-(fx * fx + fy * fy + fz * fz) * 14) +
                           0.6 * exp(-(gx * gx + fy * fy * 3 + fz * fz) * 30) +
                           0.15 * sin(fx * 17) * cos(fy * 11 + fz * 5);
                vf[(z * dim[1] + y) * dim[0] + x] =
                    (float)(v < 0 ? 0 : v > 1 ? 1 : v);
            }
    for (int t = 0; t < 3; t++) {
        vp_context *ctx[2];
        vp_params p;
        int same = 1, views = 0, ok = 1;
        for (size_t i = 0; i < n; i++) {
            if (types[t] == VP_TYPE_UINT8)
                ((uint8_t *)vol)[i] = (uint8_t)(vf[i] * 255 + 0.5f);
            else if (types[t] == VP_TYPE_UINT16)
                ((uint16_t *)vol)[i] = (uint16_t)(vf[i] * 65535 + 0.5f);
            else
                ((float *)vol)[i] = vf[i];
        }
        for (int s = 0; s < 2; s++) {
            ctx[s] = vp_context_new();
            if (!ctx[s] || vp_volume_set(ctx[s], &b, types[t], vol))
                return 1;
        }
        vp_classify_axes_set(ctx[0], 0);    /* lazy: from the volume */
        for (int tf = 0; tf < 2; tf++) {
            scene(&p, types[t], tf);
            for (int v = 0; v < 3; v++) {
                view(&p, v);
                for (int s = 0; s < 2; s++)
                    ok &= vp_params_set(ctx[s], &p) == 0 &&
                          vp_render(ctx[s], img[s]) == 0;
                same &= memcmp(img[0], img[1],
                               (size_t)W * H * 4 * sizeof(float)) == 0;
                views++;
            }
        }
        {
            /* the scene must show something, else equality proves little */
            double sum = 0;
            for (size_t i = 0; i < (size_t)W * H * 4; i += 4)
                sum += img[1][i + 3];
            tap_ok(ok && sum > 0.05 * W * H,
                   "%s: %d frames rendered, alpha sum %.0f of %d pixels",
                   tname[t], views, sum, W * H);
        }
        tap_ok(same, "%s: axes 0 and 1 transposed from axis 2's copy give "
               "the image of the copies classified from the volume, bit "
               "for bit (3 axes x 2 transfer functions)", tname[t]);
        for (int s = 0; s < 2; s++)
            vp_context_free(ctx[s]);
    }
    free(vf);
    free(vol);
    free(img[0]);
    free(img[1]);
    return tap_done();
}
