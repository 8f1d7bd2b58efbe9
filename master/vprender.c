/*
 * vprender.c: the single-process renderer.  Reads the same scene language
 * as the master (common/scene.h), renders each frame with our shear-warp
 * library in one process (volpack/vp.h) and writes PNG frames.  For users
 * without PVM, for tests (the P = 1 reference of the parallel pipeline),
 * and a few tools: making test volumes and comparing images.
 *
 *   vprender [options] SCENE|-      frame commands from SCENE, then stdin
 *   vprender --mkvol KIND N OUT.nrrd        sphere|ml|phantom|ramp, N^3
 *   vprender --resample IN F OUT.nrrd       trilinear, F or FX,FY,FZ
 *   vprender --decimate IN K OUT.nrrd       every K-th voxel, K or KX,KY,KZ
 *   vprender --compare A.png B.png          max abs difference, PSNR, IoU
 */
#include <errno.h>
#include <math.h>
#include <signal.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "clock.h"
#include "frameloop.h"
#include "opt.h"
#include "outfile.h"
#include "png_out.h"
#include "scene.h"
#include "timing.h"
#include "vp.h"

static const char *prog = "vprender";

static void die(const char *fmt, ...)
{
    va_list ap;
    fprintf(stderr, "%s: error: ", prog);
    va_start(ap, fmt);
    vfprintf(stderr, fmt, ap);
    va_end(ap);
    fputc('\n', stderr);
    exit(1);
}

/* A fatal signal while a frame is written must not leave its temporary
 * file: remove it, then die of the signal as before. */
static void on_fatal_signal(int sig)
{
    outfile_remove_temps();
    signal(sig, SIG_DFL);
    raise(sig);
}

static void catch_signals(void)
{
    static const int sigs[] = { SIGINT, SIGTERM, SIGHUP, SIGQUIT, SIGPIPE };
    struct sigaction sa;
    size_t i;

    memset(&sa, 0, sizeof sa);
    sa.sa_handler = on_fatal_signal;
    sigemptyset(&sa.sa_mask);
    for (i = 0; i < sizeof sigs / sizeof sigs[0]; i++)
        sigaddset(&sa.sa_mask, sigs[i]);
    for (i = 0; i < sizeof sigs / sizeof sigs[0]; i++)
        sigaction(sigs[i], &sa, NULL);
}

/* ---- options (one table drives parsing and --help; common/opt.h
 * parses them as the master's: "--timing FILE" or "--timing=FILE") ---- */
struct vopts {
    const char *pattern, *timing;
    int same_name, alpha, stats, quiet, repeat;
};
#define VOFF(f) offsetof(struct vopts, f)
static const opt_def opts[] = {
    {"-o", OPT_STR, 0, 0, "frame%04d.png", "PATTERN", VOFF(pattern),
     "output frame names, one %d (frame index from 0)"},
    {"--same-name", OPT_FLAG, 0, 1, "off", NULL, VOFF(same_name),
     "allow several frames under one output name (a pattern without %d)"},
    {"--alpha", OPT_FLAG, 0, 1, "off", NULL, VOFF(alpha),
     "write RGBA PNGs (default: RGB over the background)"},
    {"--stats", OPT_FLAG, 0, 1, "off", NULL, VOFF(stats),
     "print renderer statistics per frame on stderr"},
    {"--timing", OPT_STR, 0, 0, "none", "FILE.csv", VOFF(timing),
     "write per-frame times as CSV"},
    {"--repeat", OPT_INT, 1, 1000, "1", "N", VOFF(repeat),
     "render each frame N times, report the median"},
    {"--quiet", OPT_FLAG, 0, 1, "off", NULL, VOFF(quiet),
     "no progress output"},
    {"--mkvol", OPT_ACTION, 3, 0, "", "KIND N OUT", 0,
     "write a test volume: sphere, ml, phantom, ramp"},
    {"--resample", OPT_ACTION, 3, 0, "", "IN F OUT", 0,
     "write IN resampled trilinearly by F or FX,FY,FZ (0.1..8 each) as "
     "OUT.nrrd, spacing and origin following the new grid"},
    {"--decimate", OPT_ACTION, 3, 0, "", "IN K OUT", 0,
     "write every K-th (or KX,KY,KZ-th) voxel of IN (exact, 1..64) as "
     "OUT.nrrd, spacing times K"},
    {"--compare", OPT_ACTION, 2, 0, "", "A B", 0,
     "print max abs channel difference, PSNR and silhouette IoU of 2 PNGs"},
    {"--help", OPT_ACTION, 0, 0, "", NULL, 0, "this text"},
    {"-h", OPT_ACTION, 0, 0, "", NULL, 0, "this text"},
    {"--version", OPT_ACTION, 0, 0, "", NULL, 0,
     "print the version and exit"},
};
#define NOPTS (sizeof opts / sizeof opts[0])

static void usage(FILE *f)
{
    char line[1024];
    size_t i;
    fprintf(f, "usage: %s [options] SCENE|-\n"
            "options (--name VALUE or --name=VALUE):\n", prog);
    for (i = 0; i < NOPTS; i++) {
        opt_help_line(&opts[i], line, sizeof line);
        fprintf(f, "%s\n", line);
    }
}

/* ---- tools ---- */

static int tool_compare(const char *a, const char *b)
{
    unsigned char *pa, *pb;
    int wa, ha, wb, hb, maxd = 0;
    char err[2400];
    size_t i, n;
    double se = 0, psnr;
    if (png_in_read(a, &wa, &ha, &pa, err, sizeof err) < 0)
        die("%s", err);
    if (png_in_read(b, &wb, &hb, &pb, err, sizeof err) < 0)
        die("%s", err);
    if (wa != wb || ha != hb)
        die("images differ in size: '%s' is %dx%d, '%s' is %dx%d", a, wa, ha,
            b, wb, hb);
    n = (size_t)wa * ha;
    for (i = 0; i < n * 4; i++) {
        int d = abs((int)pa[i] - (int)pb[i]);
        if (d > maxd)
            maxd = d;
        if (i % 4 != 3)
            se += (double)d * d;
    }
    se /= (double)n * 3;
    psnr = se > 0 ? 10 * log10(255.0 * 255.0 / se) : INFINITY;
    {
        /* silhouettes: alpha >= 1/2 when both images have an alpha
         * channel (some alpha below 255), else pixels more than 8/255
         * away (any channel) from the image's top-left pixel, the
         * background */
        size_t in_a = 0, in_b = 0, both = 0;
        int alpha = 0, ta = 0;
        for (i = 0; i < n; i++) {
            ta |= pa[i * 4 + 3] < 255;
            alpha |= pb[i * 4 + 3] < 255;
        }
        alpha &= ta;
        for (i = 0; i < n; i++) {
            int sa = 0, sb = 0;
            if (alpha) {
                sa = pa[i * 4 + 3] >= 128;
                sb = pb[i * 4 + 3] >= 128;
            } else {
                for (int c = 0; c < 4; c++) {
                    sa |= abs((int)pa[i * 4 + c] - (int)pa[c]) > 8;
                    sb |= abs((int)pb[i * 4 + c] - (int)pb[c]) > 8;
                }
            }
            in_a += (size_t)sa;
            in_b += (size_t)sb;
            both += (size_t)(sa && sb);
        }
        printf("maxdiff %d psnr %.2f iou %.4f\n", maxd, psnr,
               in_a + in_b - both ? (double)both / (double)(in_a + in_b -
                                                            both) : 1.0);
    }
    free(pa);
    free(pb);
    return 0;
}

static void *read_volume(const vp_volfile *vf, char *err, size_t errlen)
{
    size_t lo[3] = {0, 0, 0};
    size_t n = vf->dim[0] * vf->dim[1] * vf->dim[2];
    void *v = malloc(n * vp_type_size(vf->type));
    if (!v) {
        snprintf(err, errlen, "cannot read '%s': out of memory for %zu "
                 "voxels", vf->path, n);
        return NULL;
    }
    if (vp_volfile_read(vf, lo, vf->dim, v, err, errlen) < 0) {
        free(v);
        return NULL;
    }
    return v;
}

static int tool_mkvol(const char *kind, const char *ns, const char *out)
{
    char err[2400], *end;
    long n = strtol(ns, &end, 10);
    size_t dim[3];
    int k;
    void *v;
    if (!strcmp(kind, "sphere"))
        k = VP_GEN_SPHERE;
    else if (!strcmp(kind, "ml"))
        k = VP_GEN_MARSCHNER_LOBB;
    else if (!strcmp(kind, "phantom"))
        k = VP_GEN_PHANTOM;
    else if (!strcmp(kind, "ramp"))
        k = VP_GEN_RAMP;
    else
        die("bad value for '--mkvol': kind '%s' (expected sphere, ml, "
            "phantom or ramp)", kind);
    if (*end || n < 1 || n > 1024)
        die("bad value for '--mkvol': size '%s' (expected 1..1024)", ns);
    dim[0] = dim[1] = dim[2] = (size_t)n;
    v = malloc(dim[0] * dim[1] * dim[2]);
    if (!v)
        die("out of memory");
    if (vp_gen_volume(v, VP_TYPE_UINT8, dim, k, err, sizeof err) < 0 ||
        vp_nrrd_write(out, v, VP_TYPE_UINT8, dim, 0, err, sizeof err) < 0)
        die("%s", err);
    free(v);
    return 0;
}

/* Parse "F" or "FX,FY,FZ" (each in lo..hi) into f[3]; what names the
 * option for messages.  integral: whole numbers only. */
static void parse_factors(const char *what, const char *fs, double lo,
                          double hi, int integral, double f[3])
{
    const char *p = fs;
    int i, n = 0;
    for (i = 0; i < 3; i++) {
        char *end;
        f[i] = strtod(p, &end);
        if (end == p || !(f[i] >= lo && f[i] <= hi) ||
            (integral && f[i] != floor(f[i])))
            die("bad value for '%s': factor '%s' (expected F or FX,FY,FZ, "
                "each %s %g..%g)", what, fs, integral ? "a whole number"
                : "in", lo, hi);
        n++;
        if (*end == '\0')
            break;
        if (*end != ',' || i == 2)
            die("bad value for '%s': factor '%s' (expected F or FX,FY,FZ)",
                what, fs);
        p = end + 1;
    }
    if (n == 1)
        f[1] = f[2] = f[0];
    else if (n != 3)
        die("bad value for '%s': factor '%s' (expected 1 or 3 factors, "
            "F or FX,FY,FZ)", what, fs);
}

/* Write IN resampled (decimate = 0: trilinear by factor f per axis;
 * decimate = 1: every f-th voxel per axis, exact) to OUT.nrrd, with the
 * spacing and origin the new grid has in IN's world and IN's axis
 * directions. */
static int tool_resample(const char *in, const char *fs, const char *out,
                         int decimate)
{
    const char *what = decimate ? "--decimate" : "--resample";
    char err[2400];
    double f[3];
    vp_volfile vf, g;
    size_t odim[3], ts;
    void *v, *o;
    int i, c;
    parse_factors(what, fs, decimate ? 1 : 0.1, decimate ? 64 : 8,
                  decimate, f);
    if (vp_volfile_open(&vf, in, err, sizeof err) < 0)
        die("%s", err);
    v = read_volume(&vf, err, sizeof err);
    if (!v)
        die("%s", err);
    for (i = 0; i < 3; i++) {
        double d = decimate ? (double)((vf.dim[i] - 1) / (size_t)f[i] + 1)
                            : floor(vf.dim[i] * f[i] + 0.5);
        odim[i] = d < 1 ? 1 : (size_t)d;
        if (odim[i] > VP_MAX_DIM)
            die("resampled size %zu on axis %d exceeds %d", odim[i], i,
                VP_MAX_DIM);
    }
    ts = vp_type_size(vf.type);
    o = malloc(odim[0] * odim[1] * odim[2] * ts);
    if (!o)
        die("out of memory");
    g = vf;
    if (decimate) {
        size_t x, y, z, k[3] = {(size_t)f[0], (size_t)f[1], (size_t)f[2]};
        unsigned char *dst = o;
        const unsigned char *src = v;
        for (z = 0; z < odim[2]; z++)
            for (y = 0; y < odim[1]; y++)
                for (x = 0; x < odim[0]; x++, dst += ts)
                    memcpy(dst, src + ((z * k[2] * vf.dim[1] + y * k[1]) *
                                       vf.dim[0] + x * k[0]) * ts, ts);
        /* voxel 0 stays where it was; steps grow by k */
        for (i = 0; i < 3; i++)
            g.spacing[i] = vf.spacing[i] * (double)k[i];
    } else {
        if (vp_volume_resample(o, odim, v, vf.dim, vf.type, err,
                               sizeof err) < 0)
            die("%s", err);
        /* output voxel o samples input index (o + 1/2) r - 1/2 with
         * r = n_in / n_out: the step is r input voxels and voxel 0 sits
         * at r/2 - 1/2 */
        for (i = 0; i < 3; i++) {
            double r = (double)vf.dim[i] / (double)odim[i];
            g.spacing[i] = vf.spacing[i] * r;
            for (c = 0; c < 3; c++)
                g.origin[c] += (0.5 * r - 0.5) * vf.spacing[i] *
                               vf.dir[i][c];
        }
    }
    if (vp_nrrd_write_geom(out, o, vf.type, odim, &g, 0, err,
                           sizeof err) < 0)
        die("%s", err);
    free(v);
    free(o);
    return 0;
}

/* ---- rendering ---- */

struct run {
    const char *pattern;
    int nconv;              /* integer conversions in pattern: 0 or 1 */
    int same_name;          /* --same-name */
    frameloop fl;           /* the frame loop (common/frameloop.h) */
    int alpha, stats, quiet, repeat;
    FILE *timing;
    const char *timing_path;
    vp_context *ctx;
    vp_volfile vf;
    void *voxels;           /* owned */
    char volkey[1100];      /* the volume currently loaded */
    unsigned char *image;   /* owned: the frame in the PNG's 8 bits,
                               width*height*(alpha ? 4 : 3) */
    size_t image_len;
    png_out *png;           /* owned: the PNG writer's state, kept */
    const float *bg;        /* the frame's background (RGB PNGs) */
    int width;              /* the frame's width */
    double conv_ms, conv_cpu_ms;    /* the frame's conversion to 8 bits */
    int frame;
};

/* vp_render_bands' band function: rows [y0, y1) of the float frame to
 * the 8 bits of r->image, the PNG's conversion (png_out.c), timed with
 * the write.  The renderer then needs no float frame: at 512^2 that is
 * 4 MB, against a band's 128 KB. */
static int frame_band(void *arg, int y0, int y1, const float *rgba)
{
    struct run *r = arg;
    int W = r->width;
    size_t ch = r->alpha ? 4 : 3, npix = (size_t)(y1 - y0) * (size_t)W;
    unsigned char *o = r->image + (size_t)y0 * (size_t)W * ch;
    double t0 = clk_mono_ms(), c0 = clk_cpu_ms();
    if (r->alpha)
        png_out_to_rgba8(o, rgba, npix);
    else
        png_out_to_rgb8(o, rgba, npix, r->bg);
    r->conv_ms += clk_mono_ms() - t0;
    r->conv_cpu_ms += clk_cpu_ms() - c0;
    return 0;
}

static int cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return x < y ? -1 : x > y;
}

static void load_volume(struct run *r, const scene *s)
{
    char err[2400], key[1100];
    vp_brick b;
    int i;
    scene_volume_key(&s->vol, key, sizeof key);
    if (r->voxels && !strcmp(key, r->volkey))
        return;
    if (scene_volume_open(&s->vol, &r->vf, err, sizeof err) < 0)
        die("%s", err);
    free(r->voxels);
    r->voxels = read_volume(&r->vf, err, sizeof err);
    if (!r->voxels)
        die("%s", err);
    memset(&b, 0, sizeof b);
    for (i = 0; i < 3; i++) {
        b.dim[i] = b.hi[i] = b.ghi[i] = r->vf.dim[i];
        b.lo[i] = b.glo[i] = 0;
    }
    if (vp_volume_set(r->ctx, &b, r->vf.type, r->voxels) < 0)
        die("volume '%s': %s", s->vol.path, vp_error(r->ctx));
    {
        double m[12];
        vp_volfile_xform(&r->vf, m);
        if (vp_volume_xform_set(r->ctx, m) < 0)
            die("volume '%s': %s", s->vol.path, vp_error(r->ctx));
    }
    snprintf(r->volkey, sizeof r->volkey, "%s", key);
}

/* One frame: render the scene in this process, write it, time it. */
static int render_frame(frameloop *fl, scene *s, const char *file,
                        int lineno)
{
    struct run *r = fl->arg;
    char err[2400], name[2100], where[1200], fx[128], built[128];
    double t0, t1, times[1000], wt, c0, wc;
    size_t need = (size_t)s->p.width * s->p.height * (r->alpha ? 4 : 3);
    int i;
    vp_stats st;

    snprintf(where, sizeof where, "%s:%d: ", file, lineno);
    if (frameloop_output(fl, s, r->frame, where, name, sizeof name))
        die("%s", fl->err);
    load_volume(r, s);
    if (vp_params_set(r->ctx, &s->p) < 0)
        die("frame %d: %s", r->frame, vp_error(r->ctx));
    if (need > r->image_len) {
        free(r->image);
        r->image = malloc(need);
        if (!r->image)
            die("out of memory for a %dx%d image", s->p.width, s->p.height);
        r->image_len = need;
    }
    r->bg = s->p.background;
    r->width = s->p.width;
    for (i = 0; i < r->repeat; i++) {
        r->conv_ms = r->conv_cpu_ms = 0;
        t0 = clk_mono_ms();
        if (vp_render_bands(r->ctx, VP_BAND_ROWS, frame_band, r) < 0)
            die("frame %d: %s", r->frame, vp_error(r->ctx));
        times[i] = clk_mono_ms() - t0 - r->conv_ms;
        if (i == 0)
            vp_stats_get(r->ctx, &st);
    }
    qsort(times, (size_t)r->repeat, sizeof times[0], cmp_double);
    t0 = clk_mono_ms();
    c0 = clk_cpu_ms();
    if (png_out_write8(r->png, name, s->p.width, s->p.height, r->alpha ? 4 : 3,
                       r->image, err, sizeof err) < 0)
        die("%s", err);
    t1 = clk_mono_ms();
    wt = t1 - t0 + r->conv_ms;
    wc = clk_cpu_ms() - c0 + r->conv_cpu_ms;
    vp_effects_names(st.effects, fx, sizeof fx);
    vp_built_names(st.rebuilt, built, sizeof built);
    if (r->timing) {
        timing_row t;
        memset(&t, 0, sizeof t);
        t.frame = r->frame;
        t.pes = 1;
        t.render_ms = times[r->repeat / 2];
        t.write_ms = wt;
        t.write_cpu_ms = wc;
        t.total_ms = times[r->repeat / 2] + wt;
        t.imbalance = 1;
        t.classify_ms = st.classify_ms;
        t.shade_ms = st.shade_ms;
        t.vp_composite_ms = st.composite_ms;
        t.warp_ms = st.warp_ms;
        t.nonempty_voxels = st.nonempty_voxels;
        t.bytes_per_voxel = st.bytes_per_voxel;
        t.effects = st.effects;
        t.rebuilt = st.rebuilt;
        if (timing_write(r->timing, &t) != 0)
            die("frame %d: cannot write '%s': %s", r->frame, r->timing_path,
                strerror(errno));
    }
    if (r->stats)
        fprintf(stderr, "frame %d: %s render %.3f ms (median of %d) "
                "classify %.3f shade %.3f composite %.3f warp %.3f ms; "
                "classified %zu bytes, %.2f bytes/voxel, %zu non-empty "
                "voxels; effects %s; rebuilt %s\n", r->frame, name,
                times[r->repeat / 2], r->repeat, st.classify_ms, st.shade_ms,
                st.composite_ms, st.warp_ms, st.classified_bytes,
                st.bytes_per_voxel, st.nonempty_voxels, fx, built);
    else if (!r->quiet && isatty(2))
        fprintf(stderr, "\rframe %d: %s (%.1f ms)   ", r->frame, name,
                times[r->repeat / 2]);
    r->frame++;
    return 0;
}

static void line_error(frameloop *fl, const char *msg)
{
    (void)fl;
    fprintf(stderr, "%s: error: %s\n", prog, msg);
}

static void on_terminal(frameloop *fl)
{
    struct run *r = fl->arg;

    if (!r->quiet)
        fprintf(stderr, "%s: reading frame commands from the terminal "
                "(end with 'quit' or Ctrl-D)\n", prog);
}

/* Every line of the scene file, every volume header and output name it
 * names, before anything is rendered (as the master checks them before
 * it spawns), on a copy of the scene. */
static void check_scene_file(struct run *r, const scene *init,
                             const char *path)
{
    scene *chk = malloc(sizeof *chk);

    if (!chk)
        die("out of memory");
    *chk = *init;
    r->fl.pattern = r->pattern;
    r->fl.nconv = r->nconv;
    r->fl.same_name = r->same_name;
    if (frameloop_check_file(&r->fl, chk, path) < 0)
        die("%s", r->fl.err);
    free(chk);
}

/* Frame commands: the scene file, then standard input (as the master
 * does), so batch scripts can pipe frames in. */
static void run_frames(struct run *r, scene *s, const char *scene_path)
{
    r->fl.render = render_frame;
    r->fl.line_error = line_error;
    r->fl.on_terminal = on_terminal;
    r->fl.arg = r;
    r->fl.pattern = r->pattern;
    r->fl.nconv = r->nconv;
    r->fl.same_name = r->same_name;
    if (frameloop_run(&r->fl, s, strcmp(scene_path, "-") != 0 ? scene_path
                      : NULL) == FRAMELOOP_ERR)
        die("%s", r->fl.err);
}

int main(int argc, char **argv)
{
    struct run r;
    scene *s;
    const char *scene_path = NULL, *timing_path = NULL;

    memset(&r, 0, sizeof r);
    {
        struct vopts o = {"frame%04d.png", NULL, 0, 0, 0, 0, 1};
        opt_parser p;
        const opt_def *d = NULL;
        const char *word = NULL, *args[OPT_ACTION_MAX];
        char err[1200];
        int rc;

        opt_begin(&p, argc, argv);
        while ((rc = opt_next(&p, opts, NOPTS, &o, &d, &word, args, err,
                              sizeof err)) != OPT_END) {
            if (rc < 0)
                die("%s (see '%s --help')", err, prog);
            if (rc == OPT_WORD) {
                if (scene_path)
                    die("more than one scene given ('%s' and '%s')",
                        scene_path, word);
                scene_path = word;
            } else if (rc == OPT_DO) {
                const char *n = d->name;
                if (!strcmp(n, "--help") || !strcmp(n, "-h")) {
                    usage(stdout);
                    return 0;
                }
                if (!strcmp(n, "--version")) {
                    const char *name = strrchr(argv[0], '/');
                    opt_version_line(name ? name + 1 : argv[0], err,
                                     sizeof err);
                    printf("%s\n", err);
                    return 0;
                }
                if (!strcmp(n, "--compare"))
                    return tool_compare(args[0], args[1]);
                if (!strcmp(n, "--mkvol"))
                    return tool_mkvol(args[0], args[1], args[2]);
                return tool_resample(args[0], args[1], args[2],
                                     !strcmp(n, "--decimate"));
            }
        }
        r.pattern = o.pattern;
        r.same_name = o.same_name;
        r.alpha = o.alpha;
        r.stats = o.stats;
        r.quiet = o.quiet;
        r.repeat = o.repeat;
        timing_path = o.timing;
    }
    if (!scene_path) {
        usage(stderr);
        die("no scene given (expected a file or '-' for standard input)");
    }
    {   /* at most one integer conversion, as the master (outfile.h) */
        char err[1200];
        if (outfile_pattern_check(r.pattern, &r.nconv, err, sizeof err))
            die("%s", err);
    }
    catch_signals();

    s = malloc(sizeof *s);
    if (!s)
        die("out of memory");
    scene_init(s);
    if (strcmp(scene_path, "-") != 0) {
        /* validate the whole file before rendering anything */
        char dir[1024], *slash;
        scene_set_dir(s, NULL);
        snprintf(dir, sizeof dir, "%s", scene_path);
        slash = strrchr(dir, '/');
        if (slash) {
            *slash = '\0';
            scene_set_dir(s, dir[0] ? dir : "/");
        }
        check_scene_file(&r, s, scene_path);
    }
    r.ctx = vp_context_new();
    r.png = png_out_new();
    if (!r.ctx || !r.png)
        die("out of memory");
    if (timing_path) {
        char err[1200];
        r.timing = timing_open(timing_path, err, sizeof err);
        if (!r.timing)
            die("%s", err);
        r.timing_path = timing_path;
    }
    run_frames(&r, s, scene_path);
    if (!r.quiet && !r.stats && isatty(2) && r.frame)
        fputc('\n', stderr);
    if (r.timing && fclose(r.timing) != 0)
        die("cannot write '%s': %s", timing_path, strerror(errno));
    vp_context_free(r.ctx);
    png_out_free(r.png);
    free(r.voxels);
    free(r.image);
    free(s);
    return 0;
}
