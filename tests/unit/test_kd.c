/*
 * test_kd.c: k-d decomposition (common/kd.c).  For P = 1..16 the bricks
 * must tile the volume exactly (every voxel in one brick), and on a
 * volume whose opaque voxels are a ball off to one side the non-empty
 * counts must be balanced: max/mean <= 1 + levels*P*plane/total, where
 * plane is the ball's largest cross-section (pi r^2) and levels =
 * ceil(log2 P): cuts fall on voxel planes, so each split level can miss
 * its target by at most one plane of the ball.  The counts with
 * gradient opacity: a closed form (a cube's faces) and the renderer's
 * own count (vp_count_nonempty).
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "kd.h"
#include "tap.h"

static void fill_ball(uint8_t *v, const size_t d[3], double cx, double cy,
                      double cz, double r)
{
    size_t x, y, z, i = 0;
    for (z = 0; z < d[2]; z++)
        for (y = 0; y < d[1]; y++)
            for (x = 0; x < d[0]; x++, i++) {
                double dx = x - cx, dy = y - cy, dz = z - cz;
                v[i] = dx * dx + dy * dy + dz * dz <= r * r ? 200 : 10;
            }
}

/* A transfer function of scalar opacity alone. */
static const kd_tf *scalar_tf(kd_tf *tf, const vp_ramp *r, float min_op)
{
    memset(tf, 0, sizeof *tf);
    tf->scalar = r;
    tf->min_opacity = min_op;
    tf->spacing[0] = tf->spacing[1] = tf->spacing[2] = 1;
    return tf;
}

/* Gradient opacity: a cube of 200 in 10, spacing (1, 1, 4), a gradient
 * ramp that is 0 below 40 and 1 from 41: inside the cube the gradient
 * is 0, on its x and y faces 95 (the central difference (200 - 10) / 2),
 * on its z faces 95 / 4 < 40; so exactly the cube's voxels on an x or y
 * face show, 10 * (10^2 - 8^2) = 360 of 1000 (closed form).  Fed in two
 * slabs cut through the cube, with the plane either side, as the master
 * reads the file. */
static void test_gradient_cube(void)
{
    size_t d[3] = { 20, 18, 16 }, n = 20 * 18 * 16, x, y, z, i = 0;
    size_t z0[3] = { 0, 0, 0 };
    uint8_t *v = malloc(n);
    vp_ramp s, gr;
    kd_tf tf;
    kd_grid *g = kd_grid_new(d, 2);
    uint64_t total;
    int rc;

    for (z = 0; z < d[2]; z++)
        for (y = 0; y < d[1]; y++)
            for (x = 0; x < d[0]; x++, i++)
                v[i] = x >= 4 && x < 14 && y >= 3 && y < 13 && z >= 2
                    && z < 12 ? 200 : 10;
    memset(&s, 0, sizeof s);
    s.n = 2, s.x[1] = 255, s.y[1] = 1;
    memset(&gr, 0, sizeof gr);
    gr.n = 3, gr.x[1] = 40, gr.x[2] = 41, gr.y[2] = 1;
    scalar_tf(&tf, &s, 0.1f);
    tf.gradient = &gr;
    tf.spacing[2] = 4;
    rc = kd_grid_add_slab(g, 0, 7, v, 0, 8, VP_TYPE_UINT8, &tf);
    rc |= kd_grid_add_slab(g, 7, 16, v + 6 * d[0] * d[1], 6, 16,
                           VP_TYPE_UINT8, &tf);
    total = kd_grid_sum(g, z0, d);
    tap_ok(rc == 0 && total == 360, "gradient opacity: the cube's x and y "
           "faces count, its inside and z faces do not (%llu, expected "
           "360)", (unsigned long long)total);
    tf.gradient = NULL;
    memset(g->count, 0, g->g[0] * g->g[1] * g->g[2] * sizeof *g->count);
    kd_grid_add_slab(g, 0, 16, v, 0, 16, VP_TYPE_UINT8, &tf);
    total = kd_grid_sum(g, z0, d);
    tap_ok(total == 1000, "without a gradient ramp the whole cube counts "
           "(%llu, expected 1000)", (unsigned long long)total);
    kd_grid_free(g);
    free(v);
}

/* Against the renderer: a soft ball (a range of gradient magnitudes)
 * with anisotropic spacing; the grid's count must match
 * vp_count_nonempty on the whole volume within 1% (the renderer
 * quantises the gradient magnitude on the ramp's breakpoints).  With
 * refinement on, the renderer counts the refined voxels; the grid counts
 * the file's, which is what the bricks are cut in. */
static void test_gradient_renderer(void)
{
    size_t d[3] = { 40, 36, 30 }, n = 40 * 36 * 30, x, y, z, i = 0;
    size_t z0[3] = { 0, 0, 0 }, ref = 0;
    uint8_t *v = malloc(n);
    vp_context *ctx = vp_context_new();
    vp_params p;
    vp_brick b;
    kd_tf tf;
    kd_grid *g = kd_grid_new(d, 0);
    double m[12] = { 1, 0, 0, 0, 0, 1.5, 0, 0, 0, 0, 2, 0 };
    uint64_t total;
    int rc;

    for (z = 0; z < d[2]; z++)
        for (y = 0; y < d[1]; y++)
            for (x = 0; x < d[0]; x++, i++) {
                double dx = x - 19.5, dy = (y - 17.0) * 1.5,
                    dz = (z - 14.0) * 2, r2 = dx * dx + dy * dy + dz * dz;
                v[i] = (uint8_t)(250 * exp(-r2 / 200.0) + 0.5);
            }
    vp_params_default(&p);
    p.opacity_scalar.n = 2;
    p.opacity_scalar.x[0] = 0, p.opacity_scalar.y[0] = 0;
    p.opacity_scalar.x[1] = 255, p.opacity_scalar.y[1] = 1;
    p.opacity_gradient.n = 3;
    p.opacity_gradient.x[0] = 0, p.opacity_gradient.y[0] = 0;
    p.opacity_gradient.x[1] = 5, p.opacity_gradient.y[1] = 0;
    p.opacity_gradient.x[2] = 20, p.opacity_gradient.y[2] = 1;
    p.min_opacity = 0.05f;
    p.max_anisotropy = 0;   /* count the voxels themselves, not refined */
    memset(&b, 0, sizeof b);
    for (i = 0; i < 3; i++)
        b.dim[i] = b.hi[i] = b.ghi[i] = d[i];
    rc = vp_volume_set(ctx, &b, VP_TYPE_UINT8, v) < 0
        || vp_volume_xform_set(ctx, m) < 0 || vp_params_set(ctx, &p) < 0
        || vp_count_nonempty(ctx, z0, d, &ref) < 0;
    memset(&tf, 0, sizeof tf);
    tf.scalar = &p.opacity_scalar;
    tf.gradient = &p.opacity_gradient;
    tf.min_opacity = p.min_opacity;
    tf.spacing[0] = 1, tf.spacing[1] = 1.5, tf.spacing[2] = 2;
    rc |= kd_grid_add_slab(g, 0, d[2], v, 0, d[2], VP_TYPE_UINT8, &tf);
    total = kd_grid_sum(g, z0, d);
    tap_ok(rc == 0 && ref > 1000 && ref < n / 2
           && fabs((double)total - (double)ref) <= 0.01 * (double)ref,
           "gradient opacity: the grid counts %llu voxels, the renderer "
           "%zu (within 1%%; %s)", (unsigned long long)total, ref,
           vp_error(ctx));
    kd_grid_free(g);
    vp_context_free(ctx);
    free(v);
}

/* Moving cuts: the slab of test_kd's measured-time case (uniform 8x8x48,
 * cut at z = 24, the far brick 3x as slow): the balanced cut is 32
 * (closed form, as there); half a step goes to 28; a held box that ends
 * at 28 stops the cut there; P = 4 bricks of a ball stay a tiling
 * inside what they hold. */
static void test_move_cuts(void)
{
    size_t t[3] = { 8, 8, 48 }, lo[4][3], hi[4][3], hlo[4][3], hhi[4][3];
    uint8_t *u = malloc(8 * 8 * 48);
    double cost[4] = { 1, 3, 1, 1 }, pred = 0;
    char err[256] = "";
    vp_ramp r;
    kd_tf tf;
    kd_grid *g = kd_grid_new(t, 4);
    int rc, k, a;

    memset(&r, 0, sizeof r);
    r.n = 2, r.x[1] = 255, r.y[1] = 1;
    memset(u, 200, 8 * 8 * 48);
    kd_grid_add_slab(g, 0, 48, u, 0, 48, VP_TYPE_UINT8,
                     scalar_tf(&tf, &r, 0.05f));
    kd_grid_prefix(g);
#define SET2(cut, h0, h1) do {                                            \
        for (a = 0; a < 3; a++) {                                        \
            lo[0][a] = hlo[0][a] = lo[1][a] = hlo[1][a] = 0;             \
            hi[0][a] = hhi[0][a] = hi[1][a] = hhi[1][a] = t[a];          \
        }                                                                \
        hi[0][2] = lo[1][2] = (cut);                                     \
        hhi[0][2] = (h0);                                                \
        hlo[1][2] = (h1);                                                \
    } while (0)
    SET2(24, 40, 8);
    rc = kd_move_cuts(g, 2, (const size_t (*)[3])hlo,
                      (const size_t (*)[3])hhi, NULL, NULL, lo, hi, cost, NULL, 1.0, &pred,
                      err, sizeof err);
    tap_ok(rc == 0 && hi[0][2] == 32 && lo[1][2] == 32
           && fabs(pred - 1) < 1e-9, "moved cut: at z = %zu (expected 32), "
           "predicted imbalance %.3f %s", hi[0][2], pred, err);
    SET2(24, 40, 8);
    rc = kd_move_cuts(g, 2, (const size_t (*)[3])hlo,
                      (const size_t (*)[3])hhi, NULL, NULL, lo, hi, cost, NULL, 0.5, NULL,
                      err, sizeof err);
    tap_ok(rc == 0 && hi[0][2] == 28, "half a step: z = %zu (expected 28)",
           hi[0][2]);
    SET2(24, 28, 8);
    rc = kd_move_cuts(g, 2, (const size_t (*)[3])hlo,
                      (const size_t (*)[3])hhi, NULL, NULL, lo, hi, cost, NULL, 1.0, NULL,
                      err, sizeof err);
    tap_ok(rc == 0 && hi[0][2] == 28 && lo[1][2] == 28,
           "held box: the cut stops at z = %zu (expected 28)", hi[0][2]);
    SET2(24, 40, 30);
    rc = kd_move_cuts(g, 2, (const size_t (*)[3])hlo,
                      (const size_t (*)[3])hhi, NULL, NULL, lo, hi, cost, NULL, 1.0, NULL,
                      err, sizeof err);
    tap_ok(rc == KD_ERR_ARG && strstr(err, "not inside") != NULL,
           "a brick outside its held box is refused: %s", err);
    kd_grid_free(g);
    free(u);
    {   /* P = 4 on a ball: still a tiling, each inside its held box */
        size_t d[3] = { 40, 36, 32 }, n = 40 * 36 * 32, z0[3] = { 0, 0, 0 };
        uint8_t *v = malloc(n), *own = calloc(n, 1);
        size_t x, y, z, bad = 0, i;
        g = kd_grid_new(d, 2);
        fill_ball(v, d, 25, 18, 10, 9);
        kd_grid_add_slab(g, 0, d[2], v, 0, d[2], VP_TYPE_UINT8,
                         scalar_tf(&tf, &r, 0.1f));
        rc = kd_grid_prefix(g);
        if (rc == 0)
            rc = kd_split(g, 4, lo, hi, NULL, NULL, err, sizeof err);
        for (k = 0; k < 4; k++)
            for (a = 0; a < 3; a++) {
                hlo[k][a] = lo[k][a] > 6 ? lo[k][a] - 6 : 0;
                hhi[k][a] = hi[k][a] + 6 < d[a] ? hi[k][a] + 6 : d[a];
            }
        if (rc == 0)
            rc = kd_move_cuts(g, 4, (const size_t (*)[3])hlo,
                              (const size_t (*)[3])hhi, NULL, NULL, lo, hi, cost, NULL, 1.0,
                              NULL, err, sizeof err);
        for (k = 0; k < 4 && rc == 0; k++) {
            for (a = 0; a < 3; a++)
                bad += lo[k][a] < hlo[k][a] || hi[k][a] > hhi[k][a];
            for (z = lo[k][2]; z < hi[k][2]; z++)
                for (y = lo[k][1]; y < hi[k][1]; y++)
                    for (x = lo[k][0]; x < hi[k][0]; x++)
                        own[(z * d[1] + y) * d[0] + x]++;
        }
        for (i = 0; i < n; i++)
            bad += own[i] != 1;
        tap_ok(rc == 0 && bad == 0 && kd_grid_sum(g, z0, d) > 0,
               "P=4 moved cuts still tile the volume inside the held boxes "
               "(%zu bad) %s", bad, err);
        kd_grid_free(g);
        free(v);
        free(own);
    }
}

/* Fixed times (a PE's serial work, kd_move_cuts' extra): on a uniform
 * slab, bricks that cost the same per count, PE 0 with a fixed time of
 * a third of the total must get a third of the counts less than PE 1
 * (closed form: (1 - e) / 2 of the counts, e = the fixed time's share),
 * the cut at z = 16 of 48; the same on PE 1 puts it at 32; a negative
 * fixed time is refused. */
static void test_move_extra(void)
{
    size_t t[3] = { 8, 8, 48 }, lo[2][3], hi[2][3], hlo[2][3], hhi[2][3];
    uint8_t *u = malloc(8 * 8 * 48);
    double cost[2] = { 1, 1 }, ex0[2] = { 2.0 / 3, 0 }, ex1[2] = { 0, 2.0 / 3 };
    double bad[2] = { -1, 0 }, pred = 0;
    char err[256] = "";
    vp_ramp r;
    kd_tf tf;
    kd_grid *g = kd_grid_new(t, 4);
    int rc, a;

    memset(&r, 0, sizeof r);
    r.n = 2, r.x[1] = 255, r.y[1] = 1;
    memset(u, 200, 8 * 8 * 48);
    kd_grid_add_slab(g, 0, 48, u, 0, 48, VP_TYPE_UINT8,
                     scalar_tf(&tf, &r, 0.05f));
    kd_grid_prefix(g);
#define SETX() do {                                                               for (a = 0; a < 3; a++) {                                                    lo[0][a] = hlo[0][a] = lo[1][a] = hlo[1][a] = 0;                         hi[0][a] = hhi[0][a] = hi[1][a] = hhi[1][a] = t[a];                  }                                                                        hi[0][2] = lo[1][2] = 24;                                            } while (0)
    SETX();
    rc = kd_move_cuts(g, 2, (const size_t (*)[3])hlo,
                      (const size_t (*)[3])hhi, NULL, NULL, lo, hi, cost,
                      ex0, 1.0, &pred, err, sizeof err);
    tap_ok(rc == 0 && hi[0][2] == 16 && lo[1][2] == 16
           && fabs(pred - 1) < 1e-9, "fixed time on pe 0: cut at z = %zu "
           "(expected 16), predicted %.4f (expected 1) %s", hi[0][2], pred,
           err);
    SETX();
    rc = kd_move_cuts(g, 2, (const size_t (*)[3])hlo,
                      (const size_t (*)[3])hhi, NULL, NULL, lo, hi, cost,
                      ex1, 1.0, &pred, err, sizeof err);
    tap_ok(rc == 0 && hi[0][2] == 32 && fabs(pred - 1) < 1e-9,
           "fixed time on pe 1: cut at z = %zu (expected 32), predicted "
           "%.4f %s", hi[0][2], pred, err);
    SETX();
    rc = kd_move_cuts(g, 2, (const size_t (*)[3])hlo,
                      (const size_t (*)[3])hhi, NULL, NULL, lo, hi, cost,
                      bad, 1.0, &pred, err, sizeof err);
    tap_ok(rc == KD_ERR_ARG && strstr(err, "fixed time of brick 0: -1")
           && hi[0][2] == 24, "a negative fixed time is refused: %s", err);
#undef SETX
    kd_grid_free(g);
    free(u);
}

/* kd_view_key against the renderer: over 600 random views and three
 * index-to-world maps (identity, anisotropic spacing with refinement,
 * a permuted and mirrored one as patient orientations give), the key
 * must name the axis of the largest component of vp_view_toward's
 * direction and its sign (views within 1e-6 of a tie left out). */
static void test_view_key(void)
{
    static const double maps[3][12] = {
        { 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0 },
        { 1, 0, 0, 0, 0, 1.5, 0, 0, 0, 0, 3, 0 },
        { 0, -1, 0, 0, 0, 0, 2, 0, 1.2, 0, 0, 0 },
    };
    size_t d[3] = { 20, 16, 12 }, n = 20 * 16 * 12;
    uint8_t *v = malloc(n);
    unsigned seed = 7;
    int mi, k, bad = 0, tried = 0, seen[KD_VIEW_KEYS] = { 0 }, all = 1;
    char err[512] = "";

    fill_ball(v, d, 10, 8, 6, 5);
    for (mi = 0; mi < 3; mi++) {
        vp_context *ctx = vp_context_new();
        vp_params p;
        vp_brick b;

        memset(&b, 0, sizeof b);
        for (k = 0; k < 3; k++)
            b.dim[k] = b.hi[k] = b.ghi[k] = d[k];
        vp_params_default(&p);
        if (ctx == NULL || vp_volume_set(ctx, &b, VP_TYPE_UINT8, v) < 0
            || vp_volume_xform_set(ctx, maps[mi]) < 0) {
            bad++;
            vp_context_free(ctx);
            continue;
        }
        for (k = 0; k < 200; k++) {
            double t[3], m1, m2;
            int a = 2, key, want;
            vp_params_default(&p);
            vp_view_rotate(p.view, 0, rand_r(&seed) % 3600 / 10.0);
            vp_view_rotate(p.view, 1, rand_r(&seed) % 3600 / 10.0);
            vp_view_rotate(p.view, 2, rand_r(&seed) % 3600 / 10.0);
            if (vp_params_set(ctx, &p) < 0 || vp_view_toward(ctx, t) < 0) {
                snprintf(err, sizeof err, "%s", vp_error(ctx));
                bad++;
                continue;
            }
            if (fabs(t[0]) > fabs(t[2]))
                a = 0;
            if (fabs(t[1]) > fabs(t[a]))
                a = 1;
            m1 = fabs(t[a]);
            m2 = fmax(fabs(t[(a + 1) % 3]), fabs(t[(a + 2) % 3]));
            if (m1 - m2 < 1e-6)
                continue;
            tried++;
            want = 2 * a + (t[a] > 0);
            key = kd_view_key(p.view, maps[mi]);
            bad += key != want;
            if (key >= 0 && key < KD_VIEW_KEYS)
                seen[key] = 1;
        }
        vp_context_free(ctx);
    }
    for (k = 0; k < KD_VIEW_KEYS; k++)
        all &= seen[k];
    tap_ok(bad == 0 && tried > 500 && all, "view key = principal axis and "
           "side of vp_view_toward on %d views (%d differ; every key "
           "seen: %d) %s", tried, bad, all, err);
    {
        double zero[16] = { 0 };
        tap_ok(kd_view_key(zero, maps[0]) == -1,
               "a singular view has no key");
    }
    free(v);
}

/* Prefix sums: on a 37x29x23 ball with a speckle, cell 3 (the far cells
 * cut short), kd_grid_sum over 300 random cell boxes with the sums must
 * equal the voxels above the threshold counted straight from the array
 * (the reference); kd_grid_add_slab drops the sums. */
static void test_prefix(void)
{
    size_t d[3] = { 37, 29, 23 }, n = 37 * 29 * 23, i, x, y, z;
    uint8_t *v = malloc(n);
    unsigned seed = 7;
    vp_ramp r;
    kd_tf tf;
    kd_grid *g = kd_grid_new(d, 3);
    int k, a, bad = 0, rc;

    memset(&r, 0, sizeof r);
    r.n = 2, r.x[1] = 255, r.y[1] = 1;
    fill_ball(v, d, 20, 12, 9, 10);
    for (i = 0; i < n; i += 1 + (rand_r(&seed) % 13))
        v[i] = 200;
    kd_grid_add_slab(g, 0, d[2], v, 0, d[2], VP_TYPE_UINT8,
                     scalar_tf(&tf, &r, 0.5f));
    rc = kd_grid_prefix(g);
    for (k = 0; k < 300 && rc == 0; k++) {
        size_t lo[3], hi[3];
        uint64_t ref = 0;
        for (a = 0; a < 3; a++) {
            size_t c0 = rand_r(&seed) % g->g[a];
            size_t c1 = c0 + 1 + rand_r(&seed) % (g->g[a] - c0);
            lo[a] = c0 * 3;
            hi[a] = c1 * 3 < d[a] ? c1 * 3 : d[a];
        }
        for (z = lo[2]; z < hi[2]; z++)
            for (y = lo[1]; y < hi[1]; y++)
                for (x = lo[0]; x < hi[0]; x++)
                    ref += v[(z * d[1] + y) * d[0] + x] > 127;
        bad += kd_grid_sum(g, lo, hi) != ref;
    }
    tap_ok(rc == 0 && g->sum != NULL && bad == 0,
           "prefix sums: %d of 300 boxes differ from the voxels counted",
           bad);
    kd_grid_add_slab(g, 0, 1, v, 0, 2, VP_TYPE_UINT8, &tf);
    tap_ok(g->sum == NULL, "kd_grid_add_slab drops the prefix sums");
    kd_grid_free(g);
    free(v);
}

/* The cut of P = 2 bricks of g after a move at step 1, as the reference
 * finds it: a copy of the counts re-weighed by kd_grid_weigh on the
 * measured bricks, and the cell boundary along the split axis where the
 * part below weighs nearest half. */
static size_t ref_cut(const kd_grid *g, const size_t (*mlo)[3],
                      const size_t (*mhi)[3], const double *cost, int axis,
                      double *imb)
{
    kd_grid *w = kd_grid_new(g->dim, g->cell);
    size_t lo[3] = { 0, 0, 0 }, hi[3], c, best = 0;
    double tot, bestd = -1, left = 0;
    char err[256];

    memcpy(w->count, g->count,
           g->g[0] * g->g[1] * g->g[2] * sizeof *w->count);
    kd_grid_weigh(w, 2, mlo, mhi, cost, err, sizeof err);
    memcpy(hi, g->dim, sizeof hi);
    tot = (double)kd_grid_sum(w, lo, hi);
    for (c = 1; c < g->g[axis]; c++) {
        double dd;
        hi[axis] = c * g->cell;
        dd = fabs((double)kd_grid_sum(w, lo, hi) - tot / 2);
        if (bestd < 0 || dd < bestd) {
            bestd = dd;
            best = c * g->cell;
            left = (double)kd_grid_sum(w, lo, hi);
        }
    }
    *imb = (left > tot - left ? left : tot - left) * 2 / tot;
    kd_grid_free(w);
    return best;
}

/* kd_move_cuts against the re-weighed copy (ref_cut) on an off-centre
 * ball: from the split, and from cuts moved two cells since the
 * measured bricks (the master's frame in flight): the same cut and
 * predicted imbalance, without a copy of the grid. */
static void test_move_ref(void)
{
    size_t d[3] = { 40, 36, 32 }, n = 40 * 36 * 32;
    size_t lo[2][3], hi[2][3], mlo[2][3], mhi[2][3], hlo[2][3], hhi[2][3];
    uint8_t *v = malloc(n);
    double cost[2] = { 1.0, 2.5 }, pred = 0, imb = 0;
    char err[256] = "";
    vp_ramp r;
    kd_tf tf;
    kd_grid *g = kd_grid_new(d, 2);
    size_t want;
    int rc, a, ax;

    memset(&r, 0, sizeof r);
    r.n = 2, r.x[1] = 255, r.y[1] = 1;
    fill_ball(v, d, 25, 18, 10, 9);
    kd_grid_add_slab(g, 0, d[2], v, 0, d[2], VP_TYPE_UINT8,
                     scalar_tf(&tf, &r, 0.1f));
    rc = kd_split(g, 2, mlo, mhi, NULL, NULL, err, sizeof err);
    rc |= kd_grid_prefix(g);
    for (ax = 0; ax < 3 && mhi[0][ax] == d[ax]; ax++)
        ;
    for (a = 0; a < 3; a++)
        hlo[0][a] = hlo[1][a] = 0, hhi[0][a] = hhi[1][a] = d[a];
    want = ref_cut(g, (const size_t (*)[3])mlo, (const size_t (*)[3])mhi,
                   cost, ax, &imb);
    memcpy(lo, mlo, sizeof lo);
    memcpy(hi, mhi, sizeof hi);
    if (rc == 0)
        rc = kd_move_cuts(g, 2, (const size_t (*)[3])hlo,
                          (const size_t (*)[3])hhi, NULL, NULL, lo, hi,
                          cost, NULL, 1.0, &pred, err, sizeof err);
    tap_ok(rc == 0 && ax < 3 && hi[0][ax] == want && lo[1][ax] == want
           && fabs(pred - imb) < 1e-9, "moved cut along %d: %zu, the "
           "re-weighed copy's %zu (from %zu); predicted %.6f, %.6f %s", ax,
           hi[0][ax], want, mhi[0][ax], pred, imb, err);
    memcpy(lo, mlo, sizeof lo);
    memcpy(hi, mhi, sizeof hi);
    hi[0][ax] = lo[1][ax] = mhi[0][ax] - 4;
    if (rc == 0)
        rc = kd_move_cuts(g, 2, (const size_t (*)[3])hlo,
                          (const size_t (*)[3])hhi,
                          (const size_t (*)[3])mlo,
                          (const size_t (*)[3])mhi, lo, hi, cost, NULL, 1.0,
                          &pred, err, sizeof err);
    tap_ok(rc == 0 && hi[0][ax] == want && fabs(pred - imb) < 1e-9,
           "moved cut from cuts moved since the measured bricks: %zu "
           "(expected %zu) %s", hi[0][ax], want, err);
    kd_grid_free(g);
    g = kd_grid_new(d, 2);
    kd_grid_add_slab(g, 0, d[2], v, 0, d[2], VP_TYPE_UINT8, &tf);
    rc = kd_move_cuts(g, 2, (const size_t (*)[3])hlo,
                      (const size_t (*)[3])hhi, NULL, NULL, lo, hi, cost, NULL,
                      1.0, NULL, err, sizeof err);
    tap_ok(rc == KD_ERR_ARG && strstr(err, "prefix sums") != NULL,
           "a grid without prefix sums is refused: %s", err);
    kd_grid_free(g);
    free(v);
}

/* Per-count cost of cells at cell x along axis 0 in frame k of a
 * 36-frame orbit: a view-dependent ramp across the volume. */
static double orbit_cost(const kd_grid *g, size_t cx, int k)
{
    double u = ((double)cx + 0.5) / (double)g->g[0] * 2 - 1;
    return 1 + 0.9 * sin(2 * M_PI * k / 36) * u;
}

/* True time of the cells [c0, c1) along axis 0 (whole along 1, 2), from
 * marg[x], the counts of the cells at x. */
static double orbit_time(const kd_grid *g, const double *marg, size_t c0,
                         size_t c1, int k)
{
    double t = 0;
    size_t x;

    for (x = c0; x < c1; x++)
        t += marg[x] * orbit_cost(g, x, k);
    return t;
}

/* An orbit through the cut mover: P = 2 on an off-centre ball cut
 * across x, each frame's true times from orbit_cost, the cuts moved
 * half a step after each frame as the master does (pipelined: the times
 * of frame k come back after frame k+1 was sent with the cuts moved
 * after frame k-1, so the move starts from those and weighs frame k's).
 * Against the balanced cut of each frame found by trying every cell
 * (the reference): after 4 frames the cut is never further from it
 * than 2 drift + 1 cells (drift = the most the reference moves in a
 * frame: a step-1/2 filter lags a ramp by (1 - s) / s drifts a move,
 * twice with the frame in flight, and one cell is the rounding), and
 * the cut turns back at most 4 times in 36 frames (the reference turns
 * twice: the ramp's sine).  Measured: 1 cell, 2 turns; weighing the
 * times on the cuts in flight instead of those measured (meas NULL, as
 * the master did before) overshoots: 2 cells, 8 turns. */
static void test_move_orbit(void)
{
    enum { N = 36 };
    size_t d[3] = { 48, 40, 36 }, n = 48 * 40 * 36, opt[N], sent[N + 2];
    size_t lo[2][3], hi[2][3], hlo[2][3], hhi[2][3], mlo[2][3], mhi[2][3];
    uint8_t *v = malloc(n);
    char err[256] = "";
    vp_ramp r;
    kd_tf tf;
    kd_grid *g = kd_grid_new(d, 1);
    double cost[2], drift = 0, worst = 0, e, marg[48] = { 0 };
    int k, a, rc, turns = 0, dir = 0, wrong = getenv("KD_ORBIT_OLD") != 0;

    memset(&r, 0, sizeof r);
    r.n = 2, r.x[1] = 255, r.y[1] = 1;
    fill_ball(v, d, 30, 20, 16, 13);
    kd_grid_add_slab(g, 0, d[2], v, 0, d[2], VP_TYPE_UINT8,
                     scalar_tf(&tf, &r, 0.1f));
    rc = kd_grid_prefix(g);
    for (k = 0; k < (int)(g->g[0] * g->g[1] * g->g[2]); k++)
        marg[k % g->g[0]] += (double)g->count[k];
    for (k = 0; k < N; k++) {   /* the reference: every cell tried */
        double tot = orbit_time(g, marg, 0, g->g[0], k), bestd = -1;
        size_t c;
        for (c = 1; c < g->g[0]; c++) {
            double dd = fabs(orbit_time(g, marg, 0, c, k) - tot / 2);
            if (bestd < 0 || dd < bestd)
                bestd = dd, opt[k] = c;
        }
        if (k > 0 && fabs((double)opt[k] - (double)opt[k - 1]) > drift)
            drift = fabs((double)opt[k] - (double)opt[k - 1]);
    }
    for (a = 0; a < 3; a++) {
        lo[0][a] = lo[1][a] = hlo[0][a] = hlo[1][a] = 0;
        hi[0][a] = hi[1][a] = hhi[0][a] = hhi[1][a] = d[a];
    }
    /* sent[k]: the cut (in cells) frame k is rendered with */
    sent[0] = sent[1] = 24;
    for (k = 0; k < N && rc == 0; k++) {
        hi[0][0] = lo[1][0] = sent[k + 1] * g->cell;
        memcpy(mlo, lo, sizeof mlo);
        memcpy(mhi, hi, sizeof mhi);
        mhi[0][0] = mlo[1][0] = sent[k] * g->cell;
        cost[0] = orbit_time(g, marg, 0, sent[k], k);
        cost[1] = orbit_time(g, marg, sent[k], g->g[0], k);
        rc = kd_move_cuts(g, 2, (const size_t (*)[3])hlo,
                          (const size_t (*)[3])hhi,
                          wrong ? NULL : (const size_t (*)[3])mlo,
                          wrong ? NULL : (const size_t (*)[3])mhi, lo, hi,
                          cost, NULL, 0.5, NULL, err, sizeof err);
        sent[k + 2] = hi[0][0] / g->cell;
    }
    for (k = 1; k < N && rc == 0; k++) {
        int s = sent[k] > sent[k - 1] ? 1 : sent[k] < sent[k - 1] ? -1 : 0;
        if (s != 0 && dir != 0 && s != dir)
            turns++;
        if (s != 0)
            dir = s;
        e = fabs((double)sent[k] - (double)opt[k]);
        if (k >= 4 && e > worst)
            worst = e;
        if (getenv("KD_ORBIT_LOG"))
            printf("# frame %d cut %zu reference %zu\n", k, sent[k], opt[k]);
    }
    tap_ok(rc == 0 && drift >= 1 && worst <= 2 * drift + 1,
           "orbit: the cut stays within %.0f cells of the balanced one "
           "(expected <= 2 * %.0f + 1) %s", worst, drift, err);
    tap_ok(rc == 0 && turns <= 4, "orbit: the cut turns back %d times in "
           "%d frames (expected <= 4)", turns, N);
    kd_grid_free(g);
    free(v);
}

/* Rays from the viewer (toward -d) through random points must meet the
 * bricks in the order kd_visibility_order gives: the position of each
 * brick entered along a ray must increase. */
static int check_order(const size_t d3[3], size_t (*lo)[3], size_t (*hi)[3],
                       int P, unsigned *seed, int *bad_rays)
{
    int order[64], pos[64], k, ray, bad = 0;
    double d[3];

    for (k = 0; k < 3; k++) {
        *seed = *seed * 1103515245u + 12345u;
        d[k] = ((*seed >> 8) & 0xffff) / 32768.0 - 1.0;
    }
    if (kd_visibility_order(order, (const size_t (*)[3])lo,
                            (const size_t (*)[3])hi, P, d) != 0)
        return -1;
    for (k = 0; k < P; k++)
        pos[order[k]] = k;
    for (ray = 0; ray < 200; ray++) {
        double p[3], len = sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
        double t;
        int last = -1, a;
        for (a = 0; a < 3; a++) {
            *seed = *seed * 1103515245u + 12345u;
            p[a] = ((*seed >> 8) & 0xffff) / 65536.0 * (double)d3[a];
        }
        for (t = -200; t <= 200; t += 0.25) {
            double q[3];
            int b;
            for (a = 0; a < 3; a++)
                q[a] = p[a] - t * d[a] / len;
            for (b = 0; b < P; b++) {
                for (a = 0; a < 3; a++)
                    if (q[a] < (double)lo[b][a] || q[a] >= (double)hi[b][a])
                        break;
                if (a == 3)
                    break;
            }
            if (b == P)
                continue;
            if (last >= 0 && pos[b] < pos[last]) {
                bad++;
                break;
            }
            last = b;
        }
    }
    *bad_rays = bad;
    return 0;
}

int main(void)
{
    size_t d[3] = { 61, 47, 39 };
    size_t n = d[0] * d[1] * d[2];
    uint8_t *v = malloc(n);
    vp_ramp ramp;
    kd_grid *g;
    size_t lo[64][3], hi[64][3];
    uint64_t cnt[64], total;
    double imb;
    char err[256];
    int P, rc;
    kd_tf tf;

    memset(&ramp, 0, sizeof ramp);
    ramp.n = 2;
    ramp.x[0] = 0, ramp.y[0] = 0;
    ramp.x[1] = 255, ramp.y[1] = 1;
    tap_ok(fabsf(vp_ramp_eval(&ramp, 51) - 0.2f) < 1e-6f
           && vp_ramp_eval(&ramp, -5) == 0 && vp_ramp_eval(&ramp, 300) == 1,
           "ramp evaluation (linear, clamped)");

    fill_ball(v, d, 40, 20, 15, 12);
    g = kd_grid_new(d, 1);
    /* add in two slabs to exercise slab feeding */
    kd_grid_add_slab(g, 0, 20, v, 0, 20, VP_TYPE_UINT8, scalar_tf(&tf, &ramp, 0.1f));
    kd_grid_add_slab(g, 20, d[2], v + 20 * d[0] * d[1], 20, d[2],
                     VP_TYPE_UINT8, &tf);
    {
        size_t z0[3] = { 0, 0, 0 }, i, ref = 0;
        for (i = 0; i < n; i++)
            ref += v[i] > 25;       /* opacity > 0.1 <=> value > 25.5 */
        total = kd_grid_sum(g, z0, d);
        tap_ok(total == ref && total > 1000,
               "grid counts the ball's voxels (%llu == %zu)",
               (unsigned long long)total, ref);
    }
    for (P = 1; P <= 16; P++) {
        uint8_t *own = calloc(n, 1);
        size_t x, y, z, i, bad = 0;
        int k;
        int levels = (int)ceil(log2((double)P));
        double bound = 1 + levels * P * (3.14159 * 12 * 12) / (double)total;

        rc = kd_split(g, P, lo, hi, cnt, &imb, err, sizeof err);
        for (k = 0; k < P && rc == 0; k++)
            for (z = lo[k][2]; z < hi[k][2]; z++)
                for (y = lo[k][1]; y < hi[k][1]; y++)
                    for (x = lo[k][0]; x < hi[k][0]; x++)
                        own[(z * d[1] + y) * d[0] + x]++;
        for (i = 0; i < n; i++)
            bad += own[i] != 1;
        tap_ok(rc == 0 && bad == 0, "P=%d: bricks tile the volume "
               "(%zu voxels not covered exactly once)", P, bad);
        tap_ok(rc == 0 && imb <= bound, "P=%d: imbalance %.3f <= %.3f",
               P, imb, bound);
        free(own);
    }
    {
        unsigned seed = 7;
        int worst = 0, fails = 0, trial;
        for (P = 1; P <= 12; P++)
            for (trial = 0; trial < 8; trial++) {
                int bad = 0;
                rc = kd_split(g, P, lo, hi, cnt, &imb, err, sizeof err);
                if (rc || check_order(d, lo, hi, P, &seed, &bad) != 0)
                    fails++;
                if (bad > worst)
                    worst = bad;
            }
        tap_ok(fails == 0 && worst == 0, "visibility order: rays from 96 "
               "random directions meet bricks front to back for P=1..12 "
               "(%d rays out of order, %d failures)", worst, fails);
    }
    {
        size_t l2[2][3] = { { 0, 0, 0 }, { 0, 0, 5 } };
        size_t h2[2][3] = { { 8, 8, 6 }, { 8, 8, 8 } };
        double dz[3] = { 0, 0, 1 };
        int ord[2];
        tap_ok(kd_visibility_order(ord, (const size_t (*)[3])l2,
                                   (const size_t (*)[3])h2, 2, dz)
               == KD_ERR_ARG, "overlapping bricks are not a k-d split");
    }
    kd_grid_free(g);

    /* coarse cells and an empty volume: split by volume, still tiles */
    memset(v, 0, n);
    g = kd_grid_new(d, 4);
    kd_grid_add_slab(g, 0, d[2], v, 0, d[2], VP_TYPE_UINT8, &tf);
    rc = kd_split(g, 7, lo, hi, cnt, &imb, err, sizeof err);
    {
        size_t vol[7], mn = (size_t)-1, mx = 0;
        int k;
        for (k = 0; k < 7 && rc == 0; k++) {
            vol[k] = (hi[k][0] - lo[k][0]) * (hi[k][1] - lo[k][1])
                * (hi[k][2] - lo[k][2]);
            if (vol[k] < mn)
                mn = vol[k];
            if (vol[k] > mx)
                mx = vol[k];
        }
        tap_ok(rc == 0 && imb == 1.0 && mx < 2 * mn,
               "empty volume: split by volume (bricks %zu..%zu voxels)", mn,
               mx);
    }
    kd_grid_free(g);

    {
        size_t t[3] = { 2, 1, 1 };
        g = kd_grid_new(t, 1);
        rc = kd_split(g, 3, lo, hi, cnt, &imb, err, sizeof err);
        tap_ok(rc == KD_ERR_ARG && strstr(err, "into 3 bricks") != NULL,
               "too many bricks rejected: %s", err);
        rc = kd_split(g, 0, lo, hi, cnt, &imb, err, sizeof err);
        tap_ok(rc == KD_ERR_ARG && strstr(err, "expected >= 1") != NULL,
               "P=0 rejected: %s", err);
        kd_grid_free(g);
    }
    {   /* balancing on measured time: a uniform slab 8x8x48, split at
         * z = 24, where the far brick took 3x as long: the re-weighed
         * split must put the cut where the predicted times are equal,
         * 24 + 24/3 = 32 (closed form: the near brick's 1 plus a third
         * of the far brick's 3 is half of 4) */
        size_t t[3] = { 8, 8, 48 }, cut[2][3], cuth[2][3], z;
        uint8_t *u = malloc(8 * 8 * 48);
        double cost[2] = { 1.0, 3.0 }, bad[2] = { -1.0, 1.0 };
        double zero[2] = { 0, 0 };
        vp_ramp r;
        memset(&r, 0, sizeof r);
        r.n = 2, r.x[0] = 0, r.x[1] = 255, r.y[0] = 0, r.y[1] = 1;
        memset(u, 200, 8 * 8 * 48);
        g = kd_grid_new(t, 1);
        kd_grid_add_slab(g, 0, 48, u, 0, 48, VP_TYPE_UINT8,
                         scalar_tf(&tf, &r, 0.05f));
        for (z = 0; z < 2; z++) {
            cut[z][0] = cut[z][1] = 0, cuth[z][0] = cuth[z][1] = 8;
            cut[z][2] = z ? 24 : 0, cuth[z][2] = z ? 48 : 24;
        }
        rc = kd_grid_weigh(g, 2, (const size_t (*)[3])cut,
                           (const size_t (*)[3])cuth, cost, err,
                           sizeof err);
        if (rc == 0)
            rc = kd_split(g, 2, lo, hi, cnt, &imb, err, sizeof err);
        tap_ok(rc == 0 && hi[0][2] == 32 && lo[1][2] == 32 && imb < 1.001,
               "time-weighed split: cut at z = %zu (expected 32), "
               "predicted imbalance %.4f", hi[0][2], imb);
        rc = kd_grid_weigh(g, 2, (const size_t (*)[3])cut,
                           (const size_t (*)[3])cuth, bad, err, sizeof err);
        tap_ok(rc == KD_ERR_ARG && strstr(err, "brick 0: -1") != NULL,
               "negative cost rejected: %s", err);
        rc = kd_grid_weigh(g, 2, (const size_t (*)[3])cut,
                           (const size_t (*)[3])cuth, zero, err,
                           sizeof err);
        tap_ok(rc == KD_ERR_ARG && strstr(err, "cost 0") != NULL,
               "all-zero costs rejected: %s", err);
        kd_grid_free(g);
        /* an empty brick's time is spread by volume: all-empty volume,
         * costs 1 and 3 -> the same cut at 32 */
        memset(u, 0, 8 * 8 * 48);
        g = kd_grid_new(t, 1);
        kd_grid_add_slab(g, 0, 48, u, 0, 48, VP_TYPE_UINT8,
                         scalar_tf(&tf, &r, 0.05f));
        rc = kd_grid_weigh(g, 2, (const size_t (*)[3])cut,
                           (const size_t (*)[3])cuth, cost, err,
                           sizeof err);
        if (rc == 0)
            rc = kd_split(g, 2, lo, hi, cnt, &imb, err, sizeof err);
        tap_ok(rc == 0 && hi[0][2] == 32,
               "time-weighed split of an empty volume: cut at z = %zu "
               "(expected 32)", hi[0][2]);
        kd_grid_free(g);
        free(u);
    }
    free(v);
    test_gradient_cube();
    test_gradient_renderer();
    test_move_cuts();
    test_move_extra();
    test_view_key();
    test_prefix();
    test_move_ref();
    test_move_orbit();
    return tap_done();
}
