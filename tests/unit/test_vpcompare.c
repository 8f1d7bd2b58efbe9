/*
 * test_vpcompare.c: agreement of our shear-warp renderer (volpack/) with
 * VolPack 1.0b3 (Debian's libvolpack1-dev, linked only by tests) on the
 * brainsmall.den MRI head with the settings of VolPack's rendervolume
 * example, plus a second view and an RGB (colour ramp) scene, and the
 * README's scene for the head, read from README.md by the scene parser,
 * against VolPack given rendervolume's own calls (so a change of the
 * README's scene that breaks the conversion rule fails here).
 *
 * How VolPack is driven to show OUR view (worked out by experiment with
 * three blobs at distinct (x, y, z), depth cueing telling near from far):
 *  - our scene "rotate y 130, rotate x -15" rotates the object about y,
 *    then about x: view V = Rx(-15) Ry(130) (right-handed, eye +z toward
 *    the viewer, image rows top first).
 *  - VolPack's vpRotate(axis, d) post-multiplies the standard rotation
 *    by -d (its matrices, as printed in vpRotate(3), act on column
 *    vectors), and VolPack's image equals ours for the model matrix
 *    Rx(180) V (it looks at the volume from the other side, rows bottom
 *    first).  So our V = Rn ... R1 is VolPack's vpRotate(X, -180), then
 *    vpRotate(axis_i, -deg_i) for i = n .. 1: for the rendervolume view,
 *    vpRotate(X, -180), vpRotate(X, 15), vpRotate(Y, -130).
 *  - lights: our light toward (lx, ly, lz) in eye space is VolPack's
 *    vpSetLight direction (-lx, ly, lz) with an identity model matrix
 *    (VolPack's vector points from the light, in its world space).
 *  - depth cueing: ours uses depth = 0.5 - eye z (0 at the front of the
 *    unit world cube); that matches VolPack's fog factor on brainsmall.
 *  - registration: VolPack's warp puts its image a view-dependent
 *    fraction of a pixel (here up to 1.25 pixels) away from ours, so the
 *    test searches our image-plane shift on a 1/4-pixel grid (tx, ty) and
 *    compares at the best one; the shift found is printed.
 * Knobs for experiments: VPCOMPARE_DUMP=DIR writes both images (PGM/PPM);
 * VPCOMPARE_ROT="y 130 x -15" replaces scene 0's rotations (both
 * renderers), VPCOMPARE_OROT those of ours only, VPCOMPARE_VPRAW passes
 * the rotations to VolPack unconverted; VPCOMPARE_FLAT (no shading),
 * VPCOMPARE_NODC (no depth cue), VPCOMPARE_LIGHT="x y z" (ours),
 * VPCOMPARE_DXYZ="dx dy dz" (object shift, voxels), VPCOMPARE_SYNTH
 * (three blobs instead of the head).
 *
 * What differs from VolPack, and why (so the images agree to ~35-40 dB,
 * not exactly):
 *  - normals: VolPack's 13-bit normal code vs our 14-bit octahedral code;
 *    shading tables evaluated at slightly different normals.
 *  - opacity and colour: VolPack stores 8-bit opacities and 8-bit pixels
 *    during compositing; we keep opacity to 1/65535 and composite in float.
 *  - opacity correction: we correct every sample for the sample spacing
 *    (1 - (1 - a)^spacing) with float precision; VolPack uses a table.
 *  - depth cueing: VolPack quantises depth to 1/255 per table entry; we
 *    evaluate the exponential per sample.
 *  - gradients at the volume faces: one-sided differences here.
 *  - the warp: both bilinear, but VolPack's image origin differs from
 *    ours by a view-dependent fraction of a pixel (registered above).
 *  - RGB: VolPack has no colour ramp; the scene's 3-point ramp is given
 *    to VolPack as 3 materials whose diffuse colours are the ramp
 *    colours, weighted by the density (the same piecewise-linear blend).
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "scene.h"
#include "tap.h"
#include "vp.h"
#include "vptest.h"

/* rotate about axis 'x', 'y' or 'z' (m = R * m) */
#define rot_mul(m, axis, deg) vp_view_rotate((m), (axis) - 'x', (deg))

#ifdef HAVE_VOLPACK
#include <volpack.h>
#endif

#define BRAIN "/usr/share/doc/libvolpack1-dev/examples/brainsmall.den"
#define NX 128
#define NY 128
#define NZ 84
#define IMG 256

static unsigned char *load_brain(void)
{
    FILE *f = fopen(BRAIN, "rb");
    unsigned char *v;
    size_t n = (size_t)NX * NY * NZ;
    if (!f)
        return NULL;
    v = malloc(n);
    if (!v || fseek(f, 62, SEEK_SET) != 0 || fread(v, 1, n, f) != n) {
        free(v);
        fclose(f);
        return NULL;
    }
    fclose(f);
    return v;
}

/* one scene: rotations applied to the object in order */
typedef struct scene_def {
    int nrot;
    char axis[4];
    double deg[4];
    int rgb;            /* colour ramp instead of grey */
    int depthcue;
    int readme;         /* VolPack gets rendervolume.c's own calls, we get
                           the README scene (the rule converts them) */
} scene_def;

static const float ramp_col[3][4] = {
    /* scalar, r, g, b */
    { 0, 1.0f, 0.3f, 0.2f },
    { 128, 1.0f, 0.9f, 0.6f },
    { 255, 0.4f, 0.6f, 1.0f }
};

static double g_shift[2];

/* The README's scene for VolPack's head, as the scene parser reads it
 * from README.md (the indented block from its 'volume' line to its
 * 'render' line): so the test follows what the README says. */
static vp_params g_readme;
#define README_VOLUME "    volume " BRAIN

static int readme_scene(vp_params *out, char *why, size_t len)
{
    FILE *f = fopen("README.md", "r");
    char line[1024];
    int lineno = 0, in = 0, rc = -1;
    scene S;
    scene_init(&S);
    snprintf(why, len, "README.md: no line '%s'", README_VOLUME);
    while (f && rc && fgets(line, sizeof line, f)) {
        lineno++;
        line[strcspn(line, "\n")] = 0;
        if (!in && strcmp(line, README_VOLUME) != 0)
            continue;
        if (strncmp(line, "    ", 4) != 0) {
            snprintf(why, len, "README.md:%d: the scene ends before its "
                     "'render' line", lineno);
            break;
        }
        in = 1;
        switch (scene_feed(&S, "README.md", lineno, line + 4)) {
        case SCENE_NONE:
            break;
        case SCENE_RENDER:
            *out = S.p;
            rc = 0;
            break;
        default:
            snprintf(why, len, "%s", S.err);
            goto done;
        }
    }
done:
    if (f)
        fclose(f);
    else
        snprintf(why, len, "README.md: cannot open it (run from the top "
                 "of the tree)");
    return rc;
}

static void our_params(vp_params *p, const scene_def *sd)
{
    if (sd->readme) {
        /* the README's scene as written, at the test's image size and
         * shifted for the registration */
        *p = g_readme;
        p->width = p->height = IMG;
        p->tx = g_shift[0] / IMG;
        p->ty = g_shift[1] / IMG;
        return;
    }
    vptest_rendervolume(p);
    vp_view_identity(p->view);     /* the scene's rotations follow */
    if (getenv("VPCOMPARE_LIGHT"))
        sscanf(getenv("VPCOMPARE_LIGHT"), "%f %f %f", &p->lights[0].dir[0],
               &p->lights[0].dir[1], &p->lights[0].dir[2]);
    p->depthcue = sd->depthcue;
    p->dc_front = 1.4f;
    p->dc_density = 1.5f;
    p->width = p->height = IMG;
    if (sd->rgb) {
        p->color.n = 3;
        for (int i = 0; i < 3; i++) {
            p->color.x[i] = ramp_col[i][0];
            for (int c = 0; c < 3; c++)
                p->color.rgb[i][c] = ramp_col[i][c + 1];
        }
    }
    /* sub-pixel registration shift, pixels (see main) */
    p->tx = g_shift[0] / IMG;
    p->ty = g_shift[1] / IMG;
    {
        /* shift the object by (dx, dy, dz) voxels (see the top) */
        double dv[3] = { 0, 0, 0 };
        if (getenv("VPCOMPARE_DXYZ"))
            sscanf(getenv("VPCOMPARE_DXYZ"), "%lf %lf %lf", &dv[0], &dv[1],
                   &dv[2]);
        p->view[3] += dv[0] / NX;
        p->view[7] += dv[1] / NX;
        p->view[11] += dv[2] / NX;
    }
    if (getenv("VPCOMPARE_OROT")) {
        char a[4][8];
        double d[4];
        int k = sscanf(getenv("VPCOMPARE_OROT"), "%7s %lf %7s %lf %7s %lf",
                       a[0], &d[0], a[1], &d[1], a[2], &d[2]);
        for (int r = 0; r < k / 2; r++)
            rot_mul(p->view, a[r][0], d[r]);
        return;
    }
    for (int r = 0; r < sd->nrot; r++)
        rot_mul(p->view, sd->axis[r], sd->deg[r]);
}

/* our render, as 8-bit channels (nch 1: luminance = red channel) */
static int our_render(const unsigned char *vol, const scene_def *sd,
                      int mode, unsigned char *out, int nch)
{
    /* one context reused across calls: a shift only changes the view,
     * which keeps the classified volume */
    static vp_context *ctx;
    static const unsigned char *ctx_vol;
    vp_brick b;
    vp_params p;
    float *img = malloc((size_t)IMG * IMG * 4 * sizeof(float));
    int rc = 0;
    if (!ctx)
        ctx = vp_context_new();
    memset(&b, 0, sizeof b);
    b.dim[0] = b.hi[0] = b.ghi[0] = NX;
    b.dim[1] = b.hi[1] = b.ghi[1] = NY;
    b.dim[2] = b.hi[2] = b.ghi[2] = NZ;
    our_params(&p, sd);
    p.mode = mode;
    if (getenv("VPCOMPARE_FLAT"))
        p.shading = 0;
    if (ctx_vol != vol)
        rc = vp_volume_set(ctx, &b, VP_TYPE_UINT8, vol);
    ctx_vol = rc ? NULL : vol;
    if (!rc)
        rc = vp_params_set(ctx, &p);
    if (!rc)
        rc = vp_render(ctx, img);
    if (rc)
        tap_diag("our render failed: %s", vp_error(ctx));
    for (int i = 0; !rc && i < IMG * IMG; i++)
        for (int c = 0; c < nch; c++) {
            float v = img[i * 4 + c] * 255.0f;
            out[i * nch + c] =
                (unsigned char)(v < 0 ? 0 : v > 255 ? 255 : v + 0.5f);
        }
    free(img);
    return rc;
}

static double psnr(const unsigned char *a, const unsigned char *b, size_t n)
{
    double se = 0;
    for (size_t i = 0; i < n; i++) {
        double d = (double)a[i] - b[i];
        se += d * d;
    }
    if (se == 0)
        return 99.0;
    return 10.0 * log10(255.0 * 255.0 / (se / n));
}

static void dump_pgm(const char *path, const unsigned char *img, int nch)
{
    FILE *f = fopen(path, "wb");
    if (!f)
        return;
    fprintf(f, "%s\n%d %d\n255\n", nch == 1 ? "P5" : "P6", IMG, IMG);
    fwrite(img, (size_t)nch, (size_t)IMG * IMG, f);
    fclose(f);
}

#ifdef HAVE_VOLPACK
typedef struct {
    short normal;
    unsigned char density;
    unsigned char gradient;
} vvox;

static int volpack_render(const unsigned char *vol, const scene_def *sd,
                          unsigned char *out, int nch)
{
    vpContext *vpc = vpCreateContext();
    size_t n = (size_t)NX * NY * NZ;
    vvox *vox = malloc(n * sizeof *vox), dummy;
    float dens[256], grad[VP_GRAD_MAX + 1];
    float shade[(VP_NORM_MAX + 1) * 3], wtab[256 * 3];
    int dx[3] = { 0, 24, 255 }, gx[4] = { 0, 5, 20, 221 };
    float dy[3] = { 0, 1, 1 }, gy[4] = { 0, 0, 1, 1 };
    int rc = 0;
    (void)dummy;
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
    if (vpVolumeNormals(vpc, (unsigned char *)vol, (int)n, 1, 2, 0) != VP_OK)
        rc = -1;
    vpRamp(dens, sizeof(float), 3, dx, dy);
    vpRamp(grad, sizeof(float), 4, gx, gy);
    vpSetClassifierTable(vpc, 0, 1, dens, sizeof dens);
    vpSetClassifierTable(vpc, 1, 2, grad, sizeof grad);
    vpSetd(vpc, VP_MIN_VOXEL_OPACITY, 0.05);
    vpSetd(vpc, VP_MAX_RAY_OPACITY, 0.95);
    if (!rc && vpClassifyVolume(vpc) != VP_OK)
        rc = -2;
    if (nch == 1) {
        vpSetLookupShader(vpc, 1, 1, 0, shade,
                          (int)((VP_NORM_MAX + 1) * sizeof(float)), 0, NULL,
                          0);
    } else {
        /* the colour ramp as VolPack's materials: 3 materials (the ramp
         * points), weights by the density, so that colour = sum of
         * material colours weighted by the ramp's interpolation */
        static float mshade[(VP_NORM_MAX + 1) * 3 * 3];
        for (int v = 0; v < 256; v++) {
            float w0 = 0, w1 = 0, w2 = 0;
            if (v <= 128) {
                w1 = v / 128.0f;
                w0 = 1 - w1;
            } else {
                w2 = (v - 128) / 127.0f;
                w1 = 1 - w2;
            }
            wtab[v * 3 + 0] = w0;
            wtab[v * 3 + 1] = w1;
            wtab[v * 3 + 2] = w2;
        }
        vpSetLookupShader(vpc, 3, 3, 0, mshade, (int)sizeof mshade, 1, wtab,
                          (int)sizeof wtab);
    }
    for (int m = 0; m < (nch == 1 ? 1 : 3); m++) {
        double r = nch == 1 ? 1 : ramp_col[m][1];
        double g = nch == 1 ? 1 : ramp_col[m][2];
        double bl = nch == 1 ? 1 : ramp_col[m][3];
        vpSetMaterial(vpc, VP_MATERIAL0 + m, VP_AMBIENT, VP_BOTH_SIDES,
                      0.18, 0.18, 0.18);
        vpSetMaterial(vpc, VP_MATERIAL0 + m, VP_DIFFUSE, VP_BOTH_SIDES,
                      0.35 * r, 0.35 * g, 0.35 * bl);
        vpSetMaterial(vpc, VP_MATERIAL0 + m, VP_SPECULAR, VP_BOTH_SIDES,
                      0.39, 0.39, 0.39);
        vpSetMaterial(vpc, VP_MATERIAL0 + m, VP_SHINYNESS, VP_BOTH_SIDES,
                      10.0, 0, 0);
    }
    /* our light toward (0.3, 0.3, 1) in eye space; VolPack's direction
     * points from the light and lives in its world space, which is ours
     * turned by Rx(180): (-lx, ly, lz) */
    vpSetLight(vpc, VP_LIGHT0, VP_DIRECTION, sd->readme ? 0.3 : -0.3, 0.3,
               1.0);
    vpSetLight(vpc, VP_LIGHT0, VP_COLOR, 1.0, 1.0, 1.0);
    vpEnable(vpc, VP_LIGHT0, 1);
    if (sd->depthcue) {
        vpSetDepthCueing(vpc, 1.4, 1.5);
        vpEnable(vpc, VP_DEPTH_CUE, 1);
    }
    /* our view V = Rn ... R1 (R1 acts first); VolPack's image equals ours
     * for VolPack's model matrix Rx(180) V, and vpRotate(axis, d)
     * post-multiplies the standard rotation by -d: so rotate by X -180,
     * then undo our rotations' signs in reverse order */
    vpCurrentMatrix(vpc, VP_MODEL);
    vpIdentityMatrix(vpc);
    if (sd->readme) {
        /* exactly rendervolume.c's view */
        vpSeti(vpc, VP_CONCAT_MODE, VP_CONCAT_LEFT);
        vpRotate(vpc, VP_Y_AXIS, 130.0);
        vpRotate(vpc, VP_X_AXIS, -15.0);
    } else if (!getenv("VPCOMPARE_VPRAW"))
        vpRotate(vpc, VP_X_AXIS, -180.0);
    for (int q = 0; q < sd->nrot && !sd->readme; q++) {
        int r = getenv("VPCOMPARE_VPRAW") ? q : sd->nrot - 1 - q;
        vpRotate(vpc, sd->axis[r] == 'x' ? VP_X_AXIS :
                      sd->axis[r] == 'y' ? VP_Y_AXIS : VP_Z_AXIS,
                 getenv("VPCOMPARE_VPRAW") ? sd->deg[r] : -sd->deg[r]);
    }
    vpSetImage(vpc, out, IMG, IMG, IMG * nch,
               nch == 1 ? VP_LUMINANCE : VP_RGB);
    if (getenv("VPCOMPARE_FLAT")) {
        for (int i = 0; i < (VP_NORM_MAX + 1) * nch; i++)
            shade[i] = 255.0f;
    } else if (!rc && vpShadeTable(vpc) != VP_OK)
        rc = -3;
    if (!rc && vpRenderClassifiedVolume(vpc) != VP_OK)
        rc = -4;
    if (rc)
        tap_diag("VolPack failed (%d): %s", rc,
                 vpGetErrorString(vpGetError(vpc)));
    vpDestroyContext(vpc);
    free(vox);
    return rc;
}
#endif

/* three blobs at distinct (x, y, z) for working out conventions */
static void synth(unsigned char *v)
{
    static const double b[3][4] = { { 32, 32, 70, 10 }, { 96, 64, 14, 14 },
                                    { 64, 100, 42, 6 } };
    for (int z = 0; z < NZ; z++)
        for (int y = 0; y < NY; y++)
            for (int x = 0; x < NX; x++) {
                double s = 0;
                for (int k = 0; k < 3; k++) {
                    double dx = x - b[k][0], dy = y - b[k][1];
                    double dz = z - b[k][2];
                    double r = sqrt(dx * dx + dy * dy + dz * dz);
                    if (r < b[k][3])
                        s = 200;
                }
                v[((size_t)z * NY + y) * NX + x] = (unsigned char)s;
            }
}

int main(void)
{
    unsigned char *vol = load_brain();
    if (vol && getenv("VPCOMPARE_SYNTH"))
        synth(vol);
    static const scene_def scenes[] = {
        { 2, { 'y', 'x' }, { 130, -15 }, 0, 1, 0 },   /* rendervolume */
        { 2, { 'x', 'z' }, { 60, 25 }, 0, 1, 0 },     /* a second view */
        { 2, { 'y', 'x' }, { 130, -15 }, 1, 0, 0 },   /* RGB colour ramp */
        /* the README's scene (read from README.md) against VolPack
         * given rendervolume's own vpRotate(Y, 130), vpRotate(X, -15)
         * and light (0.3, 0.3, 1) */
        { 0, { 0 }, { 0 }, 0, 1, 1 },
    };
    static const char *names[] = { "rendervolume view", "second view",
                                   "RGB colour ramp",
                                   "README scene vs rendervolume.c's own "
                                   "view and light" };
    const char *dump = getenv("VPCOMPARE_DUMP");
    const char *rot = getenv("VPCOMPARE_ROT");   /* "y 130 x -15": scene 0 */
    scene_def sc[4];
    memcpy(sc, scenes, sizeof sc);
    if (getenv("VPCOMPARE_NODC"))
        sc[0].depthcue = 0;
    if (rot) {
        char a[4][8];
        double d[4];
        int k = sscanf(rot, "%7s %lf %7s %lf %7s %lf", a[0], &d[0], a[1],
                       &d[1], a[2], &d[2]);
        sc[0].nrot = k / 2;
        for (int r = 0; r < k / 2; r++) {
            sc[0].axis[r] = a[r][0];
            sc[0].deg[r] = d[r];
        }
    }
    if (!vol) {
        tap_skip_one("brainsmall.den not found at " BRAIN,
                     "VolPack agreement");
        return tap_done();
    }
#ifndef HAVE_VOLPACK
    tap_skip_one("VolPack (libvolpack1-dev) not installed",
                 "VolPack agreement");
#else
    char why[1024];
    int readme_ok = readme_scene(&g_readme, why, sizeof why) == 0;
    for (int s = 0; s < 4; s++) {
        int nch = sc[s].rgb ? 3 : 1;
        if (sc[s].readme && !readme_ok) {
            tap_ok(0, "%s: %s", names[s], why);
            continue;
        }
        size_t n = (size_t)IMG * IMG * nch;
        unsigned char *a = calloc(n, 1), *b = calloc(n, 1);
        int rb = volpack_render(vol, &sc[s], b, nch), ra = 0;
        double q = -1, best[2] = { 0, 0 };
        /* register: VolPack's warp puts its image a view-dependent
         * fraction of a pixel (up to ~1.5) away from ours; search the
         * shift on a 1/4-pixel grid, then compare at the best one */
        for (int pass = 0; pass < 2 && !ra; pass++) {
            double c0 = best[0], c1 = best[1], st = pass ? 0.25 : 0.5;
            for (int iy = -4; iy <= 4 && !ra; iy++)
                for (int ix = -4; ix <= 4 && !ra; ix++) {
                    double qq;
                    if (pass && (abs(ix) > 1 || abs(iy) > 1))
                        continue;
                    g_shift[0] = c0 + ix * st;
                    g_shift[1] = c1 + iy * st;
                    ra = our_render(vol, &sc[s], VP_MODE_CLASSIFIED, a, nch);
                    qq = psnr(a, b, n);
                    if (qq > q) {
                        q = qq;
                        best[0] = g_shift[0];
                        best[1] = g_shift[1];
                    }
                }
        }
        g_shift[0] = best[0];
        g_shift[1] = best[1];
        if (!ra)
            ra = our_render(vol, &sc[s], VP_MODE_CLASSIFIED, a, nch);
        tap_diag("%s: best registration shift (%.2f, %.2f) pixels",
                 names[s], best[0], best[1]);
        if (dump) {
            char path[512];
            snprintf(path, sizeof path, "%s/cmp%d_ours.p%cm", dump, s,
                     nch == 1 ? 'g' : 'p');
            dump_pgm(path, a, nch);
            snprintf(path, sizeof path, "%s/cmp%d_volpack.p%cm", dump, s,
                     nch == 1 ? 'g' : 'p');
            dump_pgm(path, b, nch);
        }
        tap_ok(!ra && !rb && q >= 35.0,
               "%s: classified path vs VolPack PSNR %.2f dB (>= 35)",
               names[s], q);
        free(a);
        free(b);
    }
#endif
    free(vol);
    return tap_done();
}
