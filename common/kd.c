/*
 * kd.c: k-d decomposition balanced on non-transparent voxels (kd.h).
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "kd.h"

#define KD_MAX_CELLS (4u << 20)

kd_grid *kd_grid_new(const size_t dim[3], size_t cell)
{
    kd_grid *g;
    size_t n;
    int a;

    for (a = 0; a < 3; a++)
        if (dim[a] < 1 || dim[a] > VP_MAX_DIM)
            return NULL;
    if (cell == 0) {
        cell = 1;
        for (;;) {
            n = 1;
            for (a = 0; a < 3; a++)
                n *= (dim[a] + cell - 1) / cell;
            if (n <= KD_MAX_CELLS)
                break;
            cell *= 2;
        }
    }
    g = calloc(1, sizeof *g);
    if (g == NULL)
        return NULL;
    n = 1;
    for (a = 0; a < 3; a++) {
        g->dim[a] = dim[a];
        g->g[a] = (dim[a] + cell - 1) / cell;
        n *= g->g[a];
    }
    g->cell = cell;
    g->count = calloc(n, sizeof *g->count);
    if (g->count == NULL) {
        free(g);
        return NULL;
    }
    return g;
}

void kd_grid_free(kd_grid *g)
{
    if (g == NULL)
        return;
    free(g->count);
    free(g);
}

/* Voxel i of a buffer of the given type as a float. */
static float voxel_at(const void *v, int type, size_t i)
{
    if (type == VP_TYPE_UINT8)
        return ((const uint8_t *)v)[i];
    if (type == VP_TYPE_UINT16)
        return ((const uint16_t *)v)[i];
    return ((const float *)v)[i];
}

/* The difference of the voxels around i along a step of st voxels
 * (central where both neighbours are given, else one-sided, else 0),
 * as the renderer's gradient takes it. */
static double diff_at(const void *v, int type, size_t i, size_t st, int lo,
                      int hi)
{
    if (lo && hi)
        return ((double)voxel_at(v, type, i + st)
                - (double)voxel_at(v, type, i - st)) * 0.5;
    if (hi)
        return (double)voxel_at(v, type, i + st) - voxel_at(v, type, i);
    if (lo)
        return (double)voxel_at(v, type, i) - voxel_at(v, type, i - st);
    return 0.0;
}

int kd_grid_add_slab(kd_grid *g, size_t z0, size_t z1, const void *voxels,
                     size_t vz0, size_t vz1, int type, const kd_tf *tf)
{
    float *lut = NULL;
    size_t nx = g->dim[0], ny = g->dim[1], sy = nx, sz = nx * ny, x, y, z;
    size_t lutn = 0;
    int grad = tf->gradient != NULL && tf->gradient->n >= 2, a;
    double inv[3];

    if (z1 > g->dim[2] || z0 > z1 || vz0 > z0 || z1 > vz1
        || vz1 > g->dim[2])
        return KD_ERR_ARG;
    for (a = 0; a < 3; a++) {
        if (!(tf->spacing[a] > 0))
            return KD_ERR_ARG;
        inv[a] = 1.0 / tf->spacing[a];
    }
    if (type == VP_TYPE_UINT8)
        lutn = 256;
    else if (type == VP_TYPE_UINT16)
        lutn = 65536;
    else if (type != VP_TYPE_FLOAT32)
        return KD_ERR_ARG;
    if (lutn) {
        lut = malloc(lutn * sizeof *lut);
        if (lut == NULL)
            return KD_ERR_NOMEM;
        for (x = 0; x < lutn; x++)
            lut[x] = vp_ramp_eval(tf->scalar, (float)x);
    }
    for (z = z0; z < z1; z++) {
        uint64_t *plane = g->count + (z / g->cell) * g->g[0] * g->g[1];
        int zlo = z > vz0, zhi = z + 1 < vz1;
        for (y = 0; y < ny; y++) {
            uint64_t *row = plane + (y / g->cell) * g->g[0];
            size_t i = (z - vz0) * sz + y * sy;
            int ylo = y > 0, yhi = y + 1 < ny;
            for (x = 0; x < nx; x++, i++) {
                float val = voxel_at(voxels, type, i);
                float op = lut ? lut[(size_t)val]
                               : vp_ramp_eval(tf->scalar, val);
                if (!(op > tf->min_opacity))
                    continue;
                if (grad) {
                    double gx = diff_at(voxels, type, i, 1, x > 0,
                                        x + 1 < nx) * inv[0];
                    double gy = diff_at(voxels, type, i, sy, ylo, yhi)
                        * inv[1];
                    double gz = diff_at(voxels, type, i, sz, zlo, zhi)
                        * inv[2];
                    float m = (float)sqrt(gx * gx + gy * gy + gz * gz);
                    if (!(op * vp_ramp_eval(tf->gradient, m)
                          > tf->min_opacity))
                        continue;
                }
                row[x / g->cell]++;
            }
        }
    }
    free(lut);
    return 0;
}

/* Cell range of a voxel box (the box is cell-aligned except at the
 * volume's far faces). */
static void cell_range(const kd_grid *g, const size_t lo[3],
                       const size_t hi[3], size_t clo[3], size_t chi[3])
{
    int a;
    for (a = 0; a < 3; a++) {
        clo[a] = lo[a] / g->cell;
        chi[a] = (hi[a] + g->cell - 1) / g->cell;
    }
}

uint64_t kd_grid_sum(const kd_grid *g, const size_t lo[3],
                     const size_t hi[3])
{
    size_t clo[3], chi[3], x, y, z;
    uint64_t s = 0;

    cell_range(g, lo, hi, clo, chi);
    for (z = clo[2]; z < chi[2]; z++)
        for (y = clo[1]; y < chi[1]; y++)
            for (x = clo[0]; x < chi[0]; x++)
                s += g->count[(z * g->g[1] + y) * g->g[0] + x];
    return s;
}

/* Voxels of cell c (cells at the far faces may be cut short). */
static uint64_t cell_voxels(const kd_grid *g, const size_t c[3])
{
    uint64_t w = 1;
    int b;

    for (b = 0; b < 3; b++) {
        size_t v0 = c[b] * g->cell, v1 = v0 + g->cell;
        if (v1 > g->dim[b])
            v1 = g->dim[b];
        w *= v1 - v0;
    }
    return w;
}

int kd_grid_weigh(kd_grid *g, int P, const size_t (*lo)[3],
                  const size_t (*hi)[3], const double *cost, char *err,
                  size_t errlen)
{
    double total = 0;
    int i;

    if (P < 1) {
        snprintf(err, errlen, "kd weigh: bad number of bricks %d "
                 "(expected >= 1)", P);
        return KD_ERR_ARG;
    }
    for (i = 0; i < P; i++) {
        if (!(cost[i] >= 0) || !isfinite(cost[i])) {
            snprintf(err, errlen, "kd weigh: bad cost of brick %d: %g "
                     "(expected a finite time >= 0)", i, cost[i]);
            return KD_ERR_ARG;
        }
        total += cost[i];
    }
    if (!(total > 0)) {
        snprintf(err, errlen, "kd weigh: all %d bricks cost 0 (expected "
                 "a measured time)", P);
        return KD_ERR_ARG;
    }
    for (i = 0; i < P; i++) {
        size_t clo[3], chi[3], c[3];
        uint64_t sum = kd_grid_sum(g, lo[i], hi[i]), vox = 0;
        double share = cost[i] / total * 1099511627776.0, f;  /* 2^40 */

        cell_range(g, lo[i], hi[i], clo, chi);
        if (sum == 0)
            for (c[2] = clo[2]; c[2] < chi[2]; c[2]++)
                for (c[1] = clo[1]; c[1] < chi[1]; c[1]++)
                    for (c[0] = clo[0]; c[0] < chi[0]; c[0]++)
                        vox += cell_voxels(g, c);
        f = share / (double)(sum ? sum : vox ? vox : 1);
        for (c[2] = clo[2]; c[2] < chi[2]; c[2]++)
            for (c[1] = clo[1]; c[1] < chi[1]; c[1]++)
                for (c[0] = clo[0]; c[0] < chi[0]; c[0]++) {
                    uint64_t *w = &g->count[(c[2] * g->g[1] + c[1])
                                                * g->g[0] + c[0]];
                    *w = (uint64_t)llround((double)(sum ? *w
                                                    : cell_voxels(g, c))
                                           * f);
                }
    }
    return 0;
}

typedef struct kd_job {
    const kd_grid *g;
    size_t (*lo)[3];
    size_t (*hi)[3];
    uint64_t *counts;
    int next;           /* next leaf index */
    uint64_t *prof;     /* scratch profile, max(g) entries */
    char *err;
    size_t errlen;
} kd_job;

static size_t ncells(const size_t clo[3], const size_t chi[3])
{
    return (chi[0] - clo[0]) * (chi[1] - clo[1]) * (chi[2] - clo[2]);
}

/* Weight profile of the box along axis a: prof[k - clo[a]]. */
static uint64_t profile(kd_job *j, const size_t clo[3], const size_t chi[3],
                        int a, int by_volume)
{
    const kd_grid *g = j->g;
    size_t c[3], k;
    uint64_t tot = 0;

    memset(j->prof, 0, (chi[a] - clo[a]) * sizeof *j->prof);
    for (c[2] = clo[2]; c[2] < chi[2]; c[2]++)
        for (c[1] = clo[1]; c[1] < chi[1]; c[1]++)
            for (c[0] = clo[0]; c[0] < chi[0]; c[0]++) {
                uint64_t w = by_volume ? cell_voxels(g, c)
                    : g->count[(c[2] * g->g[1] + c[1]) * g->g[0] + c[0]];
                k = c[a] - clo[a];
                j->prof[k] += w;
                tot += w;
            }
    return tot;
}

static int split_box(kd_job *j, const size_t lo[3], const size_t hi[3],
                     int P)
{
    const kd_grid *g = j->g;
    size_t clo[3], chi[3], order[3], best_c = 0, k;
    int P1 = P / 2, P2 = P - P1, a, ai, best_axis = -1, by_volume;
    double best_diff = 0, best_geo = 0;

    if (P == 1) {
        memcpy(j->lo[j->next], lo, 3 * sizeof(size_t));
        memcpy(j->hi[j->next], hi, 3 * sizeof(size_t));
        if (j->counts)
            j->counts[j->next] = kd_grid_sum(g, lo, hi);
        j->next++;
        return 0;
    }
    cell_range(g, lo, hi, clo, chi);
    by_volume = kd_grid_sum(g, lo, hi) == 0;
    /* axes by decreasing extent in cells (ties: z, y, x, so that slabs
     * of an x-fastest file stay contiguous) */
    order[0] = 2, order[1] = 1, order[2] = 0;
    for (ai = 0; ai < 3; ai++)
        for (k = ai + 1; k < 3; k++)
            if (chi[order[k]] - clo[order[k]]
                > chi[order[ai]] - clo[order[ai]]) {
                size_t t = order[ai];
                order[ai] = order[k];
                order[k] = t;
            }
    for (ai = 0; ai < 3 && best_axis < 0; ai++) {
        size_t n, other, c;
        uint64_t tot, left = 0;
        double target;

        a = (int)order[ai];
        n = chi[a] - clo[a];
        if (n < 2)
            continue;
        other = ncells(clo, chi) / n;
        tot = profile(j, clo, chi, a, by_volume);
        target = (double)tot * P1 / P;
        for (c = 1; c < n; c++) {
            double diff, geo;
            left += j->prof[c - 1];
            if (c * other < (size_t)P1 || (n - c) * other < (size_t)P2)
                continue;
            diff = fabs((double)left - target);
            geo = fabs((double)c - (double)n * P1 / P);
            if (best_axis < 0 || diff < best_diff
                || (diff == best_diff && geo < best_geo)) {
                best_axis = a;
                best_c = clo[a] + c;
                best_diff = diff;
                best_geo = geo;
            }
        }
    }
    if (best_axis < 0) {
        snprintf(j->err, j->errlen, "cannot split a box of %zux%zux%zu "
                 "cells into %d bricks (expected at least one cell per "
                 "brick)", chi[0] - clo[0], chi[1] - clo[1],
                 chi[2] - clo[2], P);
        return KD_ERR_ARG;
    }
    {
        size_t lhi[3], rlo[3], cut = best_c * g->cell;
        int rc;
        if (cut > g->dim[best_axis])
            cut = g->dim[best_axis];
        memcpy(lhi, hi, sizeof lhi);
        memcpy(rlo, lo, sizeof rlo);
        lhi[best_axis] = cut;
        rlo[best_axis] = cut;
        rc = split_box(j, lo, lhi, P1);
        if (rc)
            return rc;
        return split_box(j, rlo, hi, P2);
    }
}

int kd_split(const kd_grid *g, int P, size_t (*lo)[3], size_t (*hi)[3],
             uint64_t *counts, double *imbalance, char *err, size_t errlen)
{
    kd_job j;
    size_t vlo[3] = { 0, 0, 0 }, maxg;
    uint64_t *cnt = counts;
    int rc, i;

    if (P < 1) {
        snprintf(err, errlen, "kd split: bad number of bricks %d "
                 "(expected >= 1)", P);
        return KD_ERR_ARG;
    }
    maxg = g->g[0];
    if (g->g[1] > maxg)
        maxg = g->g[1];
    if (g->g[2] > maxg)
        maxg = g->g[2];
    memset(&j, 0, sizeof j);
    j.g = g;
    j.lo = lo;
    j.hi = hi;
    j.err = err;
    j.errlen = errlen;
    j.prof = calloc(maxg, sizeof *j.prof);
    if (cnt == NULL)
        cnt = calloc((size_t)P, sizeof *cnt);
    if (j.prof == NULL || cnt == NULL) {
        free(j.prof);
        if (cnt != counts)
            free(cnt);
        return KD_ERR_NOMEM;
    }
    j.counts = cnt;
    rc = split_box(&j, vlo, g->dim, P);
    if (rc == 0 && imbalance) {
        uint64_t mx = 0, sum = 0;
        for (i = 0; i < P; i++) {
            sum += cnt[i];
            if (cnt[i] > mx)
                mx = cnt[i];
        }
        *imbalance = sum ? (double)mx * P / (double)sum : 1.0;
    }
    free(j.prof);
    if (cnt != counts)
        free(cnt);
    return rc;
}

/* The axis that splits leaves [first, first+n) into the first n/2 and
 * the rest (every left brick below every right one), or -1. */
static int split_axis(const size_t (*lo)[3], const size_t (*hi)[3],
                      int first, int n)
{
    int nl = n / 2, a, i;

    for (a = 0; a < 3; a++) {
        size_t lmax = 0, rmin = (size_t)-1;
        for (i = first; i < first + nl; i++)
            if (hi[i][a] > lmax)
                lmax = hi[i][a];
        for (i = first + nl; i < first + n; i++)
            if (lo[i][a] < rmin)
                rmin = lo[i][a];
        if (lmax <= rmin)
            return a;
    }
    return -1;
}

typedef struct kd_move {
    kd_job j;                   /* g = the weighed grid */
    const size_t (*hold_lo)[3], (*hold_hi)[3];
    size_t (*lo)[3], (*hi)[3];
    double step;
} kd_move;

static int move_node(kd_move *mv, int first, int n)
{
    const kd_grid *g = mv->j.g;
    size_t blo[3], bhi[3], clo[3], chi[3], c0 = 0, cmin = 0, cmax, best;
    int nl = n / 2, a, i, k;
    uint64_t tot, left = 0;
    double target, bestd = -1, c;

    if (n == 1)
        return 0;
    a = split_axis((const size_t (*)[3])mv->lo, (const size_t (*)[3])mv->hi,
                   first, n);
    if (a < 0) {
        snprintf(mv->j.err, mv->j.errlen, "kd move: bricks %d..%d are not "
                 "a k-d split in leaf order", first, first + n - 1);
        return KD_ERR_ARG;
    }
    for (k = 0; k < 3; k++) {
        blo[k] = (size_t)-1;
        bhi[k] = 0;
    }
    for (i = first; i < first + n; i++)
        for (k = 0; k < 3; k++) {
            if (mv->lo[i][k] < blo[k])
                blo[k] = mv->lo[i][k];
            if (mv->hi[i][k] > bhi[k])
                bhi[k] = mv->hi[i][k];
        }
    for (i = first; i < first + nl; i++)
        if (mv->hi[i][a] > c0)
            c0 = mv->hi[i][a];
    /* how far the cut may go: the bricks touching it keep a cell and
     * stay inside what their PEs hold */
    cmax = bhi[a];
    for (i = first; i < first + n; i++) {
        int is_left = i < first + nl;
        if (is_left && mv->hi[i][a] == c0) {
            if (mv->lo[i][a] + g->cell > cmin)
                cmin = mv->lo[i][a] + g->cell;
            if (mv->hold_hi[i][a] < cmax)
                cmax = mv->hold_hi[i][a];
        } else if (!is_left && mv->lo[i][a] == c0) {
            if (mv->hold_lo[i][a] > cmin)
                cmin = mv->hold_lo[i][a];
            if (mv->hi[i][a] - 1 < cmax)
                cmax = mv->hi[i][a] - 1;
        }
    }
    /* the balanced cell boundary along a */
    cell_range(g, blo, bhi, clo, chi);
    tot = profile(&mv->j, clo, chi, a, 0);
    target = (double)tot * nl / n;
    best = c0;
    for (k = 1; k < (int)(chi[a] - clo[a]); k++) {
        double d;
        left += mv->j.prof[k - 1];
        d = fabs((double)left - target);
        if (bestd < 0 || d < bestd) {
            bestd = d;
            best = (clo[a] + (size_t)k) * g->cell;
        }
    }
    /* a fraction of the way, on a cell boundary inside [cmin, cmax] */
    c = (double)c0 + mv->step * ((double)best - (double)c0);
    best = (size_t)llround(c / (double)g->cell) * g->cell;
    if (best < cmin)
        best = (cmin + g->cell - 1) / g->cell * g->cell;
    if (best > cmax)
        best = cmax / g->cell * g->cell;
    if (best < cmin || best > cmax || best <= blo[a] || best >= bhi[a])
        best = c0;              /* no room: keep the cut */
    for (i = first; i < first + n; i++) {
        if (i < first + nl && mv->hi[i][a] == c0)
            mv->hi[i][a] = best;
        else if (i >= first + nl && mv->lo[i][a] == c0)
            mv->lo[i][a] = best;
    }
    k = move_node(mv, first, nl);
    return k ? k : move_node(mv, first + nl, n - nl);
}

int kd_move_cuts(const kd_grid *g, int P, const size_t (*hold_lo)[3],
                 const size_t (*hold_hi)[3], size_t (*lo)[3],
                 size_t (*hi)[3], const double *cost, double step,
                 double *pred, char *err, size_t errlen)
{
    kd_grid *w;
    kd_move mv;
    size_t n, maxg;
    int i, a, rc;

    if (P < 1 || P > 1 << 20 || !(step > 0 && step <= 1)) {
        snprintf(err, errlen, "kd move: bad bricks %d or step %g (expected "
                 ">= 1 and 0 < step <= 1)", P, step);
        return KD_ERR_ARG;
    }
    for (i = 0; i < P; i++)
        for (a = 0; a < 3; a++)
            if (!(hold_lo[i][a] <= lo[i][a] && lo[i][a] < hi[i][a]
                  && hi[i][a] <= hold_hi[i][a]
                  && hold_hi[i][a] <= g->dim[a])) {
                snprintf(err, errlen, "kd move: brick %d along axis %d: "
                         "[%zu,%zu) not inside the held [%zu,%zu)", i, a,
                         lo[i][a], hi[i][a], hold_lo[i][a], hold_hi[i][a]);
                return KD_ERR_ARG;
            }
    w = kd_grid_new(g->dim, g->cell);
    if (w == NULL)
        return KD_ERR_NOMEM;
    n = g->g[0] * g->g[1] * g->g[2];
    memcpy(w->count, g->count, n * sizeof *w->count);
    rc = kd_grid_weigh(w, P, (const size_t (*)[3])lo,
                       (const size_t (*)[3])hi, cost, err, errlen);
    if (rc) {
        kd_grid_free(w);
        return rc;
    }
    memset(&mv, 0, sizeof mv);
    maxg = w->g[0] > w->g[1] ? w->g[0] : w->g[1];
    if (w->g[2] > maxg)
        maxg = w->g[2];
    mv.j.g = w;
    mv.j.err = err;
    mv.j.errlen = errlen;
    mv.j.prof = calloc(maxg, sizeof *mv.j.prof);
    mv.hold_lo = hold_lo;
    mv.hold_hi = hold_hi;
    mv.lo = lo;
    mv.hi = hi;
    mv.step = step;
    if (mv.j.prof == NULL) {
        kd_grid_free(w);
        return KD_ERR_NOMEM;
    }
    rc = move_node(&mv, 0, P);
    if (rc == 0 && pred) {
        double mx = 0, sum = 0, t;
        for (i = 0; i < P; i++) {
            t = (double)kd_grid_sum(w, lo[i], hi[i]);
            sum += t;
            if (t > mx)
                mx = t;
        }
        *pred = sum > 0 ? mx * P / sum : 1.0;
    }
    free(mv.j.prof);
    kd_grid_free(w);
    return rc;
}

/* Order bricks [first, first+n) into out; returns the count or -1. */
static int order_range(int *out, const size_t (*lo)[3], const size_t (*hi)[3],
                       int first, int n, const double d[3])
{
    int nl = n / 2, a, k;

    if (n == 1) {
        out[0] = first;
        return 1;
    }
    /* the split axis: every left brick lies below every right brick */
    a = split_axis(lo, hi, first, n);
    if (a < 0)
        return -1;
    if (d[a] > 0) {             /* the viewer is on the high side */
        k = order_range(out, lo, hi, first + nl, n - nl, d);
        if (k < 0 || order_range(out + k, lo, hi, first, nl, d) < 0)
            return -1;
    } else {
        k = order_range(out, lo, hi, first, nl, d);
        if (k < 0 || order_range(out + k, lo, hi, first + nl, n - nl, d) < 0)
            return -1;
    }
    return n;
}

int kd_visibility_order(int *order, const size_t (*lo)[3],
                        const size_t (*hi)[3], int P,
                        const double toward_viewer[3])
{
    if (P < 1)
        return KD_ERR_ARG;
    return order_range(order, lo, hi, 0, P, toward_viewer) == P ? 0
        : KD_ERR_ARG;
}
