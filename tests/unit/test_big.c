/*
 * test_big.c: the renderer on a volume of more than 2^31 voxels
 * (1300^3 = 2.197e9, 8-bit), where any int-sized voxel index or offset
 * would wrap.  Two opaque cubes, one in the first slices and one past
 * byte offset 2^31, rendered unshaded along z on the classified path;
 * the reference is the same scene at a tenth of the size (130^3, where
 * nothing can overflow) rendered to the same image size: the images must
 * agree, and each cube must be where the small render puts it.
 *
 * The volume is calloc'd (2.2 GB, mostly untouched zero pages); when the
 * allocation fails the checks are skipped with the reason.  Set
 * VP_TEST_BIG=0 to skip on purpose.
 */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "tap.h"
#include "vp.h"

#define IMG 260

/* cube [c0, c1) in x and y, [z0, z1) in z, all in units of n / 130 */
typedef struct cube { size_t c0, c1, z0, z1; } cube;
static const cube cubes[2] = {
    { 10, 20, 1, 3 },       /* first slices */
    { 100, 110, 127, 129 }, /* past 2^31 bytes in the big volume */
};

static uint8_t *make_volume(size_t n)
{
    size_t f = n / 130;
    uint8_t *v = calloc(n * n, n);
    if (!v)
        return NULL;
    for (int c = 0; c < 2; c++)
        for (size_t z = cubes[c].z0 * f; z < cubes[c].z1 * f; z++)
            for (size_t y = cubes[c].c0 * f; y < cubes[c].c1 * f; y++)
                memset(&v[(z * n + y) * n + cubes[c].c0 * f], 255,
                       (cubes[c].c1 - cubes[c].c0) * f);
    return v;
}

static int render(const uint8_t *vol, size_t n, float *out, char *err,
                  size_t errlen)
{
    vp_context *ctx = vp_context_new();
    vp_brick b;
    vp_params p;
    int rc;
    memset(&b, 0, sizeof b);
    for (int d = 0; d < 3; d++)
        b.dim[d] = b.hi[d] = b.ghi[d] = n;
    vp_params_default(&p);
    p.opacity_scalar.n = 3;
    p.opacity_scalar.x[0] = 0;
    p.opacity_scalar.y[0] = 0;
    p.opacity_scalar.x[1] = 128;
    p.opacity_scalar.y[1] = 0;
    p.opacity_scalar.x[2] = 255;
    p.opacity_scalar.y[2] = 1;
    p.width = p.height = IMG;
    p.mode = VP_MODE_CLASSIFIED;
    rc = vp_volume_set(ctx, &b, VP_TYPE_UINT8, vol);
    /* one view: classifying the other two axes of 2.2e9 voxels would
     * triple the test's time and test nothing more */
    vp_classify_axes_set(ctx, 0);
    if (!rc)
        rc = vp_params_set(ctx, &p);
    if (!rc)
        rc = vp_render(ctx, out);
    snprintf(err, errlen, "%s", rc ? vp_error(ctx) : "");
    vp_context_free(ctx);
    return rc;
}

/* alpha-weighted centroid of the pixels of image im within radius 30 of
 * (cx, cy), and their alpha sum */
static double blob(const float *im, double cx, double cy, double *mx,
                   double *my)
{
    double s = 0, sx = 0, sy = 0;
    for (int y = 0; y < IMG; y++)
        for (int x = 0; x < IMG; x++) {
            double a = im[((size_t)y * IMG + x) * 4 + 3];
            if (hypot(x + 0.5 - cx, y + 0.5 - cy) > 30)
                continue;
            s += a;
            sx += a * (x + 0.5);
            sy += a * (y + 0.5);
        }
    *mx = s > 0 ? sx / s : -1;
    *my = s > 0 ? sy / s : -1;
    return s;
}

int main(void)
{
    const size_t nb = 1300, ns = 130;
    const char *e = getenv("VP_TEST_BIG");
    float *big = malloc(sizeof(float) * IMG * IMG * 4);
    float *small = malloc(sizeof(float) * IMG * IMG * 4);
    uint8_t *vs = make_volume(ns), *vb = NULL;
    char err[256];
    double dsum = 0, dmax = 0;
    if (!big || !small || !vs) {
        tap_ok(0, "allocate the small scene");
        return tap_done();
    }
    tap_ok(render(vs, ns, small, err, sizeof err) == VP_OK,
           "small reference (130^3) renders %s", err);
    if (e && !strcmp(e, "0")) {
        tap_skip_one("VP_TEST_BIG=0", "render a 1300^3 volume");
        return tap_done();
    }
    tap_ok(nb * nb * nb > ((size_t)1 << 31), "1300^3 = %zu voxels > 2^31",
           nb * nb * nb);
    vb = make_volume(nb);
    if (!vb) {
        tap_skip_one("cannot allocate 2.2 GB", "render a 1300^3 volume");
        return tap_done();
    }
    tap_ok(render(vb, nb, big, err, sizeof err) == VP_OK,
           "1300^3 classified renders %s", err);
    free(vb);
    for (size_t i = 0; i < (size_t)IMG * IMG * 4; i++) {
        double d = fabs(big[i] - small[i]);
        dsum += d;
        if (d > dmax)
            dmax = d;
    }
    /* the cube edges fall on different voxel grids (1 vs 10 voxels per
     * cube unit), so edge pixels differ by up to about one bilinear
     * weight; the bulk must agree */
    tap_ok(dsum / (IMG * IMG * 4) < 0.01,
           "1300^3 vs 130^3 image: mean abs difference %.5f < 0.01 (max %.3f)",
           dsum / (IMG * IMG * 4), dmax);
    for (int c = 0; c < 2; c++) {
        /* where the small render puts the cube */
        double cx = (cubes[c].c0 + cubes[c].c1) * 0.5 * IMG / 130.0;
        double sx, sy, bx, by, as, ab;
        as = blob(small, cx, cx, &sx, &sy);
        if (as < 1)     /* y may run the other way in the image */
            as = blob(small, cx, IMG - cx, &sx, &sy);
        ab = blob(big, sx, sy, &bx, &by);
        tap_ok(as > 300 && fabs(ab - as) < 0.02 * as,
               "cube %d (%s): alpha %.1f vs %.1f in the small render", c,
               c ? "past 2^31 bytes" : "first slices", ab, as);
        tap_ok(hypot(bx - sx, by - sy) < 0.25,
               "cube %d: at (%.2f, %.2f), small render (%.2f, %.2f)", c,
               bx, by, sx, sy);
    }
    free(big);
    free(small);
    free(vs);
    return tap_done();
}
