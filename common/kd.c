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
    free(g->sum);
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
    free(g->sum);               /* the counts change */
    g->sum = NULL;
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

int kd_grid_prefix(kd_grid *g)
{
    size_t s0 = g->g[0] + 1, s1 = g->g[1] + 1, s2 = g->g[2] + 1, x, y, z;
    uint64_t *s;

    free(g->sum);
    g->sum = NULL;
    s = calloc(s0 * s1 * s2, sizeof *s);
    if (s == NULL)
        return KD_ERR_NOMEM;
    /* S(x,y,z) = counts of cells [0,x) x [0,y) x [0,z): the row's running
     * sum plus the two neighbours back in y and z, less their overlap */
    for (z = 1; z < s2; z++)
        for (y = 1; y < s1; y++) {
            const uint64_t *c = g->count + ((z - 1) * g->g[1] + (y - 1))
                                               * g->g[0];
            uint64_t *o = s + (z * s1 + y) * s0, *oy = o - s0;
            uint64_t *oz = o - s1 * s0, *oyz = oz - s0, row = 0;
            for (x = 1; x < s0; x++) {
                row += c[x - 1];
                o[x] = row + oy[x] + oz[x] - oyz[x];
            }
        }
    g->sum = s;
    return 0;
}

/* Counts of the cell box [a, b) from the prefix sums (g->sum). */
static uint64_t box_count(const kd_grid *g, const size_t a[3],
                          const size_t b[3])
{
    size_t s0 = g->g[0] + 1, s1 = g->g[1] + 1;
#define S(x, y, z) g->sum[((z) * s1 + (y)) * s0 + (x)]
    return S(b[0], b[1], b[2]) - S(a[0], b[1], b[2]) - S(b[0], a[1], b[2])
        - S(b[0], b[1], a[2]) + S(a[0], a[1], b[2]) + S(a[0], b[1], a[2])
        + S(b[0], a[1], a[2]) - S(a[0], a[1], a[2]);
#undef S
}

uint64_t kd_grid_sum(const kd_grid *g, const size_t lo[3],
                     const size_t hi[3])
{
    size_t clo[3], chi[3], x, y, z;
    uint64_t s = 0;

    cell_range(g, lo, hi, clo, chi);
    if (g->sum)
        return box_count(g, clo, chi);
    for (z = clo[2]; z < chi[2]; z++)
        for (y = clo[1]; y < chi[1]; y++)
            for (x = clo[0]; x < chi[0]; x++)
                s += g->count[(z * g->g[1] + y) * g->g[0] + x];
    return s;
}

/* Voxels of the cell box [a, b) (cells at the far faces may be cut
 * short). */
static uint64_t box_voxels(const kd_grid *g, const size_t a[3],
                           const size_t b[3])
{
    uint64_t w = 1;
    int k;

    for (k = 0; k < 3; k++) {
        size_t v0 = a[k] * g->cell, v1 = b[k] * g->cell;
        if (v1 > g->dim[k])
            v1 = g->dim[k];
        w *= v1 - v0;
    }
    return w;
}

/* Voxels of cell c. */
static uint64_t cell_voxels(const kd_grid *g, const size_t c[3])
{
    size_t e[3];
    int k;

    for (k = 0; k < 3; k++)
        e[k] = c[k] + 1;
    return box_voxels(g, c, e);
}

/* The sum of P measured brick times into *total; -1 with err set (who:
 * the caller's name) when one is negative or not finite, or all are 0. */
static int cost_total(const char *who, const double *cost, int P,
                      double *total, char *err, size_t errlen)
{
    int i;

    *total = 0;
    for (i = 0; i < P; i++) {
        if (!(cost[i] >= 0) || !isfinite(cost[i])) {
            snprintf(err, errlen, "%s: bad cost of brick %d: %g (expected "
                     "a finite time >= 0)", who, i, cost[i]);
            return -1;
        }
        *total += cost[i];
    }
    if (!(*total > 0)) {
        snprintf(err, errlen, "%s: all %d bricks cost 0 (expected a "
                 "measured time)", who, P);
        return -1;
    }
    return 0;
}

int kd_grid_weigh(kd_grid *g, int P, const size_t (*lo)[3],
                  const size_t (*hi)[3], const double *cost, char *err,
                  size_t errlen)
{
    double total;
    int i;

    if (P < 1) {
        snprintf(err, errlen, "kd weigh: bad number of bricks %d "
                 "(expected >= 1)", P);
        return KD_ERR_ARG;
    }
    if (cost_total("kd weigh", cost, P, &total, err, errlen) != 0)
        return KD_ERR_ARG;
    /* the sums over the old counts would mislead kd_grid_sum below */
    free(g->sum);
    g->sum = NULL;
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
    const kd_grid *g;           /* with prefix sums */
    int P;
    size_t (*mlo)[3], (*mhi)[3];        /* cell boxes of the bricks the
                                           costs were measured on, owned */
    double *f;                  /* brick j's weight per count (per voxel
                                   where by_vox[j]), owned */
    unsigned char *by_vox;      /* brick j held no count, owned */
    double *ext;                /* brick j's fixed time (its PE's serial
                                   work), on the scale of f, owned */
    const size_t (*hold_lo)[3], (*hold_hi)[3];
    size_t (*lo)[3], (*hi)[3];  /* the cuts being moved */
    double step;
    char *err;
    size_t errlen;
} kd_move;

/* Predicted time of the cell box [a, b): each measured brick's weight
 * per count (or voxel) times the counts (voxels) the box shares with it,
 * as the re-weighed grid of kd_grid_weigh would sum them, in
 * O(P) lookups of the prefix sums. */
static double box_weight(const kd_move *mv, const size_t a[3],
                         const size_t b[3])
{
    double w = 0;
    int j, k;

    for (j = 0; j < mv->P; j++) {
        size_t ia[3], ib[3];
        for (k = 0; k < 3; k++) {
            ia[k] = a[k] > mv->mlo[j][k] ? a[k] : mv->mlo[j][k];
            ib[k] = b[k] < mv->mhi[j][k] ? b[k] : mv->mhi[j][k];
            if (ia[k] >= ib[k])
                break;
        }
        if (k < 3)
            continue;
        w += mv->f[j] * (double)(mv->by_vox[j] ? box_voxels(mv->g, ia, ib)
                                               : box_count(mv->g, ia, ib));
    }
    return w;
}

static int move_node(kd_move *mv, int first, int n)
{
    const kd_grid *g = mv->g;
    size_t blo[3], bhi[3], clo[3], chi[3], part[3], c0 = 0, cmin = 0, cmax;
    size_t best;
    int nl = n / 2, a, i, k;
    double target, bestd = -1, c;

    if (n == 1)
        return 0;
    a = split_axis((const size_t (*)[3])mv->lo, (const size_t (*)[3])mv->hi,
                   first, n);
    if (a < 0) {
        snprintf(mv->err, mv->errlen, "kd move: bricks %d..%d are not "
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
    /* the balanced cell boundary along a: the part of the box below it
     * and the fixed times of its bricks weigh nl/n of the whole and all
     * fixed times (a PE's serial work does not move with its cells) */
    cell_range(g, blo, bhi, clo, chi);
    {
        double el = 0, e = 0;
        for (i = first; i < first + n; i++) {
            e += mv->ext[i];
            if (i < first + nl)
                el += mv->ext[i];
        }
        target = (box_weight(mv, clo, chi) + e) * nl / n - el;
    }
    memcpy(part, chi, sizeof part);
    best = c0;
    for (k = 1; k < (int)(chi[a] - clo[a]); k++) {
        double d;
        part[a] = clo[a] + (size_t)k;
        d = fabs(box_weight(mv, clo, part) - target);
        if (bestd < 0 || d < bestd) {
            bestd = d;
            best = (clo[a] + (size_t)k) * g->cell;
        }
    }
    /* a fraction of the way, on the nearest cell boundary (halfway:
     * the one toward the balance, so that a step of 1/2 closes a gap of
     * one cell either way), inside [cmin, cmax] */
    c = ((double)c0 + mv->step * ((double)best - (double)c0))
        / (double)g->cell;
    if (c - floor(c) == 0.5)
        c = best > c0 ? ceil(c) : floor(c);
    best = (size_t)llround(c) * g->cell;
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
                 const size_t (*hold_hi)[3], const size_t (*meas_lo)[3],
                 const size_t (*meas_hi)[3], size_t (*lo)[3],
                 size_t (*hi)[3], const double *cost, const double *extra,
                 double step, double *pred, char *err, size_t errlen)
{
    kd_move mv;
    double total;
    int i, a, rc;

    if (P < 1 || P > 1 << 20 || !(step > 0 && step <= 1)) {
        snprintf(err, errlen, "kd move: bad bricks %d or step %g (expected "
                 ">= 1 and 0 < step <= 1)", P, step);
        return KD_ERR_ARG;
    }
    if (g->sum == NULL) {
        snprintf(err, errlen, "kd move: the grid has no prefix sums "
                 "(expected kd_grid_prefix after the last count)");
        return KD_ERR_ARG;
    }
    for (i = 0; i < P; i++) {
        for (a = 0; a < 3; a++)
            if (!(hold_lo[i][a] <= lo[i][a] && lo[i][a] < hi[i][a]
                  && hi[i][a] <= hold_hi[i][a]
                  && hold_hi[i][a] <= g->dim[a])) {
                snprintf(err, errlen, "kd move: brick %d along axis %d: "
                         "[%zu,%zu) not inside the held [%zu,%zu)", i, a,
                         lo[i][a], hi[i][a], hold_lo[i][a], hold_hi[i][a]);
                return KD_ERR_ARG;
            }
        for (a = 0; a < 3 && meas_lo; a++)
            if (!(meas_lo[i][a] < meas_hi[i][a]
                  && meas_hi[i][a] <= g->dim[a])) {
                snprintf(err, errlen, "kd move: measured brick %d along "
                         "axis %d: [%zu,%zu) (expected a part of [0,%zu))",
                         i, a, meas_lo[i][a], meas_hi[i][a], g->dim[a]);
                return KD_ERR_ARG;
            }
    }
    if (cost_total("kd move", cost, P, &total, err, errlen) != 0)
        return KD_ERR_ARG;
    for (i = 0; extra && i < P; i++) {
        if (!(extra[i] >= 0) || !isfinite(extra[i])) {
            snprintf(err, errlen, "kd move: bad fixed time of brick %d: %g "
                     "(expected a finite time >= 0)", i, extra[i]);
            return KD_ERR_ARG;
        }
    }
    memset(&mv, 0, sizeof mv);
    mv.g = g;
    mv.P = P;
    mv.mlo = malloc((size_t)P * sizeof *mv.mlo);
    mv.mhi = malloc((size_t)P * sizeof *mv.mhi);
    mv.f = malloc((size_t)P * sizeof *mv.f);
    mv.by_vox = malloc((size_t)P);
    mv.ext = malloc((size_t)P * sizeof *mv.ext);
    if (mv.mlo == NULL || mv.mhi == NULL || mv.f == NULL
        || mv.by_vox == NULL || mv.ext == NULL) {
        rc = KD_ERR_NOMEM;
        goto out_free;
    }
    /* each measured brick's time spread over its counts (its voxels if
     * it has none), as kd_grid_weigh would weigh a copy of the grid */
    for (i = 0; i < P; i++) {
        uint64_t w;
        if (meas_lo)
            cell_range(g, meas_lo[i], meas_hi[i], mv.mlo[i], mv.mhi[i]);
        else
            cell_range(g, lo[i], hi[i], mv.mlo[i], mv.mhi[i]);
        w = box_count(g, mv.mlo[i], mv.mhi[i]);
        mv.by_vox[i] = w == 0;
        if (w == 0)
            w = box_voxels(g, mv.mlo[i], mv.mhi[i]);
        mv.f[i] = cost[i] / total / (double)(w ? w : 1);
        mv.ext[i] = extra ? extra[i] / total : 0;
    }
    mv.err = err;
    mv.errlen = errlen;
    mv.hold_lo = hold_lo;
    mv.hold_hi = hold_hi;
    mv.lo = lo;
    mv.hi = hi;
    mv.step = step;
    rc = move_node(&mv, 0, P);
    if (rc == 0 && pred) {
        double mx = 0, sum = 0, t;
        size_t clo[3], chi[3];
        for (i = 0; i < P; i++) {
            cell_range(g, lo[i], hi[i], clo, chi);
            t = box_weight(&mv, clo, chi) + mv.ext[i];
            sum += t;
            if (t > mx)
                mx = t;
        }
        *pred = sum > 0 ? mx * P / sum : 1.0;
    }
out_free:
    free(mv.mlo);
    free(mv.mhi);
    free(mv.f);
    free(mv.by_vox);
    free(mv.ext);
    return rc;
}

int kd_view_key(const double view[16], const double xf[12])
{
    double L[3][3], t[3], det;
    int r, k, q, a = 2;

    /* index -> eye, L = view * xf; the direction toward the viewer in
     * index space is L^-1 (0, 0, 1), the cross product of L's first two
     * rows over det L */
    for (r = 0; r < 3; r++)
        for (k = 0; k < 3; k++) {
            L[r][k] = 0;
            for (q = 0; q < 3; q++)
                L[r][k] += view[r * 4 + q] * xf[q * 4 + k];
        }
    t[0] = L[0][1] * L[1][2] - L[0][2] * L[1][1];
    t[1] = L[0][2] * L[1][0] - L[0][0] * L[1][2];
    t[2] = L[0][0] * L[1][1] - L[0][1] * L[1][0];
    det = L[2][0] * t[0] + L[2][1] * t[1] + L[2][2] * t[2];
    if (!(fabs(det) > 1e-300))
        return -1;
    /* ties as the renderer breaks them (vp_view.c) */
    if (fabs(t[0]) > fabs(t[2]))
        a = 0;
    if (fabs(t[1]) > fabs(t[a]))
        a = 1;
    return 2 * a + ((t[a] > 0) == (det > 0));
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
