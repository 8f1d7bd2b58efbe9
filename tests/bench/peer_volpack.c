/*
 * peer_volpack.c: the accuracy plot's VolPack point.  Renders VolPack's
 * brainsmall.den with the settings of its rendervolume example (the
 * "brain" scene of `make accuracy`: density ramp 0:0 24:1 255:1, gradient
 * ramp 0:0 5:0 20:1 221:1, min voxel opacity 0.05, max ray opacity 0.95,
 * Phong 0.18 0.35 0.39 10, light toward (0.3, 0.3, 1), depth cue 1.4 1.5,
 * rotate y 130, x -15) through VolPack 1.0b3 (Debian's libvolpack1-dev),
 * at 256x256, grey.
 *
 *   peer_volpack BRAIN.den OUT.png REPEAT
 *
 * prints "ms M classify_ms C": the median time of vpRenderClassifiedVolume
 * over REPEAT frames after one untimed frame, and of the classification
 * (vpVolumeNormals + vpClassifyVolume, once).  The view and light
 * conventions are those worked out in tests/unit/test_vpcompare.c: our
 * V = Rx(-15) Ry(130) is VolPack's vpRotate(X, -180), vpRotate(X, 15),
 * vpRotate(Y, -130); our light (lx, ly, lz) is VolPack's (-lx, ly, lz).
 * VolPack's image sits a fraction of a pixel off ours; the caller
 * registers it (accuracy --png-error-reg).
 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#ifdef HAVE_VOLPACK
#include <volpack.h>
#endif

#include "clock.h"
#include "png_out.h"

#define NX 128
#define NY 128
#define NZ 84
#define IMG 256

static int cmp_d(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return x < y ? -1 : x > y;
}

#ifdef HAVE_VOLPACK
typedef struct {
    short normal;
    unsigned char density;
    unsigned char gradient;
} vvox;

int main(int argc, char **argv)
{
    size_t n = (size_t)NX * NY * NZ;
    unsigned char *raw = malloc(n), *img = malloc(IMG * IMG);
    float *out = malloc(IMG * IMG * sizeof(float));
    vvox *vox = malloc(n * sizeof *vox), dummy;
    float dens[256], grad[VP_GRAD_MAX + 1], shade[VP_NORM_MAX + 1];
    int dx[3] = { 0, 24, 255 }, gx[4] = { 0, 5, 20, 221 };
    float dy[3] = { 0, 1, 1 }, gy[4] = { 0, 0, 1, 1 };
    int rep = argc > 3 ? atoi(argv[3]) : 5, rc = 1;
    double *t = NULL, t0, cms;
    char err[512];
    vpContext *vpc;
    FILE *f;

    if (argc != 4 || rep < 1) {
        fprintf(stderr, "usage: peer_volpack BRAIN.den OUT.png REPEAT\n");
        return 2;
    }
    t = malloc((size_t)rep * sizeof *t);
    if (!raw || !img || !out || !vox || !t) {
        fprintf(stderr, "peer_volpack: error: out of memory\n");
        return 1;
    }
    /* brainsmall.den: a 62-byte header, then 128x128x84 bytes */
    f = fopen(argv[1], "rb");
    if (!f || fseek(f, 62, SEEK_SET) != 0 || fread(raw, 1, n, f) != n) {
        fprintf(stderr, "peer_volpack: error: cannot read '%s' (expected "
                "VolPack's brainsmall.den, %dx%dx%d)\n", argv[1], NX, NY, NZ);
        if (f)
            fclose(f);
        return 1;
    }
    fclose(f);
    (void)dummy;
    vpc = vpCreateContext();
    vpSetVolumeSize(vpc, NX, NY, NZ);
    vpSetVoxelSize(vpc, sizeof(vvox), 3, 2, 2);
    vpSetVoxelField(vpc, 0, sizeof(short),
                    (int)((char *)&dummy.normal - (char *)&dummy),
                    VP_NORM_MAX);
    vpSetVoxelField(vpc, 1, 1, (int)((char *)&dummy.density - (char *)&dummy),
                    255);
    vpSetVoxelField(vpc, 2, 1,
                    (int)((char *)&dummy.gradient - (char *)&dummy),
                    VP_GRAD_MAX);
    vpSetRawVoxels(vpc, vox, (int)(n * sizeof *vox), sizeof(vvox),
                   NX * sizeof(vvox), NX * NY * sizeof(vvox));
    vpRamp(dens, sizeof(float), 3, dx, dy);
    vpRamp(grad, sizeof(float), 4, gx, gy);
    vpSetClassifierTable(vpc, 0, 1, dens, sizeof dens);
    vpSetClassifierTable(vpc, 1, 2, grad, sizeof grad);
    vpSetd(vpc, VP_MIN_VOXEL_OPACITY, 0.05);
    vpSetd(vpc, VP_MAX_RAY_OPACITY, 0.95);
    t0 = clk_mono_ms();
    if (vpVolumeNormals(vpc, raw, (int)n, 1, 2, 0) != VP_OK ||
        vpClassifyVolume(vpc) != VP_OK)
        goto out_fail;
    cms = clk_mono_ms() - t0;
    vpSetLookupShader(vpc, 1, 1, 0, shade, (int)sizeof shade, 0, NULL, 0);
    vpSetMaterial(vpc, VP_MATERIAL0, VP_AMBIENT, VP_BOTH_SIDES, 0.18, 0.18,
                  0.18);
    vpSetMaterial(vpc, VP_MATERIAL0, VP_DIFFUSE, VP_BOTH_SIDES, 0.35, 0.35,
                  0.35);
    vpSetMaterial(vpc, VP_MATERIAL0, VP_SPECULAR, VP_BOTH_SIDES, 0.39, 0.39,
                  0.39);
    vpSetMaterial(vpc, VP_MATERIAL0, VP_SHINYNESS, VP_BOTH_SIDES, 10.0, 0, 0);
    vpSetLight(vpc, VP_LIGHT0, VP_DIRECTION, -0.3, 0.3, 1.0);
    vpSetLight(vpc, VP_LIGHT0, VP_COLOR, 1.0, 1.0, 1.0);
    vpEnable(vpc, VP_LIGHT0, 1);
    vpSetDepthCueing(vpc, 1.4, 1.5);
    vpEnable(vpc, VP_DEPTH_CUE, 1);
    vpCurrentMatrix(vpc, VP_MODEL);
    vpIdentityMatrix(vpc);
    vpRotate(vpc, VP_X_AXIS, -180.0);
    vpRotate(vpc, VP_X_AXIS, 15.0);
    vpRotate(vpc, VP_Y_AXIS, -130.0);
    vpSetImage(vpc, img, IMG, IMG, IMG, VP_LUMINANCE);
    if (vpShadeTable(vpc) != VP_OK ||
        vpRenderClassifiedVolume(vpc) != VP_OK)
        goto out_fail;
    for (int r = 0; r < rep; r++) {
        t0 = clk_mono_ms();
        if (vpRenderClassifiedVolume(vpc) != VP_OK)
            goto out_fail;
        t[r] = clk_mono_ms() - t0;
    }
    qsort(t, (size_t)rep, sizeof *t, cmp_d);
    /* VolPack's rows run bottom first here (test_vpcompare's Rx(180)
     * turns the view, not the rows): the image is written as it is */
    for (size_t i = 0; i < (size_t)IMG * IMG; i++)
        out[i] = img[i] / 255.0f;
    if (png_out_write_grey(argv[2], IMG, IMG, out, err, sizeof err) < 0) {
        fprintf(stderr, "peer_volpack: error: %s\n", err);
        goto out_free;
    }
    printf("ms %.3f classify_ms %.3f\n", t[rep / 2], cms);
    rc = 0;
    goto out_free;
out_fail:
    fprintf(stderr, "peer_volpack: error: VolPack: %s\n",
            vpGetErrorString(vpGetError(vpc)));
out_free:
    vpDestroyContext(vpc);
    free(raw);
    free(img);
    free(out);
    free(vox);
    free(t);
    return rc;
}
#else
int main(void)
{
    (void)now_ms;
    (void)cmp_d;
    fprintf(stderr, "peer_volpack: built without VolPack (libvolpack1-dev)\n");
    return 77;
}
#endif
