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

/* Classify the need-box once (object order) into a dense array; empty
 * voxels get a = 0. */
static vp_cvox *classify_dense(vp_context *ctx, size_t *nonempty)
{
    size_t nx = ctx->nb_hi[0] - ctx->nb_lo[0];
    size_t ny = ctx->nb_hi[1] - ctx->nb_lo[1];
    size_t nz = ctx->nb_hi[2] - ctx->nb_lo[2];
    size_t cnt = 0;
    vp_cvox *d = calloc(nx * ny * nz, sizeof *d);
    if (!d)
        return NULL;
    for (size_t z = 0; z < nz; z++)
        for (size_t y = 0; y < ny; y++) {
            vp_cvox *row = &d[(z * ny + y) * nx];
            for (size_t x = 0; x < nx; x++)
                cnt += (size_t)vp__classify(ctx, ctx->nb_lo[0] + x,
                                            ctx->nb_lo[1] + y,
                                            ctx->nb_lo[2] + z, &row[x]);
        }
    *nonempty = cnt;
    return d;
}

/* Encode one principal axis from the dense classification. */
static int encode_axis(vp_context *ctx, int c, const vp_cvox *d,
                       size_t nonempty)
{
    vp_rle *r = &ctx->rle[c];
    int pm[3] = { (c + 1) % 3, (c + 2) % 3, c };
    size_t n[3], str[3], ostr[3], run_cap, nrun = 0, nv = 0;
    ostr[0] = 1;
    ostr[1] = ctx->nb_hi[0] - ctx->nb_lo[0];
    ostr[2] = ostr[1] * (ctx->nb_hi[1] - ctx->nb_lo[1]);
    for (int q = 0; q < 3; q++) {
        n[q] = ctx->nb_hi[pm[q]] - ctx->nb_lo[pm[q]];
        str[q] = ostr[pm[q]];
    }
    r->ni = n[0];
    r->nj = n[1];
    r->nk = n[2];
    r->row_run = malloc((n[1] * n[2] + 1) * sizeof(size_t));
    r->row_vox = malloc((n[1] * n[2] + 1) * sizeof(size_t));
    r->vox = malloc((nonempty ? nonempty : 1) * sizeof(vp_cvox));
    run_cap = n[1] * n[2] * 2 + 2 * nonempty + 16;
    r->runs = malloc(run_cap * sizeof(uint16_t));
    if (!r->row_run || !r->row_vox || !r->vox || !r->runs)
        return vp__fail(ctx, VP_ERR_NOMEM,
                        "no memory for the classified volume (%zu voxels)",
                        nonempty);
    for (size_t k = 0; k < n[2]; k++)
        for (size_t j = 0; j < n[1]; j++) {
            const vp_cvox *base = d + k * str[2] + j * str[1];
            size_t i = 0, row = k * n[1] + j;
            r->row_run[row] = nrun;
            r->row_vox[row] = nv;
            while (i < n[0]) {
                size_t t0 = i;
                while (i < n[0] && base[i * str[0]].a == 0)
                    i++;
                r->runs[nrun++] = (uint16_t)(i - t0);
                if (i == n[0])
                    break;
                t0 = i;
                while (i < n[0] && base[i * str[0]].a != 0)
                    r->vox[nv++] = base[(i++) * str[0]];
                r->runs[nrun++] = (uint16_t)(i - t0);
            }
        }
    r->row_run[n[1] * n[2]] = nrun;
    r->row_vox[n[1] * n[2]] = nv;
    r->nruns = nrun;
    r->nvox = nv;
    r->built = 1;
    return VP_OK;
}

/* Build the three classified copies if the classification changed.
 * Errors: VP_ERR_NOMEM. */
int vp__rle_build(vp_context *ctx)
{
    size_t nonempty = 0;
    vp_cvox *d;
    int rc = VP_OK;
    if (ctx->rle_valid)
        return VP_OK;
    vp__rle_free(ctx);
    d = classify_dense(ctx, &nonempty);
    if (!d)
        return vp__fail(ctx, VP_ERR_NOMEM,
                        "no memory to classify the volume");
    if (ctx->need_grad)
        ctx->st.rebuilt |= VP_BUILT_GRADIENT;
    if (ctx->need_norm)
        ctx->st.rebuilt |= VP_BUILT_NORMALS;
    for (int c = 0; c < 3 && !rc; c++)
        rc = encode_axis(ctx, c, d, nonempty);
    free(d);
    if (rc) {
        vp__rle_free(ctx);
        return rc;
    }
    ctx->rle_valid = 1;
    ctx->st.rebuilt |= VP_BUILT_CLASSIFIED;
    return VP_OK;
}

/* Shade slice k (global perm k) from the current axis' runs. */
void vp__rle_fill(vp_context *ctx, int k, vp_slice *s)
{
    const vp_rle *r = &ctx->rle[ctx->v.axis];
    size_t kk = (size_t)k - vp__nb_lo_perm(ctx, 2), pw = r->ni + 2;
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
        if (r->row_vox[row] == r->row_vox[row + 1])
            continue;
        while (run < rend) {
            i += *run++;
            if (run >= rend)
                break;
            {
                size_t len = *run++;
                if (len && x0 < 0)
                    x0 = (int)i + 1;
                for (size_t q = 0; q < len; q++, i++, vx++)
                    vp__shade(ctx, vx, &px[(i + 1) * 4]);
                if (len)
                    x1 = (int)i + 1;
            }
        }
        if (x0 >= 0) {
            s->sx0[j + 1] = x0;
            s->sx1[j + 1] = x1;
            s->any = 1;
        }
    }
}
