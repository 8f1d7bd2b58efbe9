/*
 * bench_effects.c: what each effect costs ("simulate only the effects a
 * scene calls for", issue 6).
 *
 * For brainsmall (128x128x84 uint8) and brainsmall upsampled 4x
 * (512x512x336), rendered at 512x512, it climbs a ladder of scenes that
 * each add one effect to the previous one:
 *   1 unshaded grey          (scalar opacity ramp only)
 *   2 unshaded colour        (+ a colour ramp over the scalar)
 *   3 shaded diffuse         (+ Phong, ambient + diffuse, one light)
 *   4 diffuse + specular     (+ specular 0.39, shininess 10)
 *   5 + gradient opacity     (+ gradient magnitude opacity ramp)
 *   6 + depth cue            (+ depth cueing 1.4, 1.5)
 *   c control: 1 + gradient opacity only
 * with VolPack's rendervolume example settings where they apply.  With
 * those settings the MRI noise around the head (values >= 24) is opaque
 * until gradient opacity removes it, so scenes 5 and 6 have ~5x (1x) to
 * ~17x (4x) fewer non-empty voxels than 1-4; the control c has the voxels
 * of 5 and 6 and no other effect, to price the effects at equal voxels.
 * Every scene gets a fresh context: the first frame (build of the
 * classified volume, gradients, normals, tables) is timed on its own,
 * then FRAMES frames at views 1 degree apart about y (all within one
 * principal axis) after that warm-up frame; the table gives the median.
 * Times are CPU time of the process (both renderers are single-threaded;
 * wall time is shown beside it), because the machine is shared.  With
 * ROUNDS > 1 all scenes are run again in turn, fresh each time, so that
 * slow drifts of the machine's load spread over all scenes.  Memory: the
 * renderer's own count of classified bytes, and the peak RSS growth of
 * the process over the scene (VmHWM, reset through /proc/self/clear_refs
 * before each scene; when it cannot be reset the growth of the running
 * peak is shown and marked).
 *
 * Then the same run renders the unshaded grey scene and the full scene
 * with VolPack 1.0b3 (when built with -DHAVE_VOLPACK=1): the usual way
 * (a voxel holding normal, scalar and gradient fields, vpVolumeNormals +
 * vpClassifyVolume + vpRenderClassifiedVolume; the classified voxel keeps
 * the normal because the lookup shader indexes by it; a constant
 * 1-channel table for "unshaded"), and also a hand-tuned grey variant
 * (a voxel holding only the scalar, indexing a constant table, no
 * normals pass) to show what a careful VolPack user can save by hand.
 *
 * Bytes per classified voxel, for both renderers: all bytes of the three
 * axis copies of the classified volume (voxels, runs, row indices) over
 * the number of non-empty voxels (opacity > min opacity), i.e. per voxel
 * over all three copies.  VolPack's sizes come from vpGeti
 * VP_VIEW_{X,Y,Z}_SIZE; its non-empty voxels are counted here from the
 * same tables VolPack classifies with.
 *
 * Usage: bench_effects [-r FRAMES] [-R ROUNDS] [-u LIST] [-s SCENES] [-n]
 *                      [-a] [-p DIR] [-v] [FILE.den]
 *   -r FRAMES  measured frames per scene after the warm-up (default 5)
 *   -R ROUNDS  repeat every scene, interleaved, ROUNDS times, each time
 *              with a fresh context (default 1); medians over all frames
 *   -u LIST    upsampling factors, comma separated (default 1,4)
 *   -s SCENES  only these scenes, e.g. 1,3,c (default all; for looking
 *              into one step; skipped scenes show as "not run")
 *   -n         skip VolPack
 *   -a         the hand-tuned VolPack variant at every scale (default:
 *              only at scale 1; at 4x it costs ~20 s for one number)
 *   -p DIR     write the last frame of every scene as DIR/NAME.png
 *   -v         progress on stderr
 * Prints Markdown on stdout.
 */
#include <malloc.h>
#include <math.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "clock.h"
#include "png_out.h"
#include "vp.h"

#ifdef HAVE_VOLPACK
#include <volpack.h>
#endif

#define BRAIN_DEN "/usr/share/doc/libvolpack1-dev/examples/brainsmall.den"
#define IMG 512
#define NRUNG 6         /* the ladder */
#define NSCENE 7        /* + the control scene */
#define CONTROL 6       /* grey + gradient opacity: the voxels of 5 and 6 */
#define MAX_FRAMES 64
#define MAX_ROUNDS 8
#define MAX_SAMPLES (MAX_FRAMES * MAX_ROUNDS)
#define MAX_SCALES 4
#define VIEW_Y0 130.0   /* degrees, rendervolume's view */
#define VIEW_X 15.0     /* degrees, applied as rotate x -15 */
#define VIEW_STEP 1.0   /* degrees between frames, about y */

typedef struct bench_opts {
    int frames;
    int rounds;
    int scales[MAX_SCALES];
    int nscales;
    int volpack;
    int lean_all;           /* hand-tuned VolPack at every scale */
    unsigned scene_mask;    /* bit k: run scene k (CONTROL: bit 6) */
    int verbose;
    const char *pngdir;
    const char *path;
} bench_opts;

/* One measured scene (ours or VolPack's), over all rounds: the samples,
 * then the summary that result_finish() computes from them. */
typedef struct bench_result {
    int started;            /* a round was attempted */
    int ok;                 /* every round attempted succeeded */
    int rounds, n;          /* rounds done, frame samples kept */
    double s_ms[MAX_SAMPLES], s_cpu[MAX_SAMPLES], s_comp[MAX_SAMPLES],
        s_warp[MAX_SAMPLES], s_shade[MAX_SAMPLES], s_first[MAX_ROUNDS],
        s_first_cpu[MAX_ROUNDS];
    double med_ms;          /* median CPU ms per frame after warm-up */
    double med_wall_ms;     /* the same in wall-clock time */
    double min_ms;          /* fastest frame, CPU ms */
    double first_ms;        /* CPU ms of the first frame, incl. builds */
    double first_wall_ms;
    double bpv;             /* bytes per classified voxel, all copies */
    double classified_mb;
    double rss_mb;          /* peak RSS growth over the scene (max) */
    size_t nonempty;
    /* ours only */
    unsigned fx, fx_want;
    unsigned built_first, built_steady; /* union over steady frames */
    double first_classify_ms, first_shade_ms;
    double med_composite_ms, med_warp_ms, med_shade_ms;
} bench_result;

static const char *rung_name[NSCENE] = {
    "unshaded grey", "unshaded colour", "shaded diffuse",
    "diffuse+specular", "+ gradient opacity", "+ depth cue",
    "control: grey + gradient opacity"
};

static const unsigned rung_fx[NSCENE] = {
    0,
    VP_FX_COLOR,
    VP_FX_COLOR | VP_FX_SHADING,
    VP_FX_COLOR | VP_FX_SHADING | VP_FX_SPECULAR,
    VP_FX_COLOR | VP_FX_SHADING | VP_FX_SPECULAR | VP_FX_GRADIENT_OPACITY,
    VP_FX_COLOR | VP_FX_SHADING | VP_FX_SPECULAR | VP_FX_GRADIENT_OPACITY |
        VP_FX_DEPTHCUE,
    VP_FX_GRADIENT_OPACITY
};

/* colour ramp of the colour scenes: scalar, r, g, b */
static const float color_pts[3][4] = {
    { 0, 1.0f, 0.3f, 0.2f }, { 128, 1.0f, 0.9f, 0.6f },
    { 255, 0.4f, 0.6f, 1.0f }
};

static int verbose;

static void note(const char *fmt, const char *a, int b)
{
    if (verbose) {
        fprintf(stderr, "bench_effects: ");
        fprintf(stderr, fmt, a, b);
        fputc('\n', stderr);
    }
}

/* CPU time of the process (both renderers are single-threaded): on a
 * shared 2-core machine it does not count the time other processes hold
 * the cores, which wall-clock time does */
static double cpu_ms(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
    return ts.tv_sec * 1e3 + ts.tv_nsec / 1e6;
}

static int cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return x < y ? -1 : x > y;
}

static double median(const double *v, int n)
{
    double s[MAX_SAMPLES];
    if (n <= 0)
        return 0;
    memcpy(s, v, (size_t)n * sizeof *s);
    qsort(s, (size_t)n, sizeof *s, cmp_double);
    return n % 2 ? s[n / 2] : 0.5 * (s[n / 2 - 1] + s[n / 2]);
}

/* ---- memory: /proc/self/status ---- */

/* kB value of a "Name:" line of /proc/self/status, -1 if absent */
static long status_kb(const char *name)
{
    FILE *f = fopen("/proc/self/status", "r");
    char line[256];
    size_t len = strlen(name);
    long v = -1;
    if (!f)
        return -1;
    while (fgets(line, sizeof line, f))
        if (strncmp(line, name, len) == 0 && line[len] == ':') {
            v = strtol(line + len + 1, NULL, 10);
            break;
        }
    fclose(f);
    return v;
}

static int hwm_resettable = 1;

/* Start a memory measurement: give freed memory back, reset the peak to
 * the current RSS where the kernel allows it; returns the baseline kB. */
static long mem_begin(void)
{
    FILE *f;
    malloc_trim(0);
    f = fopen("/proc/self/clear_refs", "w");
    if (!f || fputs("5", f) == EOF || fclose(f) == EOF) {
        if (f)
            fclose(f);
        hwm_resettable = 0;
    }
    return hwm_resettable ? status_kb("VmRSS") : status_kb("VmHWM");
}

static double mem_end_mb(long base_kb)
{
    long hwm = status_kb("VmHWM");
    if (hwm < 0 || base_kb < 0)
        return -1;
    return (hwm - base_kb) / 1024.0;
}

/* ---- the scenes ---- */

/* frame f's view: rotate y (130 - f) then rotate x -15 */
static double frame_y_deg(int f)
{
    return VIEW_Y0 - VIEW_STEP * f;
}

static void set_view(vp_params *p, int f)
{
    double m[16] = { 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1 };
    vp_view_rotate(m, 1, frame_y_deg(f));
    vp_view_rotate(m, 0, -VIEW_X);
    memcpy(p->view, m, sizeof m);
}

static void set_ramp(vp_ramp *r, int n, const float *xy)
{
    r->n = n;
    for (int i = 0; i < n; i++) {
        r->x[i] = xy[2 * i];
        r->y[i] = xy[2 * i + 1];
    }
}

/* the parameters of rung k (0-based; CONTROL: rung 0 + gradient opacity) */
static void rung_params(vp_params *p, int k)
{
    static const float dens[] = { 0, 0, 24, 1, 255, 1 };
    static const float grad[] = { 0, 0, 5, 0, 20, 1, 221, 1 };
    vp_params_default(p);
    p->width = p->height = IMG;
    set_ramp(&p->opacity_scalar, 3, dens);
    p->opacity_gradient.n = 0;
    p->color.n = 0;
    p->min_opacity = 0.05f;
    p->max_ray_opacity = 0.95f;
    p->shading = 0;
    p->depthcue = 0;
    p->mode = VP_MODE_CLASSIFIED;
    set_view(p, 0);
    if (k == CONTROL) {
        set_ramp(&p->opacity_gradient, 4, grad);
        return;
    }
    if (k >= 1) {
        p->color.n = 3;
        for (int i = 0; i < 3; i++) {
            p->color.x[i] = color_pts[i][0];
            for (int c = 0; c < 3; c++)
                p->color.rgb[i][c] = color_pts[i][1 + c];
        }
    }
    if (k >= 2) {
        p->shading = 1;
        p->ambient = 0.18f;
        p->diffuse = 0.35f;
        p->specular = 0;
        p->shininess = 10;
        p->nlights = 1;
        p->lights[0].dir[0] = 0.3f;
        p->lights[0].dir[1] = 0.3f;
        p->lights[0].dir[2] = 1.0f;
        p->lights[0].rgb[0] = p->lights[0].rgb[1] = p->lights[0].rgb[2] = 1;
    }
    if (k >= 3)
        p->specular = 0.39f;
    if (k >= 4)
        set_ramp(&p->opacity_gradient, 4, grad);
    if (k >= 5) {
        p->depthcue = 1;
        p->dc_front = 1.4f;
        p->dc_density = 1.5f;
    }
}

static void fx_names(unsigned fx, char *buf, size_t len)
{
    static const struct { unsigned bit; const char *name; } t[] = {
        { VP_FX_COLOR, "colour" }, { VP_FX_SHADING, "shading" },
        { VP_FX_SPECULAR, "specular" },
        { VP_FX_GRADIENT_OPACITY, "gradient opacity" },
        { VP_FX_DEPTHCUE, "depth cue" }
    };
    size_t used = 0;
    buf[0] = '\0';
    for (size_t i = 0; i < sizeof t / sizeof t[0]; i++)
        if (fx & t[i].bit) {
            int n = snprintf(buf + used, len - used, "%s%s",
                             used ? ", " : "", t[i].name);
            if (n < 0 || (size_t)n >= len - used)
                return;
            used += (size_t)n;
        }
    if (!used)
        snprintf(buf, len, "none");
}

static void built_names(unsigned b, char *buf, size_t len)
{
    static const struct { unsigned bit; const char *name; } t[] = {
        { VP_BUILT_GRADIENT, "grad" }, { VP_BUILT_NORMALS, "normals" },
        { VP_BUILT_CLASSIFIED, "classified" }, { VP_BUILT_OCTREE, "octree" },
        { VP_BUILT_SHADE_TABLE, "shade table" }
    };
    size_t used = 0;
    buf[0] = '\0';
    for (size_t i = 0; i < sizeof t / sizeof t[0]; i++)
        if (b & t[i].bit) {
            int n = snprintf(buf + used, len - used, "%s%s",
                             used ? "+" : "", t[i].name);
            if (n < 0 || (size_t)n >= len - used)
                return;
            used += (size_t)n;
        }
    if (!used)
        snprintf(buf, len, "nothing");
}

static void write_png_rgba(const bench_opts *o, const char *name,
                           const float *img)
{
    char path[1200], err[256];
    static const float black[3] = { 0, 0, 0 };
    if (!o->pngdir)
        return;
    snprintf(path, sizeof path, "%s/%s.png", o->pngdir, name);
    if (png_out_write(NULL, path, IMG, IMG, img, black, 0, err, sizeof err) < 0)
        fprintf(stderr, "bench_effects: %s\n", err);
}

/* ---- our renderer ---- */

static int bench_ours(const bench_opts *o, const unsigned char *vox,
                      const size_t dim[3], int k, float *img,
                      bench_result *res, char *err, size_t errlen)
{
    vp_context *c;
    vp_brick b;
    vp_params p;
    vp_stats st;
    double t0, c0, mb;
    long base;
    int rc = 0;

    if (!res->started) {
        memset(res, 0, sizeof *res);
        res->ok = res->started = 1;
    }
    memset(&b, 0, sizeof b);
    for (int i = 0; i < 3; i++)
        b.dim[i] = b.hi[i] = b.ghi[i] = dim[i];
    rung_params(&p, k);
    res->fx_want = rung_fx[k];

    base = mem_begin();
    t0 = clk_mono_ms();
    c0 = cpu_ms();
    c = vp_context_new();
    if (!c) {
        snprintf(err, errlen, "vp_context_new: no memory");
        return -1;
    }
    if (vp_volume_set(c, &b, VP_TYPE_UINT8, vox) < 0 ||
        vp_params_set(c, &p) < 0 || vp_render(c, img) < 0) {
        snprintf(err, errlen, "scene '%s': %s", rung_name[k], vp_error(c));
        rc = -1;
        goto out_free_ctx;
    }
    res->s_first_cpu[res->rounds] = cpu_ms() - c0;
    res->s_first[res->rounds] = clk_mono_ms() - t0;
    vp_stats_get(c, &st);
    res->fx = st.effects;
    res->built_first = st.rebuilt;
    res->first_classify_ms = st.classify_ms;
    res->first_shade_ms = st.shade_ms;
    res->bpv = st.bytes_per_voxel;
    res->classified_mb = st.classified_bytes / (1024.0 * 1024.0);
    res->nonempty = st.nonempty_voxels;

    for (int f = 0; f < o->frames; f++) {
        set_view(&p, f + 1);
        t0 = clk_mono_ms();
        c0 = cpu_ms();
        if (vp_params_set(c, &p) < 0 || vp_render(c, img) < 0) {
            snprintf(err, errlen, "scene '%s' frame %d: %s", rung_name[k],
                     f + 1, vp_error(c));
            rc = -1;
            goto out_free_ctx;
        }
        res->s_cpu[res->n] = cpu_ms() - c0;
        res->s_ms[res->n] = clk_mono_ms() - t0;
        vp_stats_get(c, &st);
        res->s_comp[res->n] = st.composite_ms;
        res->s_warp[res->n] = st.warp_ms;
        res->s_shade[res->n] = st.shade_ms;
        res->n++;
        res->built_steady |= st.rebuilt;
    }
    mb = mem_end_mb(base);
    if (mb > res->rss_mb)
        res->rss_mb = mb;
    res->rounds++;

out_free_ctx:
    if (rc)
        res->ok = 0;
    vp_context_free(c);
    return rc;
}

/* ---- VolPack ---- */
#ifdef HAVE_VOLPACK

enum { VPK_GREY = 0, VPK_FULL, VPK_LEAN, VPK_GREY_RGB, VPK_COUNT };

static const char *vpk_name[VPK_COUNT] = {
    "unshaded grey", "full (+ depth cue)", "unshaded grey, hand-tuned",
    "unshaded grey, RGB image"
};

/* the usual voxel: shade fields first (normal, scalar), then gradient */
typedef struct vpk_voxel {
    uint16_t normal;
    uint8_t scalar;
    uint8_t grad;
} vpk_voxel;

static int vpk_check(vpContext *vpc, int r, const char *what, char *err,
                     size_t errlen)
{
    if (r == VP_OK)
        return 0;
    snprintf(err, errlen, "VolPack %s: %s", what,
             vpGetErrorString(vpGetError(vpc)));
    return -1;
}

static void vpk_view(vpContext *vpc, int f)
{
    /* our view Rx(-15) Ry(deg) as VolPack's model matrix, by the
     * convention test_vpcompare.c worked out: VolPack shows our image
     * (rows as ours) for the model matrix Rx(180) V, and vpRotate(a, d)
     * post-multiplies the rotation by -d; so X -180, then our rotations
     * with their signs undone, last first */
    vpCurrentMatrix(vpc, VP_MODEL);
    vpIdentityMatrix(vpc);
    vpRotate(vpc, VP_X_AXIS, -180.0);
    vpRotate(vpc, VP_X_AXIS, VIEW_X);
    vpRotate(vpc, VP_Y_AXIS, -frame_y_deg(f));
}

static void vpk_png(const bench_opts *o, const char *name,
                    const unsigned char *pix, int nch, float *img)
{
    /* with the view of vpk_view() VolPack's rows run as ours */
    for (int y = 0; y < IMG; y++)
        for (int x = 0; x < IMG; x++) {
            const unsigned char *s = pix + ((size_t)y * IMG + x) *
                                     (size_t)nch;
            float *d = img + ((size_t)y * IMG + x) * 4;
            for (int ch = 0; ch < 3; ch++)
                d[ch] = s[nch == 1 ? 0 : ch] / 255.0f;
            d[3] = 1;
        }
    write_png_rgba(o, name, img);
}

/* The grey scene once more on the same classified volume, into an RGB
 * image: VolPack then needs a 3-channel shade table and composites three
 * channels, though all three are equal.  rgb->first_* is the switch plus
 * one frame (nothing is reclassified). */
static int vpk_grey_rgb(const bench_opts *o, vpContext *vpc, size_t tab_n,
                        bench_result *rgb, char *err, size_t errlen)
{
    float *tab3 = malloc(tab_n * 3 * sizeof *tab3);
    unsigned char *pix3 = malloc((size_t)IMG * IMG * 3);
    double t0, c0;
    int rc = 0;
    if (!rgb->started) {
        memset(rgb, 0, sizeof *rgb);
        rgb->ok = rgb->started = 1;
    }
    if (!tab3 || !pix3) {
        snprintf(err, errlen, "VolPack: no memory");
        rc = -1;
        goto out_free;
    }
    t0 = clk_mono_ms();
    c0 = cpu_ms();
    for (size_t i = 0; i < tab_n * 3; i++)
        tab3[i] = 255.0f;
    rc = vpk_check(vpc, vpSetLookupShader(vpc, 3, 1, 0, tab3,
                                          (int)(tab_n * 3 * sizeof *tab3), 0,
                                          NULL, 0),
                   "vpSetLookupShader (RGB)", err, errlen);
    vpSetImage(vpc, pix3, IMG, IMG, IMG * 3, VP_RGB);
    vpk_view(vpc, 0);
    if (!rc)
        rc = vpk_check(vpc, vpRenderClassifiedVolume(vpc),
                       "vpRenderClassifiedVolume (RGB)", err, errlen);
    rgb->s_first_cpu[rgb->rounds] = cpu_ms() - c0;
    rgb->s_first[rgb->rounds] = clk_mono_ms() - t0;
    for (int f = 0; f < o->frames && !rc; f++) {
        t0 = clk_mono_ms();
        c0 = cpu_ms();
        vpk_view(vpc, f + 1);
        rc = vpk_check(vpc, vpRenderClassifiedVolume(vpc),
                       "vpRenderClassifiedVolume (RGB)", err, errlen);
        rgb->s_cpu[rgb->n] = cpu_ms() - c0;
        rgb->s_ms[rgb->n++] = clk_mono_ms() - t0;
    }
    if (!rc)
        rgb->rounds++;
out_free:
    if (rc)
        rgb->ok = 0;
    free(tab3);
    free(pix3);
    return rc;
}

static int bench_volpack(const bench_opts *o, const unsigned char *scal,
                         const size_t dim[3], int kind, int scale,
                         float *img, bench_result *res, bench_result *rgb,
                         char *err, size_t errlen)
{
    static float dens[256], grad[VP_GRAD_MAX + 1];
    static float weights[256 * 3];
    static int dx[3] = { 0, 24, 255 }, gx[4] = { 0, 5, 20, 221 };
    static float dy[3] = { 0, 1, 1 }, gy[4] = { 0, 0, 1, 1 };
    size_t n = dim[0] * dim[1] * dim[2];
    int nch = kind == VPK_FULL ? 3 : 1;
    int nmat = kind == VPK_FULL ? 3 : 1;
    size_t tab_n = kind == VPK_LEAN ? 256 : (size_t)VP_NORM_MAX + 1;
    vpContext *vpc = NULL;
    vpk_voxel *vox = NULL;
    uint16_t *lean = NULL;
    float *ctab = NULL;
    unsigned char *pix = NULL;
    double t0, c0, mb;
    long base;
    int rc = 0, xs, ys, zs;

    if (!res->started) {
        memset(res, 0, sizeof *res);
        res->ok = res->started = 1;
    }
    if (n * sizeof(vpk_voxel) > 0x7fffffffu) {
        snprintf(err, errlen, "VolPack: volume of %zu voxels too large for "
                 "its int sizes", n);
        return -1;
    }
    vpRamp(dens, sizeof(float), 3, dx, dy);
    vpRamp(grad, sizeof(float), 4, gx, gy);

    base = mem_begin();
    t0 = clk_mono_ms();
    c0 = cpu_ms();
    vpc = vpCreateContext();
    ctab = calloc(tab_n * (size_t)nmat * (size_t)nch, sizeof *ctab);
    pix = malloc((size_t)IMG * IMG * (size_t)nch);
    if (!vpc || !ctab || !pix) {
        snprintf(err, errlen, "VolPack: no memory");
        rc = -1;
        goto out_free;
    }
    vpSetVolumeSize(vpc, (int)dim[0], (int)dim[1], (int)dim[2]);
    if (kind == VPK_LEAN) {
        /* the voxel is the scalar alone, one field for shading and
         * classification; 2 bytes wide, because VolPack's lookup shader
         * rejects a 1-byte colour index field at render time
         * (VPERROR_BAD_SHADER, found by experiment) */
        /* + padding: vpClassifyVolume reads a byte past the last voxel
         * (ASan, VolPack 1.0b3) */
        lean = calloc(n + 8, sizeof *lean);
        if (!lean) {
            snprintf(err, errlen, "VolPack: no memory for %zu voxels", n);
            rc = -1;
            goto out_free;
        }
        for (size_t i = 0; i < n; i++)
            lean[i] = scal[i];
        rc |= vpk_check(vpc, vpSetVoxelSize(vpc, 2, 1, 1, 1), "voxel size",
                        err, errlen);
        rc |= vpk_check(vpc, vpSetVoxelField(vpc, 0, 2, 0, 255), "field",
                        err, errlen);
        vpSetRawVoxels(vpc, lean, (int)(n * sizeof *lean), 2,
                       (int)(dim[0] * 2), (int)(dim[0] * dim[1] * 2));
        rc |= vpk_check(vpc, vpSetClassifierTable(vpc, 0, 0, dens,
                                                  sizeof dens),
                        "classifier", err, errlen);
    } else {
        int ncls = kind == VPK_FULL ? 2 : 1;
        int nshade = kind == VPK_FULL ? 2 : 1;
        vox = calloc(n + 8, sizeof *vox);    /* padded as above */
        if (!vox) {
            snprintf(err, errlen, "VolPack: no memory for %zu voxels", n);
            rc = -1;
            goto out_free;
        }
        rc |= vpk_check(vpc, vpSetVoxelSize(vpc, sizeof(vpk_voxel), 3,
                                            nshade, ncls),
                        "voxel size", err, errlen);
        vpSetVoxelField(vpc, 0, 2, offsetof(vpk_voxel, normal), VP_NORM_MAX);
        vpSetVoxelField(vpc, 1, 1, offsetof(vpk_voxel, scalar), 255);
        vpSetVoxelField(vpc, 2, 1, offsetof(vpk_voxel, grad), VP_GRAD_MAX);
        vpSetRawVoxels(vpc, vox, (int)(n * sizeof *vox), sizeof *vox,
                       (int)(dim[0] * sizeof *vox),
                       (int)(dim[0] * dim[1] * sizeof *vox));
        if (!rc)
            rc = vpk_check(vpc, vpVolumeNormals(vpc, (unsigned char *)scal,
                                                (int)n, 1, 2, 0),
                           "vpVolumeNormals", err, errlen);
        rc |= vpk_check(vpc, vpSetClassifierTable(vpc, 0, 1, dens,
                                                  sizeof dens),
                        "classifier", err, errlen);
        if (kind == VPK_FULL)
            rc |= vpk_check(vpc, vpSetClassifierTable(vpc, 1, 2, grad,
                                                      sizeof grad),
                            "classifier", err, errlen);
    }
    vpSetd(vpc, VP_MIN_VOXEL_OPACITY, 0.05);
    vpSetd(vpc, VP_MAX_RAY_OPACITY, 0.95);
    if (!rc)
        rc = vpk_check(vpc, vpClassifyVolume(vpc), "vpClassifyVolume", err,
                       errlen);
    if (rc)
        goto out_free;

    if (kind == VPK_FULL) {
        /* the colour ramp as three materials weighted by the scalar */
        for (int v = 0; v < 256; v++) {
            float w[3] = { 0, 0, 0 };
            if (v <= 128) {
                w[1] = v / 128.0f;
                w[0] = 1 - w[1];
            } else {
                w[2] = (v - 128) / 127.0f;
                w[1] = 1 - w[2];
            }
            memcpy(weights + v * 3, w, sizeof w);
        }
        rc = vpk_check(vpc, vpSetLookupShader(vpc, 3, 3, 0, ctab,
                                              (int)(tab_n * 9 * sizeof *ctab),
                                              1, weights, sizeof weights),
                       "vpSetLookupShader", err, errlen);
        for (int m = 0; m < 3; m++) {
            const float *cl = color_pts[m] + 1;
            vpSetMaterial(vpc, VP_MATERIAL0 + m, VP_AMBIENT, VP_BOTH_SIDES,
                          0.18 * cl[0], 0.18 * cl[1], 0.18 * cl[2]);
            vpSetMaterial(vpc, VP_MATERIAL0 + m, VP_DIFFUSE, VP_BOTH_SIDES,
                          0.35 * cl[0], 0.35 * cl[1], 0.35 * cl[2]);
            vpSetMaterial(vpc, VP_MATERIAL0 + m, VP_SPECULAR, VP_BOTH_SIDES,
                          0.39, 0.39, 0.39);
            vpSetMaterial(vpc, VP_MATERIAL0 + m, VP_SHINYNESS, VP_BOTH_SIDES,
                          10.0, 0, 0);
        }
        /* our light toward (0.3, 0.3, 1) in eye space, turned by the
         * Rx(180) of vpk_view() (test_vpcompare.c) */
        vpSetLight(vpc, VP_LIGHT0, VP_DIRECTION, -0.3, 0.3, 1.0);
        vpSetLight(vpc, VP_LIGHT0, VP_COLOR, 1.0, 1.0, 1.0);
        vpEnable(vpc, VP_LIGHT0, 1);
        vpSetDepthCueing(vpc, 1.4, 1.5);
        vpEnable(vpc, VP_DEPTH_CUE, 1);
    } else {
        /* unshaded: every table entry is full white (0..255 scale) */
        for (size_t i = 0; i < tab_n; i++)
            ctab[i] = 255.0f;
        rc = vpk_check(vpc, vpSetLookupShader(vpc, 1, 1, 0, ctab,
                                              (int)(tab_n * sizeof *ctab),
                                              0, NULL, 0),
                       "vpSetLookupShader", err, errlen);
    }
    vpSetImage(vpc, pix, IMG, IMG, IMG * nch,
               nch == 1 ? VP_LUMINANCE : VP_RGB);
    vpk_view(vpc, 0);
    if (!rc && kind == VPK_FULL)
        rc = vpk_check(vpc, vpShadeTable(vpc), "vpShadeTable", err, errlen);
    if (!rc)
        rc = vpk_check(vpc, vpRenderClassifiedVolume(vpc),
                       "vpRenderClassifiedVolume", err, errlen);
    if (rc)
        goto out_free;
    res->s_first_cpu[res->rounds] = cpu_ms() - c0;
    res->s_first[res->rounds] = clk_mono_ms() - t0;

    for (int f = 0; f < o->frames && !rc; f++) {
        t0 = clk_mono_ms();
        c0 = cpu_ms();
        vpk_view(vpc, f + 1);
        /* the shade table depends on the view (specular): redo it, as a
         * VolPack program must */
        if (kind == VPK_FULL)
            rc = vpk_check(vpc, vpShadeTable(vpc), "vpShadeTable", err,
                           errlen);
        if (!rc)
            rc = vpk_check(vpc, vpRenderClassifiedVolume(vpc),
                           "vpRenderClassifiedVolume", err, errlen);
        res->s_cpu[res->n] = cpu_ms() - c0;
        res->s_ms[res->n++] = clk_mono_ms() - t0;
    }
    if (rc)
        goto out_free;
    mb = mem_end_mb(base);
    if (mb > res->rss_mb)
        res->rss_mb = mb;

    if (kind == VPK_GREY && rgb &&
        (rc = vpk_grey_rgb(o, vpc, tab_n, rgb, err, errlen)) < 0)
        goto out_free;

    if (vpGeti(vpc, VP_VIEW_X_SIZE, &xs) != VP_OK ||
        vpGeti(vpc, VP_VIEW_Y_SIZE, &ys) != VP_OK ||
        vpGeti(vpc, VP_VIEW_Z_SIZE, &zs) != VP_OK) {
        rc = vpk_check(vpc, -1, "vpGeti VP_VIEW_*_SIZE", err, errlen);
        goto out_free;
    }
    /* non-empty voxels, from the tables VolPack classified with */
    res->nonempty = 0;
    for (size_t i = 0; i < n; i++) {
        float a = kind == VPK_LEAN ? dens[scal[i]] : dens[vox[i].scalar];
        if (kind == VPK_FULL)
            a *= grad[vox[i].grad];
        res->nonempty += a > 0.05f;
    }
    res->classified_mb = ((double)xs + ys + zs) / (1024.0 * 1024.0);
    res->bpv = res->nonempty ? ((double)xs + ys + zs) / res->nonempty : 0;
    res->rounds++;
    if (kind == VPK_GREY && rgb) {
        rgb->nonempty = res->nonempty;
        rgb->classified_mb = res->classified_mb;
        rgb->bpv = res->bpv;
        rgb->rss_mb = -2;   /* the same context as the grey row */
    }
    {
        char name[64];
        snprintf(name, sizeof name, "volpack_x%d_%s", scale,
                 kind == VPK_GREY ? "grey" : kind == VPK_FULL ? "full"
                                                              : "lean");
        vpk_png(o, name, pix, nch, img);
    }

out_free:
    if (rc)
        res->ok = 0;
    if (vpc)
        vpDestroyContext(vpc);
    free(vox);
    free(lean);
    free(ctab);
    free(pix);
    return rc;
}
#endif /* HAVE_VOLPACK */

/* medians and first-frame median from the samples of all rounds */
static void result_finish(bench_result *r)
{
    if (!r->ok || r->rounds == 0) {
        r->ok = 0;
        return;
    }
    r->med_ms = median(r->s_cpu, r->n);
    r->med_wall_ms = median(r->s_ms, r->n);
    r->min_ms = r->s_cpu[0];
    for (int i = 1; i < r->n; i++)
        if (r->s_cpu[i] < r->min_ms)
            r->min_ms = r->s_cpu[i];
    r->med_composite_ms = median(r->s_comp, r->n);
    r->med_warp_ms = median(r->s_warp, r->n);
    r->med_shade_ms = median(r->s_shade, r->n);
    r->first_ms = median(r->s_first_cpu, r->rounds);
    r->first_wall_ms = median(r->s_first, r->rounds);
}

/* ---- report ---- */

static void print_mb(double mb)
{
    if (mb < 0)
        printf(" n/a |");
    else
        printf(" %.1f%s |", mb, hwm_resettable ? "" : "*");
}

static void ladder_row(const bench_result *r, int k, const bench_result *prev)
{
    char fx[128];
    if (k == CONTROL)
        printf("| c |");
    else
        printf("| %d |", k + 1);
    if (!r->ok) {
        printf(" %s | %s | | | | | | | |\n", rung_name[k],
               r->started ? "(failed)" : "(not run)");
        return;
    }
    fx_names(r->fx, fx, sizeof fx);
    printf(" %s | %s%s | %.1f | %.1f | %.2f | %.1f |", rung_name[k], fx,
           r->fx == r->fx_want ? "" : " (!)", r->med_ms, r->first_ms, r->bpv,
           r->classified_mb);
    print_mb(r->rss_mb);
    if (prev && prev->ok) {
        double d = r->med_ms - prev->med_ms;
        printf(" %+.1f | %+.0f%% |\n", d,
               prev->med_ms > 0 ? 100.0 * d / prev->med_ms : 0);
    } else {
        printf(" - | - |\n");
    }
}

static void report_ladder(const bench_opts *o, int scale, const size_t dim[3],
                          const bench_result *r)
{
    char fx[128], b1[128], b2[128];
    const bench_result *full = &r[NRUNG - 1], *ctl = &r[CONTROL];
    printf("### Effect ladder, brainsmall %s%dx%dx%d, %dx%d image\n\n",
           scale == 1 ? "" : "upsampled, ", (int)dim[0], (int)dim[1],
           (int)dim[2], IMG, IMG);
    printf("Median of %d frames (%d round%s x %d frames, views %.0f..%.0f "
           "degrees about y, one principal axis) after a warm-up frame; "
           "first frame (fresh context: every build) median of %d; times "
           "are CPU time of this single-threaded process (wall time, which "
           "counts other processes on the shared cores, is in the second "
           "table); step = vs the row above (c: vs 1).\n\n",
           o->rounds * o->frames, o->rounds, o->rounds == 1 ? "" : "s",
           o->frames, frame_y_deg(1), frame_y_deg(o->frames), o->rounds);
    printf("| # | scene | active effects | ms/frame (median) | first-frame "
           "ms | bytes/classified voxel | classified MB | peak RSS growth MB "
           "| step ms | step %% |\n");
    printf("|---|---|---|---:|---:|---:|---:|---:|---:|---:|\n");
    for (int k = 0; k < NRUNG; k++)
        ladder_row(&r[k], k, k > 0 ? &r[k - 1] : NULL);
    ladder_row(ctl, CONTROL, &r[0]);
    if (r[0].ok && full->ok && r[0].med_ms > 0)
        printf("\nFull scene (6) vs unshaded grey (1): %.1f vs %.1f ms/frame "
               "(%.2fx), %.2f vs %.2f bytes/voxel, %.1f vs %.1f classified "
               "MB, first frame %.0f vs %.0f ms; non-empty voxels %zu vs "
               "%zu.\n", full->med_ms, r[0].med_ms, full->med_ms / r[0].med_ms,
               full->bpv, r[0].bpv, full->classified_mb, r[0].classified_mb,
               full->first_ms, r[0].first_ms, full->nonempty, r[0].nonempty);
    if (ctl->ok && full->ok && ctl->med_ms > 0)
        printf("Gradient opacity removes voxels (the MRI noise around the "
               "head), so for the same non-empty voxels compare the full "
               "scene with the control c (grey + gradient opacity, %zu "
               "voxels): %.1f vs %.1f ms/frame (full = %.2fx control), %.2f "
               "vs %.2f bytes/voxel, first frame %.0f vs %.0f ms.\n",
               ctl->nonempty, full->med_ms, ctl->med_ms,
               full->med_ms / ctl->med_ms, full->bpv, ctl->bpv,
               full->first_ms, ctl->first_ms);
    for (int k = 0; k < NSCENE; k++)
        if (r[k].ok && r[k].fx != r[k].fx_want) {
            fx_names(r[k].fx_want, fx, sizeof fx);
            printf("\n(!) scene '%s': the renderer reported effects 0x%x, "
                   "expected 0x%x (%s).\n", rung_name[k], r[k].fx,
                   r[k].fx_want, fx);
        }
    printf("\nWhere the time goes (the renderer's own statistics, wall ms, "
           "medians over the steady frames; first frame: its statistics; "
           "ns/voxel: median CPU ms/frame per non-empty voxel; interference "
           "from other processes only adds time, so the fastest frame is "
           "the least disturbed estimate):\n\n");
    printf("| # | scene | fastest CPU ms/frame | wall ms/frame | composite "
           "| warp | shade tables | first: wall ms | first: classify | "
           "first: shade | built in first frame | rebuilt in steady frames "
           "| non-empty voxels | ns/voxel/frame |\n");
    printf("|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---|---|---:|"
           "---:|\n");
    for (int k = 0; k < NSCENE; k++) {
        if (!r[k].ok)
            continue;
        built_names(r[k].built_first, b1, sizeof b1);
        built_names(r[k].built_steady, b2, sizeof b2);
        if (k == CONTROL)
            printf("| c |");
        else
            printf("| %d |", k + 1);
        printf(" %s | %.1f | %.1f | %.1f | %.1f | %.2f | %.1f | %.1f | %.2f "
               "| %s | %s | %zu | %.1f |\n", rung_name[k], r[k].min_ms,
               r[k].med_wall_ms,
               r[k].med_composite_ms, r[k].med_warp_ms, r[k].med_shade_ms,
               r[k].first_wall_ms, r[k].first_classify_ms,
               r[k].first_shade_ms, b1, b2, r[k].nonempty,
               r[k].nonempty ? r[k].med_ms * 1e6 / (double)r[k].nonempty
                             : 0.0);
    }
    printf("\n");
}

#ifdef HAVE_VOLPACK
static void vpk_row(const char *who, const char *scene, const char *image,
                    const bench_result *r, const bench_result *ours)
{
    if (!r->ok) {
        if (r->started)
            printf("| %s | %s | %s | (failed) | | | | | |\n", who, scene,
                   image);
        return;
    }
    printf("| %s | %s | %s | %.1f (%.1f) | %.1f (%.1f) | %.2f | %.1f |", who,
           scene, image, r->med_ms, r->med_wall_ms, r->first_ms,
           r->first_wall_ms, r->bpv, r->classified_mb);
    if (r->rss_mb == -2)
        printf(" (as above) |");
    else
        print_mb(r->rss_mb);
    if (ours && ours->ok && ours->med_ms > 0)
        printf(" %.2f |\n", r->med_ms / ours->med_ms);
    else
        printf(" |\n");
}

static void report_volpack(int scale, const bench_result *ours,
                           const bench_result *vpk)
{
    const bench_result *g = &vpk[VPK_GREY], *c = &vpk[VPK_GREY_RGB];
    printf("### Against VolPack 1.0b3, same volume and image (x%d)\n\n",
           scale);
    printf("CPU ms as above; wall ms in brackets; last column: VolPack's "
           "median over ours for the same scene.\n\n");
    printf("| renderer | scene | image | ms/frame (median) | first-frame ms | "
           "bytes/classified voxel | classified MB | peak RSS growth MB | "
           "VolPack/ours ms |\n");
    printf("|---|---|---|---:|---:|---:|---:|---:|---:|\n");
    vpk_row("ours", rung_name[0], "float RGBA", &ours[0], NULL);
    vpk_row("VolPack", vpk_name[VPK_GREY], "luminance 8-bit", g, &ours[0]);
    vpk_row("VolPack", vpk_name[VPK_GREY_RGB], "RGB 8-bit", c, &ours[0]);
    vpk_row("VolPack", vpk_name[VPK_LEAN], "luminance 8-bit", &vpk[VPK_LEAN],
            &ours[0]);
    vpk_row("ours", "full (+ depth cue)", "float RGBA", &ours[NRUNG - 1],
            NULL);
    vpk_row("VolPack", vpk_name[VPK_FULL], "RGB 8-bit", &vpk[VPK_FULL],
            &ours[NRUNG - 1]);
    if (g->ok && c->ok && g->med_ms > 0)
        printf("\nVolPack's work the grey scene does not need: the RGB image "
               "costs %+.1f ms/frame (%+.0f%%) over the luminance image of "
               "the same classified volume (a 3-channel table and three "
               "equal channels composited); and every classified voxel "
               "carries the 2-byte normal index (%.2f bytes per voxel over "
               "3 copies, vs %.2f for ours in the same scene).\n",
               c->med_ms - g->med_ms, 100.0 * (c->med_ms - g->med_ms) /
               g->med_ms, g->bpv, ours[0].ok ? ours[0].bpv : 0.0);
    printf("\nVolPack rows: \"unshaded grey\" is the usual setup (voxel = "
           "normal, scalar, gradient; vpVolumeNormals + vpClassifyVolume; "
           "the classified voxel keeps the 2-byte normal because the lookup "
           "shader indexes by it; constant 1-channel table); \"RGB image\" "
           "renders the same classified volume into an RGB image with a "
           "constant 3-channel table (first frame: the switch plus one "
           "frame); \"hand-tuned\" (scale 1 unless -a) is a voxel holding "
           "only the scalar (as a 2-byte field: the lookup shader rejects a "
           "1-byte index) indexing a constant table, with no "
           "vpVolumeNormals pass, which only a user who knows the scene can "
           "set up; \"full\" adds the gradient classifier, 3 materials "
           "weighted by the scalar for the colour ramp (RGB table), Phong "
           "via vpShadeTable (redone every frame, as the view changes), "
           "depth cue.  VolPack's peak RSS includes its raw voxel array (4 "
           "bytes/voxel usual, 2 hand-tuned).  VolPack's non-empty voxels: "
           "%zu (grey), %zu (full).\n\n", g->nonempty,
           vpk[VPK_FULL].nonempty);
}
#endif

/* ---- main ---- */

static int parse_scales(bench_opts *o, const char *s)
{
    char *end;
    o->nscales = 0;
    while (*s) {
        long v = strtol(s, &end, 10);
        if (end == s || v < 1 || v > 8 || o->nscales == MAX_SCALES)
            return -1;
        o->scales[o->nscales++] = (int)v;
        s = *end == ',' ? end + 1 : end;
        if (*end && *end != ',')
            return -1;
    }
    return o->nscales ? 0 : -1;
}

static int parse_scenes(bench_opts *o, const char *s)
{
    o->scene_mask = 0;
    for (; *s; s++) {
        if (*s >= '1' && *s <= '0' + NRUNG)
            o->scene_mask |= 1u << (*s - '1');
        else if (*s == 'c')
            o->scene_mask |= 1u << CONTROL;
        else if (*s != ',')
            return -1;
    }
    return o->scene_mask ? 0 : -1;
}

static void usage(void)
{
    fprintf(stderr, "usage: bench_effects [-r FRAMES] [-R ROUNDS] "
            "[-u LIST] [-s SCENES] [-n] [-a] [-p DIR] [-v] [FILE.den]\n");
}

int main(int argc, char **argv)
{
    bench_opts o;
    vp_volfile vf;
    char err[1024];
    size_t lo[3] = { 0, 0, 0 };
    unsigned char *src;
    float *img;
    int opt, status = 0;

    memset(&o, 0, sizeof o);
    o.frames = 5;
    o.rounds = 1;
    o.scene_mask = (1u << NSCENE) - 1;
    o.scales[0] = 1;
    o.scales[1] = 4;
    o.nscales = 2;
    o.volpack = 1;
    o.path = BRAIN_DEN;
    while ((opt = getopt(argc, argv, "r:R:u:s:nap:vh")) != -1) {
        switch (opt) {
        case 'r':
            o.frames = atoi(optarg);
            if (o.frames < 1 || o.frames > MAX_FRAMES) {
                fprintf(stderr, "bench_effects: error: bad value for '-r': "
                        "'%s' (expected 1..%d)\n", optarg, MAX_FRAMES);
                return 2;
            }
            break;
        case 'R':
            o.rounds = atoi(optarg);
            if (o.rounds < 1 || o.rounds > MAX_ROUNDS) {
                fprintf(stderr, "bench_effects: error: bad value for '-R': "
                        "'%s' (expected 1..%d)\n", optarg, MAX_ROUNDS);
                return 2;
            }
            break;
        case 'a':
            o.lean_all = 1;
            break;
        case 's':
            if (parse_scenes(&o, optarg) < 0) {
                fprintf(stderr, "bench_effects: error: bad value for '-s': "
                        "'%s' (expected a comma list of 1..6 and c)\n",
                        optarg);
                return 2;
            }
            break;
        case 'u':
            if (parse_scales(&o, optarg) < 0) {
                fprintf(stderr, "bench_effects: error: bad value for '-u': "
                        "'%s' (expected a comma list of 1..8, at most %d)\n",
                        optarg, MAX_SCALES);
                return 2;
            }
            break;
        case 'n':
            o.volpack = 0;
            break;
        case 'p':
            o.pngdir = optarg;
            break;
        case 'v':
            o.verbose = verbose = 1;
            break;
        default:
            usage();
            return 2;
        }
    }
    if (optind < argc)
        o.path = argv[optind++];
    if (optind < argc) {
        usage();
        return 2;
    }

    if (vp_volfile_open(&vf, o.path, err, sizeof err) < 0) {
        fprintf(stderr, "bench_effects: error: %s\n", err);
        return 1;
    }
    if (vf.type != VP_TYPE_UINT8) {
        fprintf(stderr, "bench_effects: error: '%s' holds %s voxels "
                "(expected uint8)\n", o.path, vp_type_name(vf.type));
        return 1;
    }
    src = malloc(vf.dim[0] * vf.dim[1] * vf.dim[2]);
    img = malloc((size_t)IMG * IMG * 4 * sizeof *img);
    if (!src || !img) {
        fprintf(stderr, "bench_effects: error: no memory\n");
        return 1;
    }
    /* touch the frame buffer now, so no scene's RSS growth counts it */
    memset(img, 0, (size_t)IMG * IMG * 4 * sizeof *img);
    if (vp_volfile_read(&vf, lo, vf.dim, src, err, sizeof err) < 0) {
        fprintf(stderr, "bench_effects: error: %s\n", err);
        return 1;
    }

    for (int si = 0; si < o.nscales; si++) {
        int s = o.scales[si];
        size_t dim[3];
        unsigned char *vox = src;
        static bench_result ours[NSCENE], vpk[4];
        for (int i = 0; i < 3; i++)
            dim[i] = vf.dim[i] * (size_t)s;
        if (s > 1) {
            vox = malloc(dim[0] * dim[1] * dim[2]);
            if (!vox) {
                fprintf(stderr, "bench_effects: error: no memory for x%d\n",
                        s);
                return 1;
            }
            if (vp_volume_resample(vox, dim, src, vf.dim, VP_TYPE_UINT8, err,
                                   sizeof err) < 0) {
                fprintf(stderr, "bench_effects: error: %s\n", err);
                return 1;
            }
        }
        memset(ours, 0, sizeof ours);
        memset(vpk, 0, sizeof vpk);
        /* rounds interleave the scenes, so that a change of the machine's
         * load during the run spreads over all of them */
        for (int round = 0; round < o.rounds; round++) {
            for (int k = 0; k < NSCENE; k++) {
                if (!(o.scene_mask & (1u << k)))
                    continue;
                note("ours %s, x%d", rung_name[k], s);
                if (bench_ours(&o, vox, dim, k, img, &ours[k], err,
                               sizeof err) < 0) {
                    fprintf(stderr, "bench_effects: error: %s\n", err);
                    status = 1;
                    continue;
                }
                if (round == o.rounds - 1) {
                    char name[64];
                    snprintf(name, sizeof name, "ours_x%d_%c", s,
                             k == CONTROL ? 'c' : '1' + k);
                    write_png_rgba(&o, name, img);
                }
            }
#ifdef HAVE_VOLPACK
            for (int kind = 0; o.volpack && kind < 3; kind++) {
                if (kind == VPK_LEAN && s > 1 && !o.lean_all)
                    continue;
                note("VolPack %s, x%d", vpk_name[kind], s);
                if (bench_volpack(&o, vox, dim, kind, s, img, &vpk[kind],
                                  kind == VPK_GREY ? &vpk[VPK_GREY_RGB]
                                                   : NULL,
                                  err, sizeof err) < 0) {
                    fprintf(stderr, "bench_effects: error: %s\n", err);
                    status = 1;
                }
            }
#endif
        }
        for (int k = 0; k < NSCENE; k++)
            result_finish(&ours[k]);
        report_ladder(&o, s, dim, ours);
#ifdef HAVE_VOLPACK
        if (o.volpack) {
            for (int kind = 0; kind < VPK_COUNT; kind++)
                result_finish(&vpk[kind]);
            report_volpack(s, ours, vpk);
        }
#endif
        if (vox != src)
            free(vox);
    }
    if (!hwm_resettable)
        printf("(*) /proc/self/clear_refs could not reset the peak RSS: "
               "the growth shown is that of the running peak, so a scene "
               "smaller than an earlier one shows too little.\n\n");
    free(img);
    free(src);
    return status;
}
