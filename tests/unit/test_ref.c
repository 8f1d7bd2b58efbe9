/*
 * test_ref.c: validates the reference ray caster (tests/ref/ref.c)
 * against closed forms, so that the reference can be trusted when it
 * judges our shear-warp renderer (Lacroute & Levoy 1994).
 *
 * With a constant colour c the emission-absorption integral has the
 * closed form  C = c * (1 - exp(-tau)),  A = 1 - exp(-tau),  where tau is
 * the integral of the extinction sigma = -ln(1 - a) (a = ramp opacity per
 * voxel length) along the ray, in voxel lengths.  The reference's exact
 * opacity correction turns its sum into the midpoint rule for tau, so:
 *  - a constant slab is exact at every step (only rounding remains);
 *  - a sharp sphere has a boundary error of at most sigma*step in tau;
 *  - a linear ramp converges as step^2.
 * Shading and depth cueing are checked on volumes with a constant
 * gradient, where the Phong formula and the fog integral are closed.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "ref.h"
#include "tap.h"

#ifdef HAVE_VOLPACK
#include <volpack.h>
/* volpack.h also defines VP_MAX_LIGHTS (6); keep ours from vp.h */
#undef VP_MAX_LIGHTS
#define VP_MAX_LIGHTS 8
#endif

/* Parameters for an unshaded, constant-colour render of a W x H image. */
static void params_basic(vp_params *p, int w, int h, float vmax, float a,
                         const float rgb[3])
{
    int c;
    memset(p, 0, sizeof *p);
    p->opacity_scalar.n = 2;
    p->opacity_scalar.x[0] = 0;
    p->opacity_scalar.y[0] = 0;
    p->opacity_scalar.x[1] = vmax;
    p->opacity_scalar.y[1] = a;
    p->color.n = 2;
    p->color.x[0] = 0;
    p->color.x[1] = vmax;
    for (c = 0; c < 3; c++)
        p->color.rgb[0][c] = p->color.rgb[1][c] = rgb[c];
    p->max_ray_opacity = 1;
    p->slices_per_voxel = 1;
    p->image_scale = 1;
    ref_identity(p->view);
    p->zoom = 1;
    p->width = w;
    p->height = h;
}

/* Eye position of a pixel centre, written from the convention in vp.h
 * independently of ref.c. */
static void pixel_eye(const vp_params *p, int col, int row, double *x,
                      double *y)
{
    double s = 1.0 / (p->zoom * (p->width < p->height ? p->width
                                                       : p->height));
    *x = (col + 0.5 - p->width / 2.0 - p->tx * p->width) * s;
    *y = (p->height / 2.0 - row - 0.5 - p->ty * p->width) * s;
}

/* Chord length (voxel lengths) of the pixel's ray through the volume's
 * box, computed in WORLD coordinates: the box is |w_a| <= dim_a /
 * (2 maxd), the view a pure rotation R (its transpose inverts it). */
static double chord_voxels(const vp_params *p, const size_t dim[3],
                           int col, int row)
{
    double xe, ye, o[3], d[3], lo = -1e300, hi = 1e300, maxd = 0;
    int a;
    for (a = 0; a < 3; a++)
        if ((double)dim[a] > maxd)
            maxd = (double)dim[a];
    pixel_eye(p, col, row, &xe, &ye);
    for (a = 0; a < 3; a++) {
        o[a] = p->view[0 * 4 + a] * xe + p->view[1 * 4 + a] * ye;
        d[a] = -p->view[2 * 4 + a];
    }
    for (a = 0; a < 3; a++) {
        double b = (double)dim[a] / (2 * maxd);
        if (fabs(d[a]) < 1e-300) {
            if (fabs(o[a]) > b)
                return 0;
            continue;
        }
        double t0 = (-b - o[a]) / d[a], t1 = (b - o[a]) / d[a];
        if (t0 > t1) {
            double s = t0;
            t0 = t1;
            t1 = s;
        }
        lo = t0 > lo ? t0 : lo;
        hi = t1 < hi ? t1 : hi;
    }
    return hi > lo ? (hi - lo) * maxd : 0;
}

/* ---- 1. constant slab: exact at any step ---- */
static void test_slab(void)
{
    size_t dim[3] = {8, 8, 12}, n = 8 * 8 * 12, i;
    const float rgb[3] = {0.8f, 0.5f, 0.2f};
    /* a as the float the ramp stores, so sigma matches the renderer's */
    const double a = (float)0.3, sigma = -log(1 - a);
    const double steps[3] = {1, 0.5, 0.25};
    uint8_t *vol = malloc(n);
    vp_params p;
    double *img;
    char err[256];
    int w = 24, h = 20, s, col, row, v;

    for (i = 0; i < n; i++)
        vol[i] = 200;
    params_basic(&p, w, h, 200, (float)a, rgb);
    img = malloc(sizeof *img * 4 * w * h);
    for (v = 0; v < 2; v++) {
        if (v == 1) {       /* an oblique view: chords vary per pixel */
            ref_rotate(p.view, 1, 30);
            ref_rotate(p.view, 0, 20);
        }
        for (s = 0; s < 3; s++) {
            double worst = 0, lmax = 0;
            int rc = ref_render(img, &p, vol, VP_TYPE_UINT8, dim, steps[s],
                                err, sizeof err);
            tap_ok(rc == 0, "slab view %d step %g renders (%s)", v,
                   steps[s], rc ? err : "ok");
            for (row = 0; row < h; row++)
                for (col = 0; col < w; col++) {
                    double L = chord_voxels(&p, dim, col, row);
                    double A = 1 - exp(-sigma * L), e;
                    const double *px = img + ((size_t)row * w + col) * 4;
                    int c;
                    e = fabs(px[3] - A);
                    for (c = 0; c < 3; c++)
                        if (fabs(px[c] - rgb[c] * A) > e)
                            e = fabs(px[c] - rgb[c] * A);
                    if (e > worst)
                        worst = e;
                    if (L > lmax)
                        lmax = L;
                }
            /* exact up to rounding; 1e-9 leaves room for the chord's
             * floating-point ends (each 1e-13 voxel lengths) */
            tap_ok(worst < 1e-9, "slab view %d step %g: max |err| %.3g < "
                   "1e-9 (longest chord %.3f voxels)", v, steps[s], worst,
                   lmax);
            if (v == 0 && s == 0)
                tap_ok(fabs(lmax - 12) < 1e-12, "slab identity view chord "
                       "is the 12 voxels of the z extent (%.15g)", lmax);
        }
    }
    free(img);
    free(vol);
}

/* ---- 2. sharp sphere (analytic field): boundary error <= sigma*step ---- */
struct ball {
    double c[3], r;
};

static double ball_field(void *user, const double pos[3], double grad[3])
{
    const struct ball *b = user;
    double d2 = 0;
    int a;
    for (a = 0; a < 3; a++)
        d2 += (pos[a] - b->c[a]) * (pos[a] - b->c[a]);
    if (grad)
        grad[0] = grad[1] = grad[2] = 0;
    return d2 <= b->r * b->r ? 1.0 : 0.0;
}

static void test_sphere(void)
{
    size_t dim[3] = {32, 32, 32};
    struct ball b = {{15.5, 15.5, 15.5}, 10.0};
    const float rgb[3] = {1.0f, 0.6f, 0.3f};
    const double a = (float)0.15, sigma = -log(1 - a);
    const double steps[3] = {1, 0.5, 0.25};
    double mean[3], worst[3], *img;
    vp_params p;
    ref_opts o;
    char err[256];
    int w = 48, h = 48, s, col, row;

    params_basic(&p, w, h, 1, (float)a, rgb);
    ref_rotate(p.view, 1, 17);
    ref_rotate(p.view, 0, -11);
    ref_opts_default(&o);
    img = malloc(sizeof *img * 4 * w * h);
    for (s = 0; s < 3; s++) {
        double sum = 0;
        int rc, cnt = 0;
        o.step = steps[s];
        rc = ref_render_field(img, &p, ball_field, &b, dim, &o, err,
                              sizeof err);
        tap_ok(rc == 0, "sphere step %g renders (%s)", steps[s],
               rc ? err : "ok");
        worst[s] = 0;
        for (row = 0; row < h; row++)
            for (col = 0; col < w; col++) {
                double xe, ye, d2, L, A, e;
                const double *px = img + ((size_t)row * w + col) * 4;
                pixel_eye(&p, col, row, &xe, &ye);
                /* the ball is centred at the world origin; the view is a
                 * rotation, so the ray's distance from it is |(xe, ye)| */
                d2 = (xe * xe + ye * ye) * 32.0 * 32.0;
                L = d2 < b.r * b.r ? 2 * sqrt(b.r * b.r - d2) : 0;
                A = 1 - exp(-sigma * L);
                e = fabs(px[3] - A);
                if (fabs(px[0] - rgb[0] * A) > e)
                    e = fabs(px[0] - rgb[0] * A);
                sum += e;
                cnt++;
                if (e > worst[s])
                    worst[s] = e;
            }
        mean[s] = sum / cnt;
        /* |exp(-t) - exp(-t')| <= |t - t'| <= sigma * step: each of the
         * two boundary crossings misassigns at most half a step */
        tap_ok(worst[s] <= sigma * steps[s], "sphere step %g: max |err| "
               "%.4g <= sigma*step %.4g (mean %.3g)", steps[s], worst[s],
               sigma * steps[s], mean[s]);
    }
    tap_ok(mean[0] > mean[1] && mean[1] > mean[2], "sphere mean error "
           "shrinks with the step: %.3g > %.3g > %.3g", mean[0], mean[1],
           mean[2]);
    free(img);
}

/* ---- 3. linear ramp along the ray, varying colour: step^2 ---- */
#define RAMP_N 16

/* Scalar along voxel z of the ramp volume (value = z, clamped). */
static double ramp_v(double z)
{
    return z < 0 ? 0 : z > RAMP_N - 1 ? RAMP_N - 1 : z;
}

/* The exact ray integral through the ramp volume, front (z = N-0.5) to
 * back (z = -0.5), with 6-point Gauss-Legendre on 400 pieces per voxel:
 * the integrand is smooth between the kinks at z = 0 and z = N-1, which
 * are piece ends, so the rule is accurate to rounding. */
static void ramp_exact(double a, const double c0[3], const double c1[3],
                       double out[4], double *tau_out)
{
    static const double gx[6] = {-0.9324695142031521, -0.6612093864662645,
                                 -0.2386191860831969, 0.2386191860831969,
                                 0.6612093864662645, 0.9324695142031521};
    static const double gw[6] = {0.1713244923791704, 0.3607615730481386,
                                 0.4679139345726910, 0.4679139345726910,
                                 0.3607615730481386, 0.1713244923791704};
    const int per = 400;
    double tau = 0, col[3] = {0, 0, 0}, len = RAMP_N;
    int k, q, c, npieces = (int)len * per;

    /* t = distance from the front face; z = N - 0.5 - t; piece ends hit
     * t = 0.5 (z = N-1) and t = N - 0.5 (z = 0) since per is even */
    for (k = 0; k < npieces; k++) {
        double ta = k / (double)per, tb = (k + 1) / (double)per;
        double hw = 0.5 * (tb - ta), mid = 0.5 * (ta + tb), dtau = 0;
        double add[3] = {0, 0, 0};
        for (q = 0; q < 6; q++) {
            double t = mid + hw * gx[q], z = RAMP_N - 0.5 - t;
            double v = ramp_v(z), f = v / (RAMP_N - 1);
            double sig = -log1p(-a * f);
            /* transmittance from the front to t: tau so far plus the
             * part of this piece before t (Gauss on [ta, t]) */
            double tin = 0;
            int r;
            for (r = 0; r < 6; r++) {
                double t2 = ta + (t - ta) * 0.5 * (1 + gx[r]);
                double f2 = ramp_v(RAMP_N - 0.5 - t2) / (RAMP_N - 1);
                tin += gw[r] * 0.5 * (t - ta) * -log1p(-a * f2);
            }
            for (c = 0; c < 3; c++)
                add[c] += gw[q] * hw * sig * exp(-(tau + tin)) *
                          (c0[c] + f * (c1[c] - c0[c]));
            dtau += gw[q] * hw * sig;
        }
        for (c = 0; c < 3; c++)
            col[c] += add[c];
        tau += dtau;
    }
    for (c = 0; c < 3; c++)
        out[c] = col[c];
    out[3] = 1 - exp(-tau);
    *tau_out = tau;
}

static void test_ramp(void)
{
    size_t dim[3] = {4, 4, RAMP_N}, i;
    float vol[4 * 4 * RAMP_N];
    const double a = 0.2, c0[3] = {0.1, 0.9, 0.4}, c1[3] = {1.0, 0.2, 0.6};
    const double steps[3] = {1, 0.5, 0.25};
    double ex[4], tau, tau_closed, err[3], img[4 * 4 * 4];
    vp_params p;
    char msg[256];
    int s, c;

    for (i = 0; i < 4 * 4 * RAMP_N; i++)
        vol[i] = (float)(i / 16);
    params_basic(&p, 4, 4, RAMP_N - 1, (float)a, (const float[3]){1, 1, 1});
    for (c = 0; c < 3; c++) {
        p.color.rgb[0][c] = (float)c0[c];
        p.color.rgb[1][c] = (float)c1[c];
    }
    /* the float ramp parameters are exact in float: use them as is */
    ramp_exact(a, c0, c1, ex, &tau);
    /* closed form of tau: (N-1) * int_0^1 -ln(1 - a s) ds plus the half
     * voxel of clamped value N-1 at the front */
    tau_closed = (RAMP_N - 1) * ((1 - a) * log(1 - a) + a) / a -
                 0.5 * log(1 - a);
    tap_ok(fabs(tau - tau_closed) < 1e-12, "ramp: quadrature tau %.15g "
           "matches closed form %.15g", tau, tau_closed);
    for (s = 0; s < 3; s++) {
        int rc = ref_render(img, &p, vol, VP_TYPE_FLOAT32, dim, steps[s],
                            msg, sizeof msg);
        tap_ok(rc == 0, "ramp step %g renders (%s)", steps[s],
               rc ? msg : "ok");
        err[s] = 0;
        /* pixel (1,1) is an interior ray (all 4x4 rays see the same ramp) */
        for (c = 0; c < 4; c++) {
            double e = fabs(img[(1 * 4 + 1) * 4 + c] - ex[c]);
            if (e > err[s])
                err[s] = e;
        }
        tap_diag("ramp step %g: max |err| %.3e", steps[s], err[s]);
    }
    tap_ok(err[0] > err[1] && err[1] > err[2], "ramp error shrinks with the "
           "step: %.3g > %.3g > %.3g", err[0], err[1], err[2]);
    /* midpoint rule: halving the step divides the error by about 4 */
    tap_ok(err[1] / err[2] > 3 && err[1] / err[2] < 5, "ramp error is "
           "second order (ratio %.3f, expected 3..5)", err[1] / err[2]);
    /* bound at the finest step: the midpoint error (L h^2 / 24) max|f''|
     * with |f''| < 0.01 here gives 4e-5; assert 1e-4 */
    tap_ok(err[2] < 1e-4, "ramp step 0.25: max |err| %.3g < 1e-4", err[2]);
}

/* ---- 4. Phong shading on a constant gradient ---- */
static void test_shading(void)
{
    size_t dim[3] = {10, 10, 10}, i, n = 1000;
    uint16_t *vol = malloc(n * sizeof *vol);
    const float rgb[3] = {0.9f, 0.7f, 0.5f};
    const double a = 0.25, sigma = -log(1 - a);
    double *img;
    vp_params p;
    char err[256];
    int w = 16, h = 16, v;

    /* value = 1000 + 50 x: gradient (50, 0, 0) inside, (25, 0, 0) at the
     * x faces; its direction is constant, N = -x in object space */
    for (i = 0; i < n; i++)
        vol[i] = (uint16_t)(1000 + 50 * (i % 10));
    params_basic(&p, w, h, 65535, (float)a, rgb);
    p.opacity_scalar.y[0] = (float)a;   /* constant opacity */
    p.shading = 1;
    p.ambient = 0.1f;
    p.diffuse = 0.6f;
    p.specular = 0.3f;
    p.shininess = 8;
    p.nlights = 1;
    img = malloc(sizeof *img * 4 * w * h);
    for (v = 0; v < 4; v++) {
        double R[16], nrm[3], L[3], H[3], nl, nh, hl, expect[3], worst = 0;
        int two = (v >= 2), c, col, row, rc;
        ref_identity(R);
        if (v & 1) {
            ref_rotate(R, 1, 30);
            ref_rotate(R, 0, 15);
        }
        memcpy(p.view, R, sizeof R);
        p.two_sided = two;
        /* light from the left-front: lights the -x face (N.L > 0); for
         * the two-sided cases from the right-front, behind the surface */
        p.lights[0].dir[0] = two ? 1.0f : -1.0f;
        p.lights[0].dir[1] = 0.5f;
        p.lights[0].dir[2] = 1.0f;
        p.lights[0].rgb[0] = 1.0f;
        p.lights[0].rgb[1] = 0.9f;
        p.lights[0].rgb[2] = 0.8f;
        /* expected: N = R * (-x), unit since R is a rotation */
        for (c = 0; c < 3; c++) {
            nrm[c] = -R[c * 4 + 0];
            L[c] = p.lights[0].dir[c];
        }
        hl = sqrt(L[0] * L[0] + L[1] * L[1] + L[2] * L[2]);
        for (c = 0; c < 3; c++)
            L[c] /= hl;
        for (c = 0; c < 3; c++)
            H[c] = L[c] + (c == 2);
        hl = sqrt(H[0] * H[0] + H[1] * H[1] + H[2] * H[2]);
        for (c = 0; c < 3; c++)
            H[c] /= hl;
        nl = nrm[0] * L[0] + nrm[1] * L[1] + nrm[2] * L[2];
        nh = nrm[0] * H[0] + nrm[1] * H[1] + nrm[2] * H[2];
        if (two) {
            nl = fabs(nl);
            nh = fabs(nh);
        } else {
            nl = nl > 0 ? nl : 0;
            nh = nh > 0 ? nh : 0;
        }
        for (c = 0; c < 3; c++)
            expect[c] = p.ambient + (double)rgb[c] * p.diffuse * nl *
                        p.lights[0].rgb[c] +
                        p.specular * pow(nh, p.shininess) *
                        p.lights[0].rgb[c];
        rc = ref_render(img, &p, vol, VP_TYPE_UINT16, dim, 0.5, err,
                        sizeof err);
        tap_ok(rc == 0, "shading case %d renders (%s)", v, rc ? err : "ok");
        for (row = 0; row < h; row++)
            for (col = 0; col < w; col++) {
                double Lc = chord_voxels(&p, dim, col, row);
                double A = 1 - exp(-sigma * Lc);
                const double *px = img + ((size_t)row * w + col) * 4;
                for (c = 0; c < 3; c++)
                    if (fabs(px[c] - expect[c] * A) > worst)
                        worst = fabs(px[c] - expect[c] * A);
                if (fabs(px[3] - A) > worst)
                    worst = fabs(px[3] - A);
            }
        /* constant colour and opacity along every ray: exact up to
         * rounding, as for the slab */
        tap_ok(worst < 1e-9, "shading %s, %s view: N.L %.4f N.H %.4f, max "
               "|err| %.3g < 1e-9", two ? "two-sided, light behind" :
               "one-sided", (v & 1) ? "oblique" : "identity", nl, nh, worst);
    }
    /* one-sided with the light behind the surface: only ambient */
    p.two_sided = 0;
    ref_identity(p.view);
    p.lights[0].dir[0] = 1.0f;
    p.lights[0].dir[1] = 0;
    p.lights[0].dir[2] = 0;
    if (ref_render(img, &p, vol, VP_TYPE_UINT16, dim, 0.5, err,
                   sizeof err) == 0) {
        double A = img[(8 * w + 8) * 4 + 3];
        tap_ok(fabs(img[(8 * w + 8) * 4] - p.ambient * A) < 1e-12,
               "light behind a one-sided surface leaves ambient only "
               "(%.6f vs %.6f)", img[(8 * w + 8) * 4], p.ambient * A);
    } else {
        tap_ok(0, "light-behind render: %s", err);
    }
    free(img);
    free(vol);
}

/* ---- 5. depth cueing through a constant slab: step^2 ---- */
static void test_depthcue(void)
{
    size_t dim[3] = {6, 6, 12}, n = 6 * 6 * 12, i;
    const float rgb[3] = {1, 1, 1};
    const double a = (float)0.2, sigma = -log(1 - a), front = (float)0.9;
    const double rho = 1.5;
    const double steps[3] = {1, 0.5, 0.25};
    uint8_t *vol = malloc(n);
    double img[8 * 8 * 4], err[3], k, ex, bound;
    vp_params p;
    char msg[256];
    int s;

    for (i = 0; i < n; i++)
        vol[i] = 255;
    params_basic(&p, 8, 8, 255, (float)a, rgb);
    p.depthcue = 1;
    p.dc_front = (float)front;
    p.dc_density = (float)rho;
    /* identity view, z the largest axis: the ray enters at eye z = +0.5
     * (depth 0) and leaves at -0.5 (depth 1); depth = t / 12 */
    k = rho / 12;
    ex = front * sigma / (sigma + k) * (1 - exp(-(sigma + k) * 12));
    for (s = 0; s < 3; s++) {
        int rc = ref_render(img, &p, vol, VP_TYPE_UINT8, dim, steps[s], msg,
                            sizeof msg);
        tap_ok(rc == 0, "depth cue step %g renders (%s)", steps[s],
               rc ? msg : "ok");
        err[s] = fabs(img[(4 * 8 + 4) * 4] - ex);
        tap_diag("depth cue step %g: %.9f vs exact %.9f", steps[s],
                 img[(4 * 8 + 4) * 4], ex);
    }
    tap_ok(err[0] > err[1] && err[1] > err[2], "depth cue error shrinks "
           "with the step: %.3g > %.3g > %.3g", err[0], err[1], err[2]);
    /* per step, exact sigma/(sigma+k) (1 - e^-(sigma+k)h) against the
     * sampled (1 - e^-sigma h) e^-kh/2 differ by h^3 sigma k (sigma/12 +
     * k/24) to leading order; summed over the ray with weight
     * e^-(sigma+k)t that is h^2 front sigma k (sigma/12 + k/24) /
     * (sigma + k); assert it with 10% for the higher orders */
    bound = 1.1 * steps[2] * steps[2] * front * sigma * k *
            (sigma / 12 + k / 24) / (sigma + k);
    tap_ok(err[2] < bound, "depth cue step 0.25: |err| %.3g < %.3g", err[2],
           bound);
    free(vol);
}

/* ---- 6. bookkeeping: errors, thread independence, compare ---- */
static void test_misc(void)
{
    size_t dim[3] = {5, 7, 9}, n = 5 * 7 * 9, i;
    uint8_t *vol = malloc(n);
    double *a1, *a2;
    float *f;
    vp_params p;
    ref_opts o;
    char err[256];
    double rmse, mx, psnr;
    int rc, same = 1;

    for (i = 0; i < n; i++)
        vol[i] = (uint8_t)((i * 37) % 251);
    params_basic(&p, 13, 11, 255, 0.5f, (const float[3]){1, 1, 1});
    p.shading = 1;
    p.ambient = 0.2f;
    p.diffuse = 0.8f;
    p.nlights = 1;
    p.lights[0].dir[2] = 1;
    p.lights[0].rgb[0] = p.lights[0].rgb[1] = p.lights[0].rgb[2] = 1;
    ref_rotate(p.view, 0, 33);
    a1 = malloc(sizeof *a1 * 4 * 13 * 11);
    a2 = malloc(sizeof *a2 * 4 * 13 * 11);
    f = malloc(sizeof *f * 4 * 13 * 11);
    ref_opts_default(&o);
    o.threads = 1;
    rc = ref_render_opts(a1, &p, vol, VP_TYPE_UINT8, dim, &o, err,
                         sizeof err);
    o.threads = 3;
    rc |= ref_render_opts(a2, &p, vol, VP_TYPE_UINT8, dim, &o, err,
                          sizeof err);
    for (i = 0; i < 4 * 13 * 11; i++)
        if (a1[i] != a2[i] || !isfinite(a1[i]))
            same = 0;
    tap_ok(rc == 0 && same, "1 and 3 threads give bit-identical images");

    rc = ref_render(a1, &p, vol, VP_TYPE_UINT8, dim, 0, err, sizeof err);
    tap_ok(rc == VP_ERR_BAD_VALUE && strstr(err, "'step'") != NULL,
           "step 0 rejected: %s", err);
    p.opacity_scalar.x[1] = -1;
    rc = ref_render(a1, &p, vol, VP_TYPE_UINT8, dim, 0.5, err, sizeof err);
    tap_ok(rc == VP_ERR_BAD_VALUE && strstr(err, "opacity_scalar") != NULL,
           "decreasing ramp rejected: %s", err);
    p.opacity_scalar.x[1] = 255;
    memset(p.view, 0, sizeof p.view);
    rc = ref_render(a1, &p, vol, VP_TYPE_UINT8, dim, 0.5, err, sizeof err);
    tap_ok(rc == VP_ERR_BAD_VALUE && strstr(err, "'view'") != NULL,
           "singular view rejected: %s", err);
    {
        float bad[2] = {1.0f, NAN};
        size_t d2[3] = {2, 1, 1};
        ref_identity(p.view);
        rc = ref_render(a1, &p, bad, VP_TYPE_FLOAT32, d2, 0.5, err,
                        sizeof err);
        tap_ok(rc == VP_ERR_DATA, "NaN voxel rejected: %s", err);
    }
    for (i = 0; i < 4 * 13 * 11; i++)
        f[i] = (float)(a2[i] + ((i % 2) ? 0.01 : -0.01));
    ref_image_compare(f, a2, 13 * 11, &rmse, &mx, &psnr);
    tap_ok(fabs(rmse - 0.01) < 1e-6 && fabs(mx - 0.01) < 1e-6 &&
           fabs(psnr - 40) < 1e-3, "compare: rmse %.6f max %.6f psnr %.3f",
           rmse, mx, psnr);
    free(a1);
    free(a2);
    free(f);
    free(vol);
}


#ifdef HAVE_VOLPACK
/* ---- 7. the depth-cue convention, checked against VolPack ----
 * man vpSetDepthCueing: T = front * exp(-density * depth), depth 0 at the
 * front clipping plane, 1 at the back one; VolPack's default window puts
 * them at eye z = +-0.5 (man vpWindow).  An opaque constant cube shows T
 * at its front face directly: at the identity view the face is ON the
 * front plane (T = 1), at y 45 its front edge is 0.207 in front of it
 * (T = e^0.207 = 1.23).  A convention with the planes at eye z = +-1
 * would give e^-0.25 = 0.78 at the identity view instead. */
struct vp_vox {
    unsigned short n;       /* normal code (unused by the table) */
    unsigned char d;        /* density: classified */
    unsigned char g;        /* gradient: classified, table all 1 */
};

/* VolPack's centre pixel (0..255) of the 16^3 cube of value 200, opacity
 * 1, shade 200, depth cue front 1 density dens, rotated deg about y. */
static int volpack_centre(double dens, double deg)
{
    static struct vp_vox vol[16][16][16];
    static float ctab[VP_NORM_MAX + 1], otab[256], gtab[VP_GRAD_MAX + 1];
    static unsigned char img[64][64];
    vpContext *vpc = vpCreateContext();
    int i, j, k, rc;

    for (i = 0; i < 16; i++)
        for (j = 0; j < 16; j++)
            for (k = 0; k < 16; k++) {
                vol[i][j][k].n = 0;
                vol[i][j][k].d = 200;
                vol[i][j][k].g = 0;
            }
    for (i = 0; i <= VP_NORM_MAX; i++)
        ctab[i] = 200;
    for (i = 0; i < 256; i++)
        otab[i] = i >= 100 ? 1.0f : 0.0f;
    for (i = 0; i <= VP_GRAD_MAX; i++)
        gtab[i] = 1;
    vpSetVolumeSize(vpc, 16, 16, 16);
    vpSetVoxelSize(vpc, sizeof(struct vp_vox), 3, 2, 2);
    vpSetVoxelField(vpc, 0, 2, 0, VP_NORM_MAX);
    vpSetVoxelField(vpc, 1, 1, 2, 255);
    vpSetVoxelField(vpc, 2, 1, 3, VP_GRAD_MAX);
    vpSetRawVoxels(vpc, vol, sizeof vol, sizeof(struct vp_vox),
                   sizeof(struct vp_vox) * 16, sizeof(struct vp_vox) * 256);
    vpSetClassifierTable(vpc, 0, 1, otab, sizeof otab);
    vpSetClassifierTable(vpc, 1, 2, gtab, sizeof gtab);
    vpSetLookupShader(vpc, 1, 1, 0, ctab, sizeof ctab, 0, NULL, 0);
    vpSetd(vpc, VP_MIN_VOXEL_OPACITY, 0.0);
    vpSetd(vpc, VP_MAX_RAY_OPACITY, 1.0);
    vpSetDepthCueing(vpc, 1.0, dens);
    vpEnable(vpc, VP_DEPTH_CUE, 1);
    vpCurrentMatrix(vpc, VP_MODEL);
    vpIdentityMatrix(vpc);
    vpRotate(vpc, VP_Y_AXIS, deg);
    vpSetImage(vpc, (unsigned char *)img, 64, 64, 64, VP_LUMINANCE);
    rc = vpRenderRawVolume(vpc);
    vpDestroyContext(vpc);
    return rc == VP_OK ? img[32][32] : -1;
}

static void test_volpack_depthcue(void)
{
    static const double degs[2] = {0, 45};
    size_t dim[3] = {16, 16, 16}, n = 4096, i;
    uint8_t *vol = malloc(n);
    double img[64 * 64 * 4];
    vp_params p;
    char err[256];
    int k;

    for (i = 0; i < n; i++)
        vol[i] = 200;
    params_basic(&p, 64, 64, 200, 1, (const float[3]){1, 1, 1});
    p.opacity_scalar.y[0] = 1;
    p.depthcue = 1;
    p.dc_front = 1;
    p.dc_density = 1;
    for (k = 0; k < 2; k++) {
        int vpx = volpack_centre(1.0, degs[k]), rc;
        ref_identity(p.view);
        ref_rotate(p.view, 1, degs[k]);
        rc = ref_render(img, &p, vol, VP_TYPE_UINT8, dim, 0.25, err,
                        sizeof err);
        /* VolPack: 8-bit image, a depth table quantised at 1/255 and
         * voxel centres at i - n/2 (half a voxel off ours): 2 levels at
         * the identity view, 6 at 45 degrees where the offset moves the
         * edge by 0.02 in depth */
        tap_ok(rc == 0 && vpx >= 0 &&
               fabs(vpx - 200 * img[(32 * 64 + 32) * 4]) <= (k ? 6 : 2),
               "depth cue vs VolPack, y %g: VolPack %d, ref %.1f (planes "
               "at +-1 would give %.1f)", degs[k], vpx,
               200 * img[(32 * 64 + 32) * 4],
               200 * exp(-(1 - (k ? sqrt(0.5) : 0.5)) / 2));
    }
    free(vol);
}

/* ---- 8. the reference against VolPack on brainsmall ----
 * Measured facts about VolPack's conventions (16^3 probes, this file's
 * volpack_centre and one-off experiments): its image rows are stored
 * bottom first; its world is (i - n/2) / max(n), half a voxel off ours
 * ((i - (n-1)/2) / max(n)); its eye frame is mirrored in z against ours
 * (it sees low eye z first, depth = z + 0.5), and its vpRotate turns the
 * other way, so a VolPack view built from vpRotate calls equals our view
 * R * diag(1,1,-1) * translate(-0.5/max(n)) with R from the same
 * rotations in our convention.  With that mapping the reference and
 * VolPack agree to 37-40 dB (unshaded, depth-cued, several views);
 * without the row flip they reach 26 dB, without the half-voxel offset
 * 33-36, without the mirror 29-36.  Assert 35 dB: VolPack quantises
 * opacity to 8 bits and composites pre-classified voxels. */
#define BRAIN "/usr/share/doc/libvolpack1-dev/examples/brainsmall.den"
#define BW 128

static void test_volpack_brain(void)
{
    static const double views[3][2] = {{0, 0}, {90, 0}, {130, -15}};
    static float ctab[VP_NORM_MAX + 1], otab[256], gtab[VP_GRAD_MAX + 1];
    static unsigned char img[BW][BW];
    const size_t dim[3] = {128, 128, 84}, n = 128 * 128 * 84;
    unsigned char *raw = malloc(n);
    struct vp_vox *vol = malloc(n * sizeof *vol);
    double *out = malloc(sizeof *out * BW * BW * 4);
    FILE *f = fopen(BRAIN, "rb");
    vp_params p;
    char err[256];
    size_t i;
    int v, x, y, k;

    if (!f || fseek(f, 62, SEEK_SET) != 0 || fread(raw, 1, n, f) != n) {
        tap_skip_one("no " BRAIN, "reference vs VolPack on brainsmall");
        if (f)
            fclose(f);
        free(raw);
        free(vol);
        free(out);
        return;
    }
    fclose(f);
    for (i = 0; i < n; i++) {
        vol[i].n = 0;
        vol[i].d = raw[i];
        vol[i].g = 0;
    }
    for (i = 0; i <= VP_NORM_MAX; i++)
        ctab[i] = 255;
    for (i = 0; i < 256; i++)       /* 0 up to 30, then to 0.1 at 255 */
        otab[i] = i < 30 ? 0.0f : (float)(0.1 * (i - 30) / 225.0);
    for (i = 0; i <= VP_GRAD_MAX; i++)
        gtab[i] = 1;
    memset(&p, 0, sizeof p);
    p.opacity_scalar.n = 3;
    p.opacity_scalar.x[1] = 30;
    p.opacity_scalar.x[2] = 255;
    p.opacity_scalar.y[2] = 0.1f;
    p.max_ray_opacity = 1;
    p.zoom = 1;
    p.width = p.height = BW;
    p.depthcue = 1;
    p.dc_front = 1;
    p.dc_density = 2;
    for (v = 0; v < 3; v++) {
        vpContext *vpc = vpCreateContext();
        double R[16], se = 0, psnr;
        int rc;
        vpSetVolumeSize(vpc, 128, 128, 84);
        vpSetVoxelSize(vpc, sizeof(struct vp_vox), 3, 2, 2);
        vpSetVoxelField(vpc, 0, 2, 0, VP_NORM_MAX);
        vpSetVoxelField(vpc, 1, 1, 2, 255);
        vpSetVoxelField(vpc, 2, 1, 3, VP_GRAD_MAX);
        vpSetRawVoxels(vpc, vol, (int)(n * sizeof *vol),
                       sizeof(struct vp_vox), sizeof(struct vp_vox) * 128,
                       sizeof(struct vp_vox) * 128 * 128);
        vpSetClassifierTable(vpc, 0, 1, otab, sizeof otab);
        vpSetClassifierTable(vpc, 1, 2, gtab, sizeof gtab);
        vpSetLookupShader(vpc, 1, 1, 0, ctab, sizeof ctab, 0, NULL, 0);
        vpSetd(vpc, VP_MIN_VOXEL_OPACITY, 0.0);
        vpSetd(vpc, VP_MAX_RAY_OPACITY, 1.0);
        vpSetDepthCueing(vpc, 1.0, 2.0);
        vpEnable(vpc, VP_DEPTH_CUE, 1);
        vpCurrentMatrix(vpc, VP_MODEL);
        vpIdentityMatrix(vpc);
        vpSeti(vpc, VP_CONCAT_MODE, VP_CONCAT_LEFT);
        vpRotate(vpc, VP_Y_AXIS, views[v][0]);
        vpRotate(vpc, VP_X_AXIS, views[v][1]);
        vpSetImage(vpc, (unsigned char *)img, BW, BW, BW, VP_LUMINANCE);
        rc = vpRenderRawVolume(vpc);
        vpDestroyContext(vpc);
        /* the same view in our convention (see above) */
        ref_identity(R);
        ref_rotate(R, 1, views[v][0]);
        ref_rotate(R, 0, views[v][1]);
        memcpy(p.view, R, sizeof R);
        for (k = 0; k < 3; k++)
            p.view[k * 4 + 2] = -R[k * 4 + 2];
        for (k = 0; k < 3; k++)
            p.view[k * 4 + 3] = -(p.view[k * 4] + p.view[k * 4 + 1] +
                                  p.view[k * 4 + 2]) * 0.5 / 128;
        if (rc != VP_OK ||
            ref_render(out, &p, raw, VP_TYPE_UINT8, dim, 0.25, err,
                       sizeof err) != 0) {
            tap_ok(0, "VolPack or reference failed on brainsmall view %d",
                   v);
            continue;
        }
        for (y = 0; y < BW; y++)
            for (x = 0; x < BW; x++) {
                double d = img[BW - 1 - y][x] / 255.0 -
                           out[((size_t)y * BW + x) * 4];
                se += d * d;
            }
        psnr = 20 * log10(1 / sqrt(se / (BW * BW)));
        tap_ok(psnr >= 35, "reference vs VolPack, brainsmall y %g x %g "
               "(unshaded, depth cue 1 2): PSNR %.2f dB >= 35", views[v][0],
               views[v][1], psnr);
    }
    free(raw);
    free(vol);
    free(out);
}
#endif

int main(void)
{
    test_slab();
    test_sphere();
    test_ramp();
    test_shading();
    test_depthcue();
    test_misc();
#ifdef HAVE_VOLPACK
    test_volpack_depthcue();
    test_volpack_brain();
#else
    tap_skip_one("built without VolPack", "depth cue vs VolPack");
    tap_skip_one("built without VolPack", "reference vs VolPack");
#endif
    return tap_done();
}
