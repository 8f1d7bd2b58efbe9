/*
 * test_geom.c: the index-to-world transform (vp_volume_xform_set) in
 * every render path, against closed forms and against the same data
 * resampled into canonical order:
 *  - anisotropic copies: every 2nd/3rd/4th slice along x, y or z with the
 *    spacing set to 2/3/4 render the silhouette (alpha >= 0.5) of the
 *    original with intersection over union >= 0.97, in every mode, as
 *    P = 1..5 bricks (slabs along the decimated axis, composited in
 *    vp_brick_order and warped once, as the slaves do), for a smooth
 *    ball and VolPack's brainsmall head (when installed), wherever the
 *    path's model keeps the silhouette on the reference ray caster
 *    (tests/ref); where it does not (a gradient ramp on brainsmall's
 *    sharp skin; with max-anisotropy 0 also every 4th slice on the
 *    pre-classified paths: opacities interpolated across a ramp's foot)
 *    within 0.01 of the reference's own loss, and each path renders
 *    every copy as the reference does in its model (IoU >= 0.97;
 *    test_aniso says why, with the numbers); the reference ray caster
 *    keeps the ball's silhouette for every copy;
 *  - max-anisotropy: nothing changes where no axis is refined
 *    (bit-identical), and a refined render is the render of the data
 *    refined in the test (test_refine);
 *  - a ball of radius R sampled on an ellipsoidal grid (spacing 1, 1.6,
 *    2.5): each pixel's alpha is 1 - (1 - a)^chord, chord = 2 sqrt(R^2 -
 *    r^2) world units, within one sample spacing of chord;
 *  - flipped and permuted index axes with the matching direction matrix
 *    render the image of the canonical data (PSNR >= 38 dB), and without
 *    the matrix they do not (PSNR < 25 dB);
 *  - gradient-opacity ramps at magnitudes 0.1 .. 1e4 data units per world
 *    unit evaluate within 1/255 of the exact ramp for uint8, uint16 and
 *    float32, and for int16 from -1024 read from a big-endian file (the
 *    reader delivers it as float32), on the classified and post paths
 *    (a linear ramp of slope D per voxel with spacing D / g);
 *  - one outlier voxel (-9999 in float data) changes no pixel farther
 *    than 4 voxels from its projection by more than 1e-6, in every mode,
 *    whole and as 3 bricks (the post path's shading fade used to scale
 *    with each brick's data range: 3.6e-4 there).
 */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "ref.h"
#include "tap.h"
#include "vp.h"
#include "vptest.h"

#define IMG 96
#define BRAIN "/usr/share/doc/libvolpack1-dev/examples/brainsmall.den"

static const char *mode_name[VP_MODE_COUNT] = { "classified", "octree",
                                                "brute", "post" };

static void xf_identity(double m[12])
{
    memset(m, 0, 12 * sizeof(double));
    m[0] = m[5] = m[10] = 1.0;
}

/* Render vol (whole volume, x fastest) with transform xf as P bricks: slabs
 * along axis sa, each given only its stored box, composited front to back
 * in vp_brick_order and warped once.  Returns a malloc'd RGBA image or
 * NULL (diagnostic printed). */
static float *render_bricks(const void *vol, int type, const size_t dim[3],
                            const double xf[12], const vp_params *p, int P,
                            int sa)
{
    size_t tsz = vp_type_size(type);
    size_t npx = (size_t)p->width * p->height;
    vp_context *whole = vp_context_new();
    float *out = malloc(npx * 4 * sizeof(float)), *acc = NULL;
    size_t lo[8][3], hi[8][3];
    int order[8], w, h, ok = 1;
    vp_brick b;
    memset(&b, 0, sizeof b);
    for (int d = 0; d < 3; d++)
        b.dim[d] = b.hi[d] = b.ghi[d] = dim[d];
    if (!whole || !out || vp_volume_set(whole, &b, type, vol) ||
        vp_volume_xform_set(whole, xf) || vp_params_set(whole, p)) {
        tap_diag("render: %s", whole ? vp_error(whole) : "no memory");
        ok = 0;
        goto out;
    }
    if (P == 1) {
        if (vp_render(whole, out)) {
            tap_diag("render: %s", vp_error(whole));
            ok = 0;
        }
        goto out;
    }
    for (int q = 0; q < P; q++)
        for (int d = 0; d < 3; d++) {
            lo[q][d] = d == sa ? dim[d] * (size_t)q / (size_t)P : 0;
            hi[q][d] = d == sa ? dim[d] * (size_t)(q + 1) / (size_t)P
                               : dim[d];
        }
    if (vp_interm_size(whole, &w, &h) ||
        vp_brick_order(whole, P, (const size_t (*)[3])lo,
                       (const size_t (*)[3])hi, order)) {
        tap_diag("bricks: %s", vp_error(whole));
        ok = 0;
        goto out;
    }
    acc = calloc((size_t)w * h * 4, sizeof(float));
    for (int q = 0; q < P && ok; q++) {
        int L = order[q];
        vp_context *c = vp_context_new();
        vp_interm bi;
        size_t s[3], n;
        unsigned char *sub;
        memcpy(b.lo, lo[L], sizeof b.lo);
        memcpy(b.hi, hi[L], sizeof b.hi);
        for (int d = 0; d < 3; d++) {
            b.glo[d] = b.lo[d] >= VP_GHOST ? b.lo[d] - VP_GHOST : 0;
            b.ghi[d] = b.hi[d] + VP_GHOST <= dim[d] ? b.hi[d] + VP_GHOST
                                                    : dim[d];
            s[d] = b.ghi[d] - b.glo[d];
        }
        n = s[0] * s[1] * s[2];
        sub = malloc(n * tsz);
        for (size_t z = 0; sub && z < s[2]; z++)
            for (size_t y = 0; y < s[1]; y++)
                memcpy(&sub[((z * s[1] + y) * s[0]) * tsz],
                       (const unsigned char *)vol +
                       (((z + b.glo[2]) * dim[1] + y + b.glo[1]) * dim[0] +
                        b.glo[0]) * tsz, s[0] * tsz);
        if (!c || !sub || !acc || vp_volume_set(c, &b, type, sub) ||
            vp_volume_xform_set(c, xf) || vp_params_set(c, p) ||
            vp_render_interm(c, &bi) || bi.w != w || bi.h != h) {
            tap_diag("brick %d: %s", L, c ? vp_error(c) : "no memory");
            ok = 0;
        } else {
            vp_over(acc, bi.rgba, w, 0, 0, w, h);
        }
        vp_context_free(c);
        free(sub);
    }
    if (ok && vp_warp(whole, acc, w, h, out)) {
        tap_diag("warp: %s", vp_error(whole));
        ok = 0;
    }
out:
    free(acc);
    vp_context_free(whole);
    if (!ok) {
        free(out);
        return NULL;
    }
    return out;
}

static float *render1(const void *vol, int type, const size_t dim[3],
                      const double xf[12], const vp_params *p)
{
    return render_bricks(vol, type, dim, xf, p, 1, 0);
}

/* The framing extent: largest world extent of the cell box (vp.h). */
static double frame_extent(const size_t dim[3], const double xf[12])
{
    double e = 0;
    for (int r = 0; r < 3; r++) {
        double t = 0;
        for (int k = 0; k < 3; k++)
            t += fabs(xf[r * 4 + k]) * (double)dim[k];
        if (t > e)
            e = t;
    }
    return e;
}

/* IoU of the silhouettes alpha >= 0.5 of two float RGBA images */
static double iou_f(const float *a, const float *b, size_t npx)
{
    size_t u = 0, in = 0;
    for (size_t i = 0; i < npx; i++) {
        int sa = a[i * 4 + 3] >= 0.5f, sb = b[i * 4 + 3] >= 0.5f;
        u += (size_t)(sa || sb);
        in += (size_t)(sa && sb);
    }
    return u ? (double)in / (double)u : 1.0;
}

static double iou_d(const double *a, const double *b, size_t npx)
{
    size_t u = 0, in = 0;
    for (size_t i = 0; i < npx; i++) {
        int sa = a[i * 4 + 3] >= 0.5, sb = b[i * 4 + 3] >= 0.5;
        u += (size_t)(sa || sb);
        in += (size_t)(sa && sb);
    }
    return u ? (double)in / (double)u : 1.0;
}

static double psnr_f(const float *a, const float *b, size_t npx)
{
    double se = 0;
    for (size_t i = 0; i < npx * 4; i++) {
        double d = (double)a[i] - b[i];
        se += d * d;
    }
    se /= (double)npx * 4;
    return se > 0 ? 10 * log10(1.0 / se) : 99.0;
}

/* Every k-th slice along axis a of vol (crop: keep slices [0, n) of the
 * original so that the copy's voxel centres span the same world box:
 * n - 1 - k (m - 1) = 2 o, copy slice i = original slice o + k i). */
typedef struct decim {
    size_t n;           /* original slices used along a */
    size_t m, o;        /* copy slices, offset of the first */
} decim;

static decim decim_plan(size_t n, size_t k)
{
    decim dp;
    for (;;) {
        dp.n = n;
        dp.m = (n - 1) / k + 1;
        if (((n - 1) - k * (dp.m - 1)) % 2 == 0)
            break;
        n--;
    }
    dp.o = ((dp.n - 1) - k * (dp.m - 1)) / 2;
    return dp;
}

/* out = the slices o + k i (i < m) along a of in; odim receives dims */
static void *decimate(const void *in, size_t tsz, const size_t dim[3],
                      int a, size_t k, size_t m, size_t o, size_t odim[3])
{
    unsigned char *out;
    memcpy(odim, dim, 3 * sizeof(size_t));
    odim[a] = m;
    out = malloc(odim[0] * odim[1] * odim[2] * tsz);
    if (!out)
        return NULL;
    for (size_t z = 0; z < odim[2]; z++)
        for (size_t y = 0; y < odim[1]; y++)
            for (size_t x = 0; x < odim[0]; x++) {
                size_t c[3] = { x, y, z };
                c[a] = o + k * c[a];
                memcpy(&out[((z * odim[1] + y) * odim[0] + x) * tsz],
                       (const unsigned char *)in +
                       ((c[2] * dim[1] + c[1]) * dim[0] + c[0]) * tsz, tsz);
            }
    return out;
}

/* A ball of radius r (voxels) at the centre, value 128 + 8 (r - d)
 * clamped to 0..255: a smooth edge a trilinear interpolant follows. */
static uint8_t *smooth_ball(const size_t dim[3], double r)
{
    uint8_t *v = malloc(dim[0] * dim[1] * dim[2]);
    for (size_t z = 0; v && z < dim[2]; z++)
        for (size_t y = 0; y < dim[1]; y++)
            for (size_t x = 0; x < dim[0]; x++) {
                double dx = x - (dim[0] - 1) / 2.0;
                double dy = y - (dim[1] - 1) / 2.0;
                double dz = z - (dim[2] - 1) / 2.0;
                double f = 128 + 8 * (r - sqrt(dx * dx + dy * dy + dz * dz));
                v[(z * dim[1] + y) * dim[0] + x] =
                    (uint8_t)(f < 0 ? 0 : f > 255 ? 255 : f + 0.5);
            }
    return v;
}

static void ball_params(vp_params *p)
{
    vp_params_default(p);
    p->opacity_scalar.n = 3;
    p->opacity_scalar.x[0] = 0;
    p->opacity_scalar.y[0] = 0;
    p->opacity_scalar.x[1] = 100;
    p->opacity_scalar.y[1] = 0;
    p->opacity_scalar.x[2] = 160;
    p->opacity_scalar.y[2] = 0.6f;
    p->shading = 1;
    p->ambient = 0.2f;
    p->diffuse = 0.7f;
    p->specular = 0.3f;
    p->shininess = 10;
    p->min_opacity = 0.01f;
    p->max_ray_opacity = 0.98f;
    p->width = p->height = IMG;
    vp_view_identity(p->view);
    vp_view_rotate(p->view, 1, 35);
    vp_view_rotate(p->view, 0, -25);
}

static double ramp_exact(const vp_ramp *r, double x)
{
    if (x <= r->x[0])
        return r->y[0];
    if (x >= r->x[r->n - 1])
        return r->y[r->n - 1];
    for (int i = 1; i < r->n; i++)
        if (x <= r->x[i])
            return r->y[i - 1] + (x - r->x[i - 1]) /
                   ((double)r->x[i] - r->x[i - 1]) *
                   ((double)r->y[i] - r->y[i - 1]);
    return r->y[r->n - 1];
}

/* The reference ray caster's image of vol (uint8, transform xf with a
 * diagonal linear part) in one of two models: post == 1, the model of
 * vp.h (classify the interpolated data: what the post path renders);
 * post == 0, the pre-classified model (classify each voxel, opacity =
 * opacity_scalar(v) * opacity_gradient(|g|) with the classified path's
 * differences and its min_opacity cut, then interpolate the opacities:
 * what the classified, octree and brute paths render), given to the
 * caster as a float volume of opacities with an identity ramp.  Alpha
 * only (colour off).  Returns a malloc'd float RGBA image or NULL. */
static float *ref_model(const uint8_t *vol, const size_t dim[3],
                        const double xf[12], const vp_params *p, int post)
{
    size_t n = dim[0] * dim[1] * dim[2], npx = (size_t)p->width * p->height;
    double *r = malloc(npx * 4 * sizeof(double));
    float *out = malloc(npx * 4 * sizeof(float)), *a = NULL;
    vp_params q = *p;
    ref_opts o;
    char err[256] = "no memory";
    int rc;
    ref_opts_default(&o);
    o.step = 0.5;
    memcpy(o.xform, xf, sizeof o.xform);
    q.shading = 0;
    q.color.n = 0;
    q.depthcue = 0;
    if (post) {
        rc = r && out ? ref_render_opts(r, &q, vol, VP_TYPE_UINT8, dim, &o,
                                        err, sizeof err) : VP_ERR_NOMEM;
    } else {
        a = malloc(n * sizeof(float));
        for (size_t z = 0; a && z < dim[2]; z++)
            for (size_t y = 0; y < dim[1]; y++)
                for (size_t x = 0; x < dim[0]; x++) {
                    size_t c[3] = { x, y, z }, st[3] = { 1, dim[0],
                                                         dim[0] * dim[1] };
                    size_t i = (z * dim[1] + y) * dim[0] + x;
                    double g2 = 0, s = ramp_exact(&p->opacity_scalar, vol[i]);
                    double op = s;
                    for (int d = 0; d < 3; d++) {
                        int lo = c[d] > 0, hi = c[d] + 1 < dim[d];
                        double f = (double)vol[i + (hi ? st[d] : 0)] -
                                   vol[i - (lo ? st[d] : 0)];
                        f = (lo && hi ? f * 0.5 : f) / xf[d * 5];
                        g2 += f * f;
                    }
                    if (p->opacity_gradient.n > 0)
                        op *= ramp_exact(&p->opacity_gradient, sqrt(g2));
                    a[i] = s <= p->min_opacity ? 0.0f : (float)op;
                }
        q.opacity_scalar.n = 2;
        q.opacity_scalar.x[0] = 0;
        q.opacity_scalar.y[0] = 0;
        q.opacity_scalar.x[1] = 1;
        q.opacity_scalar.y[1] = 1;
        q.opacity_gradient.n = 0;
        rc = a && r && out ? ref_render_opts(r, &q, a, VP_TYPE_FLOAT32, dim,
                                             &o, err, sizeof err)
                           : VP_ERR_NOMEM;
    }
    if (rc) {
        tap_diag("reference: %s", err);
        free(out);
        out = NULL;
    }
    for (size_t i = 0; out && i < npx * 4; i++)
        out[i] = (float)r[i];
    free(a);
    free(r);
    return out;
}

/* Original against every-k-th-slice copies along each axis, the modes
 * given, P cycling over 1..5 (each P and mode meets every axis).  Why
 * the checks are what they are (measured on the ball and brainsmall,
 * every 4th slice, silhouettes alpha >= 0.5):
 *  - the geometry (sample positions, box, framing, opacity correction,
 *    in-slice resampling) is shared by all paths; the post path, which
 *    classifies the interpolated data, keeps the ball's silhouette at
 *    IoU 0.996-0.997 along x, y and z, and with an opacity ramp that has
 *    no kink inside the data the pre-classified paths reach 0.982-0.995
 *    as well;
 *  - with a ramp whose foot lies inside the ball's smooth edge the
 *    pre-classified paths give 0.964-0.977: between a voxel below the
 *    foot (opacity 0) and one above it they interpolate a positive
 *    opacity over up to 2 world units where the classified field is 0,
 *    so the faint outer shell grows where the surface leaves the coarse
 *    axis (growth only, at the two ends; the IoU falls to 0.94 at alpha
 *    >= 0.1 and rises to 0.99 at 0.9, while the post path stays at
 *    0.99-0.998 at every threshold);
 *  - brainsmall with VolPack's gradient-opacity ramp loses as much on
 *    both paths (0.957-0.971), and so does the reference ray caster on
 *    the same two volumes (0.960 along z, 0.972 along x): central
 *    differences over 8 world units across the skin, an edge about two
 *    voxels wide, see a smaller gradient (the copy has lost the edge's
 *    sharpness; no renderer can restore it); without the gradient term
 *    every path keeps 0.998-0.9996.
 * With max-anisotropy R > 0 (the default 1.5, read from the settings
 * table; k = 3 for every 4th slice, 2 for every 2nd and 3rd) the
 * pre-classified paths refine the coarse axis before classifying
 * (vp_refine.c): they classify data interpolated over at most R world
 * units, so their model becomes the post path's (the ball's copies then
 * keep >= 0.995; brainsmall's gradient loss stays, as it does on the
 * post path).
 * So for every copy and mode: (1) the path renders the copy as the
 * reference ray caster renders it in the path's own model (IoU >= 0.97:
 * where a geometric bias would show); (2) the copy has the original's
 * silhouette, IoU >= 0.97, wherever that model keeps it on the
 * reference (reference IoU >= 0.98), and otherwise loses at most 0.01
 * more than the reference does.  The references run for every 4th slice
 * (every 2nd and 3rd slice meet (2) at 0.97 outright). */
static void test_aniso(const char *what, const uint8_t *vol,
                       const size_t dim[3], const vp_params *base,
                       const size_t *ks, int nk, const int *modes, int nm,
                       double max_aniso)
{
    double worst = 1.0, worst_ref = 1.0, worst_rel = 1.0;
    double worst_model[2] = { 1.0, 1.0 };
    int count = 0, cyc = 0, bad = 0, bad_ref = 0, nref = 0;
    for (int a = 0; a < 3; a++)
        for (int ki = 0; ki < nk; ki++) {
            size_t k = ks[ki], cdim[3], ddim[3];
            decim dp = decim_plan(dim[a], k);
            uint8_t *crop, *dec;
            double xf[12], ixf[12], model[2] = { 1.0, 1.0 }, zoom;
            float *ref_copy[2] = { NULL, NULL };
            memcpy(cdim, dim, sizeof cdim);
            cdim[a] = dp.n;
            crop = decimate(vol, 1, dim, a, 1, dp.n, 0, cdim);
            dec = decimate(crop, 1, cdim, a, k, dp.m, dp.o, ddim);
            xf_identity(xf);
            xf_identity(ixf);
            xf[a * 5] = (double)k;
            /* the copy's box is m k long along a, the original's n:
             * where that is the largest extent, the framing differs by
             * their ratio; compare at the same world scale */
            zoom = base->zoom * frame_extent(ddim, xf) /
                   frame_extent(cdim, ixf);
            for (int post = 0; k >= 4 && post < 2; post++) {
                vp_params p = *base;
                p.max_anisotropy = max_aniso;
                float *r0 = ref_model(crop, cdim, ixf, &p, post);
                p.zoom = zoom;
                ref_copy[post] = ref_model(dec, ddim, xf, &p, post);
                model[post] = r0 && ref_copy[post]
                    ? iou_f(r0, ref_copy[post], (size_t)IMG * IMG) : 0;
                if (model[post] < worst_model[post])
                    worst_model[post] = model[post];
                free(r0);
            }
            for (int mi = 0; mi < nm; mi++) {
                vp_params p = *base;
                double u, g = 1.0, bound = 0.97;
                float *i0, *i1;
                int P = getenv("GEOM_P") ? atoi(getenv("GEOM_P"))
                                         : 1 + cyc++ % 5;
                int post = modes[mi] == VP_MODE_POST;
                /* refined, a pre-classified path classifies the data
                 * interpolated to at most max_aniso world units: the
                 * model of the post path */
                int model_of = post || max_aniso > 0;
                p.mode = modes[mi];
                p.max_anisotropy = max_aniso;
                i0 = render1(crop, VP_TYPE_UINT8, cdim, ixf, &p);
                p.zoom = zoom;
                i1 = render_bricks(dec, VP_TYPE_UINT8, ddim, xf, &p, P, a);
                u = i0 && i1 ? iou_f(i0, i1, (size_t)IMG * IMG) : 0.0;
                if (k >= 4) {
                    g = i1 && ref_copy[model_of]
                        ? iou_f(i1, ref_copy[model_of], (size_t)IMG * IMG)
                        : 0;
                    if (model[model_of] < 0.98)
                        bound = model[model_of] - 0.01;
                    if (g < worst_ref)
                        worst_ref = g;
                    bad_ref += !(g >= 0.97);
                    nref++;
                }
                bad += !(u >= bound);
                if (bound < 0.97) {
                    if (u < worst_rel)
                        worst_rel = u;
                } else if (u < worst) {
                    worst = u;
                }
                if (!(u >= bound) || !(g >= 0.97) || getenv("GEOM_VERBOSE"))
                    tap_diag("%s: every %zu along %c, %s, P %d: IoU %.4f "
                             "(bound %.4f); against the reference's image "
                             "of the copy %.4f; reference's own %.4f "
                             "(max-anisotropy %g)", what, k, "xyz"[a],
                             mode_name[p.mode], P, u, bound, g,
                             model[model_of], max_aniso);
                count++;
                free(i0);
                free(i1);
            }
            free(ref_copy[0]);
            free(ref_copy[1]);
            free(crop);
            free(dec);
        }
    tap_ok(bad_ref == 0 && nref > 0, "%s, max-anisotropy %g: %d "
           "every-4th-slice copies (x, y, z, %d modes, P 1..5): each path "
           "renders the copy as the reference ray caster does in the "
           "path's model: worst IoU %.4f (>= 0.97)", what, max_aniso, nref,
           nm, worst_ref);
    tap_ok(bad == 0, "%s, max-anisotropy %g: %d anisotropic copies (every "
           "%s slice along x, y, z, %d modes, P 1..5) have the original's "
           "silhouette: worst IoU %.4f (>= 0.97) where the model keeps it "
           "on the reference; where it does not (reference's worst %.4f "
           "pre-classified, %.4f post) %s %.4f (within 0.01 of the "
           "reference's)", what, max_aniso, count, nk > 1 ? "2nd..4th"
           : "4th", nm, worst, worst_model[0], worst_model[1],
           worst_rel < 1.0 ? "worst" : "none:", worst_rel);
}

/* Largest difference of two float RGBA images. */
static double maxdiff_f(const float *a, const float *b, size_t npx)
{
    double m = 0;
    for (size_t i = 0; i < npx * 4; i++)
        if (fabs((double)a[i] - b[i]) > m)
            m = fabs((double)a[i] - b[i]);
    return m;
}

/* max-anisotropy in the pre-classified modes:
 *  - isotropic data, and data whose spacing ratio is within R, render
 *    bit-identically with R = 2 and R = 0 (nothing refined);
 *  - a ball on a 1 x 1 x 4 grid with R = 2 renders as the same data
 *    refined here (each voxel's z cell linearly interpolated to 2 float
 *    samples at z + (m + 0.5) / 2 - 0.5, clamped at the ends, spacing 2,
 *    origin moved by -1) with R = 0: what the renderer refines is this
 *    grid, at P = 1 and as 3 bricks along z (their ghosts supply the
 *    refined samples at the brick faces). */
static void test_refine(void)
{
    size_t dim[3] = { 33, 35, 31 }, cdim[3] = { 33, 35, 12 }, rdim[3];
    uint8_t *ball = smooth_ball(dim, 12), *coarse = smooth_ball(cdim, 12);
    float *fine;
    double xf[12], worst = 0;
    int same = 1, n = 0;
    vp_params p;
    ball_params(&p);
    for (int s = 0; s < 2; s++)
        for (int m = 0; m < 3; m++) {
            float *a, *b;
            xf_identity(xf);
            xf[10] = s ? 2.0 : 1.0;
            p.mode = m;
            p.max_anisotropy = 0;
            a = render_bricks(ball, VP_TYPE_UINT8, dim, xf, &p, 1 + 2 * s, 2);
            p.max_anisotropy = 2;
            b = render_bricks(ball, VP_TYPE_UINT8, dim, xf, &p, 1 + 2 * s, 2);
            same &= a && b && memcmp(a, b, (size_t)IMG * IMG * 4 *
                                     sizeof(float)) == 0;
            free(a);
            free(b);
        }
    tap_ok(same, "max-anisotropy: isotropic data and a 1 x 1 x 2 grid render "
           "bit-identically with max-anisotropy 2 and 0 (classified, "
           "octree, brute; P 1 and 3)");
    memcpy(rdim, cdim, sizeof rdim);
    rdim[2] *= 2;
    fine = malloc(rdim[0] * rdim[1] * rdim[2] * sizeof(float));
    for (size_t z = 0; fine && z < rdim[2]; z++) {
        double q = (z + 0.5) / 2 - 0.5;
        size_t z0 = q < 0 ? 0 : (size_t)q;
        size_t z1 = z0 + 1 < cdim[2] ? z0 + 1 : z0;
        double w = q < 0 ? 0 : q - (double)z0;
        for (size_t i = 0; i < cdim[0] * cdim[1]; i++) {
            double v0 = coarse[z0 * cdim[0] * cdim[1] + i];
            double v1 = coarse[z1 * cdim[0] * cdim[1] + i];
            fine[z * cdim[0] * cdim[1] + i] = (float)(v0 + w * (v1 - v0));
        }
    }
    for (int P = 1; P <= 3; P += 2)
        for (int m = 0; m < 3; m++) {
            double fx[12];
            float *a, *b;
            xf_identity(xf);
            xf[10] = 4.0;
            xf_identity(fx);
            fx[10] = 2.0;
            fx[11] = -1.0;
            p.mode = m;
            p.max_anisotropy = 2;
            a = render_bricks(coarse, VP_TYPE_UINT8, cdim, xf, &p, P, 2);
            p.max_anisotropy = 0;
            b = fine ? render_bricks(fine, VP_TYPE_FLOAT32, rdim, fx, &p, P,
                                     2) : NULL;
            if (a && b) {
                double d = maxdiff_f(a, b, (size_t)IMG * IMG);
                if (d > worst)
                    worst = d;
                n++;
            }
            free(a);
            free(b);
        }
    tap_ok(n == 6 && worst <= 1e-5, "max-anisotropy 2: a 1 x 1 x 4 grid "
           "renders as the data refined to 1 x 1 x 2 in the test (classified, "
           "octree, brute; P 1 and 3): largest difference %.2g (<= 1e-5)",
           worst);
    free(fine);
    free(ball);
    free(coarse);
}

/* The reference ray caster with the transform: every 2nd, 3rd and 4th
 * slice along x, y and z of a ball keep its silhouette. */
static void test_aniso_ref(void)
{
    static const double r_ident[12] = { 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0 };
    size_t dim[3] = { 49, 55, 53 };
    uint8_t *ball = smooth_ball(dim, 18);
    double *r0 = malloc(sizeof(double) * 64 * 64 * 4);
    double *r1 = malloc(sizeof(double) * 64 * 64 * 4);
    double worst = 1.0;
    char err[256] = "no memory";
    int rc = !ball || !r0 || !r1;
    for (int a = 0; !rc && a < 3; a++)
        for (size_t k = 2; !rc && k <= 4; k++) {
            size_t cdim[3], ddim[3];
            decim dp = decim_plan(dim[a], k);
            uint8_t *crop, *dec;
            vp_params p;
            ref_opts o;
            double u;
            memcpy(cdim, dim, sizeof cdim);
            cdim[a] = dp.n;
            crop = decimate(ball, 1, dim, a, 1, dp.n, 0, cdim);
            dec = decimate(crop, 1, cdim, a, k, dp.m, dp.o, ddim);
            ball_params(&p);
            p.width = p.height = 64;
            ref_opts_default(&o);
            o.step = 0.5;
            rc = ref_render_opts(r0, &p, crop, VP_TYPE_UINT8, cdim, &o, err,
                                 sizeof err);
            o.xform[a * 5] = (double)k;
            p.zoom = frame_extent(ddim, o.xform) /
                     frame_extent(cdim, r_ident);
            if (!rc)
                rc = ref_render_opts(r1, &p, dec, VP_TYPE_UINT8, ddim, &o,
                                     err, sizeof err);
            u = rc ? 0.0 : iou_d(r0, r1, 64 * 64);
            if (u < worst)
                worst = u;
            if (u < 0.97 || getenv("GEOM_VERBOSE"))
                tap_diag("refrender: every %zu along %c: IoU %.4f", k,
                         "xyz"[a], u);
            free(crop);
            free(dec);
        }
    tap_ok(rc == 0 && worst >= 0.97,
           "refrender: every 2nd, 3rd, 4th slice along x, y, z with the "
           "spacing set has the original's silhouette: worst IoU %.4f "
           "(>= 0.97)%s%s", worst, rc ? ": " : "", rc ? err : "");
    free(ball);
    free(r0);
    free(r1);
}

/* Ball of radius R world units on a grid of spacing sp: alpha per pixel
 * against 1 - (1 - a)^chord. */
static void test_chord(int mode, int side)
{
    const double sp[3] = { 1.0, 1.6, 2.5 }, R = 20.0;
    const float a = 0.04f;
    size_t dim[3];
    float *vol, *img;
    double xf[12], worst = 0, E = 0, c[3];
    vp_params p;
    int bad = 0, n = 0;
    for (int d = 0; d < 3; d++) {
        dim[d] = (size_t)ceil(2 * (R + 4) / sp[d]) | 1;
        c[d] = (dim[d] - 1) / 2.0;
        if (dim[d] * sp[d] > E)
            E = dim[d] * sp[d];
    }
    vol = malloc(sizeof(float) * dim[0] * dim[1] * dim[2]);
    for (size_t z = 0; z < dim[2]; z++)
        for (size_t y = 0; y < dim[1]; y++)
            for (size_t x = 0; x < dim[0]; x++) {
                double dx = (x - c[0]) * sp[0], dy = (y - c[1]) * sp[1];
                double dz = (z - c[2]) * sp[2];
                /* signed distance to the sphere, world units */
                vol[(z * dim[1] + y) * dim[0] + x] =
                    (float)(R - sqrt(dx * dx + dy * dy + dz * dz));
            }
    vp_params_default(&p);
    p.opacity_scalar.n = 2;
    p.opacity_scalar.x[0] = -0.001f;
    p.opacity_scalar.y[0] = 0;
    p.opacity_scalar.x[1] = 0.001f;
    p.opacity_scalar.y[1] = a;
    p.min_opacity = 0;
    p.max_ray_opacity = 1;
    p.mode = mode < 0 ? VP_MODE_POST : mode;
    p.width = p.height = IMG;
    vp_view_identity(p.view);
    if (side)
        vp_view_rotate(p.view, 1, 90);     /* rays along world x */
    xf_identity(xf);
    for (int d = 0; d < 3; d++)
        xf[d * 5] = sp[d];
    if (mode < 0) {
        /* the reference ray caster with the same transform */
        ref_opts o;
        double *ri = malloc(sizeof(double) * IMG * IMG * 4);
        char err[256];
        ref_opts_default(&o);
        memcpy(o.xform, xf, sizeof o.xform);
        o.step = 0.25;
        img = malloc(sizeof(float) * IMG * IMG * 4);
        if (!ri || !img || ref_render_opts(ri, &p, vol, VP_TYPE_FLOAT32, dim,
                                           &o, err, sizeof err)) {
            tap_diag("reference: %s", err);
            free(img);
            img = NULL;
        } else {
            for (size_t i = 0; i < (size_t)IMG * IMG * 4; i++)
                img[i] = (float)ri[i];
        }
        free(ri);
    } else {
        img = render1(vol, VP_TYPE_FLOAT32, dim, xf, &p);
    }
    for (int row = 0; img && row < IMG; row++)
        for (int col = 0; col < IMG; col++) {
            double ex = (col + 0.5 - IMG / 2.0) / IMG * E;
            double ey = (IMG / 2.0 - row - 0.5) / IMG * E;
            double r2 = ex * ex + ey * ey, chord, A, h, tol, err;
            if (r2 > 0.8 * 0.8 * R * R)
                continue;
            chord = 2 * sqrt(R * R - r2);
            A = 1 - pow(1 - a, chord);
            /* one sample spacing of chord (h world units along the ray)
             * plus rounding */
            h = mode < 0 ? 0.25 : side ? sp[0] : sp[2];
            tol = -log(1 - a) * (1 - A) * h + 0.004;
            err = fabs(img[(row * IMG + col) * 4 + 3] - A);
            if (err / tol > worst)
                worst = err / tol;
            bad += err > tol;
            n++;
        }
    tap_ok(img && n > 100 && bad == 0, "chord: ball R %g on a %gx%gx%g grid "
           "(%s, rays along %c): %d pixels within one sample spacing of "
           "1 - (1 - a)^chord (worst %.2f of the bound)", R, sp[0], sp[1],
           sp[2], mode < 0 ? "reference" : mode_name[mode], side ? 'x' : 'z',
           n, worst);
    free(img);
    free(vol);
}

/* Flipped/permuted index axes with the matching direction matrix. */
static void test_orient(void)
{
    size_t dim[3] = { 40, 34, 28 };
    size_t n = dim[0] * dim[1] * dim[2];
    uint8_t *vol = malloc(n);
    vp_params p;
    double xf[12];
    float *ref[2];
    static const struct {
        const char *name;
        int src[3];     /* new axis q is old axis src[q] */
        int flip[3];    /* new axis q runs backwards */
    } cs[] = {
        { "flip x", { 0, 1, 2 }, { 1, 0, 0 } },
        { "flip y and z", { 0, 1, 2 }, { 0, 1, 1 } },
        { "permute (y, z, x)", { 1, 2, 0 }, { 0, 0, 0 } },
        { "permute (z, x, y), flip new x", { 2, 0, 1 }, { 1, 0, 0 } },
    };
    /* three smooth blobs of different sizes at distinct places */
    for (size_t z = 0; z < dim[2]; z++)
        for (size_t y = 0; y < dim[1]; y++)
            for (size_t x = 0; x < dim[0]; x++) {
                static const double b[3][4] = { { 12, 10, 9, 7 },
                                                { 27, 20, 14, 5 },
                                                { 17, 24, 20, 4 } };
                double f = 0;
                for (int q = 0; q < 3; q++) {
                    double dx = x - b[q][0], dy = y - b[q][1];
                    double dz = z - b[q][2];
                    double g = 128 + 16 * (b[q][3] -
                                           sqrt(dx * dx + dy * dy + dz * dz));
                    if (g > f)
                        f = g;
                }
                vol[(z * dim[1] + y) * dim[0] + x] =
                    (uint8_t)(f < 0 ? 0 : f > 255 ? 255 : f);
            }
    ball_params(&p);
    xf_identity(xf);
    for (int m = 0; m < 2; m++) {
        p.mode = m ? VP_MODE_POST : VP_MODE_CLASSIFIED;
        ref[m] = render1(vol, VP_TYPE_UINT8, dim, xf, &p);
    }
    for (size_t c = 0; c < sizeof cs / sizeof cs[0]; c++) {
        size_t nd[3];
        uint8_t *nv = malloc(n);
        double m[12];
        for (int q = 0; q < 3; q++)
            nd[q] = dim[cs[c].src[q]];
        /* new voxel (i0, i1, i2) = old voxel with old axis src[q] at
         * i_q (or nd[q]-1-i_q when flipped) */
        for (size_t k = 0; k < nd[2]; k++)
            for (size_t j = 0; j < nd[1]; j++)
                for (size_t i = 0; i < nd[0]; i++) {
                    size_t ni[3] = { i, j, k }, o[3];
                    for (int q = 0; q < 3; q++)
                        o[cs[c].src[q]] = cs[c].flip[q] ? nd[q] - 1 - ni[q]
                                                        : ni[q];
                    nv[(k * nd[1] + j) * nd[0] + i] =
                        vol[(o[2] * dim[1] + o[1]) * dim[0] + o[0]];
                }
        /* world (old index) = column q: +-unit along old axis src[q] */
        memset(m, 0, sizeof m);
        for (int q = 0; q < 3; q++) {
            int r = cs[c].src[q];
            m[r * 4 + q] = cs[c].flip[q] ? -1.0 : 1.0;
            m[r * 4 + 3] = cs[c].flip[q] ? (double)nd[q] - 1 : 0.0;
        }
        for (int md = 0; md < 2; md++) {
            float *with, *without;
            double pw, po;
            p.mode = md ? VP_MODE_POST : VP_MODE_CLASSIFIED;
            with = render1(nv, VP_TYPE_UINT8, nd, m, &p);
            without = render1(nv, VP_TYPE_UINT8, nd, xf, &p);
            pw = with && ref[md] ? psnr_f(with, ref[md], IMG * IMG) : 0;
            po = without && ref[md] ? psnr_f(without, ref[md], IMG * IMG)
                                    : 99;
            tap_ok(pw >= 38 && po < 25, "orientation: %s (%s): with its "
                   "direction matrix PSNR %.1f dB against the canonical "
                   "data (>= 38), without %.1f dB (< 25)", cs[c].name,
                   mode_name[p.mode], pw, po);
            free(with);
            free(without);
        }
        if (c == sizeof cs / sizeof cs[0] - 1) {
            /* the reference ray caster: same world samples, so the two
             * renders agree to double rounding */
            ref_opts o;
            double *r0 = malloc(sizeof(double) * IMG * IMG * 4);
            double *r1 = malloc(sizeof(double) * IMG * IMG * 4);
            double mx = 1;
            char err[256];
            ref_opts_default(&o);
            o.step = 0.5;
            p.mode = VP_MODE_POST;
            if (r0 && r1 && !ref_render_opts(r0, &p, vol, VP_TYPE_UINT8, dim,
                                             &o, err, sizeof err)) {
                memcpy(o.xform, m, sizeof o.xform);
                if (!ref_render_opts(r1, &p, nv, VP_TYPE_UINT8, nd, &o, err,
                                     sizeof err)) {
                    mx = 0;
                    for (size_t i = 0; i < (size_t)IMG * IMG * 4; i++)
                        if (fabs(r0[i] - r1[i]) > mx)
                            mx = fabs(r0[i] - r1[i]);
                }
            }
            tap_ok(mx < 1e-6, "orientation: %s in the reference ray caster: "
                   "largest difference %.2g from the canonical data "
                   "(< 1e-6)", cs[c].name, mx);
            free(r0);
            free(r1);
        }
        free(nv);
    }
    free(ref[0]);
    free(ref[1]);
    free(vol);
}

/* Gradient-opacity ramps evaluate within 1/255 over types and
 * magnitudes: an 8x8x1 volume rising by D per voxel along x with spacing
 * s = D / g along x and y has |grad| = g everywhere; one slice one world
 * unit thick, so the pixel alpha is a = A0 * ramp(g). */
/* Write the 64 integer values v (-32768..32767) as a big-endian int16
 * raw file and read them back through the file reader into v (float32,
 * the data's units): 0, or -1. */
static int read_int16(const char *path, float *v, const size_t dim[3])
{
    unsigned char b[128];
    vp_volfile vf;
    size_t lo[3] = { 0, 0, 0 };
    char err[256];
    FILE *f = fopen(path, "wb");
    for (int i = 0; i < 64; i++) {
        int x = (int)v[i];
        b[2 * i] = (unsigned char)((x >> 8) & 255);
        b[2 * i + 1] = (unsigned char)(x & 255);
    }
    if (!f || fwrite(b, 1, sizeof b, f) != sizeof b) {
        if (f)
            fclose(f);
        return -1;
    }
    fclose(f);
    memset(v, 0, 64 * sizeof *v);
    if (vp_volfile_raw(&vf, path, dim, VP_FTYPE_INT16, 1, 0, err,
                       sizeof err) != VP_OK || vf.type != VP_TYPE_FLOAT32 ||
        vp_volfile_read(&vf, lo, dim, v, err, sizeof err) != VP_OK)
        return -1;
    return 0;
}

static void test_grad_bounds(void)
{
    static const double mags[] = { 0.1, 0.3, 1, 3, 10, 30, 100, 300, 1000,
                                   3000, 10000 };
    /* the fourth: int16 as a CT holds it, from -1024 up, stored
     * big-endian in a raw file and delivered by the file reader (as
     * float32 in the data's units: vp_volfile_read) */
    static const int types[4] = { VP_TYPE_UINT8, VP_TYPE_UINT16,
                                   VP_TYPE_FLOAT32, -1 };
    const float A0 = 0.8f;
    double worst = 0;
    int cases = 0, bad = 0;
    char path[64];
    snprintf(path, sizeof path, "/tmp/test_geom.%ld.i16", (long)getpid());
    for (int t = 0; t < 4; t++)
        for (size_t mi = 0; mi < sizeof mags / sizeof mags[0]; mi++)
            for (int rk = 0; rk < 3; rk++)
                for (int md = 0; md < 2; md++) {
                    double g = mags[mi], D, s, want, got, A;
                    size_t dim[3] = { 8, 8, 1 };
                    float vf[64];
                    uint16_t v16[64];
                    uint8_t v8[64];
                    const void *vol;
                    double xf[12];
                    vp_params p;
                    float *img;
                    int type = types[t] < 0 ? VP_TYPE_FLOAT32 : types[t];
                    D = types[t] == VP_TYPE_UINT8 ? 20
                        : types[t] == VP_TYPE_UINT16 ? 5000
                        : types[t] < 0 ? 500 : g;
                    s = D / g;
                    for (int i = 0; i < 64; i++) {
                        double v = (types[t] < 0 ? -1024 : 10) + D * (i % 8);
                        vf[i] = (float)v;
                        v16[i] = (uint16_t)v;
                        v8[i] = (uint8_t)v;
                    }
                    if (types[t] < 0 && read_int16(path, vf, dim) != 0) {
                        bad++;
                        tap_diag("%s: the int16 file did not read back",
                                 path);
                    }
                    vol = types[t] == VP_TYPE_UINT8 ? (const void *)v8
                          : types[t] == VP_TYPE_UINT16 ? (const void *)v16
                          : (const void *)vf;
                    vp_params_default(&p);
                    p.opacity_scalar.n = 2;
                    p.opacity_scalar.x[0] = 0;
                    p.opacity_scalar.y[0] = A0;
                    p.opacity_scalar.x[1] = 1e6f;
                    p.opacity_scalar.y[1] = A0;
                    p.min_opacity = 0;
                    p.max_ray_opacity = 1;
                    p.mode = md ? VP_MODE_POST : VP_MODE_CLASSIFIED;
                    p.width = p.height = 16;
                    if (rk == 0) {          /* wide: 0.5g .. 2g */
                        p.opacity_gradient.n = 2;
                        p.opacity_gradient.x[0] = (float)(0.5 * g);
                        p.opacity_gradient.y[0] = 0;
                        p.opacity_gradient.x[1] = (float)(2 * g);
                        p.opacity_gradient.y[1] = 1;
                    } else if (rk == 1) {   /* narrow: g +- 2 % */
                        p.opacity_gradient.n = 2;
                        p.opacity_gradient.x[0] = (float)(0.98 * g);
                        p.opacity_gradient.y[0] = 0;
                        p.opacity_gradient.x[1] = (float)(1.02 * g);
                        p.opacity_gradient.y[1] = 1;
                    } else {                /* many points, over decades */
                        p.opacity_gradient.n = 6;
                        for (int q = 0; q < 6; q++) {
                            p.opacity_gradient.x[q] =
                                (float)(0.01 * pow(10, q) * (1 + 0.3 * q));
                            p.opacity_gradient.y[q] = q % 2 ? 1.0f : 0.1f;
                        }
                    }
                    /* x, y spacing s, one slice 1 world unit thick
                     * (alpha = a); zoom so the 8s square fills the
                     * image */
                    xf_identity(xf);
                    xf[0] = xf[5] = s;
                    p.zoom = (8 * s > 1 ? 8 * s : 1) / (8 * s);
                    img = render1(vol, type, dim, xf, &p);
                    want = A0 * ramp_exact(&p.opacity_gradient, g);
                    A = img ? img[(8 * 16 + 8) * 4 + 3] : 0;
                    got = A;
                    cases++;
                    if (!img || !(fabs(got - want) <= A0 / 255.0)) {
                        bad++;
                        if (bad < 6)
                            tap_diag("gradient ramp %d, %s, |g| %g, %s: "
                                     "a %.5f, exact %.5f", rk,
                                     types[t] < 0 ? "int16 file"
                                     : vp_type_name(types[t]), g,
                                     mode_name[p.mode], got, want);
                    }
                    if (fabs(got - want) / A0 > worst)
                        worst = fabs(got - want) / A0;
                    free(img);
                }
    remove(path);
    tap_ok(bad == 0, "gradient opacity: %d cases (uint8, uint16, float32, "
           "int16 from -1024 read from a big-endian file; "
           "|grad| 0.1..1e4 per world unit; wide, narrow and 6-point ramps; "
           "classified and post) within 1/255 of the exact ramp (worst "
           "%.5f)", cases, worst);
}

/* An outlier voxel changes the image only near its projection. */
static void test_outlier(int mode, int P)
{
    size_t dim[3] = { 48, 48, 48 }, n = 48 * 48 * 48;
    float *vol = malloc(n * sizeof(float)), *i0, *i1;
    size_t ox = 30, oy = 18, oz = 36;
    double xf[12], far = 0;
    vp_params p;
    int changed_near = 0;
    for (size_t z = 0; z < 48; z++)
        for (size_t y = 0; y < 48; y++)
            for (size_t x = 0; x < 48; x++) {
                double dx = x - 23.5, dy = y - 23.5, dz = z - 23.5;
                double f = 50 + 6 * (16 - sqrt(dx * dx + dy * dy + dz * dz));
                vol[(z * 48 + y) * 48 + x] =
                    (float)(f < 0 ? 0 : f > 100 ? 100 : f);
            }
    vp_params_default(&p);
    p.opacity_scalar.n = 3;
    p.opacity_scalar.x[0] = 0;
    p.opacity_scalar.y[0] = 0;
    p.opacity_scalar.x[1] = 40;
    p.opacity_scalar.y[1] = 0;
    p.opacity_scalar.x[2] = 80;
    p.opacity_scalar.y[2] = 0.5f;
    p.opacity_gradient.n = 3;
    p.opacity_gradient.x[0] = 0;
    p.opacity_gradient.y[0] = 0;
    p.opacity_gradient.x[1] = 2;
    p.opacity_gradient.y[1] = 0.3f;
    p.opacity_gradient.x[2] = 6;
    p.opacity_gradient.y[2] = 1;
    p.color.n = 2;
    p.color.x[0] = 40;
    p.color.rgb[0][0] = 1;
    p.color.rgb[0][1] = 0.5f;
    p.color.rgb[0][2] = 0.2f;
    p.color.x[1] = 100;
    p.color.rgb[1][0] = 0.3f;
    p.color.rgb[1][1] = 0.6f;
    p.color.rgb[1][2] = 1;
    p.shading = 1;
    p.ambient = 0.2f;
    p.diffuse = 0.7f;
    p.specular = 0.2f;
    p.shininess = 10;
    p.mode = mode;
    p.width = p.height = IMG;
    vp_view_identity(p.view);
    xf_identity(xf);
    i0 = render_bricks(vol, VP_TYPE_FLOAT32, dim, xf, &p, P, 2);
    vol[(oz * 48 + oy) * 48 + ox] = -9999.0f;
    i1 = render_bricks(vol, VP_TYPE_FLOAT32, dim, xf, &p, P, 2);
    for (int row = 0; i0 && i1 && row < IMG; row++)
        for (int col = 0; col < IMG; col++) {
            /* identity view: pixel centre -> voxel x, y */
            double vx = (col + 0.5) / IMG * 48 - 0.5;
            double vy = 47 - ((row + 0.5) / IMG * 48 - 0.5);
            double dist = hypot(vx - ox, vy - oy);
            for (int c = 0; c < 4; c++) {
                double d = fabs(i0[(row * IMG + col) * 4 + c] -
                                i1[(row * IMG + col) * 4 + c]);
                if (dist > 4 && d > far)
                    far = d;
                if (dist <= 4 && d > 1.0 / 255)
                    changed_near = 1;
            }
        }
    tap_ok(i0 && i1 && far <= 1e-6 && changed_near, "outlier: one voxel "
           "at -9999 in float data (%s, P %d) changes no pixel farther than "
           "4 voxels from it (largest change there %.2g <= 1e-6) and does "
           "change pixels near it", mode_name[mode], P, far);
    free(i0);
    free(i1);
    free(vol);
}

static uint8_t *load_brain(size_t dim[3])
{
    FILE *f = fopen(BRAIN, "rb");
    size_t n = 128 * 128 * 84;
    uint8_t *v;
    if (!f)
        return NULL;
    v = malloc(n);
    if (!v || fseek(f, 62, SEEK_SET) != 0 || fread(v, 1, n, f) != n) {
        free(v);
        v = NULL;
    }
    fclose(f);
    dim[0] = dim[1] = 128;
    dim[2] = 84;
    return v;
}

int main(void)
{
    static const int all_modes[4] = { VP_MODE_CLASSIFIED, VP_MODE_OCTREE,
                                      VP_MODE_BRUTE, VP_MODE_POST };
    static const int pre_modes[3] = { VP_MODE_CLASSIFIED, VP_MODE_OCTREE,
                                      VP_MODE_BRUTE };
    static const size_t ks[3] = { 2, 3, 4 };
    /* the default max-anisotropy, from the settings table */
    const double R = vp_setting_find("max_anisotropy")->def;
    {
        size_t dim[3] = { 57, 61, 53 };
        uint8_t *ball = smooth_ball(dim, 20);
        vp_params p;
        ball_params(&p);
        test_aniso("ball", ball, dim, &p, ks, 3, all_modes, 4, R);
        test_aniso("ball", ball, dim, &p, &ks[2], 1, pre_modes, 3, 0);
        free(ball);
    }
    {
        size_t dim[3];
        uint8_t *brain = load_brain(dim);
        if (brain) {
            vp_params p;
            static const size_t kb[2] = { 2, 4 };
            static const int bm[2] = { VP_MODE_CLASSIFIED, VP_MODE_POST };
            vptest_rendervolume(&p);
            p.width = p.height = IMG;
            test_aniso("brainsmall", brain, dim, &p, kb, 2, bm, 2, R);
            test_aniso("brainsmall", brain, dim, &p, &kb[1], 1, bm, 1, 0);
            /* the same without the gradient term: a scalar ramp alone */
            p.opacity_gradient.n = 0;
            test_aniso("brainsmall, scalar ramp", brain, dim, &p, kb, 2,
                       all_modes, 4, R);
            test_aniso("brainsmall, scalar ramp", brain, dim, &p, &kb[1], 1,
                       pre_modes, 3, 0);
            free(brain);
        } else {
            tap_skip_one(BRAIN " not installed", "brainsmall anisotropy");
        }
    }
    test_aniso_ref();
    test_refine();
    for (int m = 0; m < 3; m++)
        for (int side = 0; side < 2; side++)
            test_chord(m == 2 ? -1 : m ? VP_MODE_POST : VP_MODE_CLASSIFIED,
                       side);
    test_orient();
    test_grad_bounds();
    for (int m = 0; m < VP_MODE_COUNT; m++)
        for (int P = 1; P <= 3; P += 2)
            test_outlier(all_modes[m], P);
    return tap_done();
}
