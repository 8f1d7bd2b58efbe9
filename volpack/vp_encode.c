/*
 * vp_encode.c: the run-length encoded classified volume (Lacroute & Levoy
 * 1994, section 4.1): after classification only voxels above the minimum
 * opacity are kept, as runs along the perm i axis, one copy per principal
 * viewing axis so that every view walks its slices in storage order.
 * Transparent runs cost nothing when a slice is shaded, and with unit
 * image scale a run is shaded only from its first voxel that some
 * non-opaque intermediate pixel reads (found with the compositor's opaque-
 * pixel bitmap), runs read only by opaque pixels not at all.  Axis 0's rows are
 * copied into slice order once built, so a slice streams through memory.
 *
 * Layout per axis: for every (k, j) row of the need-box, an offset and a
 * count into runs[] (lengths alternating transparent, nonempty, ...,
 * starting with a transparent one, possibly 0) and into the nonempty
 * voxel arrays, which hold only what the classification uses: opacity
 * (4 bytes), the normal code when shading (2), the colour index when the
 * colour varies (2).  The copies are built after a classification
 * change (vp__rle_build); the gradients and normals are computed row by
 * row while classifying and not kept, and the other axes' copies are
 * axis 2's transposed.
 */
#include <math.h>
#include <pthread.h>
#include <stdlib.h>
#include <string.h>

#include "vp_internal.h"

/* ---- the block pool (see vp_pool) ----
 * Two axes' copies are built at the same time (vp__rle_build), so the
 * pool is taken and given back under a lock (a few dozen times a build;
 * one lock for every context: never contended for long). */
static pthread_mutex_t pool_mu = PTHREAD_MUTEX_INITIALIZER;
#define POOL_HDR 16     /* header holding the usable size; keeps 16-byte
                           alignment */

/* A block of at least bytes: the smallest pooled one that is not more
 * than twice too big, else fresh memory. */
static void *pool_take(vp_pool *pl, size_t bytes)
{
    int best = -1;
    char *b;
    for (int i = 0; i < VP_POOL; i++)
        if (pl->blk[i] && pl->sz[i] >= bytes &&
            pl->sz[i] <= 2 * bytes + 65536 &&
            (best < 0 || pl->sz[i] < pl->sz[best]))
            best = i;
    if (best >= 0) {
        b = pl->blk[best];
        pl->blk[best] = NULL;
        return b + POOL_HDR;
    }
    if (bytes > (size_t)-1 - POOL_HDR)
        return NULL;
    b = malloc(bytes + POOL_HDR);
    if (!b)
        return NULL;
    memcpy(b, &bytes, sizeof bytes);
    return b + POOL_HDR;
}

static size_t pool_size(const void *p)
{
    size_t sz;
    memcpy(&sz, (const char *)p - POOL_HDR, sizeof sz);
    return sz;
}

/* Give a block back (NULL-safe); when the pool is full the smallest
 * block goes back to the system. */
static void pool_give(vp_pool *pl, void *p)
{
    int slot = -1;
    char *b;
    if (!p)
        return;
    b = (char *)p - POOL_HDR;
    for (int i = 0; i < VP_POOL; i++) {
        if (!pl->blk[i]) {
            slot = i;
            break;
        }
        if (slot < 0 || pl->sz[i] < pl->sz[slot])
            slot = i;
    }
    if (pl->blk[slot]) {
        if (pl->sz[slot] >= pool_size(p)) {
            free(b);
            return;
        }
        free(pl->blk[slot]);
    }
    pl->blk[slot] = b;
    pl->sz[slot] = pool_size(p);
}

static void *pool_alloc(vp_pool *pl, size_t bytes)
{
    void *p;
    pthread_mutex_lock(&pool_mu);
    p = pool_take(pl, bytes);
    pthread_mutex_unlock(&pool_mu);
    return p;
}

static void pool_free(vp_pool *pl, void *p)
{
    pthread_mutex_lock(&pool_mu);
    pool_give(pl, p);
    pthread_mutex_unlock(&pool_mu);
}

/* Below twice this many planes an axis is classified by one thread. */
#ifndef VP_SPLIT_PLANES
#define VP_SPLIT_PLANES 4
#endif

static void *pool_zalloc(vp_pool *pl, size_t bytes)
{
    void *p = pool_alloc(pl, bytes);
    if (p)
        memset(p, 0, bytes);
    return p;
}

void vp__pool_destroy(vp_pool *pl)
{
    for (int i = 0; i < VP_POOL; i++) {
        free(pl->blk[i]);
        pl->blk[i] = NULL;
    }
}

void vp__rle_free(vp_context *ctx)
{
    vp_pool *pl = &ctx->pool;
    for (int a = 0; a < 3; a++) {
        vp_rle *r = &ctx->rle[a];
        if (r->built) {
            ctx->rle_hint[a][0] = r->nvox;
            ctx->rle_hint[a][1] = r->nruns;
        }
        pool_free(pl, r->row_run);
        pool_free(pl, r->row_vox);
        pool_free(pl, r->sl_run);
        pool_free(pl, r->sl_vox);
        pool_free(pl, r->rr_run);
        pool_free(pl, r->rr_vox);
        pool_free(pl, r->row_nrun);
        pool_free(pl, r->row_nvox);
        pool_free(pl, r->runs);
        pool_free(pl, r->va);
        pool_free(pl, r->vq);
        pool_free(pl, r->pal);
        pool_free(pl, r->vn);
        pool_free(pl, r->vc);
        memset(r, 0, sizeof *r);
    }
    ctx->rle_valid = 0;
}

/* ---- building one axis' copy ----
 *
 * Opacities are stored as 16-bit indices into a table of the distinct
 * opacities (lossless: the table holds the exact floats) while there are
 * at most VP_PAL_MAX of them (always for 8-bit data without a gradient
 * ramp; usually with one), coded as each voxel is stored, so that no
 * float copy exists at any time; past that many the voxels coded so far
 * are turned into floats and the rest stored as floats. */
#define PAL_SLOTS 131072u   /* open-addressing hash, load <= 1/2 */
#ifndef VP_PAL_MAX
#define VP_PAL_MAX 65536 /* (a build with fewer runs the float fallback) */
#endif

/* The encoder's state while one axis is built. */
typedef struct enc {
    vp_rle *r;              /* the copy being built, BORROWED */
    vp_pool *po;            /* the context's pool, BORROWED */
    size_t run_cap;         /* entries allocated in r->runs */
    size_t vox_cap;         /* entries allocated in r->vq or r->va, r->vn,
                               r->vc (all the same) */
    size_t nrun, nv;        /* entries used */
    uint32_t *key;          /* palette hash: opacity bits, */
    uint16_t *idx;          /* its index, */
    uint8_t *used;          /* slot in use; OWNED, NULL after a fallback */
} enc;

/* Resize a voxel or run array to want elements, copying the first n; the
 * old block goes back to the system (not to the pool: it would stay
 * resident next to its bigger successor).  NULL on no memory (p kept). */
static void *enc_resize(vp_pool *po, void *p, size_t n, size_t want,
                        size_t elem)
{
    void *np;
    if (want > ((size_t)-1 - 64) / elem)
        return NULL;
    np = pool_alloc(po, want * elem);
    if (np && p)
        memcpy(np, p, n * elem);
    if (np && p)
        free((char *)p - POOL_HDR);
    return np;
}

/* Room for nr more runs and nv more voxels: each array grows to twice
 * its size plus what is asked for, or to exactly what is needed when
 * exact.  -1 on no memory. */
static int enc_room(enc *e, size_t nr, size_t nv, int exact)
{
    vp_rle *r = e->r;
    if (e->nrun + nr > e->run_cap) {
        size_t want = exact ? e->nrun + nr : e->run_cap * 2 + nr;
        uint16_t *np = enc_resize(e->po, r->runs, e->nrun, want,
                                  sizeof *np);
        if (!np)
            return -1;
        r->runs = np;
        e->run_cap = want;
    }
    if (e->nv + nv > e->vox_cap) {
        size_t want = exact ? e->nv + nv : e->vox_cap * 2 + nv, n = e->nv;
        void *a = r->vq ? enc_resize(e->po, r->vq, n, want, 2)
                        : enc_resize(e->po, r->va, n, want, 4);
        uint16_t *vn = r->vn ? enc_resize(e->po, r->vn, n, want, 2) : NULL;
        uint16_t *vc = r->vc ? enc_resize(e->po, r->vc, n, want, 2) : NULL;
        /* on failure some arrays may have moved: keep what moved */
        if (a) {
            if (r->vq) r->vq = a; else r->va = a;
        }
        if (vn) r->vn = vn;
        if (vc) r->vc = vc;
        if (!a || (r->vn && !vn) || (r->vc && !vc))
            return -1;
        e->vox_cap = want;
    }
    return 0;
}

/* Room for one more row (ni voxels, ni + 2 runs).  -1 on no memory. */
static int enc_reserve(enc *e, size_t ni)
{
    return enc_room(e, ni + 2, ni, 0);
}

/* More than VP_PAL_MAX distinct opacities: the voxels coded so far become
 * floats, and so will the rest.  -1 on no memory. */
static int enc_to_float(enc *e)
{
    vp_rle *r = e->r;
    float *va = pool_alloc(e->po, e->vox_cap * sizeof *va);
    if (!va)
        return -1;
    for (size_t v = 0; v < e->nv; v++)
        va[v] = r->pal[r->vq[v]];
    pool_free(e->po, r->vq);
    pool_free(e->po, r->pal);
    r->vq = NULL;
    r->pal = NULL;
    r->npal = 0;
    r->va = va;
    return 0;
}

/* The palette index of opacity a, added when new; -1 when the palette
 * is full. */
static inline long pal_index(enc *e, float a)
{
    vp_rle *r = e->r;
    uint32_t u, h;
    memcpy(&u, &a, sizeof u);
    h = (u * 2654435761u) >> 15;    /* top 17 bits */
    while (e->used[h] && e->key[h] != u)
        h = (h + 1) & (PAL_SLOTS - 1);
    if (!e->used[h]) {
        if (r->npal == VP_PAL_MAX)
            return -1;
        e->used[h] = 1;
        e->key[h] = u;
        e->idx[h] = (uint16_t)r->npal;
        r->pal[r->npal++] = a;
    }
    return e->idx[h];
}

/* Store opacity a as voxel e->nv.  -1 on no memory. */
static inline int enc_opacity(enc *e, float a)
{
    vp_rle *r = e->r;
    long q;
    if (r->vq && (q = pal_index(e, a)) >= 0) {
        r->vq[e->nv] = (uint16_t)q;
        return 0;
    }
    if (r->vq && enc_to_float(e))
        return -1;
    r->va[e->nv] = a;
    return 0;
}

/* Run-length encode one row of classified voxels (src[0 .. ni), empty
 * where a == 0) as row `row` of r: a transparent run (possibly 0) and a
 * nonempty one by turns, the last one always stored.  -1 on no memory. */
static int enc_row(enc *e, const vp_cvox *src, size_t row)
{
    vp_rle *r = e->r;
    size_t ni = r->ni, r0 = e->nrun, v0 = e->nv, i = 0;
    if (enc_reserve(e, ni))
        return -1;
    for (;;) {
        size_t t = i;
        while (i < ni && src[i].a == 0.0f)
            i++;
        r->runs[e->nrun++] = (uint16_t)(i - t);
        if (i == ni)
            break;
        for (t = i; i < ni && src[i].a != 0.0f; i++, e->nv++) {
            if (enc_opacity(e, src[i].a))
                return -1;
            if (r->vn)
                r->vn[e->nv] = src[i].n;
            if (r->vc)
                r->vc[e->nv] = src[i].c;
        }
        r->runs[e->nrun++] = (uint16_t)(i - t);
        if (i == ni)
            break;
    }
    r->row_run[row] = r0;
    r->row_vox[row] = v0;
    r->row_nrun[row] = (uint32_t)(e->nrun - r0);
    r->row_nvox[row] = (uint32_t)(e->nv - v0);
    return 0;
}

/* Replace the absolute row offsets of r (in (k, j) order, with the
 * end sentinel) by per-slice bases and 32-bit offsets within the slice
 * (a slice has at most 4096 rows of 4097 runs).  Returns -1 when out of
 * memory (r unchanged). */
static int compact_rows(vp_pool *pl, vp_rle *r)
{
    size_t nj = r->nj, nk = r->nk;
    r->sl_run = pool_alloc(pl, (nk + 1) * sizeof(size_t));
    r->sl_vox = pool_alloc(pl, (nk + 1) * sizeof(size_t));
    r->rr_run = pool_alloc(pl, (nk * (nj + 1) + 1) * sizeof(uint32_t));
    r->rr_vox = pool_alloc(pl, (nk * (nj + 1) + 1) * sizeof(uint32_t));
    if (!r->sl_run || !r->sl_vox || !r->rr_run || !r->rr_vox)
        return -1;      /* vp__rle_free releases them */
    for (size_t k = 0; k < nk; k++) {
        size_t b0 = r->row_run[k * nj], b1 = r->row_vox[k * nj];
        r->sl_run[k] = b0;
        r->sl_vox[k] = b1;
        for (size_t j = 0; j <= nj; j++) {
            r->rr_run[k * (nj + 1) + j] =
                (uint32_t)(r->row_run[k * nj + j] - b0);
            r->rr_vox[k * (nj + 1) + j] =
                (uint32_t)(r->row_vox[k * nj + j] - b1);
        }
    }
    pool_free(pl, r->row_run);
    pool_free(pl, r->row_vox);
    r->row_run = NULL;
    r->row_vox = NULL;
    return 0;
}

/* Copy n voxels' fields from index s of r's arrays to index d of the
 * arrays a (opacity: 2 bytes coded, else 4), vn, vc. */
static void vox_copy(const vp_rle *r, void *a, uint16_t *vn, uint16_t *vc,
                     size_t d, size_t s, size_t n)
{
    if (r->vq)
        memcpy((uint16_t *)a + d, r->vq + s, n * sizeof *r->vq);
    else
        memcpy((float *)a + d, r->va + s, n * sizeof *r->va);
    if (vn)
        memcpy(vn + d, r->vn + s, n * sizeof *vn);
    if (vc)
        memcpy(vc + d, r->vc + s, n * sizeof *vc);
}

/* Store the rows of r in (k, j) order, so that a slice's rows, read one
 * after the other while it is shaded, are contiguous in memory (the
 * build order of axis 0 interleaves the slices).  The arrays are copied
 * at their exact sizes and the old ones go back to the system.  Returns
 * -1 when out of memory (r unchanged). */
static int row_order(vp_pool *pl, vp_rle *r)
{
    size_t nrows = r->nj * r->nk, nrun = 0, nv = 0;
    size_t ab = r->vq ? sizeof *r->vq : sizeof *r->va;
    uint16_t *runs = pool_alloc(pl, (r->nruns + 1) * sizeof(uint16_t));
    void *a = pool_alloc(pl, (r->nvox + 1) * ab);
    uint16_t *vn = r->vn ? pool_alloc(pl, (r->nvox + 1) * sizeof(uint16_t)) : NULL;
    uint16_t *vc = r->vc ? pool_alloc(pl, (r->nvox + 1) * sizeof(uint16_t)) : NULL;
    if (!runs || !a || (r->vn && !vn) || (r->vc && !vc)) {
        pool_free(pl, runs);
        pool_free(pl, a);
        pool_free(pl, vn);
        pool_free(pl, vc);
        return -1;
    }
    for (size_t row = 0; row < nrows; row++) {
        size_t n = r->row_nrun[row], m = r->row_nvox[row];
        memcpy(&runs[nrun], &r->runs[r->row_run[row]], n * sizeof *runs);
        vox_copy(r, a, vn, vc, nv, r->row_vox[row], m);
        r->row_run[row] = nrun;
        r->row_vox[row] = nv;
        nrun += n;
        nv += m;
    }
    r->row_run[nrows] = nrun;
    r->row_vox[nrows] = nv;
    free((char *)r->runs - POOL_HDR);
    free((char *)(r->vq ? (void *)r->vq : (void *)r->va) - POOL_HDR);
    if (r->vn)
        free((char *)r->vn - POOL_HDR);
    if (r->vc)
        free((char *)r->vc - POOL_HDR);
    r->runs = runs;
    if (r->vq)
        r->vq = a;
    else
        r->va = a;
    r->vn = vn;
    r->vc = vc;
    return 0;
}

/* Gradient rows for classify_plane (at most UT rows of the need-box's
 * x extent each): computed row by row while classifying, so that the
 * classified path never holds a gradient per voxel (4 bytes a voxel,
 * more than the three copies together), unless a valid gradient cache
 * exists (the octree path builds one), which holds the same values. */
enum { UT = 16 };
typedef struct grad_rows {
    uint16_t *q, *n;        /* UT rows each, OWNED by encode_axis */
} grad_rows;

/* The gradient levels and normal codes of need-box row (gy, gz) (need-box
 * index nbase of its first voxel), computed into row t of g when there
 * is no cache; NULL when the classification needs none. */
static void grad_row_of(const vp_context *ctx, size_t gy, size_t gz,
                        size_t nbase, const grad_rows *g, size_t t,
                        const uint16_t **rq, const uint16_t **rn)
{
    size_t n0 = ctx->nb_hi[0] - ctx->nb_lo[0];
    if (ctx->gq && (ctx->nc || !ctx->need_norm)) {
        *rq = &ctx->gq[nbase];
        *rn = ctx->nc ? &ctx->nc[nbase] : NULL;
    } else if (ctx->need_grad) {
        uint16_t *on = ctx->need_norm ? &g->n[t * n0] : NULL;
        vp__grad_row(ctx, gy, gz, &g->q[t * n0], on, 0);
        *rq = &g->q[t * n0];
        *rn = on;
    } else {
        *rq = *rn = NULL;
    }
}

/* Classify plane pl of the need-box for principal axis c into the
 * scratch rows scr[row][i] (perm i fastest; empty voxels get a = 0),
 * reading the volume in storage order: z planes for c = 2 and 0 (the
 * scratch is then the plane transposed), y planes for c = 1. */
static void classify_plane(const vp_context *ctx, int c, size_t pl,
                           vp_cvox *scr, size_t ni, const grad_rows *g)
{
    const vp_brick *b = &ctx->brick;
    size_t nb[3] = { ctx->nb_hi[0] - ctx->nb_lo[0],
                     ctx->nb_hi[1] - ctx->nb_lo[1],
                     ctx->nb_hi[2] - ctx->nb_lo[2] };
    size_t sy = ctx->sdim[0], sz = ctx->sdim[0] * ctx->sdim[1];
    size_t nu = c == 1 ? nb[2] : nb[1], gx0 = ctx->nb_lo[0];
    if (c == 0) {
        /* the scratch is the plane transposed (row = x): walk it in tiles
         * of UT lines of u, so that each x writes UT consecutive scratch
         * voxels instead of one 8-byte store per scratch row, each a
         * cache line and a page apart */
        size_t sb[UT];
        const uint16_t *rq[UT], *rn[UT];
        for (size_t u0 = 0; u0 < nu; u0 += UT) {
            size_t nt = u0 + UT < nu ? UT : nu - u0;
            for (size_t t = 0; t < nt; t++) {
                size_t gy = ctx->nb_lo[1] + u0 + t;
                size_t gz = ctx->nb_lo[2] + pl;
                sb[t] = (gz - b->glo[2]) * sz + (gy - b->glo[1]) * sy +
                        (gx0 - b->glo[0]);
                grad_row_of(ctx, gy, gz, ((gz - ctx->nb_lo[2]) * nb[1] +
                                          (gy - ctx->nb_lo[1])) * nb[0],
                            g, t, &rq[t], &rn[t]);
            }
            for (size_t x = 0; x < nb[0]; x++) {
                vp_cvox *cv = &scr[x * ni + u0];
                for (size_t t = 0; t < nt; t++)
                    if (!vp__classify_fast(
                            ctx, vp__value_at(ctx, sb[t] + x),
                            rq[t] ? rq[t][x] : 0,
                            rn[t] ? rn[t][x] : VP_NZERO, &cv[t]))
                        cv[t].a = 0.0f;
            }
        }
        return;
    }
    for (size_t u = 0; u < nu; u++) {
        size_t gy = ctx->nb_lo[1] + (c == 1 ? pl : u);
        size_t gz = ctx->nb_lo[2] + (c == 1 ? u : pl);
        size_t sbase = (gz - b->glo[2]) * sz + (gy - b->glo[1]) * sy +
                       (gx0 - b->glo[0]);
        const uint16_t *rq, *rn;
        grad_row_of(ctx, gy, gz, ((gz - ctx->nb_lo[2]) * nb[1] +
                                  (gy - ctx->nb_lo[1])) * nb[0], g, 0,
                    &rq, &rn);
        for (size_t x = 0; x < nb[0]; x++) {
            /* (row, i) of voxel (x, u) in this plane */
            size_t row = c == 2 ? u : x, i = c == 2 ? x : u;
            vp_cvox *cv = &scr[row * ni + i];
            if (!vp__classify_fast(ctx, vp__value_at(ctx, sbase + x),
                                   rq ? rq[x] : 0, rn ? rn[x] : VP_NZERO,
                                   cv))
                cv->a = 0.0f;
        }
    }
}

/* The nonempty voxels of row j of slice k of copy r (axis 2's: perm
 * (i, j, k) = (x, y, z)) as classified voxels, voxel x at dst[x * stride]
 * (the empty ones are left alone).  Another axis' copy is this one
 * transposed: the same voxels with the same fields. */
static void decode_row(const vp_rle *r, size_t k, size_t j, vp_cvox *dst,
                       size_t stride)
{
    size_t rr = k * (r->nj + 1) + j;
    const uint16_t *run = &r->runs[r->sl_run[k] + r->rr_run[rr]];
    size_t nrun = r->rr_run[rr + 1] - r->rr_run[rr];
    size_t v = r->sl_vox[k] + r->rr_vox[rr], x = 0;
    for (size_t q = 0; q < nrun; q++) {
        size_t end = x + run[q];
        if (q % 2 == 0) {
            x = end;
            continue;
        }
        for (; x < end; x++, v++) {
            vp_cvox *cv = &dst[x * stride];
            cv->a = r->vq ? r->pal[r->vq[v]] : r->va[v];
            cv->n = r->vn ? r->vn[v] : (uint16_t)VP_NZERO;
            cv->c = r->vc ? r->vc[v] : 0;
        }
    }
}

/* Plane pl of the need-box for axis c (0 or 1; the planes and scratch
 * layout of classify_plane) from axis 2's copy instead of the volume:
 * no gradient and no table lookup. */
static void derive_plane(const vp_context *ctx, int c, size_t pl,
                         vp_cvox *scr, size_t ni)
{
    const vp_rle *r2 = &ctx->rle[2];
    size_t nu = c == 1 ? r2->nk : r2->nj;
    /* empty first, in one sequential pass (not one store a scratch row) */
    memset(scr, 0, r2->ni * ni * sizeof *scr);
    for (size_t u = 0; u < nu; u++)
        decode_row(r2, c == 1 ? u : pl, c == 1 ? pl : u, &scr[u], ni);
}

/* The voxel count of the classification's copies when one is built,
 * else NVOX_UNKNOWN (read before two axes are built at once). */
#define NVOX_UNKNOWN ((size_t)-1)
static size_t nvox_known(const vp_context *ctx)
{
    size_t nvk = NVOX_UNKNOWN;
    for (int a = 0; a < 3; a++)
        if (ctx->rle[a].built)
            nvk = ctx->rle[a].nvox;
    return nvk;
}

/* The run and voxel arrays of r (hv voxels, hr runs) and the palette,
 * an encoder e for them.  -1 on no memory (what was allocated is in r
 * and e). */
static int enc_alloc_vox(vp_context *ctx, vp_rle *r, size_t hv, size_t hr,
                         enc *e)
{
    vp_pool *po = &ctx->pool;
    memset(e, 0, sizeof *e);
    e->r = r;
    e->po = po;
    e->run_cap = hr;
    e->vox_cap = hv;
    r->va = NULL;
    r->npal = 0;
    r->runs = pool_alloc(po, hr * sizeof(uint16_t));
    r->vq = pool_alloc(po, hv * sizeof(uint16_t));
    r->pal = pool_alloc(po, VP_PAL_MAX * sizeof(float));
    r->vn = ctx->need_norm ? pool_alloc(po, hv * sizeof(uint16_t)) : NULL;
    r->vc = !ctx->ctab_const ? pool_alloc(po, hv * sizeof(uint16_t)) : NULL;
    e->key = pool_alloc(po, PAL_SLOTS * sizeof *e->key);
    e->idx = pool_alloc(po, PAL_SLOTS * sizeof *e->idx);
    e->used = pool_zalloc(po, PAL_SLOTS);
    return !r->runs || !r->vq || !r->pal || (ctx->need_norm && !r->vn) ||
           (!ctx->ctab_const && !r->vc) || !e->key || !e->idx || !e->used
           ? -1 : 0;
}

/* Give back an encoder's palette hash. */
static void enc_free(enc *e)
{
    pool_free(e->po, e->key);
    pool_free(e->po, e->idx);
    pool_free(e->po, e->used);
    e->key = NULL;
    e->idx = NULL;
    e->used = NULL;
}

/* The arrays of axis c's copy at their first sizes.  When another axis
 * of the same classification is built (nvk, its voxel count, is not
 * NVOX_UNKNOWN), this one has the same voxels, and a row of ni voxels
 * holds at most 2 runs per nonempty voxel plus one, so nothing grows;
 * otherwise the last build of this axis (a TF change rebuilds about the
 * same) plus an eighth.  -1 on no memory. */
static int enc_alloc(vp_context *ctx, int c, size_t nvk, enc *e)
{
    vp_rle *r = &ctx->rle[c];
    vp_pool *po = &ctx->pool;
    size_t nrows = r->nj * r->nk, hv, hr;
    if (nvk != NVOX_UNKNOWN) {
        hv = nvk + r->ni;
        hr = nrows + 2 * nvk + r->ni + 2;
    } else {
        hv = ctx->rle_hint[c][0] + ctx->rle_hint[c][0] / 8;
        hr = ctx->rle_hint[c][1] + ctx->rle_hint[c][1] / 8;
        if (hv < 4096) hv = 4096;
        if (hr < nrows * 2 + 64) hr = nrows * 2 + 64;
    }
    r->row_run = pool_alloc(po, (nrows + 1) * sizeof(size_t));
    r->row_vox = pool_alloc(po, (nrows + 1) * sizeof(size_t));
    r->row_nrun = pool_alloc(po, nrows * sizeof(uint32_t));
    r->row_nvox = pool_alloc(po, nrows * sizeof(uint32_t));
    return enc_alloc_vox(ctx, r, hv, hr, e) || !r->row_run ||
           !r->row_vox || !r->row_nrun || !r->row_nvox ? -1 : 0;
}

/* Row (k, j) of axis c's copy of scratch row q of plane pl. */
static size_t plane_row(int c, size_t nj, size_t pl, size_t q)
{
    return c == 0 ? q * nj + pl : pl * nj + q;
}

/* Planes [pl0, pl1) of axis c (z planes for c = 2 and 0, y planes for
 * c = 1) classified from the volume, or transposed from axis 2's copy
 * when it is built, into a scratch plane of perm rows, each finished row
 * run-length encoded by e (enc_row).  -1 on no memory. */
static int encode_planes(const vp_context *ctx, int c, enc *e, size_t pl0,
                         size_t pl1)
{
    vp_rle *r = e->r;
    vp_pool *po = e->po;
    size_t nb0 = ctx->nb_hi[0] - ctx->nb_lo[0];
    size_t prow = c == 0 ? nb0 : r->nj;     /* scratch rows per plane */
    int derive = c != 2 && ctx->rle[2].built;
    vp_cvox *scr = pool_alloc(po, prow * r->ni * sizeof *scr);
    grad_rows g = { NULL, NULL };
    int ok = scr != NULL;
    if (!derive && ctx->need_grad) {
        g.q = pool_alloc(po, UT * nb0 * sizeof *g.q);
        g.n = pool_alloc(po, UT * nb0 * sizeof *g.n);
        ok = ok && g.q && g.n;
    }
    for (size_t pl = pl0; ok && pl < pl1; pl++) {
        if (derive)
            derive_plane(ctx, c, pl, scr, r->ni);
        else
            classify_plane(ctx, c, pl, scr, r->ni, &g);
        for (size_t q = 0; ok && q < prow; q++)
            ok = enc_row(e, &scr[q * r->ni],
                         plane_row(c, r->nj, pl, q)) == 0;
    }
    pool_free(po, scr);
    pool_free(po, g.q);
    pool_free(po, g.n);
    return ok ? 0 : -1;
}

/* Planes encoded by a second thread into their own arrays (r, sharing
 * the copy's row arrays), with their own palette. */
typedef struct plane_job {
    const vp_context *ctx;  /* BORROWED */
    int c;
    size_t pl0, pl1;        /* the planes */
    vp_rle r;               /* runs, voxels, palette OWNED; rows BORROWED */
    enc e;
    int rc;
} plane_job;

static void *plane_job_run(void *arg)
{
    plane_job *j = arg;
    j->rc = encode_planes(j->ctx, j->c, &j->e, j->pl0, j->pl1);
    return NULL;
}

/* Give back a job's arrays (NULL-safe fields). */
static void plane_job_free(plane_job *j)
{
    vp_pool *po = j->e.po;
    vp_rle *r1 = &j->r;
    pool_free(po, r1->runs);
    pool_free(po, r1->vq);
    pool_free(po, r1->va);
    pool_free(po, r1->pal);
    pool_free(po, r1->vn);
    pool_free(po, r1->vc);
    enc_free(&j->e);
}

/* Append the job's runs and voxels (planes [j->pl0, j->pl1)) to e's:
 * its opacities as indices of e's palette, or both as floats when the
 * two palettes together hold more than VP_PAL_MAX (the opacities are
 * the same floats either way), its rows' offsets moved past e's.  The
 * job's arrays are given back.  -1 on no memory. */
static int enc_merge(enc *e, plane_job *j, size_t prow)
{
    vp_rle *r = e->r, *r1 = &j->r;
    size_t nr = e->nrun, nv = e->nv, n1 = j->e.nv;
    uint16_t *map = NULL;
    int rc = -1;
    if (r->vq && r1->vq) {
        map = pool_alloc(e->po, (r1->npal + 1) * sizeof *map);
        if (!map)
            goto out_free_job;
        for (size_t p = 0; p < r1->npal && map; p++) {
            long q = pal_index(e, r1->pal[p]);
            if (q < 0) {
                pool_free(e->po, map);
                map = NULL;
            } else {
                map[p] = (uint16_t)q;
            }
        }
    }
    if (r->vq && !map && enc_to_float(e))
        goto out_free_job;
    if (enc_room(e, j->e.nrun, n1, 1))
        goto out_free_job;
    memcpy(&r->runs[nr], r1->runs, j->e.nrun * sizeof *r->runs);
    for (size_t v = 0; v < n1; v++) {
        if (map)
            r->vq[nv + v] = map[r1->vq[v]];
        else
            r->va[nv + v] = r1->vq ? r1->pal[r1->vq[v]] : r1->va[v];
    }
    if (r->vn)
        memcpy(&r->vn[nv], r1->vn, n1 * sizeof *r->vn);
    if (r->vc)
        memcpy(&r->vc[nv], r1->vc, n1 * sizeof *r->vc);
    for (size_t pl = j->pl0; pl < j->pl1; pl++)
        for (size_t q = 0; q < prow; q++) {
            size_t row = plane_row(j->c, r->nj, pl, q);
            r->row_run[row] += nr;
            r->row_vox[row] += nv;
        }
    e->nrun += j->e.nrun;
    e->nv += n1;
    rc = 0;
out_free_job:
    pool_free(e->po, map);
    plane_job_free(j);
    return rc;
}

/* Encode principal axis c: the need-box's planes in storage order
 * (cache friendly whatever the axis, encode_planes); from the volume,
 * the second half of the planes in a second thread with its own arrays,
 * appended after the join (enc_merge).  Rows are stored in build order,
 * found through per-row offsets, then put in slice order (row_order,
 * axis 0 only) and the offsets compacted.  nvk: nvox_known's, read
 * before.  Writes only ctx->rle[c] and the pool, so that two axes can be
 * encoded at once; -1 on no memory (the caller reports it). */
static int encode_axis(vp_context *ctx, int c, size_t nvk)
{
    vp_rle *r = &ctx->rle[c];
    vp_pool *po = &ctx->pool;
    int pm[3] = { (c + 1) % 3, (c + 2) % 3, c };
    size_t nb[3] = { ctx->nb_hi[0] - ctx->nb_lo[0],
                     ctx->nb_hi[1] - ctx->nb_lo[1],
                     ctx->nb_hi[2] - ctx->nb_lo[2] };
    size_t nplanes = c == 1 ? nb[1] : nb[2];
    size_t prow = c == 0 ? nb[0] : nb[pm[1]];
    size_t nrows;
    int derive = c != 2 && ctx->rle[2].built;
    enc e;
    int ok;
    r->ni = nb[pm[0]];
    r->nj = nb[pm[1]];
    r->nk = nb[pm[2]];
    nrows = r->nj * r->nk;
    ok = enc_alloc(ctx, c, nvk, &e) == 0;
    if (ok && !derive && nplanes >= 2 * VP_SPLIT_PLANES) {
        plane_job j;
        pthread_t th;
        int threaded;
        memset(&j, 0, sizeof j);
        j.ctx = ctx;
        j.c = c;
        j.pl0 = nplanes / 2;
        j.pl1 = nplanes;
        j.r = *r;
        j.rc = enc_alloc_vox(ctx, &j.r, e.vox_cap / 2 + r->ni,
                             e.run_cap / 2 + r->ni + 2, &j.e);
        threaded = j.rc == 0 &&
                   pthread_create(&th, NULL, plane_job_run, &j) == 0;
        ok = encode_planes(ctx, c, &e, 0, j.pl0) == 0;
        if (threaded)
            pthread_join(th, NULL);
        else if (j.rc == 0)
            plane_job_run(&j);
        if (ok && j.rc == 0)
            ok = enc_merge(&e, &j, prow) == 0;
        else
            plane_job_free(&j);
        ok = ok && j.rc == 0;
    } else if (ok) {
        ok = encode_planes(ctx, c, &e, 0, nplanes) == 0;
    }
    enc_free(&e);
    if (!ok)
        goto out_nomem;
    r->nruns = e.nrun;
    r->nvox = e.nv;
    {
        /* rows in (k, j) order make row_run/row_vox prefix arrays (row
         * lengths are differences), so the per-row counts can go; axes
         * 1 and 2 are built in that order, axis 0 is reordered */
        int ordered = c != 0 && (nrows == 0 || (r->row_run[0] == 0 &&
                                                r->row_vox[0] == 0));
        for (size_t row = 0; ordered && row + 1 < nrows; row++)
            ordered = r->row_run[row] + r->row_nrun[row] ==
                          r->row_run[row + 1] &&
                      r->row_vox[row] + r->row_nvox[row] ==
                          r->row_vox[row + 1];
        if (ordered) {
            r->row_run[nrows] = e.nrun;
            r->row_vox[nrows] = e.nv;
        } else if (row_order(po, r))
            goto out_nomem;
    }
    pool_free(po, r->row_nrun);
    pool_free(po, r->row_nvox);
    r->row_nrun = NULL;
    r->row_nvox = NULL;
    if (compact_rows(po, r))
        goto out_nomem;
    r->built = 1;
    return 0;
out_nomem:
    return -1;
}

static int rle_build_axis(vp_context *ctx, int c);

void vp_classify_axes_set(vp_context *ctx, int all)
{
    if (ctx)
        ctx->rle_lazy = !all;
}

/* One axis encoded by a second thread (vp__rle_build). */
typedef struct axis_job {
    vp_context *ctx;        /* BORROWED; the job writes only rle[c] */
    int c;                  /* the axis */
    size_t nvk;             /* nvox_known's */
    int rc;                 /* encode_axis's */
} axis_job;

static void *axis_job_run(void *arg)
{
    axis_job *j = arg;
    j->rc = encode_axis(j->ctx, j->c, j->nvk);
    return NULL;
}

/* What building axis c's copy from the volume or from another copy
 * rebuilt (the stats' flags). */
static void rle_built(vp_context *ctx)
{
    /* gradients (and normals) computed while classifying */
    if (ctx->need_grad && !(ctx->gq && (ctx->nc || !ctx->need_norm)))
        ctx->st.rebuilt |= VP_BUILT_GRADIENT |
                           (ctx->need_norm ? VP_BUILT_NORMALS : 0u);
    ctx->st.rebuilt |= VP_BUILT_CLASSIFIED;
}

/* Make the classified copies, reclassifying when the classification
 * changed: all three, as VolPack classifies its three copies, so that an
 * orbit never stalls at an axis switch (a transfer-function change pays
 * for three; mode octree is the path for exploring transfer functions),
 * axis 2 first, from the volume, then axes 0 and 1 transposed from it
 * (derive_plane: the gradients are computed once), the two at the same
 * time in two threads (each reads only axis 2's copy and writes its
 * own; the images do not depend on the order), then the pool's leftover
 * blocks go back to the system; or only the current axis when lazy.
 * Errors: VP_ERR_NOMEM. */
int vp__rle_build(vp_context *ctx)
{
    int rc, built;
    if (ctx->rle_lazy)
        return rle_build_axis(ctx, ctx->v.axis);
    built = !ctx->rle_valid || !ctx->rle[0].built || !ctx->rle[1].built ||
            !ctx->rle[2].built;
    if ((rc = rle_build_axis(ctx, 2)))
        return rc;
    if (!ctx->rle[0].built && !ctx->rle[1].built) {
        axis_job j = { ctx, 1, nvox_known(ctx), 0 };
        pthread_t th;
        int threaded = pthread_create(&th, NULL, axis_job_run, &j) == 0;
        int rc0 = encode_axis(ctx, 0, j.nvk);
        if (threaded)
            pthread_join(th, NULL);
        else
            axis_job_run(&j);
        if (rc0 || j.rc) {
            vp__rle_free(ctx);
            return vp__fail(ctx, VP_ERR_NOMEM, "no memory for the "
                            "classified volume (axis %d)", rc0 ? 0 : 1);
        }
        rle_built(ctx);
    }
    for (int c = 0; c < 2; c++)
        if ((rc = rle_build_axis(ctx, c)))
            return rc;
    if (built)
        vp__pool_destroy(&ctx->pool);
    return VP_OK;
}

/* The classified copy for principal axis c (vp__rle_build). */
static int rle_build_axis(vp_context *ctx, int c)
{
    if (!ctx->rle_valid) {
        vp__rle_free(ctx);
        ctx->rle_valid = 1;
    }
    if (ctx->rle[c].built)
        return VP_OK;
    if (encode_axis(ctx, c, nvox_known(ctx))) {
        vp__rle_free(ctx);
        return vp__fail(ctx, VP_ERR_NOMEM,
                        "no memory for the classified volume (axis %d)", c);
    }
    rle_built(ctx);
    return VP_OK;
}

/* Shade n consecutive nonempty voxels (classified arrays from index vx)
 * into px (vst floats per voxel), with the per-frame shading mode
 * decided once per span instead of once per voxel.  coded (a constant
 * at each call, so that each case compiles to its own loops): the
 * opacities are palette indices (r->vq, r->pal), else floats (r->va). */
#define SPAN_A(q) (coded ? pal[vq[q]] : va[q])
static inline __attribute__((always_inline)) void
shade_span_g(const vp_context *ctx, const vp_rle *r, size_t vx, size_t n,
             float *restrict px, const int coded)
{
    const float *restrict va = coded ? NULL : r->va + vx;
    const uint16_t *restrict vq = coded ? r->vq + vx : NULL;
    const float *restrict pal = r->pal;
    const uint16_t *restrict vn = r->vn ? r->vn + vx : NULL;
    const uint16_t *restrict vc = r->vc ? r->vc + vx : NULL;
    if (ctx->grey && ctx->sh_mode == 1) {
        const float *restrict t = ctx->sh_comb1;
        if (vn)
            for (size_t q = 0; q < n; q++) {
                float a = SPAN_A(q);
                px[2 * q] = a * t[vn[q]];
                px[2 * q + 1] = a;
            }
        else
            for (size_t q = 0; q < n; q++) {
                float a = SPAN_A(q);
                px[2 * q] = a * t[VP_NZERO];
                px[2 * q + 1] = a;
            }
        return;
    }
    if (ctx->grey && ctx->sh_mode == 0) {
        const float *restrict t = ctx->ctab;
        for (size_t q = 0; q < n; q++) {
            float a = SPAN_A(q);
            px[2 * q] = a * t[vc ? (size_t)vc[q] * 3 : 0];
            px[2 * q + 1] = a;
        }
        return;
    }
    if (!ctx->grey && ctx->sh_mode == 1) {
        /* four floats at once: the entry's colour and the next float
         * (sh_comb ends in one more), times a; then the alpha over it */
        const float *restrict t = ctx->sh_comb;
        for (size_t q = 0; q < n; q++) {
            float a = SPAN_A(q);
            vf4 c;
            memcpy(&c, &t[(size_t)(vn ? vn[q] : VP_NZERO) * 3], sizeof c);
            c *= a;
            memcpy(&px[4 * q], &c, sizeof c);
            px[4 * q + 3] = a;
        }
        return;
    }
    if (!ctx->grey && ctx->sh_mode == 2 && vn && vc) {
        /* shaded colour ramp: vp__shade without vp__shade_fast's
         * per-voxel choice of shortcut */
        for (size_t q = 0; q < n; q++) {
            vp_cvox cv;
            cv.a = SPAN_A(q);
            cv.n = vn[q];
            cv.c = vc[q];
            vp__shade(ctx, &cv, &px[4 * q]);
        }
        return;
    }
    for (size_t q = 0; q < n; q++) {
        vp_cvox cv;
        cv.a = SPAN_A(q);
        cv.n = vn ? vn[q] : (uint16_t)VP_NZERO;
        cv.c = vc ? vc[q] : 0;
        vp__shade_fast(ctx, &cv, &px[q * (size_t)ctx->vst]);
    }
}
#undef SPAN_A

static void shade_span(const vp_context *ctx, const vp_rle *r, size_t vx,
                       size_t n, float *restrict px)
{
    if (r->vq)
        shade_span_g(ctx, r, vx, n, px, 1);
    else
        shade_span_g(ctx, r, vx, n, px, 0);
}

/* Shade slice k (global perm k) from the current axis' runs.  With skip
 * links on, voxels that only opaque pixels read are left unshaded (a
 * voxel shaded needlessly would change nothing: the compositor never
 * reads it for an opaque pixel). */
/* vp__rle_fill's body; hot (a constant at each call) inlines the span
 * loop for palette-coded opacities (grey, constant colour, shaded: the
 * common case, VolPack's rendervolume scene), else calls shade_span;
 * clip (a constant too) when the owned cells may end inside a run (a
 * brick holding a margin beyond its cuts), else no run is tested for
 * it. */
static inline __attribute__((always_inline)) void
rle_fill_body(vp_context *ctx, int k, vp_slice *s, size_t jl, size_t jh,
              const int hot, const int clip)
{
    const vp_rle *r = &ctx->rle[ctx->v.axis];
    size_t kk = (size_t)k - vp__nb_lo_perm(ctx, 2), pw = r->ni + 2;
    long i0 = (long)vp__nb_lo_perm(ctx, 0), j0 = (long)vp__nb_lo_perm(ctx, 1);
    int skip = ctx->skip_on, vs = ctx->vst;
    long cl, ch;
    size_t ilo, ihi;
    vp_vis_rows vr = { 0 };
    if (k < (int)vp__nb_lo_perm(ctx, 2) || kk >= r->nk)
        return;
    if (skip)
        vp__vis_slice(ctx, (long)floor(ctx->v.shi * k),
                      (long)floor(ctx->v.shj * k), i0, &vr);
    /* only the voxels the owned cells read (vp_brick_own): cells
     * [cl, ch) read voxels [cl, ch] */
    vp__brick_cells(ctx, 1, &cl, &ch);
    if (jl + j0 < (size_t)(cl > j0 ? cl : j0))
        jl = (size_t)((cl > j0 ? cl : j0) - j0);
    if (jh > (size_t)(ch + 1 - j0))
        jh = (size_t)(ch + 1 - j0);
    if (jh > r->nj)
        jh = r->nj;
    vp__brick_cells(ctx, 0, &cl, &ch);
    ilo = cl > i0 ? (size_t)(cl - i0) : 0;
    ihi = (size_t)(ch + 1 - i0) < r->ni ? (size_t)(ch + 1 - i0) : r->ni;
    for (size_t j = jl; j < jh; j++) {
        size_t rq = kk * (r->nj + 1) + j;
        const uint16_t *run = &r->runs[r->sl_run[kk] + r->rr_run[rq]];
        const uint16_t *rend = &r->runs[r->sl_run[kk] + r->rr_run[rq + 1]];
        size_t vx = r->sl_vox[kk] + r->rr_vox[rq];
        float *px;
        uint64_t *nz;
        size_t i = 0;
        int x0 = -1, x1 = -1;
        long nn = -1;       /* first voxel >= i that a non-opaque pixel
                               reads (padded local); opacities do not change
                               while the slice is filled */
        if (r->rr_vox[rq + 1] == r->rr_vox[rq])
            continue;
        if (skip && !vp__vis_row(ctx, j0 + (long)j, &vr))
            continue;
        px = vp__slice_row(s, j + 1, pw, vs);
        nz = ctx->nz_on ? vp__slice_nz(s, j + 1) : NULL;
        while (run < rend) {
            i += *run++;
            if (run >= rend || (clip && i >= ihi))
                break;          /* (past the owned cells: nothing more) */
            {
                /* the part [a, e) of the run [i, end) to shade */
                size_t len = *run++, end = i + len, a = i, e = end;
                if (clip && len && (i < ilo || end > ihi)) {
                    /* a run reaching outside the owned cells: its part
                     * inside */
                    a = i > ilo ? i : ilo;
                    e = end < ihi ? end : ihi;
                }
                if (skip && a < e) {
                    /* from the first voxel some non-opaque pixel reads
                     * (of the part inside the owned cells too: shading
                     * it whole cost a PE holding a margin 10-20 % more);
                     * the rest is shaded whole, which is cheaper than
                     * testing every voxel */
                    if (nn < (long)a + 1)
                        nn = vp__first_needed(&vr, (long)a + 1);
                    a = (long)e + 1 <= nn ? e : (size_t)nn - 1;
                }
                if (a < e) {
                    ctx->st.shaded_voxels += e - a;
                    if (hot)
                        shade_span_g(ctx, r, vx + (a - i), e - a,
                                     &px[(a + 1) * 2], 1);
                    else
                        shade_span(ctx, r, vx + (a - i), e - a,
                                   &px[(a + 1) * vs]);
                    if (nz)
                        vp__bits_set(nz, a + 1, e + 1);
                    if (x0 < 0)
                        x0 = (int)a + 1;
                    x1 = (int)e + 1;
                }
                vx += len;
                i = end;
            }
        }
        if (x0 >= 0) {
            s->sx0[j + 1] = x0;
            s->sx1[j + 1] = x1;
            s->any = 1;
        }
    }
}

void vp__rle_fill(vp_context *ctx, int k, vp_slice *s, size_t j0,
                  size_t j1)
{
    const vp_rle *r = &ctx->rle[ctx->v.axis];
    long cl, ch, i0 = (long)vp__nb_lo_perm(ctx, 0);
    int hot = ctx->grey && ctx->sh_mode == 1 && r->vq && r->vn, clip;
    vp__brick_cells(ctx, 0, &cl, &ch);
    clip = cl > i0 || ch + 1 - i0 < (long)r->ni;
    /* a PE holding a margin (clip) takes the inlined span loop too */
    if (hot && clip)
        rle_fill_body(ctx, k, s, j0, j1, 1, 1);
    else if (hot)
        rle_fill_body(ctx, k, s, j0, j1, 1, 0);
    else if (clip)
        rle_fill_body(ctx, k, s, j0, j1, 0, 1);
    else
        rle_fill_body(ctx, k, s, j0, j1, 0, 0);
}
