/*
 * vp_rle.c: the run-length encoded classified volume (Lacroute & Levoy
 * 1994, section 4.1): after classification only voxels above the minimum
 * opacity are kept, as runs along the perm i axis, one copy per principal
 * viewing axis so that every view walks its slices in storage order.
 * Transparent runs cost nothing when a slice is shaded.
 *
 * Layout per axis: for every (k, j) row of the need-box, an offset into
 * runs[] (lengths alternating transparent, nonempty, ..., starting with a
 * transparent one, possibly 0) and into vox[] (the nonempty voxels).
 */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "vp_internal.h"

void vp__rle_free(vp_context *ctx)
{
    for (int a = 0; a < 3; a++) {
        vp_rle *r = &ctx->rle[a];
        free(r->row_run);
        free(r->row_vox);
        free(r->runs);
        free(r->vox);
        memset(r, 0, sizeof *r);
    }
    ctx->rle_valid = 0;
}

/* Encode principal axis c: classify the need-box in perm order (k, j, i)
 * from the voxels and the gradient cache, keeping nonempty voxels as
 * runs along i. */
static int encode_axis(vp_context *ctx, int c)
{
    vp_rle *r = &ctx->rle[c];
    const vp_brick *b = &ctx->brick;
    int pm[3] = { (c + 1) % 3, (c + 2) % 3, c };
    size_t n[3], nstr[3], sstr[3], bstr[3], run_cap = 0, vox_cap = 0;
    size_t nrun = 0, nv = 0, nb[3] = { ctx->nb_hi[0] - ctx->nb_lo[0],
                                       ctx->nb_hi[1] - ctx->nb_lo[1],
                                       ctx->nb_hi[2] - ctx->nb_lo[2] };
    size_t s_obj[3] = { 1, ctx->sdim[0], ctx->sdim[0] * ctx->sdim[1] };
    size_t n_obj[3] = { 1, nb[0], nb[0] * nb[1] };
    size_t sbase = 0;
    for (int d = 0; d < 3; d++)
        sbase += (ctx->nb_lo[d] - b->glo[d]) * s_obj[d];
    for (int q = 0; q < 3; q++) {
        n[q] = nb[pm[q]];
        nstr[q] = n_obj[pm[q]];
        sstr[q] = s_obj[pm[q]];
    }
    (void)bstr;
    r->ni = n[0];
    r->nj = n[1];
    r->nk = n[2];
    r->row_run = malloc((n[1] * n[2] + 1) * sizeof(size_t));
    r->row_vox = malloc((n[1] * n[2] + 1) * sizeof(size_t));
    r->runs = vp__grow(NULL, &run_cap, n[1] * n[2] * 2 + 64,
                       sizeof(uint16_t));
    r->vox = vp__grow(NULL, &vox_cap, 1024, sizeof(vp_cvox));
    if (!r->row_run || !r->row_vox || !r->runs || !r->vox)
        goto out_nomem;
    for (size_t k = 0; k < n[2]; k++)
        for (size_t j = 0; j < n[1]; j++) {
            size_t row = k * n[1] + j, i = 0;
            size_t nb0 = k * nstr[2] + j * nstr[1];
            size_t sb0 = sbase + k * sstr[2] + j * sstr[1];
            int in_run = 0;
            size_t len = 0;
            r->row_run[row] = nrun;
            r->row_vox[row] = nv;
            /* each row: at most ni + 1 runs */
            if (nrun + n[0] + 2 > run_cap) {
                r->runs = vp__grow(r->runs, &run_cap,
                                   run_cap * 2 + n[0] + 2, sizeof(uint16_t));
                if (!r->runs)
                    goto out_nomem;
            }
            if (nv + n[0] > vox_cap) {
                r->vox = vp__grow(r->vox, &vox_cap, vox_cap * 2 + n[0],
                                  sizeof(vp_cvox));
                if (!r->vox)
                    goto out_nomem;
            }
            for (i = 0; i < n[0]; i++) {
                size_t ni = nb0 + i * nstr[0];
                float val = vp__value_at(ctx, sb0 + i * sstr[0]);
                int ne = vp__classify_from(ctx, val,
                                           ctx->gq ? ctx->gq[ni] : 0,
                                           ctx->nc ? ctx->nc[ni] : VP_NZERO,
                                           &r->vox[nv]);
                if (ne != in_run) {
                    r->runs[nrun++] = (uint16_t)len;
                    len = 0;
                    in_run = ne;
                }
                len++;
                nv += (size_t)ne;
            }
            r->runs[nrun++] = (uint16_t)len;
        }
    r->row_run[n[1] * n[2]] = nrun;
    r->row_vox[n[1] * n[2]] = nv;
    r->nruns = nrun;
    r->nvox = nv;
    r->built = 1;
    return VP_OK;
out_nomem:
    return vp__fail(ctx, VP_ERR_NOMEM,
                    "no memory for the classified volume (axis %d)", c);
}

/* Make the classified copy for the current principal axis, reclassifying
 * when the classification changed (the other axes are built when a view
 * needs them).  Errors: VP_ERR_NOMEM. */
int vp__rle_build(vp_context *ctx)
{
    int rc, c = ctx->v.axis;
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

/* Is voxel i of perm row j (padded-local indices li, lj) read by a pixel
 * that is not yet opaque?  With unit scale the voxel feeds pixels
 * a = li - 1 + ca - 1 .. li - 1 + ca of rows lj - 1 + cb - 1 .. + cb
 * (ca, cb: the plane's integer shifts). */
typedef struct vis_rows {
    int32_t *r0, *r1;   /* skip links of the two pixel rows, NULL = none */
    long ca;            /* pixel a of the cell with padded-local corner 0 */
    long w;
} vis_rows;

/* first voxel (padded local) >= li that some non-opaque pixel reads */
static inline long next_needed(const vis_rows *vr, long li)
{
    long best = 1L << 40;
    for (int q = 0; q < 2; q++) {
        int32_t *sk = q ? vr->r1 : vr->r0;
        long a = li - 1 + vr->ca, f;
        if (!sk)
            continue;
        if (a < 0)
            a = 0;
        if (a >= vr->w)
            continue;
        f = vp__skip_find(sk, (int32_t)a);
        if (f >= vr->w)
            continue;
        /* pixel f reads voxels f - ca and f - ca + 1 (padded local) */
        f = f - vr->ca;
        if (f < li)
            f = li;
        if (f < best)
            best = f;
    }
    return best;
}

/* Shade slice k (global perm k) from the current axis' runs.  With skip
 * links on, voxels that only opaque pixels read are left unshaded. */
void vp__rle_fill(vp_context *ctx, int k, vp_slice *s)
{
    const vp_rle *r = &ctx->rle[ctx->v.axis];
    const vp_view *v = &ctx->v;
    size_t kk = (size_t)k - vp__nb_lo_perm(ctx, 2), pw = r->ni + 2;
    long i0 = (long)vp__nb_lo_perm(ctx, 0), j0 = (long)vp__nb_lo_perm(ctx, 1);
    long ib = (long)floor(v->shi * k), jb = (long)floor(v->shj * k);
    long oai = (long)v->oa, obi = (long)v->ob;
    int skip = ctx->skip_on;
    if (k < (int)vp__nb_lo_perm(ctx, 2) || kk >= r->nk)
        return;
    for (size_t j = 0; j < r->nj; j++) {
        size_t row = kk * r->nj + j;
        const uint16_t *run = &r->runs[r->row_run[row]];
        const uint16_t *rend = &r->runs[r->row_run[row + 1]];
        const vp_cvox *vx = &r->vox[r->row_vox[row]];
        float *px = &s->px[(j + 1) * pw * 4];
        size_t i = 0;
        int x0 = -1, x1 = -1;
        vis_rows vr = { NULL, NULL, 0, 0 };
        if (r->row_vox[row] == r->row_vox[row + 1])
            continue;
        if (skip) {
            /* voxel row j (global j0 + j) feeds cells fj = j0+j-1, j0+j,
             * i.e. pixel rows fj + ob - jb */
            long gj = j0 + (long)j;
            for (int q = 0; q < 2; q++) {
                long b = gj - 1 + q + obi - jb;
                int32_t *sk = b >= 0 && b < v->h
                    ? &ctx->skip[(size_t)b * (v->w + 1)] : NULL;
                if (q) vr.r1 = sk; else vr.r0 = sk;
            }
            /* cell with global corner fi sits at pixel fi + oa - ib; the
             * padded-local index of voxel fi is fi - i0 + 1 */
            vr.ca = oai - ib + i0 - 1;
            vr.w = v->w;
            if (!vr.r0 && !vr.r1)
                continue;
        }
        while (run < rend) {
            i += *run++;
            if (run >= rend)
                break;
            {
                size_t len = *run++, end = i + len;
                if (skip) {
                    while (i < end) {
                        long nd = next_needed(&vr, (long)i + 1) - 1;
                        if (nd >= (long)end) {
                            vx += end - i;
                            i = end;
                            break;
                        }
                        if (nd > (long)i) {
                            vx += (size_t)nd - i;
                            i = (size_t)nd;
                        }
                        /* shade up to the next opaque stretch lazily: one
                         * voxel at a time keeps the test exact */
                        vp__shade_fast(ctx, vx, &px[(i + 1) * 4]);
                        if (x0 < 0)
                            x0 = (int)i + 1;
                        x1 = (int)i + 2;
                        i++;
                        vx++;
                    }
                } else {
                    if (len && x0 < 0)
                        x0 = (int)i + 1;
                    for (; i < end; i++, vx++)
                        vp__shade_fast(ctx, vx, &px[(i + 1) * 4]);
                    if (len)
                        x1 = (int)i + 1;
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
