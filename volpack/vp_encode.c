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
 * colour varies (2).  A copy is built the first time a view needs its
 * axis after a classification change (the gradients come from the
 * per-volume gradient cache, so this is table lookups only).
 */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "vp_internal.h"

/* ---- the block pool (see vp_pool) ---- */
#define POOL_HDR 16     /* header holding the usable size; keeps 16-byte
                           alignment */

/* A block of at least bytes: the smallest pooled one that is not more
 * than twice too big, else fresh memory. */
static void *pool_alloc(vp_pool *pl, size_t bytes)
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
static void pool_free(vp_pool *pl, void *p)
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

static void *pool_zalloc(vp_pool *pl, size_t bytes)
{
    void *p = pool_alloc(pl, bytes);
    if (p)
        memset(p, 0, bytes);
    return p;
}

/* vp__grow for pooled blocks: *cap (elements) >= want on success; the
 * old block is copied and given back; NULL (old block given back) on no
 * memory. */
static void *pool_grow(vp_pool *pl, void *p, size_t *cap, size_t want,
                       size_t elem)
{
    void *np;
    if (p && want <= *cap)
        return p;
    if (want == 0)
        want = 1;
    if (want > ((size_t)-1 - POOL_HDR) / elem) {
        pool_free(pl, p);
        *cap = 0;
        return NULL;
    }
    np = pool_alloc(pl, want * elem);
    if (!np) {
        pool_free(pl, p);
        *cap = 0;
        return NULL;
    }
    if (p)
        memcpy(np, p, *cap * elem);
    pool_free(pl, p);
    *cap = pool_size(np) / elem;
    return np;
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

/* Replace the float opacities of r by 16-bit indices into a table of
 * its distinct opacities when there are at most 65536 of them (always
 * for 8-bit data without a gradient ramp; usually with one).  Lossless:
 * the table holds the exact floats.  Leaves r unchanged when there are
 * more distinct values or no memory (the float array stays valid). */
#define PAL_SLOTS 131072u   /* open-addressing hash, load <= 1/2 */
#ifndef VP_PAL_MAX
#define VP_PAL_MAX 65536 /* (tests may build with fewer, to run the
                             float fallback) */
#endif
static void palette_code(vp_pool *pl, vp_rle *r)
{
    uint32_t *key = pool_alloc(pl, PAL_SLOTS * sizeof *key);
    uint16_t *idx = pool_alloc(pl, PAL_SLOTS * sizeof *idx);
    uint8_t *used = pool_zalloc(pl, PAL_SLOTS);
    float *pal = pool_alloc(pl, VP_PAL_MAX * sizeof *pal);
    uint16_t *vq = pool_alloc(pl, (r->nvox + 1) * sizeof *vq);
    size_t npal = 0, v;
    if (!key || !idx || !used || !pal || !vq)
        goto fail;
    for (v = 0; v < r->nvox; v++) {
        uint32_t u, h;
        memcpy(&u, &r->va[v], sizeof u);
        h = (u * 2654435761u) >> 15;    /* top 17 bits */
        while (used[h] && key[h] != u)
            h = (h + 1) & (PAL_SLOTS - 1);
        if (!used[h]) {
            if (npal == VP_PAL_MAX)
                goto fail;
            used[h] = 1;
            key[h] = u;
            idx[h] = (uint16_t)npal;
            pal[npal++] = r->va[v];
        }
        vq[v] = idx[h];
    }
    pool_free(pl, key);
    pool_free(pl, idx);
    pool_free(pl, used);
    pool_free(pl, r->va);
    r->va = NULL;
    r->vq = vq;
    r->pal = pal;
    r->npal = npal;
    return;
fail:
    pool_free(pl, key);
    pool_free(pl, idx);
    pool_free(pl, used);
    pool_free(pl, pal);
    pool_free(pl, vq);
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

/* Store the rows of r in (k, j) order, so that a slice's rows, read one
 * after the other while it is shaded, are contiguous in memory (the
 * build order of axis 0 interleaves the slices).  Returns -1 when out of
 * memory (r unchanged). */
static int row_order(vp_pool *pl, vp_rle *r)
{
    size_t nrows = r->nj * r->nk, nrun = 0, nv = 0;
    uint16_t *runs = pool_alloc(pl, (r->nruns + 1) * sizeof(uint16_t));
    float *va = pool_alloc(pl, (r->nvox + 1) * sizeof(float));
    uint16_t *vn = r->vn ? pool_alloc(pl, (r->nvox + 1) * sizeof(uint16_t)) : NULL;
    uint16_t *vc = r->vc ? pool_alloc(pl, (r->nvox + 1) * sizeof(uint16_t)) : NULL;
    if (!runs || !va || (r->vn && !vn) || (r->vc && !vc)) {
        pool_free(pl, runs);
        pool_free(pl, va);
        pool_free(pl, vn);
        pool_free(pl, vc);
        return -1;
    }
    for (size_t row = 0; row < nrows; row++) {
        size_t n = r->row_nrun[row], m = r->row_nvox[row];
        memcpy(&runs[nrun], &r->runs[r->row_run[row]], n * sizeof *runs);
        memcpy(&va[nv], &r->va[r->row_vox[row]], m * sizeof *va);
        if (vn)
            memcpy(&vn[nv], &r->vn[r->row_vox[row]], m * sizeof *vn);
        if (vc)
            memcpy(&vc[nv], &r->vc[r->row_vox[row]], m * sizeof *vc);
        r->row_run[row] = nrun;
        r->row_vox[row] = nv;
        nrun += n;
        nv += m;
    }
    r->row_run[nrows] = nrun;
    r->row_vox[nrows] = nv;
    pool_free(pl, r->runs);
    pool_free(pl, r->va);
    pool_free(pl, r->vn);
    pool_free(pl, r->vc);
    r->runs = runs;
    r->va = va;
    r->vn = vn;
    r->vc = vc;
    return 0;
}

/* Encode principal axis c.  The need-box is classified plane by plane in
 * storage order (cache friendly whatever the axis) into a scratch plane
 * of perm rows, and each finished row is run-length encoded; rows are
 * therefore stored in build order and found through per-row offsets. */
static int encode_axis(vp_context *ctx, int c)
{
    vp_rle *r = &ctx->rle[c];
    vp_pool *po = &ctx->pool;
    const vp_brick *b = &ctx->brick;
    int pm[3] = { (c + 1) % 3, (c + 2) % 3, c };
    size_t nb[3] = { ctx->nb_hi[0] - ctx->nb_lo[0],
                     ctx->nb_hi[1] - ctx->nb_lo[1],
                     ctx->nb_hi[2] - ctx->nb_lo[2] };
    size_t sy = ctx->sdim[0], sz = ctx->sdim[0] * ctx->sdim[1];
    size_t ni = nb[pm[0]], nj = nb[pm[1]], nk = nb[pm[2]];
    size_t run_cap = 0, nrun = 0, nv = 0, nrows;
    /* capacities (elements) of va, vn, vc; vox_cap = the least of those
     * in use */
    size_t va_cap = 0, vn_cap = 0, vc_cap = 0, vox_cap = 0;
    /* first sizes: the last build of this axis (a TF change rebuilds
     * about the same), plus an eighth */
    size_t hv = ctx->rle_hint[c][0], hr = ctx->rle_hint[c][1];
    /* plane loop: z planes for c = 2 and 0, y planes for c = 1 */
    size_t nplanes = c == 1 ? nb[1] : nb[2];
    size_t prow = c == 0 ? nb[0] : nb[pm[1]];   /* scratch rows per plane */
    vp_cvox *scr = NULL;
    r->ni = ni;
    r->nj = nj;
    r->nk = nk;
    nrows = nj * nk;
    r->row_run = pool_alloc(po, (nrows + 1) * sizeof(size_t));
    r->row_vox = pool_alloc(po, (nrows + 1) * sizeof(size_t));
    r->row_nrun = pool_alloc(po, nrows * sizeof(uint32_t));
    r->row_nvox = pool_alloc(po, nrows * sizeof(uint32_t));
    r->runs = pool_grow(po, NULL, &run_cap,
                        (nrows * 2 + 64 > hr + hr / 8 ? nrows * 2 + 64
                                                      : hr + hr / 8),
                        sizeof(uint16_t));
    {
        /* only the fields the classification uses are stored */
        size_t want = hv + hv / 8 > 4096 ? hv + hv / 8 : 4096;
        r->va = pool_grow(po, NULL, &va_cap, want, sizeof(float));
        vox_cap = va_cap;
        if (ctx->need_norm) {
            r->vn = pool_grow(po, NULL, &vn_cap, want, sizeof(uint16_t));
            vox_cap = vn_cap < vox_cap ? vn_cap : vox_cap;
        }
        if (!ctx->ctab_const) {
            r->vc = pool_grow(po, NULL, &vc_cap, want, sizeof(uint16_t));
            vox_cap = vc_cap < vox_cap ? vc_cap : vox_cap;
        }
        if ((ctx->need_norm && !r->vn) || (!ctx->ctab_const && !r->vc))
            goto out_nomem;
    }
    scr = pool_alloc(po, prow * ni * sizeof(vp_cvox));
    if (!r->row_run || !r->row_vox || !r->row_nrun || !r->row_nvox ||
        !r->runs || !r->va || !scr)
        goto out_nomem;
    for (size_t pl = 0; pl < nplanes; pl++) {
        /* classify the plane in storage order into scr[row][i] */
        size_t nu = c == 1 ? nb[2] : nb[1];
        size_t gx0 = ctx->nb_lo[0];
        if (c == 0) {
            /* the scratch is the plane transposed (row = x): walk it in
             * tiles of UT lines of u, so that each x writes UT
             * consecutive scratch voxels instead of one 8-byte store per
             * scratch row, each a cache line and a page apart */
            enum { UT = 16 };
            size_t sb[UT], nbs[UT];
            for (size_t u0 = 0; u0 < nu; u0 += UT) {
                size_t nt = u0 + UT < nu ? UT : nu - u0;
                for (size_t t = 0; t < nt; t++) {
                    size_t gy = ctx->nb_lo[1] + u0 + t;
                    size_t gz = ctx->nb_lo[2] + pl;
                    sb[t] = (gz - b->glo[2]) * sz + (gy - b->glo[1]) * sy +
                            (gx0 - b->glo[0]);
                    nbs[t] = ((gz - ctx->nb_lo[2]) * nb[1] +
                              (gy - ctx->nb_lo[1])) * nb[0];
                }
                for (size_t x = 0; x < nb[0]; x++) {
                    vp_cvox *cv = &scr[x * ni + u0];
                    for (size_t t = 0; t < nt; t++) {
                        size_t nx = nbs[t] + x;
                        if (!vp__classify_fast(
                                ctx, vp__value_at(ctx, sb[t] + x),
                                ctx->gq ? ctx->gq[nx] : 0,
                                ctx->nc ? ctx->nc[nx] : VP_NZERO, &cv[t]))
                            cv[t].a = 0.0f;
                    }
                }
            }
        } else {
            for (size_t u = 0; u < nu; u++) {
                size_t gy = ctx->nb_lo[1] + (c == 1 ? pl : u);
                size_t gz = ctx->nb_lo[2] + (c == 1 ? u : pl);
                size_t sbase = (gz - b->glo[2]) * sz + (gy - b->glo[1]) * sy +
                               (gx0 - b->glo[0]);
                size_t nbase = ((gz - ctx->nb_lo[2]) * nb[1] +
                                (gy - ctx->nb_lo[1])) * nb[0];
                for (size_t x = 0; x < nb[0]; x++) {
                    /* (row, i) of voxel (x, u) in this plane */
                    size_t row = c == 2 ? u : x, i = c == 2 ? x : u;
                    vp_cvox *cv = &scr[row * ni + i];
                    size_t nx = nbase + x;
                    if (!vp__classify_fast(ctx, vp__value_at(ctx, sbase + x),
                                           ctx->gq ? ctx->gq[nx] : 0,
                                           ctx->nc ? ctx->nc[nx] : VP_NZERO,
                                           cv))
                        cv->a = 0.0f;
                }
            }
        }
        /* encode the plane's rows */
        for (size_t q = 0; q < prow; q++) {
            const vp_cvox *src = &scr[q * ni];
            /* perm (k, j) of scratch row q */
            size_t k = c == 0 ? q : pl, j = c == 0 ? pl : q;
            size_t row = k * nj + j, len = 0, r0 = nrun, v0 = nv;
            int in_run = 0;
            if (nrun + ni + 2 > run_cap) {
                r->runs = pool_grow(po, r->runs, &run_cap,
                                   run_cap * 2 + ni + 2, sizeof(uint16_t));
                if (!r->runs)
                    goto out_nomem;
            }
            if (nv + ni > vox_cap) {
                size_t want = vox_cap * 2 + ni;
                r->va = pool_grow(po, r->va, &va_cap, want, sizeof(float));
                vox_cap = va_cap;
                if (r->vn) {
                    r->vn = pool_grow(po, r->vn, &vn_cap, want,
                                      sizeof(uint16_t));
                    vox_cap = vn_cap < vox_cap ? vn_cap : vox_cap;
                }
                if (r->vc) {
                    r->vc = pool_grow(po, r->vc, &vc_cap, want,
                                      sizeof(uint16_t));
                    vox_cap = vc_cap < vox_cap ? vc_cap : vox_cap;
                }
                if (!r->va || (ctx->need_norm && !r->vn) ||
                    (!ctx->ctab_const && !r->vc))
                    goto out_nomem;
            }
            for (size_t i = 0; i < ni; i++) {
                int ne = src[i].a != 0.0f;
                if (ne != in_run) {
                    r->runs[nrun++] = (uint16_t)len;
                    len = 0;
                    in_run = ne;
                }
                if (ne) {
                    r->va[nv] = src[i].a;
                    if (r->vn)
                        r->vn[nv] = src[i].n;
                    if (r->vc)
                        r->vc[nv] = src[i].c;
                    nv++;
                }
                len++;
            }
            r->runs[nrun++] = (uint16_t)len;
            r->row_run[row] = r0;
            r->row_vox[row] = v0;
            r->row_nrun[row] = (uint32_t)(nrun - r0);
            r->row_nvox[row] = (uint32_t)(nv - v0);
        }
    }
    pool_free(po, scr);
    scr = NULL;
    r->nruns = nrun;
    r->nvox = nv;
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
            r->row_run[nrows] = nrun;
            r->row_vox[nrows] = nv;
        } else if (row_order(po, r))
            goto out_nomem;
    }
    pool_free(po, r->row_nrun);
    pool_free(po, r->row_nvox);
    r->row_nrun = NULL;
    r->row_nvox = NULL;
    if (compact_rows(po, r))
        goto out_nomem;
    palette_code(po, r);
    r->built = 1;
    return VP_OK;
out_nomem:
    pool_free(po, scr);
    return vp__fail(ctx, VP_ERR_NOMEM,
                    "no memory for the classified volume (axis %d)", c);
}

static int rle_build_axis(vp_context *ctx, int c);

void vp_classify_axes_set(vp_context *ctx, int all)
{
    if (ctx)
        ctx->rle_lazy = !all;
}

/* Make the classified copies, reclassifying when the classification
 * changed: the current principal axis first, then the other two, as
 * VolPack classifies its three copies, so that an orbit never stalls at
 * an axis switch (a transfer-function change pays for three; mode
 * octree is the path for exploring transfer functions).  Errors:
 * VP_ERR_NOMEM. */
int vp__rle_build(vp_context *ctx)
{
    int rc, c = ctx->v.axis;
    if ((rc = rle_build_axis(ctx, c)) || ctx->rle_lazy)
        return rc;
    for (int k = 1; k < 3; k++)
        if ((rc = rle_build_axis(ctx, (c + k) % 3)))
            return rc;
    return VP_OK;
}

/* The classified copy for principal axis c (vp__rle_build). */
static int rle_build_axis(vp_context *ctx, int c)
{
    int rc;
    if (!ctx->rle_valid) {
        vp__rle_free(ctx);
        ctx->rle_valid = 1;
    }
    if (ctx->rle[c].built)
        return VP_OK;
    if ((rc = vp__grad_build(ctx)))
        return rc;
    if ((rc = encode_axis(ctx, c))) {
        vp__rle_free(ctx);
        return rc;
    }
    ctx->st.rebuilt |= VP_BUILT_CLASSIFIED;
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
        const float *restrict t = ctx->sh_comb;
        for (size_t q = 0; q < n; q++) {
            const float *col = &t[(size_t)(vn ? vn[q] : VP_NZERO) * 3];
            float a = SPAN_A(q);
            px[4 * q] = a * col[0];
            px[4 * q + 1] = a * col[1];
            px[4 * q + 2] = a * col[2];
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
 * common case, VolPack's rendervolume scene), else calls shade_span. */
static inline __attribute__((always_inline)) void
rle_fill_body(vp_context *ctx, int k, vp_slice *s, const int hot)
{
    const vp_rle *r = &ctx->rle[ctx->v.axis];
    size_t kk = (size_t)k - vp__nb_lo_perm(ctx, 2), pw = r->ni + 2;
    long i0 = (long)vp__nb_lo_perm(ctx, 0), j0 = (long)vp__nb_lo_perm(ctx, 1);
    int skip = ctx->skip_on, vs = ctx->vst;
    long ibk = (long)floor(ctx->v.shi * k), jbk = (long)floor(ctx->v.shj * k);
    if (k < (int)vp__nb_lo_perm(ctx, 2) || kk >= r->nk)
        return;
    for (size_t j = 0; j < r->nj; j++) {
        size_t rq = kk * (r->nj + 1) + j;
        const uint16_t *run = &r->runs[r->sl_run[kk] + r->rr_run[rq]];
        const uint16_t *rend = &r->runs[r->sl_run[kk] + r->rr_run[rq + 1]];
        size_t vx = r->sl_vox[kk] + r->rr_vox[rq];
        float *px = &s->px[(j + 1) * pw * (size_t)vs];
        size_t i = 0;
        int x0 = -1, x1 = -1;
        long nn = -1;       /* first voxel >= i that a non-opaque pixel
                               reads (padded local); opacities do not change
                               while the slice is filled */
        vp_vis_rows vr = { NULL, NULL, 0, 0 };
        if (r->rr_vox[rq + 1] == r->rr_vox[rq])
            continue;
        if (skip && !vp__vis_rows_at(ctx, ibk, jbk, j0 + (long)j, i0, &vr))
            continue;
        while (run < rend) {
            i += *run++;
            if (run >= rend)
                break;
            {
                size_t len = *run++, end = i + len;
                if (skip && len) {
                    /* shade from the run's first voxel some non-opaque
                     * pixel reads; the rest of the run is shaded whole,
                     * which is cheaper than testing every voxel */
                    size_t f;
                    if (nn < (long)i + 1)
                        nn = vp__first_needed(&vr, (long)i + 1);
                    f = (long)end + 1 <= nn ? end : (size_t)nn - 1;
                    if (f < end) {
                        if (hot)
                            shade_span_g(ctx, r, vx + (f - i), end - f,
                                         &px[(f + 1) * 2], 1);
                        else
                            shade_span(ctx, r, vx + (f - i), end - f,
                                       &px[(f + 1) * vs]);
                        if (x0 < 0)
                            x0 = (int)f + 1;
                        x1 = (int)end + 1;
                    }
                    vx += len;
                    i = end;
                } else {
                    if (len) {
                        if (x0 < 0)
                            x0 = (int)i + 1;
                        if (hot)
                            shade_span_g(ctx, r, vx, len, &px[(i + 1) * 2],
                                         1);
                        else
                            shade_span(ctx, r, vx, len, &px[(i + 1) * vs]);
                        x1 = (int)end + 1;
                    }
                    vx += len;
                    i = end;
                }
            }
        }
        if (x0 >= 0) {
            s->sx0[j + 1] = x0;
            s->sx1[j + 1] = x1;
            s->any = 1;
        }
    }
}

void vp__rle_fill(vp_context *ctx, int k, vp_slice *s)
{
    const vp_rle *r = &ctx->rle[ctx->v.axis];
    if (ctx->grey && ctx->sh_mode == 1 && r->vq && r->vn)
        rle_fill_body(ctx, k, s, 1);
    else
        rle_fill_body(ctx, k, s, 0);
}
