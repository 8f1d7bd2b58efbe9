/*
 * bench_vp.c: our shear-warp renderer against VolPack 1.0b3 in the same
 * run, on brainsmall.den and its 2x and 4x trilinear upsamplings, at
 * several image sizes, classified and octree paths, plus the cost of a
 * transfer-function change (reclassify + render) and the bytes per
 * nonempty voxel of the classified volume.  Median ms of several runs,
 * single-threaded.  Prints a Markdown table on stdout.
 *
 *   bench_vp [-s "1 2 4"] [-i "256 512 1024"] [-r RUNS]
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "vp.h"
#include "vptest.h"
#ifdef HAVE_VOLPACK
#include <volpack.h>
#endif

#define BRAIN "/usr/share/doc/libvolpack1-dev/examples/brainsmall.den"

static double now_ms(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec * 1e3 + ts.tv_nsec * 1e-6;
}

static int cmpd(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return x < y ? -1 : x > y;
}

static double median(double *v, int n)
{
    qsort(v, (size_t)n, sizeof *v, cmpd);
    return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

static void params_of(vp_params *p, int img, int mode, int tfalt)
{
    vptest_rendervolume(p);
    if (tfalt)      /* the transfer-function change: a second ramp */
        p->opacity_scalar.x[1] = 40.0f;
    p->width = p->height = img;
    p->mode = mode;
}

typedef struct result {
    double render, tfchange, bpv;
    size_t nonempty;        /* ours: voxels above min opacity */
    double clbytes;         /* VolPack: classified bytes, 3 axes */
} result;

static result ours(const unsigned char *vol, const size_t dim[3], int img,
                   int mode, int runs, float *out)
{
    vp_context *ctx = vp_context_new();
    vp_brick b;
    vp_params p;
    vp_stats st;
    double t[32];
    result r = { -1, -1, 0, 0, 0 };
    memset(&b, 0, sizeof b);
    for (int d = 0; d < 3; d++)
        b.dim[d] = b.hi[d] = b.ghi[d] = dim[d];
    params_of(&p, img, mode, 0);
    if (vp_volume_set(ctx, &b, VP_TYPE_UINT8, vol) || vp_params_set(ctx, &p)
        || vp_render(ctx, out)) {
        fprintf(stderr, "bench_vp: %s\n", vp_error(ctx));
        vp_context_free(ctx);
        return r;
    }
    vp_stats_get(ctx, &st);
    r.bpv = st.bytes_per_voxel;
    r.nonempty = st.nonempty_voxels;
    for (int i = 0; i < runs; i++) {
        double t0 = now_ms();
        vp_render(ctx, out);
        t[i] = now_ms() - t0;
    }
    r.render = median(t, runs);
    vp_stats_get(ctx, &st);
    if (getenv("BENCH_STATS"))
        fprintf(stderr, "ours %s %d: classify %.2f shade %.2f composite "
                "%.2f warp %.2f ms, nonempty %zu\n",
                mode ? "octree" : "classified", img, st.classify_ms,
                st.shade_ms, st.composite_ms, st.warp_ms,
                st.nonempty_voxels);
    for (int i = 0; i < runs; i++) {
        double t0 = now_ms();
        params_of(&p, img, mode, (i + 1) % 2);
        vp_params_set(ctx, &p);
        vp_render(ctx, out);
        t[i] = now_ms() - t0;
    }
    r.tfchange = median(t, runs);
    vp_context_free(ctx);
    return r;
}

#ifdef HAVE_VOLPACK
typedef struct { short n; unsigned char d, g; } vvox;

static result volpack(const unsigned char *vol, const size_t dim[3], int img,
                      int octree, int runs)
{
    vpContext *vpc = vpCreateContext();
    size_t n = dim[0] * dim[1] * dim[2];
    vvox *vox = malloc(n * sizeof *vox);
    unsigned char *out = malloc((size_t)img * img);
    static float dens[2][256], grad[VP_GRAD_MAX + 1], shade[VP_NORM_MAX + 1];
    int dx0[3] = { 0, 24, 255 }, dx1[3] = { 0, 40, 255 };
    int gx[4] = { 0, 5, 20, 221 };
    float dy[3] = { 0, 1, 1 }, gy[4] = { 0, 0, 1, 1 };
    double t[32];
    result r = { -1, -1, 0, 0, 0 };
    vpSetVolumeSize(vpc, (int)dim[0], (int)dim[1], (int)dim[2]);
    vpSetVoxelSize(vpc, sizeof(vvox), 3, 2, 2);
    vpSetVoxelField(vpc, 0, 2, 0, VP_NORM_MAX);
    vpSetVoxelField(vpc, 1, 1, 2, 255);
    vpSetVoxelField(vpc, 2, 1, 3, VP_GRAD_MAX);
    vpSetRawVoxels(vpc, vox, (int)(n * sizeof *vox), sizeof(vvox),
                   (int)(dim[0] * sizeof(vvox)),
                   (int)(dim[0] * dim[1] * sizeof(vvox)));
    vpVolumeNormals(vpc, (unsigned char *)vol, (int)n, 1, 2, 0);
    vpRamp(dens[0], sizeof(float), 3, dx0, dy);
    vpRamp(dens[1], sizeof(float), 3, dx1, dy);
    vpRamp(grad, sizeof(float), 4, gx, gy);
    vpSetClassifierTable(vpc, 0, 1, dens[0], sizeof dens[0]);
    vpSetClassifierTable(vpc, 1, 2, grad, sizeof grad);
    vpSetd(vpc, VP_MIN_VOXEL_OPACITY, 0.05);
    vpSetd(vpc, VP_MAX_RAY_OPACITY, 0.95);
    vpSetLookupShader(vpc, 1, 1, 0, shade, sizeof shade, 0, NULL, 0);
    vpSetMaterial(vpc, VP_MATERIAL0, VP_AMBIENT, VP_BOTH_SIDES, .18, .18, .18);
    vpSetMaterial(vpc, VP_MATERIAL0, VP_DIFFUSE, VP_BOTH_SIDES, .35, .35, .35);
    vpSetMaterial(vpc, VP_MATERIAL0, VP_SPECULAR, VP_BOTH_SIDES,
                  .39, .39, .39);
    vpSetMaterial(vpc, VP_MATERIAL0, VP_SHINYNESS, VP_BOTH_SIDES, 10, 0, 0);
    vpSetLight(vpc, VP_LIGHT0, VP_DIRECTION, -.3, .3, 1);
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
    vpSetImage(vpc, out, img, img, img, VP_LUMINANCE);
    vpShadeTable(vpc);
    if (octree) {
        vpMinMaxOctreeThreshold(vpc, 0, 4);
        vpMinMaxOctreeThreshold(vpc, 1, 4);
        if (vpCreateMinMaxOctree(vpc, 0, 4) != VP_OK)
            goto out;
        vpRenderRawVolume(vpc);
    } else {
        int sx = 0, sy = 0, sz = 0;
        if (vpClassifyVolume(vpc) != VP_OK)
            goto out;
        vpRenderClassifiedVolume(vpc);
        vpGeti(vpc, VP_VIEW_X_SIZE, &sx);
        vpGeti(vpc, VP_VIEW_Y_SIZE, &sy);
        vpGeti(vpc, VP_VIEW_Z_SIZE, &sz);
        r.clbytes = (double)sx + sy + sz;
    }
    for (int i = 0; i < runs; i++) {
        double t0 = now_ms();
        if (octree)
            vpRenderRawVolume(vpc);
        else
            vpRenderClassifiedVolume(vpc);
        t[i] = now_ms() - t0;
    }
    r.render = median(t, runs);
    for (int i = 0; i < runs; i++) {
        double t0 = now_ms();
        vpSetClassifierTable(vpc, 0, 1, dens[(i + 1) % 2], sizeof dens[0]);
        if (octree) {
            vpRenderRawVolume(vpc);
        } else {
            vpClassifyVolume(vpc);
            vpRenderClassifiedVolume(vpc);
        }
        t[i] = now_ms() - t0;
    }
    r.tfchange = median(t, runs);
out:
    vpDestroyContext(vpc);
    free(vox);
    free(out);
    return r;
}
#endif

int main(int argc, char **argv)
{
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
    }
    if (runs < 1) runs = 1;
    if (runs > 31) runs = 31;
    if (!f || fseek(f, 62, SEEK_SET) || fread(brain, 1, n, f) != n) {
        fprintf(stderr, "bench_vp: cannot read '%s'\n", BRAIN);
        return 1;
    }
    fclose(f);
    printf("| volume | image | path | ours ms | VolPack ms | ratio | "
           "TF change ours ms | TF change VolPack ms | B/voxel/axis ours "
           "| B/voxel/axis VolPack |\n");
    printf("|---|---|---|---|---|---|---|---|---|---|\n");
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
            for (int mode = 0; mode < 2; mode++) {
                result o = ours(vol, dim, img, mode, runs, out);
                result v = { -1, -1, 0, 0, 0 };
#ifdef HAVE_VOLPACK
                v = volpack(vol, dim, img, mode == 1, runs);
#endif
                if (mode == 0)
                    last_ne = o.nonempty;
                if (mode == 0)
                    printf("| %zux%zux%zu | %d | %s | %.2f | %.2f | %.2f | "
                           "%.1f | %.1f | %.1f | %.1f |\n", dim[0], dim[1],
                           dim[2], img, "classified", o.render, v.render,
                           v.render > 0 ? o.render / v.render : 0,
                           o.tfchange, v.tfchange, o.bpv,
                           last_ne ? v.clbytes / 3.0 / (double)last_ne : 0);
                else
                    printf("| %zux%zux%zu | %d | %s | %.2f | %.2f | %.2f | "
                           "%.1f | %.1f | - | - |\n", dim[0], dim[1], dim[2],
                           img, "octree", o.render, v.render,
                           v.render > 0 ? o.render / v.render : 0,
                           o.tfchange, v.tfchange);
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
