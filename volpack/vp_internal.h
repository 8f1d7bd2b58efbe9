/*
 * vp_internal.h: the renderer context and the interfaces between the
 * pipeline stages of volpack/ (shear-warp, Lacroute & Levoy 1994).
 * Only the volpack/ sources include it.
 *
 * Pipeline, one file per stage, run in this order by vp_render.c (the
 * render entry points):
 *   vp_view.c      factor the view into shear and warp
 *   vp_classify.c  opacity, colour index, gradient, normal code
 *   vp_encode.c    the classified run-length copies (one per principal
 *                  axis) and the slices shaded from them;
 *                  vp_octree.c and vp_fill.c are the other slice sources
 *                  (min-max octree; brute force and post-classified)
 *   vp_shade.c     per-view Phong tables, shading one voxel
 *   vp_composite.c slices into the float intermediate image, one plane
 *                  at a time, each plane's row kernel from vp_kernel.c
 *   vp_warp.c      the 2D warp to the final image
 * vp_context.c holds the parameters, dirty flags and errors;
 * vp_brick.c the brick's sample ownership and the bricks' order.
 *
 * Coordinate spaces named in comments:
 *   object  = voxel coordinates (x, y, z), global volume
 *   perm    = object axes permuted so k is the principal viewing axis:
 *             c = 2: (i,j,k) = (x,y,z); c = 0: (y,z,x); c = 1: (z,x,y)
 *   sheared = intermediate image pixels (a, b); pixel centres at integers
 *   image   = final image, continuous (U, V), pixel (x, y) centre at +0.5
 */
#ifndef VP_INTERNAL_H
#define VP_INTERNAL_H

#include <stddef.h>
#include <math.h>
#include <stdint.h>
#include "vp.h"

/* Normal encoding: octahedral map of the unit sphere onto a
 * VP_NGRID x VP_NGRID grid (VP_NGRID^2 codes, ~1.4 degree cells), plus one
 * code for "no normal" (zero gradient: ambient only, never NaN). */
#define VP_NGRID 128
#define VP_NCODES (VP_NGRID * VP_NGRID + 1)
#define VP_NZERO (VP_NGRID * VP_NGRID)

/* Gradient magnitudes are quantised to VP_GLEVELS levels on the gradient
 * ramp's own breakpoints: each of its n - 1 segments gets
 * (VP_GLEVELS - 1) / (n - 1) >= 260 levels, magnitudes below its first
 * point and above its last (where the ramp is constant) clamp to the
 * end levels, so the ramp evaluates within 1/520 of its exact value
 * whatever the data's type or range, and one outlier voxel stretches no
 * scale (same quantisation in every pre-classified path). */
#define VP_GLEVELS 16384
/* Squared lengths 4 |g|^2 of an 8-bit central difference: 0 .. 3 * 255^2. */
#define VP_GQ_SQ (3u * 255u * 255u + 1u)
/* Colour index for float data: VP_CLEVELS bins over the data range. */
#define VP_CLEVELS 4096
/* Opacity correction table resolution over alpha in [0, 1]. */
#define VP_OCLEVELS 4096

/* Four lanes of float, GCC/Clang vector extensions (SSE2 on x86-64,
 * plain code elsewhere): the shading tables (vp_shade.c) and the
 * colour fill's voxels (vp_encode.c). */
typedef float vf4 __attribute__((vector_size(16)));

/* One classified voxel (8 bytes): opacity (float: tiny opacities over
 * thousands of slices must not be quantised), normal code, colour index
 * (scalar for integer types, bin for float). */
typedef struct vp_cvox {
    float a;            /* opacity, > min_opacity; 0 = empty */
    uint16_t n;         /* normal code 0..VP_NCODES-1 */
    uint16_t c;         /* colour table index */
} vp_cvox;

/* Factored view (vp_view.c). */
/* the largest intermediate frame, pixels */
#define VP_INTERM_MAX_PX (1u << 28)

typedef struct vp_view {
    int axis;               /* principal axis c (0 x, 1 y, 2 z) */
    int perm[3];            /* perm[0] = object axis of i, [1] j, [2] k */
    int kdir;               /* +1: k increasing is front to back, -1 */
    double shi, shj;        /* perm i, j change per unit k along a ray */
    double scale;           /* = sa */
    double sa, sb;          /* sheared pixels per voxel along perm i, j:
                               image_scale, times the axis' spacing over
                               the finest spacing (1 for unit spacing) */
    double oa, ob;          /* sheared a = sa*(i - shi*k) + oa, b =
                               sb*(j - shj*k) + ob */
    int w, h;               /* intermediate frame (global) */
    size_t max_px;          /* the largest w * h of any view direction at
                               this scale (at least w * h): what the
                               intermediate image reserves once, so that
                               an orbit never moves it (a moved block is
                               paid for again by first touches, about 20 us
                               a 4 KiB page on the machines measured) */
    double A[3][4];         /* object -> (U, V, eye z) */
    double wa[2][3];        /* image (U,V,1) -> sheared (a, b) */
    double spacing;         /* ray length per unit k, world units */
    double dep[4];          /* cue depth = dep0 + dep1*a + dep2*b +
                               dep3*k (0.5 - eye z) */
    double eye_n[3][3];     /* world normal -> eye normal (inverse
                               transpose of the view's linear part) */
    double toward[3];       /* toward the viewer, index space, unit */
} vp_view;

/* A dense shaded slice: premultiplied RGBA per voxel of the brick's
 * need-box in perm (i, j), with one zero pad voxel on every side. */
typedef struct vp_slice {
    float *px;          /* (ni+2)*(nj+2)*4 floats, OWNED */
    int *sx0, *sx1;     /* per padded row: nonempty voxels [sx0, sx1) in
                           local padded i, sx0 >= sx1 when empty; OWNED */
    size_t px_cap;      /* floats allocated in px */
    size_t rows_cap;    /* entries allocated in sx0, sx1 */
    int k;              /* global perm k held, -1 none */
    int any;            /* 1 when some voxel is nonempty */
    size_t ring;        /* padded rows held: row p is at p % ring (the
                           whole slice, or a band of rows in turn) */
    uint64_t *nz;       /* per padded row (at p % ring, nz_wpr words):
                           bit i set when voxel i may have an opacity > 0
                           (at least those that have; every mode but
                           post), zero outside the row's span: left zero
                           like px; OWNED */
    size_t nz_wpr;      /* words a row: pw / 64 + 2, so that 64 bits read
                           from any voxel of the row stay inside it */
    size_t nz_cap;      /* words allocated in nz */
} vp_slice;

/* The nonempty-voxel bits of padded row p of slice s. */
static inline uint64_t *vp__slice_nz(const vp_slice *s, size_t p)
{
    return &s->nz[(p < s->ring ? p : p % s->ring) * s->nz_wpr];
}

/* Set bits [i0, i1) of a bitmap row, i0 < i1. */
static inline void vp__bits_set(uint64_t *row, size_t i0, size_t i1)
{
    size_t w0 = i0 >> 6, w1 = (i1 - 1) >> 6;
    uint64_t lo = ~(uint64_t)0 << (i0 & 63);
    uint64_t hi = ~(uint64_t)0 >> (63 - ((i1 - 1) & 63));
    if (w0 == w1) {
        row[w0] |= lo & hi;
        return;
    }
    row[w0] |= lo;
    for (size_t w = w0 + 1; w < w1; w++)
        row[w] = ~(uint64_t)0;
    row[w1] |= hi;
}

/* Padded row p of slice s (vst floats a voxel, pw voxels a row). */
static inline float *vp__slice_row(const vp_slice *s, size_t p, size_t pw,
                                   int vst)
{
    /* no division per row where the ring holds the whole slice */
    return &s->px[(p < s->ring ? p : p % s->ring) * pw * (size_t)vst];
}

/* Run-length classified volume for one principal axis (vp_encode.c). */
typedef struct vp_rle {
    int built;
    size_t ni, nj, nk;      /* need-box dims in perm order */
    size_t *row_run;        /* while building only (NULL after): */
    size_t *row_vox;        /* nj*nk+1 offsets into runs and the voxel
                               arrays; rows end up in (k, j) order, row
                               r in [row_run[r], row_run[r+1]) */
    size_t *sl_run;         /* nk offsets of each slice's first run and */
    size_t *sl_vox;         /* first voxel, OWNED */
    uint32_t *rr_run;       /* nk*(nj+1): row j of slice k has runs */
    uint32_t *rr_vox;       /* sl_run[k] + [rr_run[k*(nj+1)+j], ...+1)
                               and voxels the same way, OWNED (8 bytes a
                               row instead of 16) */
    uint32_t *row_nrun;     /* per-row run and nonempty voxel counts, */
    uint32_t *row_nvox;     /* only while building (NULL after) */
    uint16_t *runs;         /* alternating transparent, nonempty lengths,
                               starting with transparent; OWNED */
    float *va;              /* nonempty voxels in run order: opacity,
                               OWNED; NULL when vq holds them */
    uint16_t *vq;           /* opacity as an index into pal (lossless:
                               used when the volume has at most 65536
                               distinct opacities), OWNED, or NULL */
    float *pal;             /* the distinct opacities, OWNED, or NULL */
    size_t npal;
    uint16_t *vn;           /* normal codes, OWNED; NULL when unshaded */
    uint16_t *vc;           /* colour indices, OWNED; NULL when the colour
                               is constant */
    size_t nruns, nvox;
} vp_rle;

/* Freed blocks kept for reuse by the classified volume (vp_encode.c): a
 * transfer-function change rebuilds arrays of about the same sizes, and
 * fresh memory from the system costs a page fault per 4 KiB (a third of
 * a small volume's reclassification on these machines). */
#define VP_POOL 64
typedef struct vp_pool {
    void *blk[VP_POOL];     /* block headers, NULL = empty slot */
    size_t sz[VP_POOL];     /* usable bytes of each */
} vp_pool;

/* Min-max blocks over the unclassified volume (vp_octree.c). */
#define VP_OCT_B 8          /* leaf block edge, voxels */
typedef struct vp_bvox {    /* one voxel of the blocked copy */
    float v;                /* scalar */
    uint16_t gq;            /* quantised |gradient| (0 when not needed) */
    uint16_t nc;            /* normal code (VP_NZERO when not needed) */
} vp_bvox;
typedef struct vp_octree {
    int built;              /* gradient/normal per voxel and block ranges */
    size_t nb[3];           /* blocks per object axis over the need-box */
    float *bmin, *bmax;     /* scalar range per block, OWNED */
    uint16_t *bgmax;        /* max quantised gradient per block, OWNED */
    uint8_t *bopen;         /* per block: 1 when it may be nonempty under
                               the current classification, OWNED */
    int open_valid;
    int has_grad;           /* bgmax was computed from gradients */
    vp_bvox *bv;            /* the need-box in block-major order (VP_OCT_B^3
                               voxels per block, x fastest inside), so that
                               slices along any axis stay cache friendly;
                               OWNED */
} vp_octree;

struct vp_context {
    /* ---- user parameters ---- */
    int have_volume;
    size_t own_lo[3], own_hi[3];    /* the samples composited
                                   (vp_brick_own), inside src_brick's
                                   owned box, in the caller's index
                                   space */
    vp_brick src_brick;         /* the volume as the caller gave it: */
    const void *src_voxels;     /* BORROWED */
    int src_type;               /* enum vp_type */
    double src_xf[12];          /* its index -> world transform */
    /* The volume in use (the pipeline reads only these): the caller's,
     * or along the axes with ref_k > 1 its refined copy (vp_refine.c),
     * the brick's index ranges times ref_k, float32 data. */
    int ref_k[3];               /* refinement factor per index axis */
    void *ref_vox;              /* the refined copy's stored box, OWNED */
    size_t ref_cap;             /* bytes allocated in ref_vox */
    vp_brick brick;
    int type;                   /* enum vp_type */
    const void *voxels;         /* src_voxels or ref_vox, stored box
                                   [glo, ghi) */
    size_t sdim[3];             /* stored box dims */
    double xf[12];              /* index -> world, row-major 3x4 */
    int xf_ident;               /* xf is the identity */
    int have_params;
    vp_params p;                /* copied, validated */

    /* ---- derived data ---- */
    size_t nb_lo[3], nb_hi[3];  /* need-box, object coords: voxels the
                                   brick's samples read */
    float vmin, vmax;           /* data range (float type), else 0..max */
    float cmin, cmax;           /* float type: the colour table spans the
                                   colour ramp's ends (the ramp is constant
                                   outside, so an outlier in the data
                                   coarsens no colour) */
    double gw[3][3];            /* index gradient -> world gradient:
                                   inverse transpose of xf's linear part */
    int gw_ident;               /* gw is the identity */
    int gqn;                    /* gradient quantisation: breakpoints of */
    float gqx[VP_MAX_RAMP];     /* the gradient ramp it was made for (0:
                                   no ramp, every level 0) */
    int gql;                    /* levels per ramp segment */
    uint16_t *gq_sq;            /* uint8 data: level per squared length
                                   4 |g|^2 of a central difference
                                   (VP_GQ_SQ entries), OWNED; NULL */
    int gq_sq_n;                /* the gqn and gqx it was made for */
    float gq_sq_x[VP_MAX_RAMP];
    float *op_s;                /* scalar opacity table (int types),
                                   OWNED; NULL for float */
    size_t op_s_n;
    float op_g[VP_GLEVELS];     /* gradient opacity per level */
    float *ctab;                /* colour per index, rgb, OWNED */
    size_t ctab_n;
    int tf_valid;               /* tables above match p */
    unsigned fx;                /* VP_FX_* of the current params */
    int need_grad, need_norm;   /* classification needs them */

    int view_valid;
    vp_view v;
    int shade_valid;
    float *sh_nrm;              /* object-space unit normal of each code
                                   but VP_NZERO, x[], y[], z[], OWNED */
    float *sh_diff;             /* VP_NCODES*3 diffuse per normal, OWNED */
    float *sh_spec;             /* VP_NCODES*3 specular, OWNED */
    float *sh_comb;             /* VP_NCODES*3 min(1, ambient + c*diffuse +
                                   specular) for a constant colour c, and
                                   one float 0 after (so that four floats
                                   load from any entry), OWNED */
    float *sh_comb1;            /* VP_NCODES: sh_comb's red channel, for
                                   grey frames (a smaller table), OWNED */
    int sh_mode;                /* 0 unshaded, 1 shaded constant colour
                                   (sh_comb), 2 shaded colour ramp */
    int comb_valid;             /* sh_comb, sh_mode, grey match ctab */
    int ctab_const;             /* every colour table entry is equal */
    int ctab_grey;              /* every colour table entry has r = g = b */
    int grey;                   /* this frame all channels are equal:
                                   slices and the intermediate image hold
                                   (luminance, alpha) pairs, expanded to
                                   RGBA at the end of compositing */
    int vst;                    /* floats per slice voxel / intermediate
                                   pixel while compositing: 2 grey, 4 */
    float ambient[3];
    float opc[VP_OCLEVELS + 2]; /* opacity correction ratio a'/a */
    double opc_spacing;         /* spacing the table was built for */
    float *dc_a, *dc_b;         /* depth-cue factor per sheared a, b */
    int dc_aw, dc_bh;

    uint16_t *gq;               /* gradient cache: per need-box voxel (x
                                   fastest) quantised |gradient|, OWNED;
                                   NULL unless gradients are needed */
    uint16_t *nc;               /* per need-box voxel normal code, OWNED */
    int grad_built;
    vp_rle rle[3];              /* per principal axis */
    vp_pool pool;               /* their freed arrays, for the next build */
    size_t rle_hint[3][2];      /* per axis: voxels and runs of the last
                                   build (initial array sizes) */
    int rle_valid;              /* classification the rle was built for */
    int rle_lazy;               /* build each axis at first use only */
    vp_octree oct;
    vp_slice slice[2];          /* ring of shaded slices */
    float *pmm;                 /* post path: per block of VP_PB^3 cells
                                   (object axes, x fastest), the min and
                                   max scalar and the largest |gradient|
                                   its cells read (3 floats), OWNED; NULL
                                   until the first post frame */
    int pmm_grad;               /* pmm holds gradients (else inf) */
    uint8_t *popen;             /* per block: 1 when its samples may be
                                   above min_opacity this frame, OWNED */
    size_t pb_lo[3], pb_n[3];   /* first global block and count per axis
                                   (cell c is in block (c + 1) / VP_PB) */
    int slices_clean;           /* the ring slices hold only zeros */
    int nz_on;                  /* this frame's fills set vp_slice.nz and
                                   the unit kernels visit only its cells */
    size_t nz_min_bytes;        /* ... when a padded slice is larger
                                   (VP_NZ_MIN_BYTES; vp__nz_min_bytes) */

    float *interm;              /* intermediate image, OWNED */
    size_t interm_cap;          /* floats */
    float *band;                /* vp_render_bands' rows of the final
                                   image, RGBA */
    size_t band_cap;            /* floats */
    int iw, ih;                 /* its frame */
    int interm_vs;              /* floats per pixel it holds now: 4, or 2
                                   when a grey frame was left unexpanded */
    int keep_grey;              /* set by vp_render around compositing:
                                   leave a grey frame unexpanded */
    int bx0, by0, bx1, by1;     /* nonempty box of the last render */
    int zw, zh, zvs;            /* interm's floats [0, zw * zh * zvs) are
                                   zero outside the box above (laid out
                                   zw x zh, zvs floats a pixel); zvs 0:
                                   nothing known */
    uint64_t *opq;              /* opaque-pixel bitmap: opq_wpr words per
                                   intermediate row, bit a set when pixel a
                                   reached max_ray_opacity; bits at and past
                                   w stay 0; OWNED */
    size_t opq_cap;
    size_t opq_wpr;             /* words per row: w / 64 + 1 */
    int skip_on;                /* unit scale, 1 slice per voxel: the fill
                                   may leave voxels seen only by opaque
                                   pixels unshaded */
    int skip_off;               /* never (vp__skip_off, tests) */
    float *scratch;             /* per-plane sample weights along a (non-unit
                                   image_scale), OWNED */
    size_t scratch_cap;
    long *scratch_fi;           /* per-plane cell corners along a, OWNED */
    size_t scratch_fi_cap;

    /* ---- diagnostics ---- */
    int err;
    char msg[256];
    vp_stats st;
};

/* vp_context.c */
int vp__fail(vp_context *ctx, int code, const char *fmt, ...)
    __attribute__((format(printf, 3, 4)));
/* Start of a public call on ctx: forget the previous call's error. */
static inline void vp__begin(vp_context *ctx)
{
    ctx->err = 0;
    ctx->msg[0] = '\0';
}
double vp__now_ms(void);
void *vp__grow(void *ptr, size_t *cap, size_t want, size_t elem);
/* The nonempty-cell bitmap pays only where most of a row's span is
 * transparent, which large slices are and small ones are not: on
 * brainsmall (130 x 130 padded voxels) the kernels composite 86 % of the
 * pixels they visit and setting the bits costs more than skipping saves
 * (callgrind: +5.5 % instructions a frame); on the 4x volume 72 % of the
 * visited pixels were transparent.  Without it the kernels visit every
 * pixel of the span and test each sample's opacity, so the image is the
 * same either way.  vp__nz_min_bytes sets the threshold (0: always, for
 * the tests that check both ways give the same image). */
#define VP_NZ_MIN_BYTES ((size_t)1 << 20)
void vp__nz_min_bytes(vp_context *ctx, size_t bytes);
/* Shade every nonempty voxel, as if no pixel were opaque (off: 1), for
 * the tests that check the skipping leaves the image as it is. */
void vp__skip_off(vp_context *ctx, int off);
size_t vp__tsize(int type);

/* vp_context.c: make (b, type, voxels, transform m) the volume in use and
 * invalidate everything derived from it (m already checked). */
void vp__volume_use(vp_context *ctx, const vp_brick *b, int type,
                    const void *voxels, const double m[12]);
/* vp_refine.c: make the volume in use match the parameters (the caller's
 * volume, or its copy refined along its coarse axes for max_anisotropy
 * in a pre-classified mode); run before any stage reads the volume.
 * Errors: VP_ERR_NOMEM. */
#define VP_REFINE_MAX 16        /* largest refinement factor of an axis */
int vp__refine_update(vp_context *ctx);

/* vp_view.c: factor the current view (global dims), fill ctx->v. */
int vp__view_update(vp_context *ctx);

/* vp_classify.c */
int vp__tf_update(vp_context *ctx);            /* tables from params */
float vp__value(const vp_context *ctx, size_t sx, size_t sy, size_t sz);
/* The ramp's largest value over [lo, hi] (vp_classify.c). */
float vp__ramp_max(const vp_ramp *r, float lo, float hi);
/* classify the voxel at object (x, y, z), which lies in the need-box;
 * returns 1 and fills *cv when its opacity exceeds min_opacity. */
int vp__classify(const vp_context *ctx, size_t x, size_t y, size_t z,
                 vp_cvox *cv);
/* gradient at object (x, y, z): quantised magnitude and normal code */
void vp__gradient(const vp_context *ctx, size_t x, size_t y, size_t z,
                  uint16_t *gq, uint16_t *nc);
/* the central-difference gradient vector, world space (data units per
 * world unit: index differences through ctx->gw) */
void vp__gradient_vec(const vp_context *ctx, size_t x, size_t y, size_t z,
                      double g[3]);
/* classification from value, gradient level, normal code */
int vp__classify_from(const vp_context *ctx, float val, unsigned gq,
                      unsigned nc, vp_cvox *cv);
/* The gradient magnitude (data units per world unit) below which the
 * post path fades the directional shading terms to ambient: a 512th of
 * the transfer function's finest data interval per voxel (vp_classify.c
 * says why). */
double vp__fade_gradient(const vp_context *ctx);
/* Build the gradient cache over the need-box (once per volume, when the
 * parameters need gradients).  Errors: VP_ERR_NOMEM. */
int vp__grad_build(vp_context *ctx);
void vp__grad_free(vp_context *ctx);
/* The quantised gradient magnitudes (oq) and, when on is not NULL, the
 * normal codes of the need-box row at global (gy, gz), x over the
 * need-box: what the cache holds for that row.  Unless transparent_too,
 * voxels of an integer type whose scalar opacity is at most min_opacity
 * (never classified nonempty) get level 0 and VP_NZERO instead, and
 * those whose opacity with the gradient term is (also never nonempty)
 * VP_NZERO. */
void vp__grad_row(const vp_context *ctx, size_t gy, size_t gz, uint16_t *oq,
                  uint16_t *on, int transparent_too);
/* Quantised gradient level of a world-space magnitude m (see
 * VP_GLEVELS). */
static inline unsigned vp__gq_level(const vp_context *ctx, double m)
{
    int n = ctx->gqn, s;
    const float *x = ctx->gqx;
    double u;
    if (n < 2 || !(m > x[0]))
        return 0;
    if (m >= x[n - 1])
        return (unsigned)((n - 1) * ctx->gql);
    for (s = 0; s < n - 2 && m >= x[s + 1]; s++)
        ;
    u = (m - x[s]) / ((double)x[s + 1] - x[s]);
    return (unsigned)(s * ctx->gql + (int)(u * ctx->gql + 0.5));
}

/* Index gradient g (data units per voxel) to world space, in place. */
static inline void vp__grad_world(const vp_context *ctx, double g[3])
{
    if (!ctx->gw_ident) {
        double t0 = g[0], t1 = g[1], t2 = g[2];
        for (int r = 0; r < 3; r++)
            g[r] = ctx->gw[r][0] * t0 + ctx->gw[r][1] * t1 +
                   ctx->gw[r][2] * t2;
    }
}

/* Scalar opacity (tables for integer types, the ramp for float). */
static inline float vp__scalar_opacity(const vp_context *ctx, float val)
{
    if (ctx->op_s)
        return ctx->op_s[(size_t)val];
    return vp_ramp_eval(&ctx->p.opacity_scalar, val);
}

/* Colour table index of a scalar. */
static inline unsigned vp__color_index(const vp_context *ctx, float val)
{
    if (ctx->type != VP_TYPE_FLOAT32)
        return (unsigned)val;
    {
        float r = ctx->cmax - ctx->cmin;
        float t = r > 0 ? (val - ctx->cmin) / r : 0.0f;
        int i = (int)(t * (VP_CLEVELS - 1) + 0.5f);
        if (i < 0) i = 0;
        if (i > VP_CLEVELS - 1) i = VP_CLEVELS - 1;
        return (unsigned)i;
    }
}

/* vp__classify_from, inlined for the fill and encode loops. */
static inline int vp__classify_fast(const vp_context *ctx, float val,
                                    unsigned gq, unsigned nc, vp_cvox *cv)
{
    float a = vp__scalar_opacity(ctx, val);
    if (a <= ctx->p.min_opacity)
        return 0;
    a *= ctx->op_g[gq];
    if (a <= ctx->p.min_opacity)
        return 0;
    cv->a = a;
    cv->n = (uint16_t)(ctx->need_norm ? nc : VP_NZERO);
    cv->c = (uint16_t)vp__color_index(ctx, val);
    return 1;
}

/* scalar of stored-box linear index i */
static inline float vp__value_at(const vp_context *ctx, size_t i)
{
    switch (ctx->type) {
    case VP_TYPE_UINT8: return ((const uint8_t *)ctx->voxels)[i];
    case VP_TYPE_UINT16: return ((const uint16_t *)ctx->voxels)[i];
    default: return ((const float *)ctx->voxels)[i];
    }
}
unsigned vp__normal_encode(double nx, double ny, double nz);
void vp__normal_decode(unsigned code, double n[3]);

/* vp_shade.c */
int vp__shade_update(vp_context *ctx);          /* per-view tables */
/* Shaded colour of a classified voxel: premultiplied
 * a * min(1, ambient + tf_colour * diffuse[n] + specular[n]) per channel
 * when shading, else a * tf_colour. */
static inline void vp__shade(const vp_context *ctx, const vp_cvox *cv,
                             float *out)
{
    float a = cv->a;
    const float *tc = &ctx->ctab[(size_t)cv->c * 3];
    if (ctx->p.shading) {
        const float *d = &ctx->sh_diff[(size_t)cv->n * 3];
        const float *s = &ctx->sh_spec[(size_t)cv->n * 3];
        for (int c = 0; c < 3; c++) {
            float col = ctx->ambient[c] + tc[c] * d[c] + s[c];
            out[c] = a * (col < 1.0f ? col : 1.0f);
        }
    } else {
        out[0] = a * tc[0];
        out[1] = a * tc[1];
        out[2] = a * tc[2];
    }
    out[3] = a;
}
/* The same, inlined for the slice fill loops, with the frame's shortcuts
 * (grey pairs, one combined table for a constant colour). */
static inline void vp__shade_fast(const vp_context *ctx, const vp_cvox *cv,
                                  float *out)
{
    float a = cv->a;
    const float *col;
    if (ctx->grey) {
        /* (luminance, alpha) */
        if (ctx->sh_mode == 1) {
            out[0] = a * ctx->sh_comb1[cv->n];
        } else if (ctx->sh_mode == 0) {
            out[0] = a * ctx->ctab[(size_t)cv->c * 3];
        } else {
            float t[4];
            vp__shade(ctx, cv, t);
            out[0] = t[0];
        }
        out[1] = a;
        return;
    }
    if (ctx->sh_mode == 1) {
        col = &ctx->sh_comb[(size_t)cv->n * 3];
    } else if (ctx->sh_mode == 0) {
        col = &ctx->ctab[(size_t)cv->c * 3];
    } else {
        vp__shade(ctx, cv, out);
        return;
    }
    out[0] = a * col[0];
    out[1] = a * col[1];
    out[2] = a * col[2];
    out[3] = a;
}

/* vp_encode.c */
int vp__rle_build(vp_context *ctx);
/* Release the classified volume (its arrays go to ctx->pool). */
void vp__rle_free(vp_context *ctx);
/* Free the pool itself (context free). */
void vp__pool_destroy(vp_pool *pl);
/* The slice fills shade voxel rows [j0, j1) (need-box local perm j) of
 * slice k (global perm k) into s. */
void vp__rle_fill(vp_context *ctx, int k, vp_slice *s, size_t j0,
                  size_t j1);

/* vp_octree.c */
int vp__octree_build(vp_context *ctx);
void vp__octree_free(vp_context *ctx);
int vp__octree_open(vp_context *ctx);           /* per classification */
void vp__octree_fill(vp_context *ctx, int k, vp_slice *s, size_t j0,
                     size_t j1);

/* vp_composite.c */
/* Opaque pixels of an intermediate row (ctx->opq).  First pixel >= a
 * that is not opaque, or lim (<= w) if there is none before lim.  A
 * bitmap (1 bit a pixel, the whole image a few dozen KiB) keeps this in
 * cache and costs one count-trailing-zeros per 64 pixels. */
static inline long vp__opq_next(const uint64_t *row, long a, long lim)
{
    size_t wi;
    uint64_t m;
    if (a >= lim)
        return lim;
    wi = (size_t)a >> 6;
    m = ~row[wi] & (~(uint64_t)0 << (a & 63));
    while (!m) {
        if ((long)(++wi << 6) >= lim)
            return lim;
        m = ~row[wi];
    }
    a = (long)(wi << 6) + __builtin_ctzll(m);
    return a < lim ? a : lim;
}

/* The 64 bits of a bitmap row of nw words from bit a on (bit 0 = a),
 * zeros past the row's end. */
static inline uint64_t vp__bits64(const uint64_t *row, long a, size_t nw)
{
    size_t wi = (size_t)a >> 6;
    int sh = (int)(a & 63);
    uint64_t b = wi < nw ? row[wi] >> sh : 0;
    if (sh && wi + 1 < nw)
        b |= row[wi + 1] << (64 - sh);
    return b;
}

static inline void vp__opq_set(uint64_t *row, long a)
{
    row[a >> 6] |= (uint64_t)1 << (a & 63);
}

static inline int vp__opq_get(const uint64_t *row, long a)
{
    return (int)(row[a >> 6] >> (a & 63)) & 1;
}

/* The bits of pixels a .. a + 3 (bit 0 = a), and OR m into them; they may
 * straddle two words, so a + 3 must be inside the row. */
static inline unsigned vp__opq_get4(const uint64_t *row, long a)
{
    int sh = (int)(a & 63);
    uint64_t b = row[a >> 6] >> sh;
    if (sh > 60)
        b |= row[(a >> 6) + 1] << (64 - sh);
    return (unsigned)b & 15u;
}

static inline void vp__opq_or4(uint64_t *row, long a, unsigned m)
{
    int sh = (int)(a & 63);
    row[a >> 6] |= (uint64_t)m << sh;
    if (sh > 60)
        row[(a >> 6) + 1] |= (uint64_t)m >> (64 - sh);
}

/* Composite the brick's slices front to back into ctx->interm.  Errors:
 * VP_ERR_NOMEM. */
int vp__composite(vp_context *ctx);

/* vp_fill.c: brute-force slices (classify and shade every voxel) */
void vp__brute_fill(vp_context *ctx, int k, vp_slice *s, size_t j0,
                    size_t j1);
/* Post-classified path: slice voxels hold (scalar, gradient x, y, z). */
void vp__post_fill(vp_context *ctx, int k, vp_slice *s);
/* Post path empty-space skipping: the block min-max ranges (once per
 * volume) and which blocks are open under this frame's ramp.  Errors:
 * VP_ERR_NOMEM. */
#define VP_PB 8
int vp__post_open(vp_context *ctx);
void vp__post_free(vp_context *ctx);

/* vp_kernel.c: the row kernels.  vp_composite.c fills one vp_plane per
 * sample plane, vp__kernel_choose picks its kernel once, and the kernel
 * runs for each intermediate row the plane touches with that row's
 * vp_row. */
typedef struct vp_plane vp_plane;
typedef struct vp_row {
    float *im;              /* intermediate row b, vs floats a pixel */
    uint64_t *ob;           /* its opaque-pixel bits */
    long b;                 /* sheared row */
    long x0, x1;            /* cells to sample: global perm i corners
                               [x0, x1), owned by the brick, x0 < x1 */
    const float *r00, *r01; /* slice s0's voxel rows j, j + 1 (padded) */
    const float *r10, *r11; /* slice s1's, NULL without s1 */
    const uint64_t *n00, *n01; /* s0's nonempty bits of rows j, j + 1
                               (vp_slice.nz; NULL: every cell may hold
                               opacity, post or vp_context.nz_on off) */
    float wy;               /* weight of voxel row j + 1 */
    float dcb;              /* depth-cue factor of the row, 1 when off */
    long ta0, ta1;          /* out: pixels written [ta0, ta1); in: -1, 0 */
} vp_row;
typedef void vp_row_kernel(const vp_plane *pl, vp_row *r);
typedef struct vp_post_light {  /* per plane, post kernel only */
    double lt[VP_MAX_LIGHTS][3]; /* unit light directions, eye space */
    double hv[VP_MAX_LIGHTS][3]; /* unit halfway vectors (viewer +z) */
    double geps;                /* world gradient below which normals
                                   fade to ambient (vp__fade_gradient) */
} vp_post_light;
struct vp_plane {
    const vp_context *ctx;  /* BORROWED */
    vp_row_kernel *kernel;  /* chosen by vp__kernel_choose */
    int unit;               /* unit image scale */
    int is_post;            /* post-classified */
    double si, sj;          /* perm i, j shift of the plane (shi k, shj k) */
    double inv_sb;          /* 1 / sb */
    long i0, j0;            /* need-box low perm i, j */
    size_t pw;              /* padded slice row, voxels */
    size_t nzw;             /* words a row of vp_slice.nz */
    int nz;                 /* the rows' n00, n01 are set (nz_on, not post) */
    long w;                 /* intermediate width */
    long oai, ib;           /* unit scale: pixel a samples cell corner
                               a - oai + ib */
    long obi, jb;           /* and row b voxel row b - obi + jb */
    long cli, chi, clj, chj; /* the brick's cells along perm i, j */
    long b_lo, b_hi;        /* intermediate rows the plane may touch */
    int vs;                 /* floats a pixel and slice voxel */
    float dcz;              /* depth-cue factor of the plane's depth */
    float uwy;              /* unit scale: weight of voxel row j + 1 */
    float w00, w10, w01, w11; /* unit scale: bilinear weights */
    float t;                /* weight of slice s1 */
    const float *opc;       /* opacity correction, BORROWED */
    float maxop;            /* max_ray_opacity */
    const float *dca;       /* depth cue per pixel a, NULL when off */
    const float *fw;        /* scaled: per pixel a its weight along a */
    const long *fi;         /* and cell corner; BORROWED (ctx->scratch) */
    vp_post_light post;
};
/* Set pl->kernel for a plane at unit image scale or not, with a second
 * slice (two) or not, under ctx's mode and colour kind. */
void vp__kernel_choose(const vp_context *ctx, vp_plane *pl, int unit,
                       int two);

/* Is voxel i of perm row j (padded-local indices li, lj) read by a pixel
 * that is not yet opaque?  With unit scale the voxel feeds pixels
 * a = li - 1 + ca - 1 .. li - 1 + ca of rows lj - 1 + cb - 1 .. + cb
 * (ca, cb: the plane's integer shifts).  Only the pixels of the cells
 * the brick owns count (the others are never composited here, so
 * they count as opaque): a brick's voxels at its cut feed its
 * neighbour's pixels too, and those never become opaque in this brick,
 * which had every run starting at the cut shaded whole (on the views
 * whose rows run across a cut, 1.5x the voxels the whole volume shades
 * there). */
typedef struct vp_vis_rows {
    const uint64_t *r0, *r1; /* opaque bits of the two pixel rows, NULL =
                                outside the frame or not owned */
    long ca;            /* pixel a of the cell with padded-local corner 0 */
    long lo, hi;        /* pixels [lo, hi) of the owned cells, in the
                           frame */
    long rb;            /* pixel row of cell row 0 */
    long clj, chj;      /* the owned cell rows */
} vp_vis_rows;

/* The first voxel (padded local) >= li read by a non-opaque pixel of
 * either row, in one scan of the opaque bitmaps.  Voxel l is read by
 * pixels l - 1 + ca and l + ca of both rows, so with z the first pixel
 * >= li - 1 + ca in [lo, hi) that is not opaque in both rows (rows
 * outside the frame count as opaque), it is max(li, z - ca); 1 << 40
 * when there is none. */
static inline long vp__first_needed(const vp_vis_rows *vr, long li)
{
    static const uint64_t all[1] = { ~(uint64_t)0 };
    const uint64_t *r0 = vr->r0, *r1 = vr->r1;
    long a = li - 1 + vr->ca, w = vr->hi, z;
    size_t wi;
    uint64_t m;
    if (a < vr->lo)
        a = vr->lo;
    if (a >= w || (!r0 && !r1))
        return 1L << 40;
    wi = (size_t)a >> 6;
    /* a missing row is all opaque: index word 0 of an all-ones word */
    m = ~((r0 ? r0[wi] : all[0]) & (r1 ? r1[wi] : all[0])) &
        (~(uint64_t)0 << (a & 63));
    while (!m) {
        if ((long)(++wi << 6) >= w)
            return 1L << 40;
        m = ~((r0 ? r0[wi] : all[0]) & (r1 ? r1[wi] : all[0]));
    }
    z = (long)(wi << 6) + __builtin_ctzll(m);
    if (z >= w)
        return 1L << 40;
    z -= vr->ca;
    return z > li ? z : li;
}

/* Set up what is the same for every voxel row of a slice whose integer
 * shifts are ib = floor(shi k), jb = floor(shj k), with i0 the need-box's
 * low perm i (vp_brick.c). */
void vp__vis_slice(const vp_context *ctx, long ib, long jb, long i0,
                   vp_vis_rows *vr);

/* The two pixel rows that voxel row gj (global perm j) of the slice
 * feeds; returns 0 when neither is in the frame and owned. */
static inline int vp__vis_row(const vp_context *ctx, long gj,
                              vp_vis_rows *vr)
{
    for (int q = 0; q < 2; q++) {
        long c = gj - 1 + q, b = c + vr->rb;
        const uint64_t *ob = c >= vr->clj && c < vr->chj && b >= 0 &&
                             b < ctx->v.h
            ? &ctx->opq[(size_t)b * ctx->opq_wpr] : NULL;
        if (q)
            vr->r1 = ob;
        else
            vr->r0 = ob;
    }
    return vr->r0 || vr->r1;
}

/* vp_brick.c: sample ownership of the context's brick, perm coords:
 * cells [cl, ch) along perm axis d (d = 0 i, 1 j), slices [kl, kh). */
void vp__brick_cells(const vp_context *ctx, int d, long *cl, long *ch);
void vp__needbox(vp_context *ctx);
/* need-box size along perm axis d */
size_t vp__nb_perm(const vp_context *ctx, int d);
size_t vp__nb_lo_perm(const vp_context *ctx, int d);

#endif
