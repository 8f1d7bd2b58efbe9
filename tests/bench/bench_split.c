/*
 * bench_split.c: what splitting a volume into two bricks costs the
 * renderer.  Renders an orbit of a scene three ways in one process, in
 * turns frame by frame: the whole volume, and the two bricks of a cut
 * (each its own context with its ghost border, as a PE holds it), and
 * prints the median render CPU time of each (this thread's, so other
 * processes' load does not stretch it) with the bricks' sum over the
 * whole, and the voxels each shaded (vp_stats.shaded_voxels).  Every frame is a new view, as in an orbit through the master.
 *
 *   bench_split [-a AXIS] [-c CUT] [-f FRAMES] [-w whole|lo|hi|all] [-v]
 *               SCENE
 *
 * SCENE sets the volume and the look (no render lines); the orbit turns
 * 360/FRAMES degrees around y a frame (default 36), after one untimed
 * orbit (every axis copy classified).  The cut is at voxel CUT (default
 * the middle) of AXIS (0 x, 1 y, 2 z; default 1).  -w renders only one
 * of the three (for callgrind --toggle-collect=timed_render); -v prints
 * every frame's times.
 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "clock.h"
#include "timing.h"
#include "scene.h"
#include "vp.h"

static double median(double *v, int n)
{
    return timing_median(v, (size_t)n);
}

/* The timed renders (the second orbit), apart for callgrind's
 * --toggle-collect=timed_render: the first orbit classifies. */
__attribute__((noinline)) static int timed_render(vp_context *ctx,
                                                  vp_interm *im)
{
    return vp_render_interm_keep(ctx, im);
}

static void die(const char *what, const char *msg)
{
    fprintf(stderr, "bench_split: %s: %s\n", what, msg);
    exit(1);
}

/* A context holding brick [lo, hi) of vf's volume with its ghost border
 * (the whole volume when lo = 0, hi = dim), as pe_volume sets one up. */
static vp_context *brick_new(const vp_volfile *vf, const size_t lo[3],
                             const size_t hi[3], void **vox)
{
    char err[1200];
    vp_brick b;
    size_t n = 1;
    double m[12];
    vp_context *ctx = vp_context_new();

    if (!ctx)
        die("context", "out of memory");
    memset(&b, 0, sizeof b);
    for (int a = 0; a < 3; a++) {
        b.dim[a] = vf->dim[a];
        b.lo[a] = lo[a];
        b.hi[a] = hi[a];
        b.glo[a] = lo[a] > VP_GHOST ? lo[a] - VP_GHOST : 0;
        b.ghi[a] = hi[a] + VP_GHOST < vf->dim[a] ? hi[a] + VP_GHOST
                                                 : vf->dim[a];
        n *= b.ghi[a] - b.glo[a];
    }
    *vox = malloc(n * vp_type_size(vf->type));
    if (!*vox)
        die(vf->path, "out of memory for the brick");
    if (vp_volfile_read(vf, b.glo, b.ghi, *vox, err, sizeof err) < 0)
        die(vf->path, err);
    if (vp_volume_set(ctx, &b, vf->type, *vox) < 0)
        die(vf->path, vp_error(ctx));
    vp_volfile_xform(vf, m);
    if (vp_volume_xform_set(ctx, m) < 0)
        die(vf->path, vp_error(ctx));
    return ctx;
}

int main(int argc, char **argv)
{
    char line[2048], err[2400], rot[64];
    const char *path = NULL, *which = "all";
    int axis = 1, frames = 36, lineno = 0, verbose = 0;
    long cut = -1;
    scene s;
    vp_volfile vf;
    FILE *f;

    for (int i = 1; i < argc; i++) {
        if (!strcmp(argv[i], "-a") && i + 1 < argc)
            axis = atoi(argv[++i]);
        else if (!strcmp(argv[i], "-c") && i + 1 < argc)
            cut = atol(argv[++i]);
        else if (!strcmp(argv[i], "-f") && i + 1 < argc)
            frames = atoi(argv[++i]);
        else if (!strcmp(argv[i], "-w") && i + 1 < argc)
            which = argv[++i];
        else if (!strcmp(argv[i], "-v"))
            verbose = 1;
        else if (argv[i][0] != '-' && !path)
            path = argv[i];
        else
            die("usage", "bench_split [-a AXIS] [-c CUT] [-f FRAMES] "
                "[-w whole|lo|hi|all] SCENE");
    }
    if (!path || axis < 0 || axis > 2 || frames < 1 || frames > 3600)
        die("usage", "bench_split [-a 0..2] [-c CUT] [-f 1..3600] "
            "[-w whole|lo|hi|all] SCENE");
    scene_init(&s);
    if (!(f = fopen(path, "r")))
        die(path, "cannot open");
    while (scene_read_line(&s, f, path, ++lineno, line, sizeof line) > 0)
        if (scene_feed(&s, path, lineno, line) < 0)
            die(path, s.err);
    fclose(f);
    if (!s.have_volume)
        die(path, "no volume line");
    if (scene_volume_open(&s.vol, &vf, err, sizeof err) < 0)
        die(s.vol.path, err);
    if (cut < 0)
        cut = (long)vf.dim[axis] / 2;
    if (cut < 1 || (size_t)cut >= vf.dim[axis])
        die("-c", "the cut must leave both bricks a voxel");

    size_t lo[3][3], hi[3][3];
    vp_context *ctx[3];
    void *data[3];
    double *ms[3], *shd[3], *cmp[3], *vox[3];
    int on[3];
    for (int q = 0; q < 3; q++) {
        for (int a = 0; a < 3; a++) {
            lo[q][a] = 0;
            hi[q][a] = vf.dim[a];
        }
        if (q == 1)
            hi[q][axis] = (size_t)cut;
        if (q == 2)
            lo[q][axis] = (size_t)cut;
        on[q] = !strcmp(which, "all") ||
                !strcmp(which, q == 0 ? "whole" : q == 1 ? "lo" : "hi");
        ctx[q] = on[q] ? brick_new(&vf, lo[q], hi[q], &data[q]) : NULL;
        ms[q] = calloc((size_t)frames, sizeof(double));
        shd[q] = calloc((size_t)frames, sizeof(double));
        cmp[q] = calloc((size_t)frames, sizeof(double));
        vox[q] = calloc((size_t)frames, sizeof(double));
        if (!ms[q] || !shd[q] || !cmp[q] || !vox[q])
            die("times", "out of memory");
    }
    snprintf(rot, sizeof rot, "rotate y %.6f", 360.0 / frames);
    for (int pass = 0; pass < 2; pass++)
        for (int fr = 0; fr < frames; fr++) {
            if (scene_feed(&s, "orbit", fr, rot) < 0)
                die("orbit", s.err);
            for (int q = 0; q < 3; q++) {
                vp_interm im;
                vp_stats st;
                double c0;
                if (!on[q])
                    continue;
                if (vp_params_set(ctx[q], &s.p) < 0)
                    die("params", vp_error(ctx[q]));
                c0 = clk_cpu_ms();
                if ((pass ? timed_render(ctx[q], &im)
                          : vp_render_interm_keep(ctx[q], &im)) < 0)
                    die("render", vp_error(ctx[q]));
                ms[q][fr] = clk_cpu_ms() - c0;
                vp_stats_get(ctx[q], &st);
                shd[q][fr] = st.shade_ms;
                cmp[q][fr] = st.composite_ms;
                vox[q][fr] = (double)st.shaded_voxels;
            }
        }
    double m[3] = {0, 0, 0}, *sum = calloc((size_t)frames, sizeof(double));
    if (!sum)
        die("times", "out of memory");
    for (int fr = 0; fr < frames; fr++) {
        sum[fr] = (ms[1][fr] + ms[2][fr]) / (ms[0][fr] > 0 ? ms[0][fr] : 1);
        if (verbose)
            printf("frame %d: whole %.2f lo %.2f hi %.2f ms, voxels shaded "
                   "%.0f %.0f %.0f\n", fr, ms[0][fr], ms[1][fr], ms[2][fr],
                   vox[0][fr], vox[1][fr], vox[2][fr]);
    }
    for (int q = 0; q < 3; q++)
        if (on[q])
            m[q] = median(ms[q], frames);
    printf("axis %d cut %ld, %d frames, median render CPU ms: whole %.2f "
           "lo %.2f hi %.2f lo+hi %.2f", axis, cut, frames, m[0], m[1], m[2],
           m[1] + m[2]);
    if (on[0] && on[1] && on[2])
        printf(" (lo+hi)/whole median of frames %.3f",
               median(sum, frames));
    printf("\n");
    for (int q = 0; q < 3; q++)
        if (on[q])
            printf("%-5s render CPU %.2f, of which shading tables %.2f, "
                   "composite %.2f (wall); voxels shaded %.0f\n",
                   q == 0 ? "whole" : q == 1 ? "lo" : "hi", m[q],
                   median(shd[q], frames), median(cmp[q], frames),
                   median(vox[q], frames));
    for (int q = 0; q < 3; q++) {
        vp_context_free(ctx[q]);
        if (on[q])
            free(data[q]);
        free(vox[q]);
        free(ms[q]);
        free(shd[q]);
        free(cmp[q]);
    }
    free(sum);
    return 0;
}
