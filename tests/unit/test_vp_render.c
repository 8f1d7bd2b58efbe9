/*
 * test_vp_render.c: our shear-warp renderer against closed forms and
 * against itself split into bricks.
 *
 *  1. Analytic: a constant-density sphere (partial-volume edge), unshaded,
 *     white: each pixel must be 1 - exp(-sigma * chord) (c = 1), for an
 *     oblique view; the mean error must shrink as the volume resolution
 *     doubles (32^3, 64^3, 128^3) and be small at 128^3.
 *  2. Bricks: the volume split into 2..9 k-d bricks (ghost VP_GHOST),
 *     each rendered into the global intermediate frame, composited with
 *     vp_over in k-d visibility order (vp_brick_order_key at each node),
 *     equals the whole-volume intermediate image within 1e-4.
 *  3. Small and odd cases render without error.
 *  4. One context rendering frame after frame (it clears only what the
 *     frame before wrote) equals fresh contexts bit for bit, through
 *     vp_render_interm and vp_render_interm_keep + vp_interm_copy.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "tap.h"
#include "vp.h"

/* rotate about axis 'x', 'y' or 'z' (m = R * m) */
#define rot(m, axis, deg) vp_view_rotate((m), (axis) - 'x', (deg))

static void whole_brick(vp_brick *b, const size_t dim[3])
{
    memset(b, 0, sizeof *b);
    for (int d = 0; d < 3; d++)
        b->dim[d] = b->hi[d] = b->ghi[d] = dim[d];
}

/* ---- 1. analytic sphere ---- */

#define SIG 4.0     /* extinction per world unit (world = largest dim) */
#define RAD 0.4     /* radius, world units */

static double sphere_error(int n, int img, double *maxerr_in)
{
    size_t dim[3] = { (size_t)n, (size_t)n, (size_t)n };
    float *vol = malloc((size_t)n * n * n * sizeof(float));
    float *out = malloc((size_t)img * img * 4 * sizeof(float));
    double c = (n - 1) * 0.5, R = RAD * n, se = 0, mx = 0;
    size_t cnt = 0;
    float a0 = (float)(1.0 - exp(-SIG / n));   /* opacity per voxel */
    vp_context *ctx = vp_context_new();
    vp_brick b;
    vp_params p;
    /* partial-volume ball: value = covered fraction along the radius */
    for (int z = 0; z < n; z++)
        for (int y = 0; y < n; y++)
            for (int x = 0; x < n; x++) {
                double r = sqrt((x - c) * (x - c) + (y - c) * (y - c) +
                                (z - c) * (z - c));
                double v = R - r + 0.5;
                vol[((size_t)z * n + y) * n + x] =
                    (float)(v < 0 ? 0 : v > 1 ? 1 : v);
            }
    whole_brick(&b, dim);
    vp_params_default(&p);
    p.opacity_scalar.n = 2;
    p.opacity_scalar.x[0] = 0;
    p.opacity_scalar.y[0] = 0;
    p.opacity_scalar.x[1] = 1;
    p.opacity_scalar.y[1] = a0;
    p.width = p.height = img;
    rot(p.view, 'y', 30);
    rot(p.view, 'x', 20);
    if (vp_volume_set(ctx, &b, VP_TYPE_FLOAT32, vol) ||
        vp_params_set(ctx, &p) || vp_render(ctx, out)) {
        tap_diag("sphere render failed: %s", vp_error(ctx));
        se = 1e9;
        cnt = 1;
    } else {
        /* pixel centre in world units: the image spans [-0.5, 0.5] */
        for (int y = 0; y < img; y++)
            for (int x = 0; x < img; x++) {
                double u = (x + 0.5) / img - 0.5, v = 0.5 - (y + 0.5) / img;
                double r2 = u * u + v * v, chord, want, got, e;
                /* the world sphere: radius RAD*n voxels / n, centred */
                chord = r2 < RAD * RAD ? 2.0 * sqrt(RAD * RAD - r2) : 0.0;
                want = 1.0 - exp(-SIG * chord);
                got = out[((size_t)y * img + x) * 4 + 3];
                e = fabs(got - want);
                se += e;
                cnt++;
                /* away from the silhouette (2 voxels) */
                if (sqrt(r2) < RAD - 2.0 / n && e > mx)
                    mx = e;
                if (fabs(out[((size_t)y * img + x) * 4] - got) > 1e-5)
                    mx = 1.0;   /* white: colour must equal alpha */
            }
    }
    *maxerr_in = mx;
    vp_context_free(ctx);
    free(vol);
    free(out);
    return se / cnt;
}

/* ---- 2. bricks ---- */

typedef struct node {
    size_t lo[3], hi[3];
    int leaf;           /* brick index when a leaf, else -1 */
    struct node *kid[2];
} node;

static node nodes[64];
static int nnodes, nleaves;
static size_t leaf_lo[16][3], leaf_hi[16][3];

/* k-d split of [lo, hi) into p bricks, uneven splits along the longest */
static node *kd(const size_t lo[3], const size_t hi[3], int p)
{
    node *nd = &nodes[nnodes++];
    memcpy(nd->lo, lo, sizeof nd->lo);
    memcpy(nd->hi, hi, sizeof nd->hi);
    nd->leaf = -1;
    if (p == 1) {
        nd->leaf = nleaves;
        memcpy(leaf_lo[nleaves], lo, sizeof nd->lo);
        memcpy(leaf_hi[nleaves], hi, sizeof nd->hi);
        nleaves++;
        return nd;
    }
    {
        int ax = 0, pl = p / 2;
        size_t l2[3], h2[3], cut;
        for (int d = 1; d < 3; d++)
            if (hi[d] - lo[d] > hi[ax] - lo[ax])
                ax = d;
        cut = lo[ax] + (hi[ax] - lo[ax]) * pl / p;
        if (cut <= lo[ax])
            cut = lo[ax] + 1;
        memcpy(l2, lo, sizeof l2);
        memcpy(h2, hi, sizeof h2);
        h2[ax] = cut;
        nd->kid[0] = kd(lo, h2, pl);
        l2[ax] = cut;
        nd->kid[1] = kd(l2, hi, p - pl);
    }
    return nd;
}

/* leaves front to back: at each node the child with the smaller key */
static void order(vp_context *ctx, const node *nd, int *out, int *n)
{
    int f;
    if (nd->leaf >= 0) {
        out[(*n)++] = nd->leaf;
        return;
    }
    f = vp_brick_order_key(ctx, nd->kid[0]->lo, nd->kid[0]->hi) <=
        vp_brick_order_key(ctx, nd->kid[1]->lo, nd->kid[1]->hi) ? 0 : 1;
    order(ctx, nd->kid[f], out, n);
    order(ctx, nd->kid[1 - f], out, n);
}

static uint8_t *blobs(const size_t dim[3])
{
    size_t n = dim[0] * dim[1] * dim[2];
    uint8_t *v = malloc(n);
    for (size_t z = 0; z < dim[2]; z++)
        for (size_t y = 0; y < dim[1]; y++)
            for (size_t x = 0; x < dim[0]; x++) {
                double fx = x / (double)dim[0], fy = y / (double)dim[1];
                double fz = z / (double)dim[2], s = 0;
                s += 200 * exp(-((fx - .4) * (fx - .4) +
                                 (fy - .5) * (fy - .5) +
                                 (fz - .5) * (fz - .5)) * 20);
                s += 120 * exp(-((fx - .7) * (fx - .7) +
                                 (fy - .3) * (fy - .3) +
                                 (fz - .6) * (fz - .6)) * 40);
                s += 30 * sin(fx * 17) * sin(fy * 11) * sin(fz * 13);
                v[(z * dim[1] + y) * dim[0] + x] =
                    (uint8_t)(s < 0 ? 0 : s > 255 ? 255 : s);
            }
    return v;
}

static void scene_params(vp_params *p, int spv, float scale)
{
    vp_params_default(p);
    p->opacity_scalar.n = 3;
    p->opacity_scalar.x[0] = 20;  p->opacity_scalar.y[0] = 0;
    p->opacity_scalar.x[1] = 90;  p->opacity_scalar.y[1] = 0.3f;
    p->opacity_scalar.x[2] = 255; p->opacity_scalar.y[2] = 0.8f;
    p->opacity_gradient.n = 2;
    p->opacity_gradient.x[0] = 0;  p->opacity_gradient.y[0] = 0.2f;
    p->opacity_gradient.x[1] = 30; p->opacity_gradient.y[1] = 1;
    p->color.n = 2;
    p->color.x[0] = 0;   p->color.rgb[0][0] = 1; p->color.rgb[0][1] = 0.5f;
    p->color.x[1] = 255; p->color.rgb[1][1] = 1; p->color.rgb[1][2] = 0.7f;
    p->shading = 1;
    p->ambient = 0.1f;
    p->diffuse = 0.6f;
    p->specular = 0.3f;
    p->depthcue = 1;
    p->dc_front = 1.0f;
    p->dc_density = 0.5f;
    p->max_ray_opacity = 1.0f;
    p->min_opacity = 0.01f;
    p->slices_per_voxel = spv;
    p->image_scale = scale;
    p->width = p->height = 96;
}

/* flat: order the leaves, listed in a scrambled order, with
 * vp_brick_order (no tree); else traverse the k-d tree with
 * vp_brick_order_key at each node */
static double brick_diff(const uint8_t *vol, const size_t dim[3], int P,
                         const vp_params *p, int flat)
{
    vp_context *whole = vp_context_new(), *bc[16];
    vp_brick b;
    vp_interm wi;
    float *acc = NULL;
    int ord[16], no = 0;
    double md = 0;
    size_t lo0[3] = { 0, 0, 0 };
    whole_brick(&b, dim);
    if (vp_volume_set(whole, &b, VP_TYPE_UINT8, vol) ||
        vp_params_set(whole, p) || vp_render_interm(whole, &wi)) {
        tap_diag("whole render failed: %s", vp_error(whole));
        vp_context_free(whole);
        return 1e9;
    }
    nnodes = nleaves = 0;
    kd(lo0, dim, P);
    if (flat) {
        size_t slo[16][3], shi[16][3];
        int perm[16], rc;
        /* a scrambled listing: q -> 7q + 3 mod n (a permutation unless 7
         * divides n), else reversed */
        for (int q = 0; q < nleaves; q++)
            perm[q] = nleaves % 7 ? (q * 7 + 3) % nleaves : nleaves - 1 - q;
        for (int q = 0; q < nleaves; q++) {
            memcpy(slo[q], leaf_lo[perm[q]], sizeof slo[q]);
            memcpy(shi[q], leaf_hi[perm[q]], sizeof shi[q]);
        }
        rc = vp_brick_order(whole, nleaves, (const size_t (*)[3])slo,
                            (const size_t (*)[3])shi, ord);
        if (rc) {
            tap_diag("vp_brick_order: %s", vp_error(whole));
            vp_context_free(whole);
            return 1e9;
        }
        for (int q = 0; q < nleaves; q++)
            ord[q] = perm[ord[q]];
        no = nleaves;
    } else {
        order(whole, &nodes[0], ord, &no);
    }
    acc = calloc((size_t)wi.w * wi.h * 4, sizeof(float));
    for (int q = 0; q < no; q++) {
        int L = ord[q];
        vp_interm bi;
        bc[q] = vp_context_new();
        memcpy(b.lo, leaf_lo[L], sizeof b.lo);
        memcpy(b.hi, leaf_hi[L], sizeof b.hi);
        for (int d = 0; d < 3; d++) {
            b.glo[d] = b.lo[d] >= VP_GHOST ? b.lo[d] - VP_GHOST : 0;
            b.ghi[d] = b.hi[d] + VP_GHOST <= dim[d] ? b.hi[d] + VP_GHOST
                                                    : dim[d];
        }
        {
            /* the brick gets only its stored box, as a slave would */
            size_t sx = b.ghi[0] - b.glo[0], sy = b.ghi[1] - b.glo[1];
            size_t sz = b.ghi[2] - b.glo[2];
            uint8_t *sub = malloc(sx * sy * sz);
            for (size_t z = 0; z < sz; z++)
                for (size_t y = 0; y < sy; y++)
                    memcpy(&sub[(z * sy + y) * sx],
                           &vol[((z + b.glo[2]) * dim[1] + y + b.glo[1]) *
                                dim[0] + b.glo[0]], sx);
            if (vp_volume_set(bc[q], &b, VP_TYPE_UINT8, sub) ||
                vp_params_set(bc[q], p) || vp_render_interm(bc[q], &bi) ||
                bi.w != wi.w || bi.h != wi.h) {
                tap_diag("brick render failed: %s", vp_error(bc[q]));
                md = 1e9;
            } else {
                /* acc (front) over this brick (behind) */
                vp_over(acc, bi.rgba, wi.w, 0, 0, wi.w, wi.h);
            }
            vp_context_free(bc[q]);
            free(sub);
        }
    }
    for (size_t i = 0; i < (size_t)wi.w * wi.h * 4; i++) {
        double d = fabs(acc[i] - wi.rgba[i]);
        if (d > md)
            md = d;
    }
    free(acc);
    vp_context_free(whole);
    return md;
}

/* ---- 4. one context frame after frame against fresh contexts ---- */

/* A context that renders frame after frame clears only what the frame
 * before wrote, and vp_interm_copy expands a grey frame within its box
 * only: over a sequence that changes the view (all three principal
 * axes), the colour kind (grey pairs, RGBA), the image size and the
 * entry point (vp_render_interm, which expands in place, and
 * vp_render_interm_keep), each frame's RGBA image must equal bit for bit
 * that of a fresh context, which clears everything.  For the whole
 * volume and for a brick owning half of it (x < 20).  Returns the number
 * of frames that differ (-1 when a render fails). */
static int reuse_diff(const uint8_t *vol, const size_t dim[3], int half)
{
    static const char axes[6] = { 'y', 'x', 'y', 'z', 'x', 'y' };
    static const double degs[6] = { 25, 100, 80, 10, 30, 170 };
    vp_context *ctx = vp_context_new();
    vp_brick b;
    vp_params p;
    int bad = 0;
    whole_brick(&b, dim);
    if (half)
        b.hi[0] = 20;
    scene_params(&p, 1, 1.0f);
    if (vp_volume_set(ctx, &b, VP_TYPE_UINT8, vol))
        bad = -1;
    for (int f = 0; f < 12 && bad >= 0; f++) {
        vp_context *fresh = vp_context_new();
        vp_interm im, ref;
        float *cp = NULL;
        int keep = f % 3 != 2;
        rot(p.view, axes[f % 6], degs[f % 6]);
        p.color.n = f % 4 == 3 ? 2 : 0;     /* colour ramp, or grey */
        p.width = p.height = f == 7 ? 130 : 96;
        if (vp_volume_set(fresh, &b, VP_TYPE_UINT8, vol) ||
            vp_params_set(ctx, &p) || vp_params_set(fresh, &p) ||
            (keep ? vp_render_interm_keep(ctx, &im)
                  : vp_render_interm(ctx, &im)) ||
            vp_render_interm(fresh, &ref) || im.w != ref.w ||
            im.h != ref.h || !(cp = malloc((size_t)im.w * im.h * 4 *
                                           sizeof(float))) ||
            vp_interm_copy(ctx, cp, im.w, im.h)) {
            tap_diag("frame %d: %s%s", f, vp_error(ctx), vp_error(fresh));
            bad = -1;
        } else if (memcmp(cp, ref.rgba, (size_t)im.w * im.h * 4 *
                          sizeof(float)) ||
                   (!keep && memcmp(im.rgba, ref.rgba, (size_t)im.w *
                                    im.h * 4 * sizeof(float)))) {
            tap_diag("frame %d (%s, %s) differs from a fresh context's", f,
                     p.color.n ? "colour" : "grey",
                     keep ? "keep + copy" : "expanded");
            bad++;
        }
        free(cp);
        vp_context_free(fresh);
    }
    vp_context_free(ctx);
    return bad;
}

int main(void)
{
    double e32, e64, e128, m32, m64, m128;
    e32 = sphere_error(32, 128, &m32);
    e64 = sphere_error(64, 128, &m64);
    e128 = sphere_error(128, 128, &m128);
    tap_diag("sphere mean |err| 32^3 %.5f 64^3 %.5f 128^3 %.5f; max inside "
             "%.4f %.4f %.4f", e32, e64, e128, m32, m64, m128);
    /* tolerance: the partial-volume edge and the bilinear resampling
     * blur the silhouette by about one voxel, so the mean error is
     * O(1/n); at 128^3 it must be below 0.5% and the max error away from
     * the silhouette below 2% (alpha), and it must decrease with n */
    tap_ok(e64 < e32 && e128 < e64,
           "sphere: mean error shrinks with resolution (%.5f > %.5f > %.5f)",
           e32, e64, e128);
    tap_ok(e128 < 0.005, "sphere 128^3: mean |err| %.5f < 0.005", e128);
    tap_ok(m128 < 0.02, "sphere 128^3: max |err| away from the edge %.4f "
           "< 0.02", m128);
    {
        size_t dim[3] = { 41, 36, 30 };
        uint8_t *vol = blobs(dim);
        static const char axes[3] = { 'y', 'x', 'z' };
        static const double degs[3][2] = { { 30, 20 }, { 120, -35 },
                                           { 45, 0 } };
        for (int P = 2; P <= 9; P++) {
            vp_params p;
            double md;
            int spv = P == 5 || P == 9 ? 2 : P == 7 ? 4 : 1;
            float sc = P == 6 || P == 9 ? 2.0f : P == 8 ? 0.5f : 1.0f;
            scene_params(&p, spv, sc);
            p.mode = P == 3 ? VP_MODE_OCTREE : P == 4 ? VP_MODE_BRUTE
                     : P == 9 ? VP_MODE_POST : VP_MODE_CLASSIFIED;
            rot(p.view, axes[P % 3], degs[P % 3][0]);
            rot(p.view, 'x', degs[P % 3][1]);
            for (int flat = 0; flat < 2; flat++) {
                md = brick_diff(vol, dim, P, &p, flat);
                tap_ok(md <= 1e-4, "bricks P=%d (%s, spv %d, scale %g, %s): "
                       "max diff vs whole %.2g <= 1e-4", P,
                       p.mode == VP_MODE_OCTREE ? "octree"
                       : p.mode == VP_MODE_BRUTE ? "brute"
                       : p.mode == VP_MODE_POST ? "post" : "classified",
                       spv, (double)sc, flat ? "vp_brick_order on the "
                       "leaves" : "k-d tree order", md);
            }
        }
        free(vol);
    }
    {
        size_t dim[3] = { 41, 36, 30 };
        uint8_t *vol = blobs(dim);
        for (int half = 0; half < 2; half++) {
            int bad = reuse_diff(vol, dim, half);
            tap_ok(bad == 0, "%s: 12 frames in one context (views, grey/"
                   "colour, sizes, keep + copy / expanded) equal fresh "
                   "contexts' bit for bit (%d differ)",
                   half ? "half brick" : "whole volume", bad);
        }
        free(vol);
    }
    /* vp_brick_order refuses what is not a k-d partition, naming bricks */
    {
        size_t dim[3] = { 3, 3, 1 };
        uint8_t vol[9] = { 0 };
        vp_context *ctx = vp_context_new();
        vp_brick b;
        vp_params p;
        int ord[5], rc;
        /* two overlapping bricks */
        static const size_t olo[2][3] = { { 0, 0, 0 }, { 1, 1, 0 } };
        static const size_t ohi[2][3] = { { 2, 2, 1 }, { 3, 3, 1 } };
        /* a pinwheel: four bricks round a centre one, no plane cuts
         * through all five */
        static const size_t plo[5][3] = { { 0, 0, 0 }, { 2, 0, 0 },
                                          { 1, 2, 0 }, { 0, 1, 0 },
                                          { 1, 1, 0 } };
        static const size_t phi[5][3] = { { 2, 1, 1 }, { 3, 2, 1 },
                                          { 3, 3, 1 }, { 1, 3, 1 },
                                          { 2, 2, 1 } };
        whole_brick(&b, dim);
        scene_params(&p, 1, 1.0f);
        vp_volume_set(ctx, &b, VP_TYPE_UINT8, vol);
        vp_params_set(ctx, &p);
        rc = vp_brick_order(ctx, 2, olo, ohi, ord);
        tap_ok(rc == VP_ERR_BAD_VALUE && strstr(vp_error(ctx), "bricks 0 and 1"),
               "vp_brick_order: overlapping bricks refused (%s)",
               vp_error(ctx));
        rc = vp_brick_order(ctx, 5, plo, phi, ord);
        tap_ok(rc == VP_ERR_BAD_VALUE && strstr(vp_error(ctx), "not a k-d partition"),
               "vp_brick_order: a pinwheel (not a k-d partition) refused "
               "(%s)", vp_error(ctx));
        vp_context_free(ctx);
    }
    /* partly and wholly out of view (the warp's per-row ranges) */
    {
        size_t dim[3] = { 41, 36, 30 };
        uint8_t *vol = blobs(dim);
        static const double shifts[4][2] = { { 0.45, 0.1 }, { -0.6, 0.3 },
                                             { 0.2, -0.05 }, { 3.0, 0.0 } };
        for (int c = 0; c < 4; c++) {
            vp_context *ctx = vp_context_new();
            vp_brick b;
            vp_params p;
            int W = c % 2 ? 333 : 1024, H = c % 2 ? 1024 : 211, rc, bad = 0;
            float *out = malloc((size_t)W * H * 4 * sizeof(float));
            double asum = 0;
            whole_brick(&b, dim);
            scene_params(&p, 1, 1.0f);
            p.width = W;
            p.height = H;
            p.tx = shifts[c][0];
            p.ty = shifts[c][1];
            rot(p.view, 'z', 35);
            rot(p.view, 'y', 60);
            rc = vp_volume_set(ctx, &b, VP_TYPE_UINT8, vol);
            if (!rc) rc = vp_params_set(ctx, &p);
            if (!rc) rc = vp_render(ctx, out);
            for (size_t i = 0; !rc && i < (size_t)W * H * 4; i++) {
                if (!isfinite(out[i]) || out[i] < 0 || out[i] > 1.0001f)
                    bad++;
                if (i % 4 == 3)
                    asum += out[i];
            }
            tap_ok(rc == 0 && bad == 0 && (c == 3 ? asum == 0 : asum > 0),
                   "%dx%d image shifted (%g, %g): renders, %d bad values, "
                   "alpha sum %.1f%s", W, H, shifts[c][0], shifts[c][1],
                   bad, asum, c == 3 ? " (out of view: 0)" : "");
            vp_context_free(ctx);
            free(out);
        }
        free(vol);
    }
    /* tiny and odd cases */
    {
        static const size_t dims[4][3] = { { 1, 1, 1 }, { 1, 1, 7 },
                                           { 2, 2, 2 }, { 5, 3, 1 } };
        for (int c = 0; c < 4; c++) {
            size_t n = dims[c][0] * dims[c][1] * dims[c][2];
            uint8_t *v = malloc(n);
            float *out = malloc(3 * 5 * 4 * sizeof(float));
            vp_context *ctx = vp_context_new();
            vp_brick b;
            vp_params p;
            int rc;
            memset(v, 200, n);
            whole_brick(&b, dims[c]);
            vp_params_default(&p);
            p.width = 3;
            p.height = 5;
            p.shading = 1;
            rot(p.view, 'y', 45);
            rc = vp_volume_set(ctx, &b, VP_TYPE_UINT8, v);
            if (!rc) rc = vp_params_set(ctx, &p);
            if (!rc) rc = vp_render(ctx, out);
            tap_ok(rc == 0 && out[(2 * 3 + 1) * 4 + 3] > 0.0f,
                   "%zux%zux%zu volume, 3x5 image, 45 deg: renders, centre "
                   "alpha %.3f", dims[c][0], dims[c][1], dims[c][2],
                   (double)(rc ? -1 : out[(2 * 3 + 1) * 4 + 3]));
            vp_context_free(ctx);
            free(v);
            free(out);
        }
    }
    return tap_done();
}
