/*
 * accuracy.c: what accuracy costs in time (`make accuracy`, driven by
 * scripts/accuracy.sh).
 *
 *   accuracy OUTDIR [--repeat N] [--ref-step S] [--quick]
 *
 * Renders a fixed scene set with our shear-warp renderer (volpack/vp.h,
 * Lacroute & Levoy 1994) under each accuracy knob -- mode
 * (classified/octree/brute), slices per voxel (1/2/4), intermediate image
 * scale (1, 2, output resolution), min-opacity (0/0.01/0.05) and
 * max-ray-opacity (0.95/0.99/1) -- and compares every image with the
 * finest reference (tests/ref/ref.h: double-precision ray casting at step
 * S voxels, no early termination, no min-opacity cut).
 *
 * Time: median over N frames of vp_render() for the same view after one
 * warm-up frame, i.e. the cost of a frame in an animation once the
 * classified data exist (the warm-up's classify time is listed apart).
 * Error: over premultiplied RGBA, 0..1: RMSE, max |diff|, PSNR.
 *
 * Writes OUTDIR/report.md (a Markdown table per scene, Pareto-optimal
 * rows marked), OUTDIR/tradeoff.tsv (scene, ms, rmse, pareto flag, knobs)
 * for gnuplot, and PNGs of each reference and of our default-knob image.
 * For the parallel runs of scripts/accuracy.sh (bin/master, P = 1..8) it
 * also writes OUTDIR/pvm_SCENE.scene: the scene's settings with an
 * absolute 'volume' line (generated volumes go to OUTDIR/vol_SCENE.nrrd).
 *
 *   accuracy --png-error REF.png TEST.png   (--png-error-reg: registered)
 *
 * prints "rmse R maxabs M psnr P maxdiff D" for two PNGs of one size:
 * over the R, G and B channels (alpha ignored) of the 8-bit values as
 * read, in 0..1 units (PSNR against peak 1), and D the largest channel
 * difference in 1/255 units.
 */
#include <limits.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "clock.h"
#include "png_out.h"
#include "ref.h"
#include "scene.h"
#include "vp.h"

#define BRAIN "/usr/share/doc/libvolpack1-dev/examples/brainsmall.den"
#define MAX_CFG 64

/* One test scene: settings in the scene language plus its volume. */
struct acc_scene {
    const char *name;
    const char *desc;
    const char *lines[24];      /* scene settings, NULL-terminated */
};

static const struct acc_scene scenes[] = {
    {"brain", "brainsmall 128x128x84 uint8, VolPack example settings",
     {"image 256 256",
      "opacity scalar 0 0 24 1 255 1",
      "opacity gradient 0 0 5 0 20 1 221 1",
      "shading phong 0.18 0.35 0.39 10",
      "light 0.3 0.3 1",
      "depthcue 1.4 1.5",
      "rotate y 130",
      "rotate x -15",
      NULL}},
    {"brain-color", "brainsmall with a colour transfer function",
     {"image 256 256",
      "opacity scalar 0 0 24 0.6 90 0.9 255 1",
      "opacity gradient 0 0 5 0 20 1 221 1",
      "color 0 0.2 0.1 0.1 40 0.9 0.6 0.4 100 1 0.95 0.8 255 0.6 0.8 1",
      "shading phong 0.18 0.35 0.39 10",
      "light 0.3 0.3 1",
      "depthcue 1.4 1.5",
      "rotate y 130",
      "rotate x -15",
      NULL}},
    {"sphere", "vp_gen sphere 64^3 uint8 (value 200, sharp edge), shaded",
     {"image 256 256",
      "opacity scalar 0 0 60 0 200 0.25",
      "shading phong 0.15 0.6 0.3 20",
      "light 0.4 0.5 1",
      "rotate y 25",
      "rotate x 15",
      NULL}},
    {"ml", "Marschner-Lobb 41^3 uint8, isosurface-like tent at 50%, shaded",
     {"image 256 256",
      "opacity scalar 0 0 100 0 127 0.9 155 0 255 0",
      "shading phong 0.15 0.6 0.3 20",
      "light 0.4 0.5 1",
      "rotate y 30",
      "rotate x -25",
      NULL}},
};
#define NSCENES (sizeof scenes / sizeof scenes[0])

struct acc_cfg {
    int mode, spv;
    float scale, minop, maxray;
};

struct acc_row {
    struct acc_cfg c;
    double ms, classify_ms, rmse, maxabs, psnr;
    double self_rmse;       /* against our own finest configuration */
    int ok, pareto, pareto_self;
    char err[160];
};

static const char *mode_name[VP_MODE_COUNT] = {"classified", "octree",
                                               "brute", "post"};

static int cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return x < y ? -1 : x > y;
}

/* Build the configuration list: the full product of mode, slices per
 * voxel and image scale without accelerations, plus min-opacity x
 * max-ray-opacity at two quality points of the classified mode. */
static int make_configs(struct acc_cfg *c, float out_scale, int quick)
{
    static const float mins[3] = {0, 0.01f, 0.05f};
    static const float maxs[3] = {0.95f, 0.99f, 1.0f};
    float scales[3] = {1, 2, out_scale};
    int n = 0, m, s, k, i, j, nscale = 3, q;

    if (out_scale <= 2.0f + 1e-3f)
        nscale = 2;
    for (m = 0; m < VP_MODE_COUNT; m++)
        for (s = 1; s <= 4; s *= 2)
            for (k = 0; k < nscale; k++) {
                if (quick && (s == 2 || k == 1))
                    continue;
                c[n].mode = m;
                c[n].spv = s;
                c[n].scale = scales[k];
                c[n].minop = 0;
                c[n].maxray = 1;
                n++;
            }
    for (q = 0; q < 2; q++)
        for (i = 0; i < 3; i++)
            for (j = 0; j < 3; j++) {
                if (mins[i] == 0 && maxs[j] == 1)
                    continue;       /* in the product above */
                if (quick && q == 1)
                    continue;
                c[n].mode = VP_MODE_CLASSIFIED;
                c[n].spv = q ? 2 : 1;
                c[n].scale = q ? 2 : 1;
                c[n].minop = mins[i];
                c[n].maxray = maxs[j];
                n++;
            }
    return n;
}

static void *load_brain(size_t dim[3], int *type, char *err, size_t len)
{
    vp_volfile vf;
    size_t lo[3] = {0, 0, 0};
    void *v;
    if (vp_volfile_open(&vf, BRAIN, err, len) < 0)
        return NULL;
    v = malloc(vf.dim[0] * vf.dim[1] * vf.dim[2] * vp_type_size(vf.type));
    if (!v) {
        snprintf(err, len, "out of memory for '%s'", BRAIN);
        return NULL;
    }
    if (vp_volfile_read(&vf, lo, vf.dim, v, err, len) < 0) {
        free(v);
        return NULL;
    }
    memcpy(dim, vf.dim, sizeof vf.dim);
    *type = vf.type;
    return v;
}

static void *gen(size_t n, int kind, size_t dim[3], int *type, char *err,
                 size_t len)
{
    void *v = malloc(n * n * n);
    dim[0] = dim[1] = dim[2] = n;
    *type = VP_TYPE_UINT8;
    if (v && vp_gen_volume(v, VP_TYPE_UINT8, dim, kind, err, len) < 0) {
        free(v);
        return NULL;
    }
    return v;
}

/* Render one configuration: warm-up, then the median of `repeat`. */
static void run_config(struct acc_row *r, const vp_params *base,
                       const void *vox, int type, const size_t dim[3],
                       const double *ref, const double *fine, int repeat,
                       float *img)
{
    vp_params p = *base;
    vp_context *ctx = vp_context_new();
    vp_brick b;
    vp_stats st;
    double *t = malloc(sizeof *t * (size_t)repeat);
    int i, rc;

    r->ok = 0;
    p.mode = r->c.mode;
    p.slices_per_voxel = r->c.spv;
    p.image_scale = r->c.scale;
    p.min_opacity = r->c.minop;
    p.max_ray_opacity = r->c.maxray;
    memset(&b, 0, sizeof b);
    for (i = 0; i < 3; i++)
        b.dim[i] = b.hi[i] = b.ghi[i] = dim[i];
    if (!ctx || !t) {
        snprintf(r->err, sizeof r->err, "out of memory");
        goto out_free;
    }
    rc = vp_volume_set(ctx, &b, type, vox);
    if (rc == 0)
        rc = vp_params_set(ctx, &p);
    if (rc == 0)
        rc = vp_render(ctx, img);
    if (rc != 0) {
        snprintf(r->err, sizeof r->err, "%s", vp_error(ctx));
        goto out_free;
    }
    vp_stats_get(ctx, &st);
    r->classify_ms = st.classify_ms;
    for (i = 0; i < repeat; i++) {
        double t0 = clk_mono_ms();
        if (vp_render(ctx, img) != 0) {
            snprintf(r->err, sizeof r->err, "%s", vp_error(ctx));
            goto out_free;
        }
        t[i] = clk_mono_ms() - t0;
    }
    qsort(t, (size_t)repeat, sizeof *t, cmp_double);
    r->ms = repeat % 2 ? t[repeat / 2]
                       : 0.5 * (t[repeat / 2 - 1] + t[repeat / 2]);
    if (ref_image_compare(img, ref, (size_t)p.width * p.height, &r->rmse,
                          &r->maxabs, &r->psnr) != 0)
        snprintf(r->err, sizeof r->err, "non-finite pixels");
    if (fine)
        ref_image_compare(img, fine, (size_t)p.width * p.height,
                          &r->self_rmse, NULL, NULL);
    r->ok = 1;
out_free:
    free(t);
    vp_context_free(ctx);
}

/* Mark rows no other row beats in both time and error (self != 0: the
 * error against our finest configuration). */
static void mark_pareto(struct acc_row *r, int n, int self)
{
    int i, j;
    for (i = 0; i < n; i++) {
        double ei = self ? r[i].self_rmse : r[i].rmse;
        int on = r[i].ok;
        for (j = 0; j < n && on; j++) {
            double ej = self ? r[j].self_rmse : r[j].rmse;
            if (j != i && r[j].ok && r[j].ms <= r[i].ms && ej <= ei &&
                (r[j].ms < r[i].ms || ej < ei))
                on = 0;
        }
        if (self)
            r[i].pareto_self = on;
        else
            r[i].pareto = on;
    }
}

static void write_png(const char *dir, const char *name, const char *what,
                      const vp_params *p, const float *img)
{
    char path[1200], err[256];
    snprintf(path, sizeof path, "%s/%s_%s.png", dir, what, name);
    if (png_out_write(NULL, path, p->width, p->height, img, p->background, 0, err,
                      sizeof err) < 0)
        fprintf(stderr, "accuracy: warning: %s\n", err);
}

/* `accuracy --png-error A B`: error of B against A over 8-bit RGB. */
static int png_error_main(const char *a, const char *b)
{
    unsigned char *pa = NULL, *pb = NULL;
    int wa, ha, wb, hb, maxd = 0, rc = 1;
    char err[1200];
    double se = 0, rmse;
    size_t i, n;

    if (png_in_read(a, &wa, &ha, &pa, err, sizeof err) < 0 ||
        png_in_read(b, &wb, &hb, &pb, err, sizeof err) < 0) {
        fprintf(stderr, "accuracy: error: %s\n", err);
        goto out;
    }
    if (wa != wb || ha != hb) {
        fprintf(stderr, "accuracy: error: '%s' is %dx%d but '%s' is %dx%d "
                "(expected the same size)\n", a, wa, ha, b, wb, hb);
        goto out;
    }
    n = (size_t)wa * (size_t)ha;
    for (i = 0; i < n * 4; i++) {
        int d;
        if (i % 4 == 3)
            continue;
        d = abs((int)pa[i] - (int)pb[i]);
        if (d > maxd)
            maxd = d;
        se += (double)d * d;
    }
    rmse = sqrt(se / ((double)n * 3)) / 255.0;
    printf("rmse %.6f maxabs %.6f psnr %.2f maxdiff %d\n", rmse,
           maxd / 255.0, rmse > 0 ? -20 * log10(rmse) : INFINITY, maxd);
    rc = 0;
out:
    free(pa);
    free(pb);
    return rc;
}

/* accuracy --png-error-reg REF.png TEST.png: as --png-error, after
 * registering TEST to REF: TEST is shifted by (dx, dy) on a 1/4-pixel
 * grid within 1.5 pixels (bilinear, black outside) and the shift with the
 * smallest RMSE wins.  For the peers (VolPack's warp puts its image a
 * fraction of a pixel off ours and the reference's, so without this its
 * error would mostly measure the offset). */
static int png_error_reg_main(const char *a, const char *b)
{
    unsigned char *pa = NULL, *pb = NULL;
    int wa, ha, wb, hb, rc = 1;
    char err[1200];
    double best = INFINITY, bmax = 0, bdx = 0, bdy = 0;

    if (png_in_read(a, &wa, &ha, &pa, err, sizeof err) < 0 ||
        png_in_read(b, &wb, &hb, &pb, err, sizeof err) < 0) {
        fprintf(stderr, "accuracy: error: %s\n", err);
        goto out;
    }
    if (wa != wb || ha != hb) {
        fprintf(stderr, "accuracy: error: '%s' is %dx%d but '%s' is %dx%d "
                "(expected the same size)\n", a, wa, ha, b, wb, hb);
        goto out;
    }
    for (int sy = -6; sy <= 6; sy++)
        for (int sx = -6; sx <= 6; sx++) {
            double dx = sx * 0.25, dy = sy * 0.25, se = 0, mx = 0;
            for (int y = 0; y < ha; y++)
                for (int x = 0; x < wa; x++) {
                    double u = x - dx, v = y - dy;
                    int x0 = (int)floor(u), y0 = (int)floor(v);
                    double fu = u - x0, fv = v - y0;
                    for (int c = 0; c < 3; c++) {
                        double t = 0, d;
                        for (int q = 0; q < 4; q++) {
                            int xx = x0 + (q & 1), yy = y0 + (q >> 1);
                            double wgt = ((q & 1) ? fu : 1 - fu) *
                                         ((q >> 1) ? fv : 1 - fv);
                            if (xx >= 0 && xx < wb && yy >= 0 && yy < hb)
                                t += wgt * pb[((size_t)yy * wb + xx) * 4 + c];
                        }
                        d = fabs(t - pa[((size_t)y * wa + x) * 4 + c]) / 255.0;
                        se += d * d;
                        if (d > mx)
                            mx = d;
                    }
                }
            se = sqrt(se / ((double)wa * ha * 3));
            if (se < best) {
                best = se;
                bmax = mx;
                bdx = dx;
                bdy = dy;
            }
        }
    printf("rmse %.6f maxabs %.6f psnr %.2f maxdiff %d shift %.2f %.2f\n",
           best, bmax, best > 0 ? -20 * log10(best) : INFINITY,
           (int)lround(bmax * 255), bdx, bdy);
    rc = 0;
out:
    free(pa);
    free(pb);
    return rc;
}

/* OUTDIR/pvm_NAME.scene for bin/master: the settings and an absolute
 * volume path (generated volumes are written next to it as NRRD). */
static void write_pvm_scene(const char *dir, const struct acc_scene *sc,
                            const void *vox, int type, const size_t dim[3])
{
    char path[1200], vol[PATH_MAX + 64], absdir[PATH_MAX], err[PATH_MAX + 256];
    FILE *f;
    int l;

    if (!realpath(dir, absdir)) {
        fprintf(stderr, "accuracy: warning: cannot resolve '%s'\n", dir);
        return;
    }
    /* the volume as NRRD for every scene (the peers read it too) */
    snprintf(vol, sizeof vol, "%s/vol_%s.nrrd", absdir, sc->name);
    if (vp_nrrd_write(vol, vox, type, dim, 0, err, sizeof err) < 0) {
        fprintf(stderr, "accuracy: warning: %s\n", err);
        return;
    }
    if (strncmp(sc->name, "brain", 5) == 0)
        snprintf(vol, sizeof vol, "%s", BRAIN);
    snprintf(path, sizeof path, "%s/pvm_%s.scene", dir, sc->name);
    if (!(f = fopen(path, "w"))) {
        fprintf(stderr, "accuracy: warning: cannot write '%s'\n", path);
        return;
    }
    fprintf(f, "# %s: %s (written by tests/bench/accuracy.c)\nvolume %s\n",
            sc->name, sc->desc, vol);
    for (l = 0; sc->lines[l]; l++)
        fprintf(f, "%s\n", sc->lines[l]);
    if (fclose(f) != 0)
        fprintf(stderr, "accuracy: warning: cannot write '%s'\n", path);
}

int main(int argc, char **argv)
{
    const char *dir = NULL;
    double ref_step = 0.125;
    int repeat = 5, quick = 0, i, rc = 0;
    size_t si;
    FILE *md, *tsv;
    char path[1200];

    if (argc == 4 && strcmp(argv[1], "--png-error-reg") == 0)
        return png_error_reg_main(argv[2], argv[3]);
    if (argc == 4 && strcmp(argv[1], "--png-error") == 0)
        return png_error_main(argv[2], argv[3]);
    for (i = 1; i < argc; i++) {
        if (strcmp(argv[i], "--repeat") == 0 && i + 1 < argc) {
            repeat = atoi(argv[++i]);
            if (repeat < 1 || repeat > 1000) {
                fprintf(stderr, "accuracy: error: bad value for '--repeat':"
                        " '%s' (expected 1..1000)\n", argv[i]);
                return 1;
            }
        } else if (strcmp(argv[i], "--ref-step") == 0 && i + 1 < argc) {
            ref_step = atof(argv[++i]);
            if (!(ref_step >= 0.01 && ref_step <= 1)) {
                fprintf(stderr, "accuracy: error: bad value for "
                        "'--ref-step': '%s' (expected 0.01..1)\n", argv[i]);
                return 1;
            }
        } else if (strcmp(argv[i], "--quick") == 0) {
            quick = 1;
        } else if (argv[i][0] != '-' && !dir) {
            dir = argv[i];
        } else {
            fprintf(stderr, "usage: accuracy OUTDIR [--repeat N] "
                    "[--ref-step S] [--quick]\n"
                    "       accuracy --png-error REF.png TEST.png\n");
            return 1;
        }
    }
    if (!dir) {
        fprintf(stderr, "usage: accuracy OUTDIR [--repeat N] [--ref-step S] "
                "[--quick]\n       accuracy --png-error REF.png TEST.png\n");
        return 1;
    }
    snprintf(path, sizeof path, "%s/report.md", dir);
    if (!(md = fopen(path, "w"))) {
        fprintf(stderr, "accuracy: error: cannot write '%s'\n", path);
        return 1;
    }
    snprintf(path, sizeof path, "%s/tradeoff.tsv", dir);
    if (!(tsv = fopen(path, "w"))) {
        fprintf(stderr, "accuracy: error: cannot write '%s'\n", path);
        fclose(md);
        return 1;
    }
    fprintf(md, "# Accuracy versus time\n\n"
            "Our renderer against the reference ray caster (double "
            "precision, step %g voxel, no early termination, no "
            "min-opacity cut).  Time: median of %d frames of the same "
            "view after a warm-up frame (classified data reused); "
            "'classify' is the warm-up's classification time.  Error over "
            "premultiplied RGBA in 0..1.  **P** marks the Pareto front "
            "(no other row is both faster and more accurate).\n\n",
            ref_step, repeat);
    {
        /* the machine may be shared: record its load next to the times */
        FILE *la = fopen("/proc/loadavg", "r");
        char buf[128];
        if (la && fgets(buf, sizeof buf, la)) {
            buf[strcspn(buf, "\n")] = '\0';
            fprintf(md, "Load average at the start: %s (timings on a busy "
                    "machine are noisy; compare rows, not runs).\n\n", buf);
        }
        if (la)
            fclose(la);
    }
    fprintf(tsv, "# scene\tms\trmse\tpareto\tmode\tspv\tscale\tminop\t"
            "maxray\tself_rmse\tpareto_self\n");

    for (si = 0; si < NSCENES; si++) {
        const struct acc_scene *sc = &scenes[si];
        struct acc_cfg cfg[MAX_CFG];
        struct acc_row row[MAX_CFG];
        scene *s = malloc(sizeof *s);
        size_t dim[3], np;
        int type, ncfg, k, l, best = -1;
        void *vox = NULL;
        double *ref = NULL, *fine = NULL, t0, maxd;
        struct acc_cfg fine_cfg;
        float *img = NULL, *tmp = NULL;
        char err[512];

        if (!s) {
            rc = 1;
            break;
        }
        scene_init(s);
        for (l = 0; sc->lines[l]; l++)
            if (scene_feed(s, sc->name, l + 1, sc->lines[l]) < 0) {
                fprintf(stderr, "accuracy: error: %s\n", s->err);
                rc = 1;
            }
        if (strncmp(sc->name, "brain", 5) == 0)
            vox = load_brain(dim, &type, err, sizeof err);
        else if (strcmp(sc->name, "sphere") == 0)
            vox = gen(64, VP_GEN_SPHERE, dim, &type, err, sizeof err);
        else
            vox = gen(41, VP_GEN_MARSCHNER_LOBB, dim, &type, err,
                      sizeof err);
        if (!vox) {
            fprintf(md, "## %s\n\nskipped: %s\n\n", sc->name, err);
            fprintf(stderr, "accuracy: %s skipped: %s\n", sc->name, err);
            free(s);
            continue;
        }
        np = (size_t)s->p.width * s->p.height;
        ref = malloc(np * 4 * sizeof *ref);
        img = malloc(np * 4 * sizeof *img);
        tmp = malloc(np * 4 * sizeof *tmp);
        if (!ref || !img || !tmp) {
            fprintf(stderr, "accuracy: error: out of memory\n");
            rc = 1;
            goto next;
        }
        t0 = clk_mono_ms();
        if (ref_render(ref, &s->p, vox, type, dim, ref_step, err,
                       sizeof err) < 0) {
            fprintf(stderr, "accuracy: error: reference %s: %s\n", sc->name,
                    err);
            rc = 1;
            goto next;
        }
        t0 = clk_mono_ms() - t0;
        for (k = 0; k < (int)np * 4; k++)
            tmp[k] = (float)ref[k];
        write_png(dir, sc->name, "ref", &s->p, tmp);
        write_pvm_scene(dir, sc, vox, type, dim);
        maxd = (double)(dim[0] > dim[1] ? dim[0] : dim[1]);
        if ((double)dim[2] > maxd)
            maxd = (double)dim[2];
        ncfg = make_configs(cfg, (float)(s->p.zoom * (s->p.width <
                            s->p.height ? s->p.width : s->p.height) / maxd),
                            quick);
        /* our finest: the most slices and the largest scale, no cuts */
        {
            struct acc_row fr;
            int f = 0;
            for (k = 1; k < ncfg; k++)
                if (cfg[k].minop == 0 && cfg[k].maxray == 1 &&
                    cfg[k].mode == VP_MODE_CLASSIFIED &&
                    (cfg[k].spv > cfg[f].spv ||
                     (cfg[k].spv == cfg[f].spv &&
                      cfg[k].scale > cfg[f].scale)))
                    f = k;
            memset(&fr, 0, sizeof fr);
            fr.c = cfg[f];
            run_config(&fr, &s->p, vox, type, dim, ref, NULL, 1, img);
            fine = malloc(np * 4 * sizeof *fine);
            if (!fr.ok || !fine) {
                fprintf(stderr, "accuracy: error: finest configuration of "
                        "%s: %s\n", sc->name, fr.ok ? "out of memory" :
                        fr.err);
                rc = 1;
                goto next;
            }
            for (k = 0; k < (int)np * 4; k++)
                fine[k] = img[k];
            fine_cfg = cfg[f];
        }
        for (k = 0; k < ncfg; k++) {
            memset(&row[k], 0, sizeof row[k]);
            row[k].c = cfg[k];
            run_config(&row[k], &s->p, vox, type, dim, ref, fine, repeat,
                       img);
            if (k == 0 && row[k].ok)
                write_png(dir, sc->name, "ours", &s->p, img);
            if (!row[k].ok)
                fprintf(stderr, "accuracy: %s %s spv %d scale %g: %s\n",
                        sc->name, mode_name[cfg[k].mode], cfg[k].spv,
                        (double)cfg[k].scale, row[k].err);
        }
        mark_pareto(row, ncfg, 0);
        mark_pareto(row, ncfg, 1);
        fprintf(md, "## %s\n\n%s; %dx%d; reference %.1f s at step %g.\n\n",
                sc->name, sc->desc, s->p.width, s->p.height, t0 / 1e3,
                ref_step);
        fprintf(md, "```\n");
        for (l = 0; sc->lines[l]; l++)
            fprintf(md, "%s\n", sc->lines[l]);
        fprintf(md, "```\n\n");
        fprintf(md, "'vs finest' is the RMSE against our own finest "
                "configuration (%s, %d slices/voxel, scale %g, no cuts): "
                "the sampling error the knobs control, without the model "
                "difference to the reference (pre- vs post-classification, "
                "normal quantisation).\n\n", mode_name[fine_cfg.mode],
                fine_cfg.spv, (double)fine_cfg.scale);
        fprintf(md, "| mode | slices/voxel | image scale | min-opacity | "
                "max-ray | ms/frame | classify ms | RMSE | max abs | "
                "PSNR dB | front | vs finest | front |\n");
        fprintf(md, "|---|---|---|---|---|---|---|---|---|---|---|---|---|"
                "\n");
        for (k = 0; k < ncfg; k++) {
            const struct acc_row *r = &row[k];
            if (!r->ok) {
                fprintf(md, "| %s | %d | %g | %g | %g | failed: %s ||||||\n",
                        mode_name[r->c.mode], r->c.spv, (double)r->c.scale,
                        (double)r->c.minop, (double)r->c.maxray, r->err);
                continue;
            }
            fprintf(md, "| %s | %d | %g | %g | %g | %.2f | %.1f | %.5f | "
                    "%.4f | %.2f | %s | %.5f | %s |\n",
                    mode_name[r->c.mode], r->c.spv, (double)r->c.scale,
                    (double)r->c.minop, (double)r->c.maxray, r->ms,
                    r->classify_ms, r->rmse, r->maxabs, r->psnr,
                    r->pareto ? "**P**" : "", r->self_rmse,
                    r->pareto_self ? "**P**" : "");
            fprintf(tsv, "%s\t%.4f\t%.6g\t%d\t%s\t%d\t%g\t%g\t%g\t"
                    "%.6g\t%d\n", sc->name, r->ms, r->rmse, r->pareto,
                    mode_name[r->c.mode], r->c.spv, (double)r->c.scale,
                    (double)r->c.minop, (double)r->c.maxray, r->self_rmse,
                    r->pareto_self);
            if (best < 0 || r->rmse < row[best].rmse)
                best = k;
        }
        if (best >= 0)
            fprintf(md, "\nMost accurate: %s, %d slices/voxel, scale %g "
                    "(RMSE %.5f, %.2f ms).\n\n", mode_name[row[best].c.mode],
                    row[best].c.spv, (double)row[best].c.scale,
                    row[best].rmse, row[best].ms);
        fprintf(tsv, "\n\n");   /* gnuplot data-set separator */
        printf("accuracy: %s: %d configurations, reference %.1f s\n",
               sc->name, ncfg, t0 / 1e3);
        fflush(stdout);
next:
        free(vox);
        free(ref);
        free(fine);
        free(img);
        free(tmp);
        free(s);
    }
    fclose(md);
    fclose(tsv);
    return rc;
}
