/*
 * test_hard.c: hard cases for OUR shear-warp renderer (volpack/vp.h,
 * Lacroute & Levoy 1994), held against the reference ray caster
 * (tests/ref/ref.h), closed forms, or itself.  Every check states its
 * bound and why.
 *
 * Two tolerances recur:
 *  - ALIGNED: a cubic volume of N voxels in an N x N image at zoom 1,
 *    viewed along a principal axis.  Pixel centres then fall exactly on
 *    voxel centres, a shear-warp renderer samples every voxel centre at
 *    slice spacing 1 with no resampling (the warp is the identity), and
 *    the reference at step 1 samples exactly the same points (its
 *    midpoints from the cell-box face are the voxel centres).  Both
 *    compute the same sum; only float rounding separates them:
 *    N slices * a few ulp < 1e-5.  We allow TOL_ALIGNED = 1e-4.
 *  - GENERIC: for an oblique view the renderers differ by design
 *    (pre-classified bilinear slices and a warp against post-classified
 *    trilinear rays).  We measure that difference once on a plain view
 *    (the baseline) and require hard cases (odd image sizes, zooms,
 *    switch angles) to be no worse than 2x the baseline RMSE + 1e-3
 *    (and 1.5x its max + 1e-3 for single pixels): the hard case must not
 *    cost accuracy.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "ref.h"
#include "tap.h"
#include "vp.h"

#define TOL_ALIGNED 1e-4

static double base_rmse = -1, base_max = -1;

/* ---- helpers ---- */

/* Render with our renderer; msg gets vp_error() on failure. */
static int our_render(float *out, const vp_params *p, const void *vox,
                      int type, const size_t dim[3], char *msg, size_t len)
{
    vp_context *ctx = vp_context_new();
    vp_brick b;
    int rc, a;

    msg[0] = '\0';
    if (!ctx) {
        snprintf(msg, len, "vp_context_new failed");
        return VP_ERR_NOMEM;
    }
    memset(&b, 0, sizeof b);
    for (a = 0; a < 3; a++) {
        b.dim[a] = b.hi[a] = b.ghi[a] = dim[a];
    }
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

static float *fimg(const vp_params *p)
{
    return calloc((size_t)p->width * p->height * 4, sizeof(float));
}

static double *dimg(const vp_params *p)
{
    return calloc((size_t)p->width * p->height * 4, sizeof(double));
}

/* RMSE and max abs of two float images of n pixels. */
static void diff_ff(const float *a, const float *b, size_t n, double *rmse,
                    double *mx)
{
    double se = 0, m = 0;
    size_t i;
    for (i = 0; i < n * 4; i++) {
        double d = fabs((double)a[i] - b[i]);
        if (!(d == d))
            d = 1;
        se += d * d;
        if (d > m)
            m = d;
    }
    *rmse = sqrt(se / (double)(n * 4));
    *mx = m;
}

/* Count non-finite values. */
static size_t nonfinite(const float *a, size_t n)
{
    size_t i, c = 0;
    for (i = 0; i < n * 4; i++)
        if (!isfinite(a[i]))
            c++;
    return c;
}

/* Check every pixel is a valid premultiplied colour: 0 <= A <= 1 and
 * 0 <= C <= cmax * A (cmax: the brightest colour the model allows).
 * Returns the number of violations beyond eps. */
static size_t bad_pixels(const float *a, size_t n, double cmax, double eps)
{
    size_t i, bad = 0;
    int c;
    for (i = 0; i < n; i++) {
        const float *px = a + i * 4;
        if (!(px[3] >= -eps && px[3] <= 1 + eps)) {
            bad++;
            continue;
        }
        for (c = 0; c < 3; c++)
            if (!(px[c] >= -eps && px[c] <= cmax * px[3] + eps)) {
                bad++;
                break;
            }
    }
    return bad;
}

/* Parameters: unshaded, opacity 0 up to 40 then linear to 0.6 at 255
 * (scaled by vs for other value ranges), colour blue -> orange. */
static void params_blob(vp_params *p, int w, int h, double vs)
{
    vp_params_default(p);
    p->opacity_scalar.n = 3;
    p->opacity_scalar.x[0] = 0;
    p->opacity_scalar.y[0] = 0;
    p->opacity_scalar.x[1] = (float)(40 * vs);
    p->opacity_scalar.y[1] = 0;
    p->opacity_scalar.x[2] = (float)(255 * vs);
    p->opacity_scalar.y[2] = 0.6f;
    p->color.n = 2;
    p->color.x[0] = 0;
    p->color.x[1] = (float)(255 * vs);
    p->color.rgb[0][0] = 0.2f;
    p->color.rgb[0][1] = 0.4f;
    p->color.rgb[0][2] = 1.0f;
    p->color.rgb[1][0] = 1.0f;
    p->color.rgb[1][1] = 0.5f;
    p->color.rgb[1][2] = 0.1f;
    p->min_opacity = 0;
    p->max_ray_opacity = 1;
    p->shading = 0;
    p->width = w;
    p->height = h;
}

/* Smooth asymmetric test field in 0..255 at voxel (x, y, z) of an n^3
 * grid: two Gaussian blobs off centre plus a gentle ramp in z, so that a
 * flipped or mirrored image would not match. */
static double blob_value(double x, double y, double z, double n)
{
    double u = x / (n - 1), v = y / (n - 1), w = z / (n - 1);
    double g1 = exp(-((u - 0.35) * (u - 0.35) + (v - 0.6) * (v - 0.6) +
                      (w - 0.45) * (w - 0.45)) / 0.03);
    double g2 = exp(-((u - 0.7) * (u - 0.7) + (v - 0.3) * (v - 0.3) +
                      (w - 0.65) * (w - 0.65)) / 0.015);
    double f = 230 * g1 + 180 * g2 + 30 * w;
    return f > 255 ? 255 : f;
}

/* Fill an n^3 volume of the given type with blob_value * scale. */
static void *make_blob(size_t n, int type, double scale)
{
    size_t x, y, z, i = 0;
    void *v = malloc(n * n * n * vp_type_size(type));
    if (!v)
        return NULL;
    for (z = 0; z < n; z++)
        for (y = 0; y < n; y++)
            for (x = 0; x < n; x++, i++) {
                double f = blob_value((double)x, (double)y, (double)z,
                                      (double)n) * scale;
                if (type == VP_TYPE_UINT8)
                    ((uint8_t *)v)[i] = (uint8_t)lround(f);
                else if (type == VP_TYPE_UINT16)
                    ((uint16_t *)v)[i] = (uint16_t)lround(f);
                else
                    ((float *)v)[i] = (float)f;
            }
    return v;
}

static void *make_const(const size_t dim[3], int type, double val)
{
    size_t n = dim[0] * dim[1] * dim[2], i;
    void *v = malloc(n * vp_type_size(type));
    if (!v)
        return NULL;
    for (i = 0; i < n; i++) {
        if (type == VP_TYPE_UINT8)
            ((uint8_t *)v)[i] = (uint8_t)val;
        else if (type == VP_TYPE_UINT16)
            ((uint16_t *)v)[i] = (uint16_t)val;
        else
            ((float *)v)[i] = (float)val;
    }
    return v;
}

/* Our image against the reference at the given step: rmse and max. */
static int vs_ref(const vp_params *p, const void *vox, int type,
                  const size_t dim[3], double step, const char *name,
                  double *rmse, double *mx)
{
    float *a = fimg(p);
    double *r = dimg(p);
    char msg[512];
    int rc = -1;

    if (!a || !r) {
        tap_ok(0, "%s: out of memory", name);
        goto out_free;
    }
    rc = our_render(a, p, vox, type, dim, msg, sizeof msg);
    if (!tap_ok(rc == 0, "%s: our renderer succeeds (%s)", name,
                rc ? msg : "ok"))
        goto out_free;
    rc = ref_render(r, p, vox, type, dim, step, msg, sizeof msg);
    if (!tap_ok(rc == 0, "%s: reference succeeds (%s)", name,
                rc ? msg : "ok"))
        goto out_free;
    if (ref_image_compare(a, r, (size_t)p->width * p->height, rmse, mx,
                          NULL) != 0)
        *rmse = *mx = 1;
out_free:
    free(a);
    free(r);
    return rc;
}

/* ---- 1. axis-aligned views along each positive and negative axis ---- */
static void test_axis_views(void)
{
    const size_t n = 24, dim[3] = {24, 24, 24};
    uint8_t *vol = make_blob(n, VP_TYPE_UINT8, 1);
    static const struct {
        const char *name;
        int axis;
        double deg;
    } views[6] = {{"-z (identity)", 1, 0}, {"+z", 1, 180},
                  {"+x", 1, 90}, {"-x", 1, -90},
                  {"+y", 0, 90}, {"-y", 0, -90}};
    vp_params p;
    int v;

    params_blob(&p, (int)n, (int)n, 1);
    for (v = 0; v < 6; v++) {
        double rm1, mx1, rmf, mxf;
        float *a = fimg(&p);
        double *r1 = dimg(&p), *rf = dimg(&p);
        char msg[512];
        float *tmp;
        size_t i, np = n * n;
        ref_identity(p.view);
        ref_rotate(p.view, views[v].axis, views[v].deg);
        if (vs_ref(&p, vol, VP_TYPE_UINT8, dim, 1.0, views[v].name, &rm1,
                   &mx1) == 0)
            /* see TOL_ALIGNED at the top */
            tap_ok(mx1 <= TOL_ALIGNED, "axis view looking %s: max |ours - "
                   "ref(step 1)| %.3g <= %.0e (rmse %.3g)", views[v].name,
                   mx1, TOL_ALIGNED, rm1);
        /* against the fine reference: ours may be no farther from it
         * than the reference's own step-1 result is (+ the aligned
         * tolerance), since both take the same samples */
        if (a && r1 && rf &&
            our_render(a, &p, vol, VP_TYPE_UINT8, dim, msg, sizeof msg) == 0 &&
            ref_render(r1, &p, vol, VP_TYPE_UINT8, dim, 1.0, msg,
                       sizeof msg) == 0 &&
            ref_render(rf, &p, vol, VP_TYPE_UINT8, dim, 0.125, msg,
                       sizeof msg) == 0) {
            tmp = malloc(np * 4 * sizeof *tmp);
            for (i = 0; tmp && i < np * 4; i++)
                tmp[i] = (float)r1[i];
            ref_image_compare(a, rf, np, &rmf, &mxf, NULL);
            if (tmp) {
                double rr, rx;
                ref_image_compare(tmp, rf, np, &rr, &rx, NULL);
                tap_ok(rmf <= rr + TOL_ALIGNED, "axis view looking %s: "
                       "rmse vs ref(step 1/8) %.3g <= ref(1)'s %.3g + %.0e",
                       views[v].name, rmf, rr, TOL_ALIGNED);
            }
            free(tmp);
        }
        free(a);
        free(r1);
        free(rf);
    }
    free(vol);
}

/* ---- 2. generic baseline, and views at the 45-degree axis switch ---- */
static void test_switch(void)
{
    const size_t dim[3] = {24, 24, 24};
    uint8_t *vol = make_blob(24, VP_TYPE_UINT8, 1);
    const double eps = 1e-6;
    vp_params p;
    float *im[4];
    char msg[512];
    double rm, mx, rstep, mstep;
    int i, ok = 1;

    params_blob(&p, 48, 48, 1);
    /* baseline: a plain oblique view */
    ref_rotate(p.view, 1, 30);
    ref_rotate(p.view, 0, 20);
    if (vs_ref(&p, vol, VP_TYPE_UINT8, dim, 0.25, "baseline view (y 30, "
               "x 20)", &rm, &mx) == 0) {
        base_rmse = rm;
        base_max = mx;
        tap_diag("generic baseline: rmse %.4g max %.4g vs ref(step 1/4)",
                 rm, mx);
        /* a sanity bound on the baseline itself: different sampling
         * schemes of the same smooth field should agree to 0.03 RMSE */
        tap_ok(rm < 0.03, "baseline rmse %.4g < 0.03", rm);
    }
    /* views around y = 45: 30, 31 (a 1-degree step elsewhere), then
     * 45 - eps, 45 + eps */
    {
        const double ang[4] = {30, 31, 45 - eps, 45 + eps};
        for (i = 0; i < 4; i++) {
            ref_identity(p.view);
            ref_rotate(p.view, 1, ang[i]);
            im[i] = fimg(&p);
            if (!im[i] || our_render(im[i], &p, vol, VP_TYPE_UINT8, dim, msg,
                                     sizeof msg) != 0) {
                tap_ok(0, "switch: render at y %.7f fails: %s", ang[i], msg);
                ok = 0;
            }
        }
    }
    if (ok) {
        diff_ff(im[0], im[1], 48 * 48, &rstep, &mstep);
        diff_ff(im[2], im[3], 48 * 48, &rm, &mx);
        /* crossing the switch changes the principal axis and so the
         * sampling pattern; the jump must stay below what a 1-degree
         * rotation changes elsewhere, or an animation would flicker */
        tap_ok(rm <= rstep, "45-degree switch (y 45 -+ 1e-6): rmse jump "
               "%.4g <= 1-degree step elsewhere %.4g (max %.4g vs %.4g)",
               rm, rstep, mx, mstep);
    }
    for (i = 0; i < 4; i++)
        free(im[i]);
    /* accuracy on, and just around, the switch: a view on a tie must be
     * as good as any (GENERIC bound) */
    {
        static const struct {
            double y, x;
            const char *name;
        } tie[5] = {{45, 0, "y 45 exactly"},
                    {45 - 1e-6, 0, "y 45-1e-6"},
                    {45 + 1e-6, 0, "y 45+1e-6"},
                    {45, 35.264389682754654, "(1,1,1) three-axis tie"},
                    {45 + 1e-6, 35.264389682754654 - 1e-6,
                     "(1,1,1) tie + 1e-6"}};
        for (i = 0; i < 5; i++) {
            ref_identity(p.view);
            ref_rotate(p.view, 1, tie[i].y);
            ref_rotate(p.view, 0, tie[i].x);
            if (vs_ref(&p, vol, VP_TYPE_UINT8, dim, 0.25, tie[i].name, &rm,
                       &mx) == 0 && base_rmse >= 0)
                tap_ok(rm <= 2 * base_rmse + 1e-3, "view %s: rmse vs ref "
                       "%.4g <= 2*baseline + 1e-3 = %.4g", tie[i].name, rm,
                       2 * base_rmse + 1e-3);
        }
    }
    free(vol);
}

/* ---- 3. accumulation over 4096 slices ---- */
static void test_accumulation(void)
{
    const size_t dim[3] = {4, 4, 4096};
    uint8_t *vol = make_const(dim, VP_TYPE_UINT8, 200);
    static const float as[2] = {1e-4f, 0.9999f};
    vp_params p;
    float img[4 * 4 * 4];
    char msg[512];
    int k;

    for (k = 0; k < 2; k++) {
        double a = as[k], expect = -expm1(4096 * log1p(-a)), worst = 0;
        int rc, i, c;
        vp_params_default(&p);
        p.opacity_scalar.n = 2;
        p.opacity_scalar.x[0] = 0;
        p.opacity_scalar.y[0] = as[k];
        p.opacity_scalar.x[1] = 255;
        p.opacity_scalar.y[1] = as[k];
        p.width = p.height = 4;
        /* the 4-voxel cross-section fills the 4x4 image: pixel = voxel */
        p.zoom = 1024;
        rc = our_render(img, &p, vol, VP_TYPE_UINT8, dim, msg, sizeof msg);
        if (!tap_ok(rc == 0, "4096 slices of opacity %g: renders (%s)", a,
                    rc ? msg : "ok"))
            continue;
        for (i = 0; i < 16; i++) {
            double e = fabs(img[i * 4 + 3] - expect);
            for (c = 0; c < 3; c++)     /* white: C must equal A */
                if (fabs(img[i * 4 + c] - img[i * 4 + 3]) > e)
                    e = fabs(img[i * 4 + c] - img[i * 4 + 3]);
            if (img[i * 4 + 3] > 1 + 1e-6 || !isfinite(img[i * 4 + 3]))
                e = 1;
            if (e > worst)
                worst = e;
        }
        /* float accumulation of n terms: at most n * 2^-24 = 2.4e-4 of
         * rounding drift in the worst case (it is usually far smaller) */
        tap_ok(worst <= 4096 * pow(2, -24), "4096 slices of opacity %g: "
               "alpha %.7f vs 1-(1-a)^4096 = %.7f, max |err| %.3g <= "
               "4096*2^-24", a, (double)img[5 * 4 + 3], expect, worst);
    }
    free(vol);
}

/* ---- 4. an opaque front slab hides everything behind it ---- */
static void test_opaque_front(void)
{
    const size_t dim[3] = {16, 16, 16};
    uint8_t *vol = malloc(16 * 16 * 16);
    vp_params p;
    int v;
    size_t i;

    /* front half (z >= 8, toward the viewer at the identity view):
     * value 255, green; back half: value 100, red; both opaque */
    for (i = 0; i < 16 * 16 * 16; i++)
        vol[i] = (i / 256 >= 8) ? 255 : 100;
    vp_params_default(&p);
    p.opacity_scalar.n = 2;
    p.opacity_scalar.x[0] = 0;
    p.opacity_scalar.y[0] = 1;
    p.opacity_scalar.x[1] = 255;
    p.opacity_scalar.y[1] = 1;
    p.color.n = 3;
    p.color.x[0] = 0;
    p.color.x[1] = 100;
    p.color.x[2] = 255;
    p.color.rgb[0][0] = p.color.rgb[1][0] = 1;
    p.color.rgb[2][1] = 1;
    p.width = p.height = 16;
    for (v = 0; v < 2; v++) {
        float *a = fimg(&p);
        double *r = dimg(&p), worst = 0;
        char msg[512];
        int rc, x, y, counted = 0;
        if (v == 1) {
            p.width = p.height = 16;
            ref_rotate(p.view, 1, 30);
            ref_rotate(p.view, 0, 20);
        }
        rc = our_render(a, &p, vol, VP_TYPE_UINT8, dim, msg, sizeof msg);
        if (rc == 0)
            rc = ref_render(r, &p, vol, VP_TYPE_UINT8, dim, 0.25, msg,
                            sizeof msg);
        if (!tap_ok(rc == 0, "opaque front slab view %d renders (%s)", v,
                    rc ? msg : "ok")) {
            free(a);
            free(r);
            continue;
        }
        /* pixels whose ray, and whose neighbours' rays, enter through the
         * front slab (the reference shows no red there and is opaque):
         * the red behind must contribute exactly nothing, since after
         * an opacity-1 sample the remaining transparency is 0 */
        for (y = 1; y < 15; y++)
            for (x = 1; x < 15; x++) {
                int dx, dy, inner = 1;
                for (dy = -1; dy <= 1; dy++)
                    for (dx = -1; dx <= 1; dx++) {
                        const double *q = r + ((y + dy) * 16 + x + dx) * 4;
                        if (q[0] != 0 || q[3] < 1)
                            inner = 0;
                    }
                if (!inner)
                    continue;
                counted++;
                if (fabs(a[(y * 16 + x) * 4 + 0]) > worst)
                    worst = fabs(a[(y * 16 + x) * 4 + 0]);
                if (!isfinite(a[(y * 16 + x) * 4 + 0]))
                    worst = 1;
            }
        tap_ok(counted > 20 && worst <= 1e-6, "opaque front slab view %d: "
               "red leaking through %.3g <= 1e-6 on %d covered pixels", v,
               worst, counted);
        free(a);
        free(r);
    }
    free(vol);
}

/* ---- 5. flat regions and a constant volume: shading stays defined ---- */
static void test_flat(void)
{
    const size_t dim[3] = {8, 8, 8};
    uint8_t *cvol = make_const(dim, VP_TYPE_UINT8, 100);
    uint8_t *half = malloc(8 * 8 * 8);
    vp_params p;
    float img[17 * 17 * 4];
    char msg[512];
    double A = -expm1(8 * log1p(-(double)0.3f)), cmax;
    int rc, k;
    size_t i;

    /* half: a plateau (x < 4, value 150) and a ramp (x >= 4) */
    for (i = 0; i < 512; i++)
        half[i] = (uint8_t)((i % 8) < 4 ? 150 : 150 + 20 * (i % 8 - 3));
    vp_params_default(&p);
    p.opacity_scalar.n = 2;
    p.opacity_scalar.x[0] = 0;
    p.opacity_scalar.y[0] = 0.3f;
    p.opacity_scalar.x[1] = 255;
    p.opacity_scalar.y[1] = 0.3f;
    p.opacity_gradient.n = 2;        /* defined at gradient 0 */
    p.opacity_gradient.x[0] = 0;
    p.opacity_gradient.y[0] = 1;
    p.opacity_gradient.x[1] = 221;
    p.opacity_gradient.y[1] = 1;
    p.shading = 1;
    p.ambient = 0.2f;
    p.diffuse = 0.5f;
    p.specular = 0.3f;
    p.shininess = 10;
    p.width = p.height = 17;
    cmax = p.ambient + p.diffuse + p.specular;
    for (k = 0; k < 2; k++) {
        rc = our_render(img, &p, k ? (void *)half : (void *)cvol,
                        VP_TYPE_UINT8, dim, msg, sizeof msg);
        if (!tap_ok(rc == 0, "%s volume, shaded: renders (%s)",
                    k ? "half-flat" : "constant", rc ? msg : "ok"))
            continue;
        tap_ok(nonfinite(img, 17 * 17) == 0, "%s volume, shaded: no NaN/Inf",
               k ? "half-flat" : "constant");
        /* the lighting model cannot exceed ambient+diffuse+specular for
         * white lights and colours */
        tap_ok(bad_pixels(img, 17 * 17, cmax, 1e-5) == 0, "%s volume: every "
               "pixel 0 <= C <= (ka+kd+ks) A, 0 <= A <= 1",
               k ? "half-flat" : "constant");
        if (k == 0) {
            /* centre pixel: 8 voxels of opacity 0.3 on the ray */
            tap_ok(fabs(img[(8 * 17 + 8) * 4 + 3] - A) <= 1e-5, "constant "
                   "volume: centre alpha %.6f = 1-(0.7)^8 = %.6f (1e-5)",
                   (double)img[(8 * 17 + 8) * 4 + 3], A);
            tap_diag("constant volume: centre colour %.6f (reference model: "
                     "ambient only, %.6f)", (double)img[(8 * 17 + 8) * 4],
                     p.ambient * A);
        }
    }
    free(cvol);
    free(half);
}

/* ---- 6. uint16 over the full range ---- */
static void test_uint16(void)
{
    const size_t dim[3] = {24, 24, 24};
    uint16_t *v16 = make_blob(24, VP_TYPE_UINT16, 257);
    uint16_t *vmax;
    vp_params p;
    double rm, mx;
    float img[9 * 9 * 4];
    char msg[512];
    int rc;

    params_blob(&p, 24, 24, 257);
    if (vs_ref(&p, v16, VP_TYPE_UINT16, dim, 1.0, "uint16 0..65535 aligned",
               &rm, &mx) == 0)
        tap_ok(mx <= TOL_ALIGNED, "uint16 full range, aligned view: max "
               "|ours - ref(1)| %.3g <= %.0e", mx, TOL_ALIGNED);
    /* the top value itself classifies (no overflow at 65535) */
    {
        const size_t d2[3] = {6, 6, 6};
        double A = -expm1(6 * log1p(-0.5));
        vmax = make_const(d2, VP_TYPE_UINT16, 65535);
        vp_params_default(&p);
        p.opacity_scalar.n = 2;
        p.opacity_scalar.x[0] = 0;
        p.opacity_scalar.y[0] = 0;
        p.opacity_scalar.x[1] = 65535;
        p.opacity_scalar.y[1] = 0.5f;
        p.width = p.height = 9;
        rc = our_render(img, &p, vmax, VP_TYPE_UINT16, d2, msg, sizeof msg);
        tap_ok(rc == 0 && fabs(img[(4 * 9 + 4) * 4 + 3] - A) <= 1e-5,
               "uint16 constant 65535: centre alpha %.6f = 1-0.5^6 = %.6f "
               "(%s)", rc ? -1.0 : (double)img[(4 * 9 + 4) * 4 + 3], A,
               rc ? msg : "ok");
        free(vmax);
    }
    free(v16);
}

/* ---- 7. float32 with huge and tiny magnitudes ---- */
static void test_float_range(void)
{
    const size_t dim[3] = {20, 20, 20};
    static const double scales[3] = {1, 1e30, 1e-30};
    float *im[3] = {NULL, NULL, NULL};
    vp_params p;
    char msg[512];
    int k;

    for (k = 0; k < 3; k++) {
        float *vol = make_blob(20, VP_TYPE_FLOAT32, scales[k]);
        int rc;
        params_blob(&p, 32, 32, scales[k]);
        p.shading = 1;
        p.ambient = 0.15f;
        p.diffuse = 0.6f;
        p.specular = 0.3f;
        p.shininess = 12;
        p.opacity_gradient.n = 2;
        p.opacity_gradient.x[0] = 0;
        p.opacity_gradient.y[0] = 0.2f;
        p.opacity_gradient.x[1] = (float)(30 * scales[k]);
        p.opacity_gradient.y[1] = 1;
        ref_rotate(p.view, 1, 25);
        ref_rotate(p.view, 0, -15);
        im[k] = fimg(&p);
        rc = our_render(im[k], &p, vol, VP_TYPE_FLOAT32, dim, msg,
                        sizeof msg);
        tap_ok(rc == 0, "float32 values x %g: renders (%s)", scales[k],
               rc ? msg : "ok");
        if (rc == 0)
            tap_ok(nonfinite(im[k], 32 * 32) == 0, "float32 values x %g: "
                   "no NaN/Inf (gradient magnitudes near %g)", scales[k],
                   30 * scales[k]);
        free(vol);
    }
    for (k = 1; k < 3; k++) {
        double rm, mx;
        diff_ff(im[0], im[k], 32 * 32, &rm, &mx);
        /* scaling data and every ramp by the same power of ten changes
         * nothing in exact arithmetic; float keeps ~1e-7 relative in the
         * ramp arguments, so 1e-4 absolute is generous */
        tap_ok(mx <= 1e-4, "float32 x %g matches x 1: max |diff| %.3g <= "
               "1e-4", scales[k], mx);
    }
    for (k = 0; k < 3; k++)
        free(im[k]);
}

/* ---- 8. degenerate volume shapes ---- */
static void test_shapes(void)
{
    static const size_t shapes[5][3] = {{1, 1, 1}, {1, 1, 9}, {9, 1, 1},
                                        {2, 2, 2}, {1024, 16, 16}};
    const double a = (double)0.3f;
    vp_params p;
    float img[33 * 33 * 4];
    char msg[512];
    int s, v;

    vp_params_default(&p);
    p.opacity_scalar.n = 2;
    p.opacity_scalar.x[0] = 0;
    p.opacity_scalar.y[0] = 0;
    p.opacity_scalar.x[1] = 200;
    p.opacity_scalar.y[1] = 0.3f;
    p.width = p.height = 33;
    for (s = 0; s < 5; s++) {
        const size_t *d = shapes[s];
        uint8_t *vol = make_const(d, VP_TYPE_UINT8, 200);
        for (v = 0; v < 2; v++) {
            int rc;
            ref_identity(p.view);
            if (v) {
                ref_rotate(p.view, 1, 30);
                ref_rotate(p.view, 0, 20);
            }
            rc = our_render(img, &p, vol, VP_TYPE_UINT8, d, msg, sizeof msg);
            if (!tap_ok(rc == 0, "shape %zux%zux%zu %s view: renders (%s)",
                        d[0], d[1], d[2], v ? "oblique" : "identity",
                        rc ? msg : "ok"))
                continue;
            tap_ok(nonfinite(img, 33 * 33) == 0 &&
                   bad_pixels(img, 33 * 33, 1, 1e-6) == 0, "shape "
                   "%zux%zux%zu %s view: finite, valid premultiplied pixels",
                   d[0], d[1], d[2], v ? "oblique" : "identity");
            if (!v) {
                /* the centre ray crosses dim z constant voxels (the odd
                 * image puts a pixel centre on the volume's centre, and
                 * a constant volume needs no interpolation) */
                double A = -expm1((double)d[2] * log1p(-a));
                tap_ok(fabs(img[(16 * 33 + 16) * 4 + 3] - A) <= 1e-4,
                       "shape %zux%zux%zu: centre alpha %.6f = 1-(1-a)^%zu "
                       "= %.6f (1e-4)", d[0], d[1], d[2],
                       (double)img[(16 * 33 + 16) * 4 + 3], d[2], A);
            }
        }
        free(vol);
    }
}

/* Reference value of one pixel of a large image, as a 1x1 image whose
 * single ray is that pixel's (ref.h: tx, ty in widths of the 1x1 image,
 * and the same eye units per pixel). */
static int ref_pixel(double out[4], const vp_params *p, const void *vox,
                     int type, const size_t dim[3], int col, int row,
                     double step)
{
    vp_params q = *p;
    char msg[256];
    int m = p->width < p->height ? p->width : p->height;
    q.zoom = p->zoom * m;
    q.width = q.height = 1;
    q.tx = -(col + 0.5 - p->width / 2.0 - p->tx * p->width);
    q.ty = row + 0.5 - p->height / 2.0 + p->ty * p->width;
    return ref_render(out, &q, vox, type, dim, step, msg, sizeof msg);
}

/* ---- 9. image sizes, 10. zoom extremes, 11. out of view ---- */
static void test_images(void)
{
    const size_t dim[3] = {16, 16, 16};
    uint8_t *vol = make_blob(16, VP_TYPE_UINT8, 1);
    static const int sizes[4][2] = {{1, 1}, {1, 37}, {37, 1}, {33, 17}};
    vp_params p;
    double rm, mx;
    int s;

    if (base_rmse < 0) {
        tap_skip_one("no baseline (switch test failed)", "image sizes");
        free(vol);
        return;
    }
    params_blob(&p, 64, 64, 1);
    ref_rotate(p.view, 1, 20);
    ref_rotate(p.view, 0, 10);
    for (s = 0; s < 4; s++) {
        char name[64];
        p.width = sizes[s][0];
        p.height = sizes[s][1];
        snprintf(name, sizeof name, "image %dx%d", p.width, p.height);
        if (vs_ref(&p, vol, VP_TYPE_UINT8, dim, 0.25, name, &rm, &mx) == 0)
            tap_ok(mx <= 1.5 * base_max + 1e-3, "%s: max |ours - ref| %.4g "
                   "<= 1.5*baseline max + 1e-3 = %.4g", name, mx,
                   1.5 * base_max + 1e-3);
    }
    /* 4096 x 4096: checked on a grid of pixels against the reference */
    {
        float *a;
        char msg[512];
        int rc, i, j, bad = 0;
        double worst = 0;
        p.width = p.height = 4096;
        a = fimg(&p);
        rc = a ? our_render(a, &p, vol, VP_TYPE_UINT8, dim, msg, sizeof msg)
               : VP_ERR_NOMEM;
        if (tap_ok(rc == 0, "image 4096x4096: renders (%s)",
                   rc ? msg : "ok")) {
            tap_ok(nonfinite(a, (size_t)4096 * 4096) == 0, "image 4096x4096: "
                   "no NaN/Inf");
            for (j = 0; j < 12; j++)
                for (i = 0; i < 12; i++) {
                    int col = 171 + i * 341, row = 205 + j * 341, c;
                    double r[4];
                    if (ref_pixel(r, &p, vol, VP_TYPE_UINT8, dim, col, row,
                                  0.25) != 0) {
                        bad++;
                        continue;
                    }
                    for (c = 0; c < 4; c++) {
                        double d = fabs(a[((size_t)row * 4096 + col) * 4 + c]
                                        - r[c]);
                        if (!(d <= worst))
                            worst = isfinite(d) ? d : 1;
                    }
                }
            tap_ok(bad == 0 && worst <= 1.5 * base_max + 1e-3, "image "
                   "4096x4096: 144 grid pixels, max |ours - ref| %.4g <= "
                   "%.4g", worst, 1.5 * base_max + 1e-3);
        }
        free(a);
    }
    /* the whole volume in one pixel: zoom 1/65 on a 65x65 image */
    {
        float a[65 * 65 * 4];
        double r[4];
        char msg[512];
        int rc, i, outside = 0;
        p.width = p.height = 65;
        p.zoom = 1.0 / 65;
        rc = our_render(a, &p, vol, VP_TYPE_UINT8, dim, msg, sizeof msg);
        if (tap_ok(rc == 0, "zoom 1/65 (volume = 1 pixel): renders (%s)",
                   rc ? msg : "ok")) {
            double d = 0;
            int c;
            ref_pixel(r, &p, vol, VP_TYPE_UINT8, dim, 32, 32, 0.25);
            for (c = 0; c < 4; c++)
                if (fabs(a[(32 * 65 + 32) * 4 + c] - r[c]) > d)
                    d = fabs(a[(32 * 65 + 32) * 4 + c] - r[c]);
            for (i = 0; i < 65 * 65; i++)
                if (i != 32 * 65 + 32 && a[i * 4 + 3] != 0)
                    outside++;
            /* the other pixels' rays pass >= 1 world unit from the
             * centre, outside the unit cube's half-diagonal 0.87 */
            tap_ok(outside == 0, "zoom 1/65: all %d other pixels empty "
                   "(%d not)", 65 * 65 - 1, outside);
            tap_ok(d <= 1.5 * base_max + 1e-3, "zoom 1/65: the pixel "
                   "(alpha %.4f) vs ref (%.4f): %.4g <= %.4g",
                   (double)a[(32 * 65 + 32) * 4 + 3], r[3], d,
                   1.5 * base_max + 1e-3);
        }
    }
    /* far larger than the image: a quarter voxel across 64 pixels */
    p.width = p.height = 64;
    p.zoom = 64;
    if (vs_ref(&p, vol, VP_TYPE_UINT8, dim, 0.25, "zoom 64", &rm, &mx) == 0)
        tap_ok(rm <= 2 * base_rmse + 1e-3, "zoom 64: rmse vs ref %.4g <= "
               "2*baseline + 1e-3 = %.4g", rm, 2 * base_rmse + 1e-3);
    /* translated out of view */
    {
        static const double sh[3][2] = {{2, 0}, {0, -3}, {-1.5, 1.5}};
        float a[64 * 64 * 4];
        char msg[512];
        int k, rc, i, lit;
        p.zoom = 1;
        for (k = 0; k < 3; k++) {
            p.tx = sh[k][0];
            p.ty = sh[k][1];
            rc = our_render(a, &p, vol, VP_TYPE_UINT8, dim, msg, sizeof msg);
            for (i = 0, lit = 0; rc == 0 && i < 64 * 64 * 4; i++)
                if (a[i] != 0)
                    lit++;
            tap_ok(rc == 0 && lit == 0, "translated %g %g (out of view): "
                   "renders (%s), image empty (%d non-zero)", p.tx, p.ty,
                   rc ? msg : "ok", lit);
        }
        p.tx = p.ty = 0;
    }
    /* a visible shift on a non-square image: vp.h gives tx and ty in
     * image WIDTHS (ref.h), so on 48x32 a shift of 0.1 is 4.8 pixels
     * both ways; GENERIC bound */
    p.width = 48;
    p.height = 32;
    p.tx = 0.1;
    p.ty = 0.1;
    if (vs_ref(&p, vol, VP_TYPE_UINT8, dim, 0.25, "translate 0.1 0.1 on "
               "48x32", &rm, &mx) == 0)
        tap_ok(rm <= 2 * base_rmse + 1e-3, "translate 0.1 0.1 on 48x32 "
               "(shift in image widths): rmse vs ref %.4g <= %.4g", rm,
               2 * base_rmse + 1e-3);
    p.tx = p.ty = 0;
    free(vol);
}

/* ---- 12. shading extremes ---- */
static void test_shading_extremes(void)
{
    const size_t dim[3] = {20, 20, 20};
    uint8_t *vol = make_blob(20, VP_TYPE_UINT8, 1);
    static const struct {
        const char *name;
        float dir[3];
        float shin;
        int two;
    } cases[4] = {{"shininess 1000", {0.3f, 0.3f, 1}, 1000, 0},
                  {"light straight behind, one-sided", {0, 0, -1}, 10, 0},
                  {"light straight behind, two-sided", {0, 0, -1}, 10, 1},
                  {"light behind at 60 deg, one-sided", {0.8f, 0, -0.5f},
                   10, 0}};
    vp_params p;
    float img[40 * 40 * 4];
    char msg[512];
    int k, rc;

    for (k = 0; k < 4; k++) {
        double cmax;
        params_blob(&p, 40, 40, 1);
        p.color.n = 0;      /* white */
        p.shading = 1;
        p.ambient = 0.1f;
        p.diffuse = 0.5f;
        p.specular = 0.6f;
        p.shininess = cases[k].shin;
        p.two_sided = cases[k].two;
        p.nlights = 1;
        memcpy(p.lights[0].dir, cases[k].dir, sizeof p.lights[0].dir);
        p.lights[0].rgb[0] = p.lights[0].rgb[1] = p.lights[0].rgb[2] = 1;
        ref_rotate(p.view, 1, 35);
        ref_rotate(p.view, 0, 10);
        rc = our_render(img, &p, vol, VP_TYPE_UINT8, dim, msg, sizeof msg);
        if (!tap_ok(rc == 0, "%s: renders (%s)", cases[k].name,
                    rc ? msg : "ok"))
            continue;
        /* white light and colour: C <= (ka + kd + ks) A whatever N is */
        cmax = p.ambient + p.diffuse + p.specular;
        tap_ok(nonfinite(img, 40 * 40) == 0 &&
               bad_pixels(img, 40 * 40, cmax, 1e-5) == 0, "%s: finite, "
               "0 <= C <= (ka+kd+ks) A", cases[k].name);
        {
            double *r = malloc(sizeof *r * 40 * 40 * 4), rm, mx;
            if (r && ref_render(r, &p, vol, VP_TYPE_UINT8, dim, 0.25, msg,
                                sizeof msg) == 0) {
                ref_image_compare(img, r, 40 * 40, &rm, &mx, NULL);
                tap_diag("%s: rmse vs ref %.4g, max %.4g", cases[k].name,
                         rm, mx);
            }
            free(r);
        }
    }
    free(vol);
}

/* ---- 13. depth cueing: density 0 is a no-op, 1.5 and 50 match ---- */
static void test_depthcue(void)
{
    const size_t dim[3] = {24, 24, 24};
    uint8_t *vol = make_blob(24, VP_TYPE_UINT8, 1);
    static const double dens[2] = {1.5, 50};
    size_t i;

    /* lift every voxel above the opacity threshold (40) so that the
     * front slices, which dominate at density 50, are not empty */
    for (i = 0; i < 24 * 24 * 24; i++)
        vol[i] = (uint8_t)(60 + vol[i] * 195 / 255);
    vp_params p;
    float a[24 * 24 * 4], b[24 * 24 * 4];
    char msg[512];
    double rm, mx;
    int k, rc;

    params_blob(&p, 24, 24, 1);
    rc = our_render(a, &p, vol, VP_TYPE_UINT8, dim, msg, sizeof msg);
    p.depthcue = 1;
    p.dc_front = 1;
    p.dc_density = 0;
    if (rc == 0)
        rc = our_render(b, &p, vol, VP_TYPE_UINT8, dim, msg, sizeof msg);
    if (tap_ok(rc == 0, "depth cue density 0: renders (%s)",
               rc ? msg : "ok")) {
        diff_ff(a, b, 24 * 24, &rm, &mx);
        /* front * exp(-0 * depth) = 1: exactly the uncued image, up to
         * float rounding of a multiplication by 1 */
        tap_ok(mx <= 1e-6, "depth cue front 1 density 0 = no depth cue: "
               "max |diff| %.3g <= 1e-6", mx);
    }
    for (k = 0; k < 2; k++) {
        char name[64];
        p.dc_density = (float)dens[k];
        snprintf(name, sizeof name, "depth cue density %g aligned",
                 dens[k]);
        /* ALIGNED: same samples as ref(step 1) at the same depths
         * (depth 0 at eye z = +0.5, 1 at -0.5, VolPack's default
         * window; see ref.h); a depth table quantised like VolPack's
         * (1/255) would err by up to density/510 relative, 10% at 50 */
        if (vs_ref(&p, vol, VP_TYPE_UINT8, dim, 1.0, name, &rm, &mx) == 0)
            tap_ok(mx <= 1e-3, "%s: max |ours - ref(1)| %.3g <= 1e-3 "
                   "(rmse %.3g)", name, mx, rm);
    }
    free(vol);
}

/* ---- 14. determinism ---- */
static void test_determinism(void)
{
    const size_t dim[3] = {20, 20, 20};
    uint8_t *vol = make_blob(20, VP_TYPE_UINT8, 1);
    vp_params p;
    float *a, *b, *c;
    char msg[512];
    vp_context *ctx;
    vp_brick br;
    int rc, i;

    params_blob(&p, 50, 40, 1);
    p.shading = 1;
    p.depthcue = 1;
    p.dc_front = 1;
    p.dc_density = 1;
    ref_rotate(p.view, 1, 37);
    ref_rotate(p.view, 0, -21);
    a = fimg(&p);
    b = fimg(&p);
    c = fimg(&p);
    rc = our_render(a, &p, vol, VP_TYPE_UINT8, dim, msg, sizeof msg);
    if (rc == 0)
        rc = our_render(b, &p, vol, VP_TYPE_UINT8, dim, msg, sizeof msg);
    /* the same context rendering again, after a different view */
    ctx = vp_context_new();
    memset(&br, 0, sizeof br);
    for (i = 0; i < 3; i++)
        br.dim[i] = br.hi[i] = br.ghi[i] = dim[i];
    if (rc == 0 && ctx) {
        vp_params q = p;
        ref_rotate(q.view, 2, 10);
        if (vp_volume_set(ctx, &br, VP_TYPE_UINT8, vol) != 0 ||
            vp_params_set(ctx, &q) != 0 || vp_render(ctx, c) != 0 ||
            vp_params_set(ctx, &p) != 0 || vp_render(ctx, c) != 0)
            rc = -1;
    }
    vp_context_free(ctx);
    tap_ok(rc == 0 && memcmp(a, b, sizeof(float) * 50 * 40 * 4) == 0,
           "determinism: two fresh contexts give bit-identical images");
    tap_ok(rc == 0 && memcmp(a, c, sizeof(float) * 50 * 40 * 4) == 0,
           "determinism: a reused context (after another view) gives the "
           "same bits");
    free(a);
    free(b);
    free(c);
    free(vol);
}

/* ---- 15. sample-spacing consistency under 2x upsampling ---- */

/* Mean of channel c over an image (float or double). */
static double fmean(const float *a, size_t n, int c)
{
    double s = 0;
    size_t i;
    for (i = 0; i < n; i++)
        s += a[i * 4 + c];
    return s / (double)n;
}

static double dmean(const double *a, size_t n, int c)
{
    double s = 0;
    size_t i;
    for (i = 0; i < n; i++)
        s += a[i * 4 + c];
    return s / (double)n;
}

static void test_spacing(void)
{
    const size_t d1[3] = {16, 16, 16}, d2[3] = {32, 32, 32}, np = 48 * 48;
    float *v1 = make_blob(16, VP_TYPE_FLOAT32, 1);
    float *v2 = malloc(32 * 32 * 32 * sizeof *v2);
    vp_params p1, p2, p3;
    float *o1, *o2, *o3;
    double *r1a, *r1b, *r2;
    char msg[512];
    int i, c, rc;

    rc = vp_volume_resample(v2, d2, v1, d1, VP_TYPE_FLOAT32, msg,
                            sizeof msg);
    if (!tap_ok(rc == 0, "vp_volume_resample 16^3 -> 32^3 (%s)",
                rc ? msg : "ok")) {
        free(v1);
        free(v2);
        return;
    }
    params_blob(&p1, 48, 48, 1);
    /* opacity linear in the value (0 -> 0, 255 -> 0.6): interpolating
     * opacities (pre-classification) then equals classifying the
     * interpolated value, so the coarse volume is not made more opaque
     * by the ramp's kink (Jensen), which would blur what is tested */
    p1.opacity_scalar.n = 2;
    p1.opacity_scalar.x[1] = 255;
    p1.opacity_scalar.y[1] = 0.6f;
    ref_rotate(p1.view, 1, 28);
    ref_rotate(p1.view, 0, 14);
    p2 = p1;
    p3 = p1;
    /* voxels of the copy are half as long: opacity per voxel length
     * a' = 1 - sqrt(1 - a(v)), tabulated at 64 points over 0..255 (the
     * piecewise-linear error is below 1e-4 in a') */
    p2.opacity_scalar.n = VP_MAX_RAMP;
    for (i = 0; i < VP_MAX_RAMP; i++) {
        double v = 255.0 * i / (VP_MAX_RAMP - 1);
        double a = ref_ramp_eval(&p1.opacity_scalar, v);
        p2.opacity_scalar.x[i] = (float)v;
        p2.opacity_scalar.y[i] = (float)(1 - sqrt(1 - a));
    }
    o1 = fimg(&p1);
    o2 = fimg(&p1);
    o3 = fimg(&p1);
    r1a = dimg(&p1);
    r1b = dimg(&p1);
    r2 = dimg(&p1);
    rc = our_render(o1, &p1, v1, VP_TYPE_FLOAT32, d1, msg, sizeof msg);
    if (rc == 0)
        rc = our_render(o2, &p2, v2, VP_TYPE_FLOAT32, d2, msg, sizeof msg);
    if (rc == 0)        /* the same copy with the UNcorrected ramp */
        rc = our_render(o3, &p3, v2, VP_TYPE_FLOAT32, d2, msg, sizeof msg);
    if (tap_ok(rc == 0, "spacing: both volumes render (%s)",
               rc ? msg : "ok") &&
        ref_render(r1a, &p1, v1, VP_TYPE_FLOAT32, d1, 1.0, msg,
                   sizeof msg) == 0 &&
        ref_render(r1b, &p1, v1, VP_TYPE_FLOAT32, d1, 0.25, msg,
                   sizeof msg) == 0 &&
        ref_render(r2, &p2, v2, VP_TYPE_FLOAT32, d2, 0.25, msg,
                   sizeof msg) == 0) {
        /* Opacity correction is a global effect: it sets how much light
         * the whole object absorbs, so compare image means per channel.
         * A missing or doubled correction moves them by ~40% (see the
         * uncorrected copy); resampling on a 16^3 instead of a 32^3
         * grid moves them only through the curvature of 1 - exp(-tau)
         * under the slices' and the warp's blur, measured at ~0.5-1% of
         * the mean.  Allowed: the reference's own difference between the
         * two volumes (upsampling, tabulation), twice what a step of 1
         * instead of 1/4 voxel changes the reference's mean (ours
         * samples at spacing >= 1 voxel), plus 2% of the mean. */
        for (c = 0; c < 4; c++) {
            double m1 = fmean(o1, np, c), m2 = fmean(o2, np, c);
            double m3 = fmean(o3, np, c);
            double dref = fabs(dmean(r1b, np, c) - dmean(r2, np, c));
            double dq = fabs(dmean(r1a, np, c) - dmean(r1b, np, c));
            double bound = dref + 2 * dq + 0.02 * dmean(r1b, np, c);
            tap_ok(fabs(m1 - m2) <= bound, "spacing: channel %d mean, 16^3 "
                   "%.5f vs 2x upsampled with corrected opacity %.5f: "
                   "|diff| %.5f <= %.5f (uncorrected: %.5f)", c, m1, m2,
                   fabs(m1 - m2), bound, m3);
        }
        {
            double rm, mx;
            diff_ff(o1, o2, np, &rm, &mx);
            tap_diag("spacing: per-pixel rmse %.4g max %.4g (uncorrected "
                     "copy: see the means)", rm, mx);
        }
    }
    free(o1);
    free(o2);
    free(o3);
    free(r1a);
    free(r1b);
    free(r2);
    free(v1);
    free(v2);
}

int main(void)
{
    test_axis_views();
    test_switch();
    test_accumulation();
    test_opaque_front();
    test_flat();
    test_uint16();
    test_float_range();
    test_shapes();
    test_images();
    test_shading_extremes();
    test_depthcue();
    test_determinism();
    test_spacing();
    return tap_done();
}
