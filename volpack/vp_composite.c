/*
 * vp_composite.c: compositing the volume slices into the intermediate
 * image in sheared space (Lacroute & Levoy 1994, section 4), shared by
 * every render path: the ring of two slices, the sample planes, and for
 * each plane the rows it touches, handed to the plane's row kernel
 * (vp_kernel.c, chosen once per plane).
 *
 * Each path fills a dense shaded slice (premultiplied RGBA per voxel, with
 * the nonempty span of every row); the compositor walks the intermediate
 * image rows a slice touches, and for each pixel not yet opaque takes the
 * bilinear sample of the slice's 2x2 voxel cell (trilinear between two
 * slices when slices_per_voxel > 1), corrects its opacity for the sample
 * spacing (a' = 1 - (1 - a)^spacing, colour scaled alike), applies depth
 * cueing and composites it front to back ("over", float, premultiplied).
 * Transparent rows and spans are skipped; so are pixels that reached
 * max_ray_opacity (early ray termination): a bitmap of opaque pixels
 * (ctx->opq, 1 bit a pixel) finds the next non-opaque one with a count of
 * trailing zeros (Lacroute's opaque-pixel skipping, without the pointer
 * chasing of skip links), and at unit image scale the fills do not shade
 * voxels that only opaque pixels would read.  When every colour and light
 * is grey, slices and the intermediate image hold (luminance, alpha)
 * pairs and are expanded to RGBA at the end (vp_render skips that and
 * warps the pairs).  The ring slices are left zeroed after a frame, so
 * the next frame clears only what it shades.
 */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "vp_internal.h"

/* Size the ring slices for the need-box and clear the spans.  A slice
 * that must grow gets room for the largest of the three axes' slices at
 * once: an orbit that starts on a smaller one then fills the same
 * blocks after an axis switch (calloc'd pages are touched only where a
 * fill writes) instead of paying first touches for new ones. */
static int slices_prepare(vp_context *ctx)
{
    size_t pw = vp__nb_perm(ctx, 0) + 2, ph = vp__nb_perm(ctx, 1) + 2;
    size_t want = pw * ph * 4, nzw = pw / 64 + 2;
    size_t most = 0, most_nz = 0, most_h = 0;
    for (int c = 0; c < 3; c++) {
        size_t a = ctx->nb_hi[(c + 1) % 3] - ctx->nb_lo[(c + 1) % 3] + 2;
        size_t b = ctx->nb_hi[(c + 2) % 3] - ctx->nb_lo[(c + 2) % 3] + 2;
        most = a * b * 4 > most ? a * b * 4 : most;
        most_nz = b * (a / 64 + 2) > most_nz ? b * (a / 64 + 2) : most_nz;
        most_h = b > most_h ? b : most_h;
    }
    for (int r = 0; r < 2; r++) {
        vp_slice *s = &ctx->slice[r];
        if (want > s->px_cap || !s->px) {
            free(s->px);
            s->px = calloc(most, sizeof(float));
            s->px_cap = s->px ? most : 0;
        } else if (!ctx->slices_clean) {
            memset(s->px, 0, want * sizeof(float));
        }
        s->nz_wpr = nzw;
        if (ph * nzw > s->nz_cap || !s->nz) {
            free(s->nz);
            s->nz = calloc(most_nz, sizeof(uint64_t));
            s->nz_cap = s->nz ? most_nz : 0;
        } else if (!ctx->slices_clean) {
            memset(s->nz, 0, s->nz_cap * sizeof(uint64_t));
        }
        if (ph > s->rows_cap || !s->sx0) {
            free(s->sx0);
            free(s->sx1);
            s->sx0 = malloc(most_h * sizeof(int));
            s->sx1 = malloc(most_h * sizeof(int));
            s->rows_cap = most_h;
        }
        if (!s->px || !s->sx0 || !s->sx1 || !s->nz) {
            s->px_cap = s->rows_cap = s->nz_cap = 0;
            return vp__fail(ctx, VP_ERR_NOMEM,
                            "no memory for slice buffers (%zux%zu)", pw, ph);
        }
        for (size_t j = 0; j < ph; j++) {
            s->sx0[j] = 1;
            s->sx1[j] = 0;
        }
        s->k = -1;
        s->any = 0;
        s->ring = ph;
    }
    ctx->slices_clean = 0;
    return VP_OK;
}

/* Zero the nonempty spans of padded rows [p0, p1) of slice s (and their
 * nonempty bits, which only a frame with nz_on sets: the slice is
 * cleared in the frame that filled it). */
static void rows_clear(vp_context *ctx, vp_slice *s, size_t p0, size_t p1)
{
    size_t pw = vp__nb_perm(ctx, 0) + 2;
    for (size_t j = p0; j < p1; j++) {
        if (s->sx0[j] < s->sx1[j]) {
            memset(vp__slice_row(s, j, pw, ctx->vst) +
                   (size_t)s->sx0[j] * ctx->vst, 0,
                   (size_t)(s->sx1[j] - s->sx0[j]) * ctx->vst *
                   sizeof(float));
            if (ctx->nz_on)
                memset(vp__slice_nz(s, j), 0, s->nz_wpr * sizeof(uint64_t));
        }
        s->sx0[j] = 1;
        s->sx1[j] = 0;
    }
}

/* The nonempty-voxel bits (vp_slice.nz) of filled padded rows [p0, p1)
 * of slice s, from the opacities inside each row's span, for the fills
 * that do not set them (the classified fill sets its runs' bits as it
 * shades them).  With them the kernels visit only the pixels whose cell
 * may hold an opacity above 0 (the others composite nothing, as the
 * kernels' own test of the sample's opacity says), 64 at a time, not
 * every pixel of the span: on the 4x volume three quarters of a span's
 * pixels are transparent. */
static void slice_nz(vp_context *ctx, vp_slice *s, size_t p0, size_t p1)
{
    size_t pw = vp__nb_perm(ctx, 0) + 2;
    int vs = ctx->vst;
    if (!ctx->nz_on || ctx->p.mode == VP_MODE_CLASSIFIED ||
        ctx->p.mode == VP_MODE_POST)
        return;
    for (size_t p = p0; p < p1; p++) {
        uint64_t *nz = vp__slice_nz(s, p);
        const float *px = vp__slice_row(s, p, pw, vs) + vs - 1;
        for (long i = s->sx0[p]; i < s->sx1[p]; i++)
            if (px[i * vs] > 0.0f)
                nz[i >> 6] |= (uint64_t)1 << (i & 63);
    }
}

/* Zero the nonempty spans of a slice before it is refilled. */
static void slice_clear(vp_context *ctx, vp_slice *s)
{
    if (s->any)
        rows_clear(ctx, s, 0, vp__nb_perm(ctx, 1) + 2);
    s->any = 0;
    s->k = -1;
}

/* Get the shaded slice k into the ring, keeping slice keep if held. */
static vp_slice *slice_get(vp_context *ctx, int k, int keep)
{
    size_t nj = vp__nb_perm(ctx, 1);
    vp_slice *s;
    for (int r = 0; r < 2; r++)
        if (ctx->slice[r].k == k)
            return &ctx->slice[r];
    s = ctx->slice[0].k == keep && keep >= 0 ? &ctx->slice[1]
                                              : &ctx->slice[0];
    slice_clear(ctx, s);
    s->ring = nj + 2;
    switch (ctx->p.mode) {
    case VP_MODE_CLASSIFIED: vp__rle_fill(ctx, k, s, 0, nj); break;
    case VP_MODE_OCTREE: vp__octree_fill(ctx, k, s, 0, nj); break;
    case VP_MODE_POST: vp__post_fill(ctx, k, s); break;
    default: vp__brute_fill(ctx, k, s, 0, nj); break;
    }
    slice_nz(ctx, s, 0, nj + 2);
    s->k = k;
    return s;
}

/* Widen the cells [*c0, *c1) (*n: any yet) by those padded row p of ss
 * touches. */
static inline void cells_add(const vp_slice *ss, long p, int *n, int *c0,
                             int *c1)
{
    int u0 = ss->sx0[p] - 1, u1 = ss->sx1[p];
    if (u0 + 1 >= u1)
        return;
    if (!*n) {
        *c0 = u0;
        *c1 = u1;
        *n = 1;
    } else {
        if (u0 < *c0) *c0 = u0;
        if (u1 > *c1) *c1 = u1;
    }
}

/* The cells row lj (padded local perm j) of the plane samples: the union
 * of the nonempty voxel spans of the slice rows read (a voxel span [x0,
 * x1) touches the cell corners [x0 - 1, x1)), as padded local corners
 * [*c0, *c1); 0 when there is none. */
static inline int cells(const vp_slice *s0, const vp_slice *s1, long lj,
                        int *c0, int *c1)
{
    int n = 0;
    cells_add(s0, lj, &n, c0, c1);
    cells_add(s0, lj + 1, &n, c0, c1);
    if (s1) {
        cells_add(s1, lj, &n, c0, c1);
        cells_add(s1, lj + 1, &n, c0, c1);
    }
    return n;
}

/* The same for the post path: only cells whose voxels are all filled, in
 * every row read (the intersection of the spans; a voxel span [x0, x1)
 * holds the corners [x0, x1 - 1)). */
static inline int cells_post(const vp_slice *s0, const vp_slice *s1,
                             long lj, int *c0, int *c1)
{
    int lo = 0, hi = 1 << 30;
    for (int q = 0; q < 4; q++) {
        const vp_slice *ss = q < 2 ? s0 : s1;
        if (!ss)
            break;
        if (ss->sx0[lj + (q & 1)] > lo) lo = ss->sx0[lj + (q & 1)];
        if (ss->sx1[lj + (q & 1)] < hi) hi = ss->sx1[lj + (q & 1)];
    }
    *c0 = lo;
    *c1 = hi - 1;
    return *c0 < *c1;
}

/* Set up the sample plane at perm depth kk (weight t of a second slice
 * when two): what is the same for every row goes into pl, its row kernel
 * is chosen once (vp__kernel_choose), and [pl->b_lo, pl->b_hi) are the
 * intermediate rows it may touch.  Errors: VP_ERR_NOMEM (sample
 * tables). */
static int plane_setup(vp_context *ctx, double kk, double t, int two,
                       vp_plane *pl)
{
    const vp_view *v = &ctx->v;
    const vp_params *p = &ctx->p;
    int w = v->w, h = v->h;
    double si = v->shi * kk, sj = v->shj * kk, ibf = floor(si), jbf = floor(sj);
    float uwx = (float)(si - ibf), uwy = (float)(sj - jbf);
    pl->ctx = ctx;
    pl->unit = v->sa == 1.0 && v->sb == 1.0;
    pl->is_post = p->mode == VP_MODE_POST;
    pl->si = si;
    pl->sj = sj;
    pl->inv_sb = 1.0 / v->sb;
    pl->i0 = (long)vp__nb_lo_perm(ctx, 0);
    pl->j0 = (long)vp__nb_lo_perm(ctx, 1);
    pl->pw = vp__nb_perm(ctx, 0) + 2;
    pl->nzw = ctx->slice[0].nz_wpr;
    pl->nz = ctx->nz_on && !pl->is_post;
    pl->w = w;
    pl->oai = (long)v->oa;
    pl->obi = (long)v->ob;
    pl->ib = (long)ibf;
    pl->jb = (long)jbf;
    pl->vs = ctx->vst;
    pl->t = (float)t;
    pl->opc = ctx->opc;
    pl->maxop = p->max_ray_opacity;
    pl->dca = p->depthcue ? ctx->dc_a : NULL;
    pl->dcz = p->depthcue
        ? (float)(p->dc_front *
                  exp(-p->dc_density * (v->dep[0] + v->dep[3] * kk)))
        : 1.0f;
    /* unit scale: the bilinear weights are the plane's */
    pl->uwy = uwy;
    pl->w00 = (1.0f - uwx) * (1.0f - uwy);
    pl->w10 = uwx * (1.0f - uwy);
    pl->w01 = (1.0f - uwx) * uwy;
    pl->w11 = uwx * uwy;
    pl->fw = NULL;
    pl->fi = NULL;
    vp__brick_cells(ctx, 0, &pl->cli, &pl->chi);
    vp__brick_cells(ctx, 1, &pl->clj, &pl->chj);
    vp__kernel_choose(ctx, pl, pl->unit, two);
    if (pl->unit) {
        /* fj = b - ob + jb */
        pl->b_lo = pl->clj + pl->obi - pl->jb;
        pl->b_hi = pl->chj + pl->obi - pl->jb;
    } else {
        pl->b_lo = (long)floor(v->sb * ((double)pl->clj - sj) + v->ob) - 1;
        pl->b_hi = (long)ceil(v->sb * ((double)pl->chj - sj) + v->ob) + 1;
    }
    if (pl->b_lo < 0) pl->b_lo = 0;
    if (pl->b_hi > h) pl->b_hi = h;
    if (!pl->unit && !pl->is_post) {
        /* the sample position along a is the same for every row of the
         * plane: tabulate cell corners and weights once */
        double inv_s = 1.0 / v->sa;
        ctx->scratch = vp__grow(ctx->scratch, &ctx->scratch_cap, (size_t)w,
                                sizeof(float));
        ctx->scratch_fi = vp__grow(ctx->scratch_fi, &ctx->scratch_fi_cap,
                                   (size_t)w, sizeof(long));
        if (!ctx->scratch || !ctx->scratch_fi) {
            ctx->scratch_cap = ctx->scratch_fi_cap = 0;
            return vp__fail(ctx, VP_ERR_NOMEM, "no memory for sample tables");
        }
        for (long a = 0; a < w; a++) {
            double xf = (a - v->oa) * inv_s + si;
            long fi = (long)floor(xf);
            ctx->scratch_fi[a] = fi;
            ctx->scratch[a] = (float)(xf - (double)fi);
        }
        pl->fw = ctx->scratch;
        pl->fi = ctx->scratch_fi;
    }
    return VP_OK;
}

/* The voxel row (global perm j) that intermediate row b samples from
 * (with the one after it, weight *wy of the second). */
static inline long plane_fj(const vp_plane *pl, long b, float *wy)
{
    const vp_view *v = &pl->ctx->v;
    double jf;
    long fj;
    if (pl->unit) {
        *wy = pl->uwy;
        return b - pl->obi + pl->jb;
    }
    jf = (b - v->ob) * pl->inv_sb + pl->sj;
    fj = (long)floor(jf);
    *wy = (float)(jf - (double)fj);
    return fj;
}

/* Composite rows [b0, b1) of plane pl from slice s0 (and s1 when the
 * plane has two) into the intermediate image: each row gets the cells it
 * samples and the slice rows they read, and runs the plane's kernel. */
static void plane_rows(vp_context *ctx, const vp_plane *pl,
                       const vp_slice *s0, const vp_slice *s1, long b0,
                       long b1)
{
    int vs = pl->vs;
    size_t pw = pl->pw;
    for (long b = b0; b < b1; b++) {
        float wy;
        long fj = plane_fj(pl, b, &wy), lj;
        int c0 = 0, c1 = 0;
        vp_row r;
        if (fj < pl->clj || fj >= pl->chj)
            continue;
        lj = fj - pl->j0 + 1;
        if (!(pl->is_post ? cells_post(s0, s1, lj, &c0, &c1)
                          : cells(s0, s1, lj, &c0, &c1)))
            continue;
        /* cells as global corners, owned only */
        r.x0 = c0 - 1 + pl->i0;
        r.x1 = c1 - 1 + pl->i0;
        if (r.x0 < pl->cli) r.x0 = pl->cli;
        if (r.x1 > pl->chi) r.x1 = pl->chi;
        if (r.x0 >= r.x1)
            continue;
        r.r00 = vp__slice_row(s0, (size_t)lj, pw, vs);
        r.r01 = vp__slice_row(s0, (size_t)lj + 1, pw, vs);
        r.r10 = s1 ? vp__slice_row(s1, (size_t)lj, pw, vs) : NULL;
        r.r11 = s1 ? vp__slice_row(s1, (size_t)lj + 1, pw, vs) : NULL;
        r.n00 = pl->nz ? vp__slice_nz(s0, (size_t)lj) : NULL;
        r.n01 = pl->nz ? vp__slice_nz(s0, (size_t)lj + 1) : NULL;
        r.im = &ctx->interm[(size_t)b * pl->w * vs];
        r.ob = &ctx->opq[(size_t)b * ctx->opq_wpr];
        r.b = b;
        r.wy = wy;
        r.dcb = pl->dca ? pl->dcz * ctx->dc_b[b] : 1.0f;
        r.ta0 = -1;
        r.ta1 = 0;
        pl->kernel(pl, &r);
        if (r.ta0 >= 0) {
            if (r.ta0 < ctx->bx0) ctx->bx0 = (int)r.ta0;
            if (r.ta1 > ctx->bx1) ctx->bx1 = (int)r.ta1;
            if (b < ctx->by0) ctx->by0 = (int)b;
            if (b + 1 > ctx->by1) ctx->by1 = (int)b + 1;
        }
    }
}

/* Composite one sample plane at perm depth kk of slice s0 (and s1 =
 * slice k+1 weighted t when given; kk = k + t then, while a plane beyond
 * the first or last slice takes s0 alone) into the intermediate image.
 * Errors: VP_ERR_NOMEM. */
static int plane_composite(vp_context *ctx, double kk, double t,
                           const vp_slice *s0, const vp_slice *s1)
{
    vp_plane pl;
    int rc = plane_setup(ctx, kk, t, s1 != NULL, &pl);
    if (!rc)
        plane_rows(ctx, &pl, s0, s1, pl.b_lo, pl.b_hi);
    return rc;
}

/* Slice k's plane when there is one plane per slice and no second slice
 * (slices_per_voxel 1, every mode but post): the slice is filled,
 * composited and cleared VP_BAND voxel rows at a time, in a ring of
 * VP_BAND + 2 padded rows of ctx->slice[0], so that the rows it shades
 * are still in cache when they are composited and cleared (a whole slice
 * of a 512^2 need-box is 2 MB grey, 4 MB in colour: more than a core's
 * cache, and it was written, read and cleared in three passes).  Each
 * intermediate row is composited once its two slice rows are filled;
 * the opaque pixels a fill consults belong to rows not yet composited
 * from this slice, as when the slice is filled whole, so the image is
 * the same.  Errors: VP_ERR_NOMEM. */
#define VP_BAND 16
#define VP_BAND_MIN_BYTES (1u << 20)   /* see vp__composite */
static int slice_banded(vp_context *ctx, int k)
{
    vp_slice *s = &ctx->slice[0];
    size_t nj = vp__nb_perm(ctx, 1), ph = nj + 2, clr = 0;
    vp_plane pl;
    long b;
    int rc;
    slice_clear(ctx, s);
    if ((rc = plane_setup(ctx, (double)k, 0.0, 0, &pl)))
        return rc;
    s->ring = VP_BAND + 2 < ph ? VP_BAND + 2 : ph;
    b = pl.b_lo;
    for (size_t j = 0; j < nj; j += VP_BAND) {
        size_t je = j + VP_BAND < nj ? j + VP_BAND : nj, keep;
        long bs = b;
        float wy;
        switch (ctx->p.mode) {
        case VP_MODE_CLASSIFIED: vp__rle_fill(ctx, k, s, j, je); break;
        case VP_MODE_OCTREE: vp__octree_fill(ctx, k, s, j, je); break;
        default: vp__brute_fill(ctx, k, s, j, je); break;
        }
        slice_nz(ctx, s, j + 1, je + 1);
        /* padded rows 0 .. je are filled (and je + 1 too, a pad, at the
         * end): the rows whose lj + 1 is among them */
        while (b < pl.b_hi &&
               (je == nj || plane_fj(&pl, b, &wy) - pl.j0 + 2 <= (long)je))
            b++;
        plane_rows(ctx, &pl, s, NULL, bs, b);
        /* the padded rows before the next row's lj are done: clear them
         * before the ring reuses their places */
        keep = je + 1;
        if (je < nj && b < pl.b_hi) {
            long lj = plane_fj(&pl, b, &wy) - pl.j0 + 1;
            if (lj < (long)keep)
                keep = lj > 0 ? (size_t)lj : 0;
        }
        if (keep > clr) {
            rows_clear(ctx, s, clr, keep);
            clr = keep;
        }
    }
    rows_clear(ctx, s, clr, ph);
    s->any = 0;
    s->k = -1;
    return VP_OK;
}

/* Zero the intermediate image for this frame (w x h, ctx->vst floats a
 * pixel): where the frame before left the same layout, only the box it
 * wrote, else the whole.  A brick's box is a part of the image, which
 * each PE cleared whole every frame, as much as the whole volume's. */
static void interm_clear(vp_context *ctx)
{
    const vp_view *v = &ctx->v;
    size_t w = (size_t)v->w, vs = (size_t)ctx->vst;
    if (ctx->zvs != ctx->vst || ctx->zw != v->w || ctx->zh != v->h) {
        memset(ctx->interm, 0, w * (size_t)v->h * vs * sizeof(float));
    } else if (ctx->bx0 < ctx->bx1) {
        for (size_t y = (size_t)ctx->by0; y < (size_t)ctx->by1; y++)
            memset(ctx->interm + (y * w + (size_t)ctx->bx0) * vs, 0,
                   (size_t)(ctx->bx1 - ctx->bx0) * vs * sizeof(float));
    }
    ctx->zvs = 0;   /* known again when the composite completes */
}

/* Composite the brick's slices front to back into ctx->interm. */
int vp__composite(vp_context *ctx)
{
    const vp_view *v = &ctx->v;
    int spv = ctx->p.slices_per_voxel, rc;
    long kl, kh, nkg = (long)ctx->brick.dim[v->perm[2]];
    long knb = (long)ctx->nb_hi[v->perm[2]];
    size_t n = (size_t)v->w * (size_t)v->h * 4;
    /* room for this scale's largest frame from the first view on: only
     * the pages a frame uses are touched, and as an orbit turns towards
     * 45 degrees the frame grows into them instead of moving to a new
     * block (which first touches cost again: a whole frame's 11 MB on
     * the 4x volume, 47-57 ms against 22 a frame) */
    if (n > ctx->interm_cap) {
        free(ctx->interm);      /* nothing in it is kept */
        ctx->zvs = 0;
        ctx->interm = malloc(v->max_px * 4 * sizeof(float));
        ctx->interm_cap = ctx->interm ? v->max_px * 4 : 0;
    }
    if (!ctx->interm) {
        return vp__fail(ctx, VP_ERR_NOMEM,
                        "no memory for the %dx%d intermediate image", v->w,
                        v->h);
    }
    /* a grey frame uses half of it until it is expanded */
    /* post-classified slices hold 4 values a voxel whatever the colour */
    ctx->vst = ctx->grey && ctx->p.mode != VP_MODE_POST ? 2 : 4;
    interm_clear(ctx);
    ctx->iw = v->w;
    ctx->ih = v->h;
    ctx->bx0 = v->w;
    ctx->by0 = v->h;
    ctx->bx1 = ctx->by1 = 0;
    if ((rc = slices_prepare(ctx)))
        return rc;
    ctx->opq_wpr = (size_t)v->w / 64 + 1;
    ctx->opq = vp__grow(ctx->opq, &ctx->opq_cap, ctx->opq_wpr * (size_t)v->h,
                        sizeof(uint64_t));
    if (!ctx->opq)
        return vp__fail(ctx, VP_ERR_NOMEM, "no memory for opaque pixels");
    memset(ctx->opq, 0, ctx->opq_wpr * (size_t)v->h * sizeof(uint64_t));
    ctx->skip_on = v->sa == 1.0 && v->sb == 1.0 && spv == 1 &&
                   !ctx->skip_off;
    if (ctx->p.mode == VP_MODE_POST && (rc = vp__post_open(ctx)))
        return rc;
    /* Sample planes: with spv slices per voxel, nk * spv planes at perm
     * depths (m + 1/2) / spv - 1/2, so that each stands for 1/spv of the
     * box [-1/2, nk - 1/2] the reference integrates (spv = 1: the slices
     * themselves).  Slice k owns the planes in [k, k + 1) (t = kk - k,
     * between k and k + 1), slice 0 also those in front of it and the
     * last slice those behind it, which take that slice alone (the volume
     * clamped to its edge, as the reference samples). */
    /* Bands only where a whole slice outgrows the cache: on brainsmall
     * (130 x 130 padded voxels, 135 KB grey) they cost 6-15 % per orbit
     * frame (the whole slice skips empty slices and fills in one pass),
     * on the 4x volume (2 MB grey) they save 5-28 %; bench_vp -O, in
     * turns, normalised by VolPack's time. */
    size_t slice_bytes = (vp__nb_perm(ctx, 0) + 2) * (vp__nb_perm(ctx, 1) + 2) *
                         (size_t)ctx->vst * sizeof(float);
    int banded = spv == 1 && ctx->p.mode != VP_MODE_POST &&
                 slice_bytes > VP_BAND_MIN_BYTES;
    ctx->nz_on = ctx->p.mode != VP_MODE_POST &&
                 slice_bytes > ctx->nz_min_bytes;
    vp__brick_cells(ctx, 2, &kl, &kh);
    for (long q = 0; q < kh - kl; q++) {
        long k = v->kdir > 0 ? kl + q : kh - 1 - q;
        int between = spv > 1 && k + 1 < nkg && k + 1 < knb;
        double off = spv % 2 ? 0.0 : 0.5 / spv;
        int m0 = k == 0 ? -spv : 0, m1 = spv;
        vp_slice *s0, *s1 = NULL;
        if (banded) {
            if ((rc = slice_banded(ctx, (int)k)))
                return rc;
            continue;
        }
        s0 = slice_get(ctx, (int)k, between ? (int)k + 1 : -1);
        if (between)
            s1 = slice_get(ctx, (int)k + 1, (int)k);
        if (!s0->any && (!s1 || !s1->any))
            continue;
        if (spv == 1)
            m0 = 0;
        for (int m = 0; m < m1 - m0; m++) {
            int mm = v->kdir > 0 ? m0 + m : m1 - 1 - m;
            double t = (double)mm / spv + off;
            if (t <= -0.5 || t >= 0.5 + (k < nkg - 1))
                continue;
            if ((rc = plane_composite(ctx, (double)k + t, t > 0 ? t : 0,
                                      s0, t > 0 && s1 ? s1 : NULL)))
                return rc;
        }
    }
    /* leave the ring slices zero, so the next frame need not clear them
     * whole (every fill writes inside its rows' spans only) */
    slice_clear(ctx, &ctx->slice[0]);
    slice_clear(ctx, &ctx->slice[1]);
    ctx->slices_clean = 1;
    if (ctx->bx0 >= ctx->bx1 || ctx->by0 >= ctx->by1)
        ctx->bx0 = ctx->by0 = ctx->bx1 = ctx->by1 = 0;
    ctx->interm_vs = ctx->vst;
    /* every pixel the kernels changed is inside the box they reported */
    ctx->zw = v->w;
    ctx->zh = v->h;
    ctx->zvs = ctx->vst;
    if (ctx->vst == 2 && !ctx->keep_grey) {
        /* (luminance, alpha) pairs to RGBA, in place from the end */
        float *im = ctx->interm;
        /* pixel 0 apart: gcc 12 vectorises this loop with a load of the
         * pair before pixel i (unused, but below the buffer at i = 0,
         * which memcheck reports) */
        for (size_t i = (size_t)v->w * (size_t)v->h; i-- > 1;) {
            float l = im[2 * i], al = im[2 * i + 1];
            im[4 * i] = im[4 * i + 1] = im[4 * i + 2] = l;
            im[4 * i + 3] = al;
        }
        if (v->w > 0 && v->h > 0) {
            im[3] = im[1];
            im[1] = im[2] = im[0];
        }
        ctx->interm_vs = 4;
        ctx->zvs = 4;       /* zero pairs became zero pixels */
    }
    return VP_OK;
}
