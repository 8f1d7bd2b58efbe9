/*
 * test_vp_bands.c: vp_render_bands hands over the frame vp_render writes,
 * a band of rows at a time.  Reference: vp_render's float frame from a
 * second context with the same settings, which every band must match bit
 * for bit (the warp of a row does not depend on the rows warped with it),
 * for band heights 1, 7, VP_BAND_ROWS, the height and more than it, in
 * grey and colour (a grey frame is warped from its (luminance, alpha)
 * pairs), at views on all three principal axes, and for an empty frame.
 * The bands must cover [0, height) in order, each `rows` high but the
 * last; a band function's non-zero return stops the frame and comes back
 * as it is; a band height below 1 is refused.  vp_warp_bands from a copy
 * of an intermediate image (what a PE warps) must give vp_warp's rows.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "tap.h"
#include "vp.h"

#define W 70
#define H 53

typedef struct check {
    const float *want;      /* vp_render's frame */
    int rows, next, bands, same, stop_at;
} check;

static int band(void *arg, int y0, int y1, const float *rgba)
{
    check *c = arg;
    if (y0 != c->next || y1 <= y0 || y1 > H ||
        (y1 - y0 != c->rows && y1 != H))
        c->same = 0;
    else if (memcmp(rgba, c->want + (size_t)y0 * W * 4,
                    (size_t)(y1 - y0) * W * 4 * sizeof(float)))
        c->same = 0;
    c->next = y1;
    c->bands++;
    return c->bands == c->stop_at ? 42 : 0;
}

int main(void)
{
    static const double views[][2] = { { 25, -15 }, { 100, 10 },
                                       { 10, 80 } };
    static const int heights[] = { 1, 7, VP_BAND_ROWS, H, H + 5 };
    size_t dim[3] = { 40, 33, 27 }, n = 40 * 33 * 27;
    unsigned char *vol = malloc(n);
    float *want = malloc((size_t)W * H * 4 * sizeof(float));
    vp_context *ctx[2];
    vp_brick b;
    vp_params p;
    double alpha = 0;
    int ok = 1, same = 1, frames = 0;
    check c;
    if (!vol || !want)
        return 1;
    for (size_t z = 0; z < dim[2]; z++)
        for (size_t y = 0; y < dim[1]; y++)
            for (size_t x = 0; x < dim[0]; x++) {
                double fx = x / 39.0 - .5, fy = y / 32.0 - .5;
                double fz = z / 26.0 - .4;
                double r = sqrt(fx * fx + fy * fy + fz * fz);
                vol[(z * dim[1] + y) * dim[0] + x] =
                    (unsigned char)(r < .42 ? 60 + 400 * r : 0);
            }
    memset(&b, 0, sizeof b);
    for (int d = 0; d < 3; d++)
        b.dim[d] = b.hi[d] = b.ghi[d] = dim[d];
    for (int s = 0; s < 2; s++) {
        ctx[s] = vp_context_new();
        if (!ctx[s] || vp_volume_set(ctx[s], &b, VP_TYPE_UINT8, vol))
            return 1;
    }
    vp_params_default(&p);
    p.width = W;
    p.height = H;
    p.opacity_scalar.n = 2;
    p.opacity_scalar.x[0] = 50;  p.opacity_scalar.y[0] = 0;
    p.opacity_scalar.x[1] = 255; p.opacity_scalar.y[1] = 0.7f;
    p.shading = 1;
    p.ambient = 0.2f;
    p.diffuse = 0.7f;
    for (int col = 0; col < 2; col++)
        for (int v = 0; v < 4; v++) {
            p.lights[0].rgb[1] = col ? 0.7f : 1.0f;
            vp_view_identity(p.view);
            vp_view_rotate(p.view, 1, views[v % 3][0]);
            vp_view_rotate(p.view, 0, views[v % 3][1]);
            /* the 4th: no voxel above the ramp's start, an empty frame */
            p.opacity_scalar.x[0] = v < 3 ? 50 : 240;
            ok &= vp_params_set(ctx[0], &p) == 0 &&
                  vp_params_set(ctx[1], &p) == 0 &&
                  vp_render(ctx[0], want) == 0;
            for (size_t i = 3; i < (size_t)W * H * 4; i += 4)
                alpha += want[i];
            for (int k = 0; k < 5; k++) {
                int rows = heights[k] < H ? heights[k] : H;
                memset(&c, 0, sizeof c);
                c.want = want;
                c.rows = rows;
                c.same = 1;
                ok &= vp_render_bands(ctx[1], heights[k], band, &c) == 0;
                same &= c.same && c.next == H &&
                        c.bands == (H + rows - 1) / rows;
            }
            frames++;
        }
    tap_ok(ok && alpha > 0.05 * W * H * 6,
           "%d frames rendered by both, mean alpha sum %.0f of %d pixels",
           frames, alpha / frames, W * H);
    tap_ok(same, "every band of heights 1, 7, %d, %d and %d is vp_render's "
           "rows, bit for bit, in order (grey and colour, 3 axes, an empty "
           "frame)", VP_BAND_ROWS, H, H + 5);
    {
        /* from an image that is not the context's own (a PE's composite
         * of bricks): its box is found from its pixels */
        vp_interm im;
        float *copy = NULL;
        double a = 0;
        int good;
        p.opacity_scalar.x[0] = 50;     /* not the empty frame */
        good = vp_params_set(ctx[0], &p) == 0 &&
               vp_render_interm(ctx[0], &im) == 0;
        size_t bytes = (size_t)im.w * (size_t)im.h * 4 * sizeof(float);
        if (good && (copy = malloc(bytes)) != NULL) {
            memcpy(copy, im.rgba, bytes);
            good = vp_warp(ctx[0], copy, im.w, im.h, want) == 0;
            memset(&c, 0, sizeof c);
            c.want = want;
            c.rows = 7;
            c.same = 1;
            good &= vp_warp_bands(ctx[0], copy, im.w, im.h, 7, band, &c) ==
                    0 && c.same && c.next == H;
            for (size_t i = 3; i < (size_t)W * H * 4; i += 4)
                a += want[i];
        }
        tap_ok(good && copy && a > 0.05 * W * H, "vp_warp_bands from a copy "
               "of the intermediate image gives vp_warp's rows, bit for bit "
               "(alpha sum %.0f)", a);
        free(copy);
    }
    memset(&c, 0, sizeof c);
    c.want = want;
    c.rows = 5;
    c.stop_at = 3;
    {
        int rc = vp_render_bands(ctx[1], 5, band, &c);
        tap_ok(rc == 42 && c.bands == 3, "a band function's 42 at the 3rd "
               "band stops the frame and is returned (%d, after %d bands)",
               rc, c.bands);
    }
    tap_ok(vp_render_bands(ctx[1], 0, band, &c) == VP_ERR_BAD_VALUE &&
           strstr(vp_error(ctx[1]), "0 rows") != NULL,
           "0 rows a band is refused: %s", vp_error(ctx[1]));
    for (int s = 0; s < 2; s++)
        vp_context_free(ctx[s]);
    free(want);
    free(vol);
    return tap_done();
}
