/*
 * test_vp_split.c: what two bricks shade against the whole volume.  With
 * opaque-pixel skipping (unit image scale, one slice per voxel) a fill
 * leaves unshaded the voxels that no pixel still short of
 * max_ray_opacity reads.  A brick composites only the pixels of the
 * cells it owns, so the voxels at its cut that only its neighbour's
 * pixels read are not needed either; counting those pixels as not
 * opaque (they never become opaque in this brick) had every run that
 * starts at a cut shaded whole, on the views whose slice rows run across
 * the cut: the two bricks shaded 1.5x the voxels of the whole volume
 * there (4x brainsmall, cut at y = 280).
 *
 * Volume: an opaque shell around a translucent blob.  Two bricks of a
 * cut along each axis, each its own context with its ghost border as a
 * PE holds it; views turning about the cut axis (rays parallel to the
 * cut plane, so no ray passes from one brick into the other and each
 * pixel sees in its brick what it sees in the whole volume), covering
 * both other principal axes: the cut runs along the slice rows on one,
 * between rows on the other.  Classified and octree paths.
 *
 *  1. The bricks shade at most 1.06x the voxels the whole volume shades
 *     (vp_stats.shaded_voxels; the plane of voxels at the cut, 1/40 to
 *     1/52 of the volume here, is read by both bricks' cells and shaded
 *     in both; a run split at the cut may also skip more than the whole
 *     run).  Without the owned pixels' bound: 1.20-1.57.
 *  2. Each brick's image equals bit for bit that of the same brick with
 *     skipping off (vp__skip_off: every nonempty voxel shaded), so no
 *     voxel a composited pixel reads was left out.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "tap.h"
#include "vp.h"
#include "vp_internal.h"

#define W 96
#define H 96

static const size_t dim[3] = { 52, 46, 40 };

/* A context for brick [lo, hi) of vol (whole when lo = 0, hi = dim)
 * with its ghost border; *box: its copy of the voxels, to free. */
static vp_context *brick_new(const unsigned char *vol, const size_t lo[3],
                             const size_t hi[3], unsigned char **box)
{
    vp_context *ctx = vp_context_new();
    vp_brick b;
    size_t sx, sy, sz;
    memset(&b, 0, sizeof b);
    for (int d = 0; d < 3; d++) {
        b.dim[d] = dim[d];
        b.lo[d] = lo[d];
        b.hi[d] = hi[d];
        b.glo[d] = lo[d] >= VP_GHOST ? lo[d] - VP_GHOST : 0;
        b.ghi[d] = hi[d] + VP_GHOST <= dim[d] ? hi[d] + VP_GHOST : dim[d];
    }
    sx = b.ghi[0] - b.glo[0];
    sy = b.ghi[1] - b.glo[1];
    sz = b.ghi[2] - b.glo[2];
    *box = malloc(sx * sy * sz);
    if (!ctx || !*box)
        return NULL;
    for (size_t z = 0; z < sz; z++)
        for (size_t y = 0; y < sy; y++)
            memcpy(&(*box)[(z * sy + y) * sx],
                   &vol[((z + b.glo[2]) * dim[1] + y + b.glo[1]) * dim[0] +
                        b.glo[0]], sx);
    if (vp_volume_set(ctx, &b, VP_TYPE_UINT8, *box)) {
        vp_context_free(ctx);
        return NULL;
    }
    return ctx;
}

int main(void)
{
    size_t n = dim[0] * dim[1] * dim[2];
    unsigned char *vol = malloc(n);
    float *img[2];
    for (int s = 0; s < 2; s++)
        img[s] = malloc((size_t)W * H * 4 * sizeof(float));
    if (!vol || !img[0] || !img[1])
        return 1;
    for (size_t z = 0; z < dim[2]; z++)
        for (size_t y = 0; y < dim[1]; y++)
            for (size_t x = 0; x < dim[0]; x++) {
                double fx = x / (dim[0] - 1.0) - .5;
                double fy = y / (dim[1] - 1.0) - .5;
                double fz = z / (dim[2] - 1.0) - .5;
                double r = sqrt(fx * fx + fy * fy + fz * fz);
                double v = exp(-(r - .4) * (r - .4) * 400) +
                           0.3 * exp(-((fx - .1) * (fx - .1) + fy * fy +
                                       fz * fz) * 30);
                vol[(z * dim[1] + y) * dim[0] + x] =
                    (unsigned char)(v > 1 ? 255 : v * 255 + .5);
            }
    for (int mode = 0; mode < 2; mode++)
    for (int cut = 0; cut < 3; cut++) {
        const int path = mode ? VP_MODE_OCTREE : VP_MODE_CLASSIFIED;
        size_t lo[3][3], hi[3][3];
        unsigned char *box[5];
        vp_context *ctx[3], *ref[2];
        vp_params p;
        double worst = 0.0;
        int same = 1, ok = 1, views = 0;
        for (int q = 0; q < 3; q++)
            for (int d = 0; d < 3; d++) {
                lo[q][d] = q == 2 && d == cut ? dim[d] / 2 + 1 : 0;
                hi[q][d] = q == 1 && d == cut ? dim[d] / 2 + 1 : dim[d];
            }
        /* the whole, the two bricks, and the bricks with skipping off */
        for (int q = 0; q < 3; q++)
            if (!(ctx[q] = brick_new(vol, lo[q], hi[q], &box[q])))
                return 1;
        for (int q = 0; q < 2; q++) {
            if (!(ref[q] = brick_new(vol, lo[q + 1], hi[q + 1], &box[3 + q])))
                return 1;
            vp__skip_off(ref[q], 1);
        }
        vp_params_default(&p);
        p.width = W;
        p.height = H;
        p.mode = path;
        p.max_ray_opacity = 0.95f;
        p.min_opacity = 0.02f;
        p.opacity_scalar.n = 3;
        p.opacity_scalar.x[0] = 0;   p.opacity_scalar.y[0] = 0;
        p.opacity_scalar.x[1] = 20;  p.opacity_scalar.y[1] = 0.05f;
        p.opacity_scalar.x[2] = 200; p.opacity_scalar.y[2] = 1.0f;
        p.shading = 1;
        p.ambient = 0.2f;
        p.diffuse = 0.6f;
        p.specular = 0.3f;
        p.shininess = 10;
        for (int a = 0; a < 180; a += 20) {
            vp_stats st;
            size_t sh[3];
            /* rays across the cut axis: the base view looks along z;
             * a y or z cut turns about its own axis, an x cut about x */
            vp_view_identity(p.view);
            if (cut == 2)
                vp_view_rotate(p.view, 0, 90);
            vp_view_rotate(p.view, cut == 2 ? 1 : cut, a + 5);
            for (int q = 0; q < 3; q++) {
                ok &= vp_params_set(ctx[q], &p) == 0 &&
                      vp_render(ctx[q], img[0]) == 0;
                vp_stats_get(ctx[q], &st);
                sh[q] = st.shaded_voxels;
                if (q == 0)
                    continue;
                ok &= vp_params_set(ref[q - 1], &p) == 0 &&
                      vp_render(ref[q - 1], img[1]) == 0;
                same &= memcmp(img[0], img[1],
                               (size_t)W * H * 4 * sizeof(float)) == 0;
            }
            ok &= sh[0] > 1000;
            if (sh[0] && (double)(sh[1] + sh[2]) / sh[0] > worst)
                worst = (double)(sh[1] + sh[2]) / sh[0];
            views++;
        }
        tap_ok(ok && worst <= 1.06,
               "%s, cut along axis %d, %d views about it: the bricks shade "
               "at most 1.06x the whole volume's voxels (worst %.3f)",
               mode ? "octree" : "classified", cut, views, worst);
        tap_ok(ok && same,
               "%s, cut along axis %d: each brick's image equals that of "
               "the brick with skipping off, bit for bit",
               mode ? "octree" : "classified", cut);
        for (int q = 0; q < 3; q++)
            vp_context_free(ctx[q]);
        for (int q = 0; q < 2; q++)
            vp_context_free(ref[q]);
        for (int q = 0; q < 5; q++)
            free(box[q]);
    }
    for (int s = 0; s < 2; s++)
        free(img[s]);
    free(vol);
    return tap_done();
}
