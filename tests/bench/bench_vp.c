/*
 * bench_vp.c: our shear-warp renderer against VolPack 1.0b3 in the same
 * run, on brainsmall.den and its 2x and 4x trilinear upsamplings, at
 * several image sizes, classified and octree paths, plus the cost of a
 * transfer-function change (reclassify + render) and the bytes per
 * nonempty voxel of the classified volume.  Median ms of several runs,
 * single-threaded; the two renderers take turns (two frames each, the
 * second timed, so each is timed warm), so that both see the same
 * machine load, and the ratio is the median of the per-turn ratios.  A
 * TF change is timed after one untimed change, and a warm-up
 * configuration runs first (the process's first reclassifications pay
 * page faults for fresh memory).  Prints a Markdown table on stdout.
 * The scene is
 * VolPack's rendervolume example (a luminance image); "classified RGB"
 * is the same with a coloured light (1, 0.8, 0.6) and an RGB image, so
 * that neither renderer can composite one channel.
 *
 *   bench_vp [-s "1 2 4"] [-i "256 512 1024"] [-r RUNS] [-O VIEWS]
 *   bench_vp -m ours|volpack -s SCALE
 *
 * -m: peak memory of one renderer alone (this process: the volume, the
 * classified copies of all three axes, one 512^2 frame, ours in 8-bit
 * RGB through vp_render_bands as vprender writes it, VolPack's in 8-bit
 * grey), printed as "peak_bytes voxels".
 * -O VIEWS measures orbits instead (what an animation does): every frame
 * a new view, VIEWS views around the y axis, each renderer rebuilding
 * its view-dependent tables (our shading tables, VolPack's vpShadeTable)
 * every frame; after one untimed orbit (both have classified every
 * axis they need), RUNS orbits in turns frame by frame; medians over all
 * frames and of the per-frame ratios, plus our shading-table time.
 */
#include <math.h>
#include <sys/resource.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "clock.h"
#include "timing.h"
#include "png_out.h"
#include "vp.h"
#include "vptest.h"
#ifdef HAVE_VOLPACK
#include <volpack.h>
#endif

#define BRAIN "/usr/share/doc/libvolpack1-dev/examples/brainsmall.den"

static double median(double *v, int n)
{
    return timing_median(v, (size_t)n);
}

/* the coloured light of the RGB rows */
static const float rgb_light[3] = { 1.0f, 0.8f, 0.6f };

static void params_of(vp_params *p, int img, int mode, int tfalt, int rgb)
{
    vptest_rendervolume(p);
    if (rgb)
        for (int c = 0; c < 3; c++)
            p->lights[0].rgb[c] = rgb_light[c];
    if (tfalt)      /* the transfer-function change: a second ramp */
        p->opacity_scalar.x[1] = 40.0f;
    p->width = p->height = img;
    p->mode = mode;
}

typedef struct result {
    double render, tfchange, bpv;
    double ratio, tfratio;  /* medians of the per-pair ratios */
    size_t nonempty;        /* ours: voxels above min opacity */
} result;

/* Ours, one context; frames are timed one at a time so that they can be
 * interleaved with VolPack's (both see the same machine load). */
typedef struct side_ours {
    vp_context *ctx;
    vp_params p;
    int img, mode, rgb;
    float *out;
    unsigned char *out8;    /* set: frames as vprender draws them, in the
                               PNG's 8 bits through vp_render_bands */
} side_ours;

static int ours_band(void *arg, int y0, int y1, const float *rgba)
{
    side_ours *o = arg;
    png_out_to_rgb8(o->out8 + (size_t)y0 * (size_t)o->img * 3, rgba,
                    (size_t)(y1 - y0) * (size_t)o->img, o->p.background);
    return 0;
}

/* One frame of ours, into o->out, or into o->out8 when that is set */
static int ours_draw(side_ours *o)
{
    return o->out8 ? vp_render_bands(o->ctx, VP_BAND_ROWS, ours_band, o)
                   : vp_render(o->ctx, o->out);
}

static int ours_setup(side_ours *o, const unsigned char *vol,
                      const size_t dim[3], int img, int mode, int rgb,
                      float *out, unsigned char *out8, result *r)
{
    vp_brick b;
    vp_stats st;
    o->ctx = vp_context_new();
    o->img = img;
    o->mode = mode;
    o->rgb = rgb;
    o->out = out;
    o->out8 = out8;
    memset(&b, 0, sizeof b);
    for (int d = 0; d < 3; d++)
        b.dim[d] = b.hi[d] = b.ghi[d] = dim[d];
    params_of(&o->p, img, mode, 0, rgb);
    if (!o->ctx || vp_volume_set(o->ctx, &b, VP_TYPE_UINT8, vol) ||
        vp_params_set(o->ctx, &o->p) || ours_draw(o)) {
        fprintf(stderr, "bench_vp: %s\n", o->ctx ? vp_error(o->ctx) : "");
        vp_context_free(o->ctx);
        o->ctx = NULL;
        return -1;
    }
    vp_stats_get(o->ctx, &st);
    r->bpv = st.bytes_per_voxel;
    r->nonempty = st.nonempty_voxels;
    return 0;
}

static double ours_frame(side_ours *o)
{
    double t0 = clk_mono_ms();
    ours_draw(o);
    return clk_mono_ms() - t0;
}

/* a transfer-function change to ramp `which` (0 or 1) and a frame */
static double ours_tf(side_ours *o, int which)
{
    double t0 = clk_mono_ms();
    params_of(&o->p, o->img, o->mode, which, o->rgb);
    vp_params_set(o->ctx, &o->p);
    ours_draw(o);
    return clk_mono_ms() - t0;
}

#ifdef HAVE_VOLPACK
typedef struct { short n; unsigned char d, g; } vvox;

typedef struct side_vp {
    vpContext *vpc;
    vvox *vox;
    unsigned char *out;
    int octree;
    double clbytes;         /* classified bytes, 3 axes */
} side_vp;

static float vp_dens[2][256], vp_grad[VP_GRAD_MAX + 1];
static float vp_shade[3 * (VP_NORM_MAX + 1)];

static int volpack_setup(side_vp *w, const unsigned char *vol,
                         const size_t dim[3], int img, int octree, int rgb)
{
    size_t n = dim[0] * dim[1] * dim[2];
    int nc = rgb ? 3 : 1;
    int dx0[3] = { 0, 24, 255 }, dx1[3] = { 0, 40, 255 };
    int gx[4] = { 0, 5, 20, 221 };
    float dy[3] = { 0, 1, 1 }, gy[4] = { 0, 0, 1, 1 };
    vpContext *vpc = vpCreateContext();
    memset(w, 0, sizeof *w);
    w->vpc = vpc;
    w->octree = octree;
    w->vox = malloc(n * sizeof *w->vox);
    w->out = malloc((size_t)img * img * nc);
    if (!w->vox || !w->out)
        return -1;
    vpSetVolumeSize(vpc, (int)dim[0], (int)dim[1], (int)dim[2]);
    vpSetVoxelSize(vpc, sizeof(vvox), 3, 2, 2);
    vpSetVoxelField(vpc, 0, 2, 0, VP_NORM_MAX);
    vpSetVoxelField(vpc, 1, 1, 2, 255);
    vpSetVoxelField(vpc, 2, 1, 3, VP_GRAD_MAX);
    vpSetRawVoxels(vpc, w->vox, (int)(n * sizeof *w->vox), sizeof(vvox),
                   (int)(dim[0] * sizeof(vvox)),
                   (int)(dim[0] * dim[1] * sizeof(vvox)));
    vpVolumeNormals(vpc, (unsigned char *)vol, (int)n, 1, 2, 0);
    vpRamp(vp_dens[0], sizeof(float), 3, dx0, dy);
    vpRamp(vp_dens[1], sizeof(float), 3, dx1, dy);
    vpRamp(vp_grad, sizeof(float), 4, gx, gy);
    vpSetClassifierTable(vpc, 0, 1, vp_dens[0], sizeof vp_dens[0]);
    vpSetClassifierTable(vpc, 1, 2, vp_grad, sizeof vp_grad);
    vpSetd(vpc, VP_MIN_VOXEL_OPACITY, 0.05);
    vpSetd(vpc, VP_MAX_RAY_OPACITY, 0.95);
    vpSetLookupShader(vpc, nc, 1, 0, vp_shade,
                      (int)(nc * (VP_NORM_MAX + 1) * sizeof(float)), 0, NULL,
                      0);
    vpSetMaterial(vpc, VP_MATERIAL0, VP_AMBIENT, VP_BOTH_SIDES, .18, .18, .18);
    vpSetMaterial(vpc, VP_MATERIAL0, VP_DIFFUSE, VP_BOTH_SIDES, .35, .35, .35);
    vpSetMaterial(vpc, VP_MATERIAL0, VP_SPECULAR, VP_BOTH_SIDES,
                  .39, .39, .39);
    vpSetMaterial(vpc, VP_MATERIAL0, VP_SHINYNESS, VP_BOTH_SIDES, 10, 0, 0);
    vpSetLight(vpc, VP_LIGHT0, VP_DIRECTION, -.3, .3, 1);
    if (rgb)
        vpSetLight(vpc, VP_LIGHT0, VP_COLOR, rgb_light[0], rgb_light[1],
                   rgb_light[2]);
    else
        vpSetLight(vpc, VP_LIGHT0, VP_COLOR, 1, 1, 1);
    vpEnable(vpc, VP_LIGHT0, 1);
    vpSetDepthCueing(vpc, 1.4, 1.5);
    vpEnable(vpc, VP_DEPTH_CUE, 1);
    vpCurrentMatrix(vpc, VP_MODEL);
    vpIdentityMatrix(vpc);
    /* our "rotate y 130, rotate x -15" (see test_vpcompare.c) */
    vpRotate(vpc, VP_X_AXIS, -180);
    vpRotate(vpc, VP_X_AXIS, 15);
    vpRotate(vpc, VP_Y_AXIS, -130);
    vpSetImage(vpc, w->out, img, img, img * nc, rgb ? VP_RGB : VP_LUMINANCE);
    vpShadeTable(vpc);
    if (octree) {
        vpMinMaxOctreeThreshold(vpc, 0, 4);
        vpMinMaxOctreeThreshold(vpc, 1, 4);
        if (vpCreateMinMaxOctree(vpc, 0, 4) != VP_OK)
            return -1;
        vpRenderRawVolume(vpc);
    } else {
        int sx = 0, sy = 0, sz = 0;
        if (vpClassifyVolume(vpc) != VP_OK)
            return -1;
        vpRenderClassifiedVolume(vpc);
        vpGeti(vpc, VP_VIEW_X_SIZE, &sx);
        vpGeti(vpc, VP_VIEW_Y_SIZE, &sy);
        vpGeti(vpc, VP_VIEW_Z_SIZE, &sz);
        w->clbytes = (double)sx + sy + sz;
    }
    return 0;
}

static double volpack_frame(side_vp *w)
{
    double t0 = clk_mono_ms();
    if (w->octree)
        vpRenderRawVolume(w->vpc);
    else
        vpRenderClassifiedVolume(w->vpc);
    return clk_mono_ms() - t0;
}

static double volpack_tf(side_vp *w, int which)
{
    double t0 = clk_mono_ms();
    vpSetClassifierTable(w->vpc, 0, 1, vp_dens[which], sizeof vp_dens[0]);
    if (w->octree) {
        vpRenderRawVolume(w->vpc);
    } else {
        vpClassifyVolume(w->vpc);
        vpRenderClassifiedVolume(w->vpc);
    }
    return clk_mono_ms() - t0;
}

static void volpack_free(side_vp *w)
{
    if (w->vpc)
        vpDestroyContext(w->vpc);
    free(w->vox);
    free(w->out);
}
#endif

/* One configuration: ours and VolPack in turn (the order alternating),
 * medians of the times and of the per-turn ratios; then
 * the same for transfer-function changes (tf), after one untimed change
 * each (the first reclassification of a process pays page faults for
 * fresh memory). */
static result measure(const unsigned char *vol, const size_t dim[3],
                      int img, int mode, int rgb, int runs, int tf,
                      float *out, double *clbytes, double *vrender,
                      double *vtf)
{
    result r = { -1, -1, 0, 0, 0, 0 };
    side_ours o;
    double to[32], tv[32], q[32];
    int have_v = 0;
#ifdef HAVE_VOLPACK
    side_vp w;
    have_v = volpack_setup(&w, vol, dim, img, mode == 1, rgb) == 0;
    *clbytes = have_v ? w.clbytes : 0;
#else
    *clbytes = 0;
#endif
    *vrender = *vtf = -1;
    if (ours_setup(&o, vol, dim, img, mode, rgb, out, NULL, &r))
        goto done;
    for (int i = 0; i < runs; i++) {
        /* each side renders an untimed frame first, so that it is timed
         * with its own data in cache, not the other renderer's (as when a
         * renderer renders frame after frame) */
        int first_ours = i % 2 == 0;
        tv[i] = 0;
        if (first_ours) {
            ours_frame(&o);
            to[i] = ours_frame(&o);
        }
#ifdef HAVE_VOLPACK
        if (have_v) {
            volpack_frame(&w);
            tv[i] = volpack_frame(&w);
        }
#endif
        if (!first_ours) {
            ours_frame(&o);
            to[i] = ours_frame(&o);
        }
        q[i] = tv[i] > 0 ? to[i] / tv[i] : 0;
    }
    r.render = median(to, runs);
    r.ratio = median(q, runs);
    if (have_v)
        *vrender = median(tv, runs);
    if (getenv("BENCH_STATS")) {
        vp_stats st;
        vp_stats_get(o.ctx, &st);
        fprintf(stderr, "ours %s %d: classify %.2f shade %.2f composite "
                "%.2f warp %.2f ms, nonempty %zu\n",
                mode ? "octree" : "classified", img, st.classify_ms,
                st.shade_ms, st.composite_ms, st.warp_ms,
                st.nonempty_voxels);
    }
    for (int i = -1; tf && i < runs; i++) {
        int which = (i + 3) % 2;
        double a = ours_tf(&o, which), b = 0;
#ifdef HAVE_VOLPACK
        if (have_v)
            b = volpack_tf(&w, which);
#endif
        if (i < 0)
            continue;
        to[i] = a;
        tv[i] = b;
        q[i] = b > 0 ? a / b : 0;
    }
    if (tf) {
        r.tfchange = median(to, runs);
        r.tfratio = median(q, runs);
        if (have_v)
            *vtf = median(tv, runs);
    }
    vp_context_free(o.ctx);
done:
#ifdef HAVE_VOLPACK
    volpack_free(&w);
#endif
    return r;
}

/* The view of orbit frame k of n: our "rotate y 130 + 360 k / n, rotate
 * x -15" and the same for VolPack (conventions as in test_vpcompare.c). */
static void orbit_ours(vp_params *p, int k, int n)
{
    vp_view_identity(p->view);
    vp_view_rotate(p->view, 1, 130.0 + 360.0 * k / n);
    vp_view_rotate(p->view, 0, -15);
}

static double orbit_frame_ours(side_ours *o, int k, int n)
{
    double t0 = clk_mono_ms();
    orbit_ours(&o->p, k, n);
    vp_params_set(o->ctx, &o->p);
    ours_draw(o);
    return clk_mono_ms() - t0;
}

#ifdef HAVE_VOLPACK
static double vp_shade_ms;      /* VolPack's last vpShadeTable */

static double orbit_frame_vp(side_vp *w, int k, int n)
{
    double t0 = clk_mono_ms(), t1;
    vpCurrentMatrix(w->vpc, VP_MODEL);
    vpIdentityMatrix(w->vpc);
    vpRotate(w->vpc, VP_X_AXIS, -180);
    vpRotate(w->vpc, VP_X_AXIS, 15);
    vpRotate(w->vpc, VP_Y_AXIS, -(130.0 + 360.0 * k / n));
    t1 = clk_mono_ms();
    vpShadeTable(w->vpc);
    vp_shade_ms = clk_mono_ms() - t1;
    vpRenderClassifiedVolume(w->vpc);
    return clk_mono_ms() - t0;
}
#endif

/* Orbit rows: classified path, luminance (rgb 0) and coloured light. */
static void measure_orbit(const unsigned char *vol, const size_t dim[3],
                          int img, int rgb, int runs, int nv, float *out)
{
    int nf = runs * nv, have_v = 0, i;
    double *to = malloc((size_t)nf * sizeof *to);
    double *tv = malloc((size_t)nf * sizeof *tv);
    double *q = malloc((size_t)nf * sizeof *q);
    double *sho = malloc((size_t)nf * sizeof *sho);
    double *shv = malloc((size_t)nf * sizeof *shv);
    double mo, mv = -1, mq = 0;
    side_ours o;
    result r;
    vp_stats st;
#ifdef HAVE_VOLPACK
    side_vp w;
    have_v = volpack_setup(&w, vol, dim, img, 0, rgb) == 0;
#endif
    if (!to || !tv || !q || !sho || !shv || ours_setup(&o, vol, dim, img, 0, rgb, out, NULL,
                                                  &r))
        goto out_free;
    /* untimed orbit: every axis classified, caches warm */
    for (i = 0; i < nv; i++) {
        orbit_frame_ours(&o, i, nv);
#ifdef HAVE_VOLPACK
        if (have_v)
            orbit_frame_vp(&w, i, nv);
#endif
    }
    vp_stats_get(o.ctx, &st);
    for (i = 0; i < nf; i++) {
        int k = i % nv, first_ours = (i / nv + k) % 2 == 0;
        tv[i] = 0;
        if (first_ours)
            to[i] = orbit_frame_ours(&o, k, nv);
#ifdef HAVE_VOLPACK
        if (have_v)
            tv[i] = orbit_frame_vp(&w, k, nv);
#endif
        if (!first_ours)
            to[i] = orbit_frame_ours(&o, k, nv);
        vp_stats_get(o.ctx, &st);
        sho[i] = st.shade_ms;
        shv[i] = vp_shade_ms;
        q[i] = tv[i] > 0 ? to[i] / tv[i] : 0;
    }
    mo = median(to, nf);
    if (have_v) {
        mv = median(tv, nf);
        mq = median(q, nf);
    }
    printf("| %zux%zux%zu | %d | orbit%s | %.2f | %.2f | %.2f | %.3f | "
           "%.3f |\n", dim[0], dim[1], dim[2], img, rgb ? " RGB" : "", mo,
           mv, mq, median(sho, nf), have_v ? median(shv, nf) : -1.0);
    fflush(stdout);
    vp_context_free(o.ctx);
out_free:
#ifdef HAVE_VOLPACK
    volpack_free(&w);
#endif
    free(to);
    free(tv);
    free(q);
    free(sho);
    free(shv);
}

int main(int argc, char **argv)
{
    int orbit = 0;
    const char *memwho = NULL;
    const char *scales = "1 2", *imgs = "256 512 1024";
    int runs = 5, s, img, off, off2;
    size_t last_ne = 0;
    size_t bd[3] = { 128, 128, 84 }, n = 128 * 128 * 84;
    unsigned char *brain = malloc(n);
    FILE *f = fopen(BRAIN, "rb");
    for (int i = 1; i + 1 < argc; i += 2) {
        if (!strcmp(argv[i], "-s")) scales = argv[i + 1];
        else if (!strcmp(argv[i], "-i")) imgs = argv[i + 1];
        else if (!strcmp(argv[i], "-r")) runs = atoi(argv[i + 1]);
        else if (!strcmp(argv[i], "-O")) orbit = atoi(argv[i + 1]);
        else if (!strcmp(argv[i], "-m")) memwho = argv[i + 1];
    }
    if (runs < 1) runs = 1;
    if (runs > 31) runs = 31;
    if (!f || fseek(f, 62, SEEK_SET) || fread(brain, 1, n, f) != n) {
        fprintf(stderr, "bench_vp: cannot read '%s'\n", BRAIN);
        return 1;
    }
    fclose(f);
    if (memwho) {
        /* before the warm-up below, which runs both renderers at once:
         * the peak must be that of one renderer doing the job */
        size_t dim[3] = { bd[0] * (size_t)atoi(scales), bd[1] *
                          (size_t)atoi(scales), bd[2] * (size_t)atoi(scales) };
        unsigned char *vol = brain;
        /* ours: the frame as vprender keeps it, in 8 bits (VolPack's is
         * 8-bit grey) */
        unsigned char *out8 = malloc((size_t)512 * 512 * 3);
        struct rusage ru;
        char err[256];
        result r;
        side_ours o;
        if (dim[0] != bd[0]) {
            vol = malloc(dim[0] * dim[1] * dim[2]);
            if (!vol || vp_volume_resample(vol, dim, brain, bd, VP_TYPE_UINT8,
                                           err, sizeof err)) {
                fprintf(stderr, "bench_vp: resample: %s\n", err);
                return 1;
            }
            free(brain);
        }
        if (!strcmp(memwho, "ours")) {
            if (!out8 || ours_setup(&o, vol, dim, 512, 0, 0, NULL, out8, &r))
                return 1;
            for (int k = 0; k < 4; k++)     /* every axis built */
                orbit_frame_ours(&o, k, 4);
        } else {
#ifdef HAVE_VOLPACK
            side_vp w;
            if (volpack_setup(&w, vol, dim, 512, 0, 0))
                return 1;
#else
            return 1;
#endif
        }
        getrusage(RUSAGE_SELF, &ru);
        printf("%.0f %zu\n", (double)ru.ru_maxrss * 1024.0,
               dim[0] * dim[1] * dim[2]);
        return 0;
    }
    {
        /* warm-up, not printed: the process's first reclassifications
         * (ours and VolPack's) pay page faults for fresh memory */
        double c1, c2, c3;
        float *w = malloc((size_t)256 * 256 * 4 * sizeof(float));
        if (w)
            measure(brain, bd, 256, 0, 0, 2, 1, w, &c1, &c2, &c3);
        free(w);
    }
    if (orbit > 0) {
        printf("| volume | image | path | ours ms | VolPack ms | ratio | "
               "our shading tables ms | VolPack's vpShadeTable ms |\n"
               "|---|---|---|---|---|---|---|---|\n");
    } else {
        printf("| volume | image | path | ours ms | VolPack ms | ratio | "
               "TF change ours ms | TF change VolPack ms | TF ratio | "
               "B/voxel/axis ours | B/voxel/axis VolPack |\n");
        printf("|---|---|---|---|---|---|---|---|---|---|---|\n");
    }
    for (const char *sp = scales; sscanf(sp, "%d%n", &s, &off) == 1;
         sp += off) {
        size_t dim[3] = { bd[0] * s, bd[1] * s, bd[2] * s };
        unsigned char *vol = brain;
        char err[256];
        if (s != 1) {
            vol = malloc(dim[0] * dim[1] * dim[2]);
            if (!vol || vp_volume_resample(vol, dim, brain, bd, VP_TYPE_UINT8,
                                           err, sizeof err)) {
                fprintf(stderr, "bench_vp: resample: %s\n", err);
                return 1;
            }
        }
        for (const char *ip = imgs; sscanf(ip, "%d%n", &img, &off2) == 1;
             ip += off2) {
            float *out = malloc((size_t)img * img * 4 * sizeof(float));
            if (orbit > 0) {
                measure_orbit(vol, dim, img, 0, runs, orbit, out);
                measure_orbit(vol, dim, img, 1, runs, orbit, out);
                free(out);
                continue;
            }
            /* rows: classified, octree, classified RGB (no TF change) */
            for (int row = 0; row < 3; row++) {
                int mode = row == 1, rgb = row == 2;
                double clb, vr, vt;
                result o = measure(vol, dim, img, mode, rgb, runs, !rgb, out,
                                   &clb, &vr, &vt);
                char tfo[32] = "-", tfv[32] = "-", tfq[32] = "-";
                if (!rgb) {
                    snprintf(tfo, sizeof tfo, "%.1f", o.tfchange);
                    snprintf(tfv, sizeof tfv, "%.1f", vt);
                    snprintf(tfq, sizeof tfq, "%.2f", o.tfratio);
                }
                if (row == 0)
                    last_ne = o.nonempty;
                if (mode == 0)
                    printf("| %zux%zux%zu | %d | %s | %.2f | %.2f | %.2f | "
                           "%s | %s | %s | %.1f | %.1f |\n", dim[0], dim[1],
                           dim[2], img, rgb ? "classified RGB" : "classified",
                           o.render, vr, o.ratio, tfo, tfv, tfq, o.bpv,
                           last_ne ? clb / 3.0 / (double)last_ne : 0);
                else
                    printf("| %zux%zux%zu | %d | %s | %.2f | %.2f | %.2f | "
                           "%s | %s | %s | - | - |\n", dim[0], dim[1],
                           dim[2], img, "octree", o.render, vr, o.ratio, tfo,
                           tfv, tfq);
                fflush(stdout);
            }
            free(out);
        }
        if (vol != brain)
            free(vol);
    }
    free(brain);
    return 0;
}
