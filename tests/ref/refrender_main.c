/*
 * refrender_main.c: bin/refrender, the reference renderer as a program.
 *
 *   refrender [--step S] [--threads N] [-o OUT.png] [--float OUT] SCENE
 *
 * Reads the scene language (common/scene.h) from SCENE ("-" for standard
 * input) and renders every 'render' line with the reference ray caster
 * (tests/ref/ref.h; a double-precision ray caster independent of our
 * shear-warp renderer, Lacroute & Levoy 1994).
 *
 * Output of frame i (0-based):
 *  - PNG: the path of -o when given (if it holds a printf conversion such
 *    as %04d it is formatted with i), else the scene's 'render FILE', else
 *    ref%04d.png.  8-bit RGB composited over the scene's background.
 *  - --float OUT (same naming rule): OUT ending in .pfm gets a PFM colour
 *    image ("PF", little-endian, scale -1, rows BOTTOM first as PFM
 *    requires) of the premultiplied RGB (that is, over black); any other
 *    name gets a raw dump of width*height*4 little-endian float32,
 *    premultiplied RGBA, rows TOP first, no header.
 * One line per frame goes to stdout: file, size, step, seconds.
 * Exit status 0, or 1 with "refrender: error: ..." on stderr.
 */
#include <errno.h>
#include <libgen.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "clock.h"
#include "opt.h"
#include "png_out.h"
#include "ref.h"
#include "scene.h"
#include "vp.h"

struct loaded {
    scene_volume desc;      /* what is loaded (compared to the scene's) */
    void *vox;              /* OWNED */
    size_t dim[3];
    int type;
    double xform[12];       /* index -> world (vp_volfile_xform) */
    int ok;
};

static void usage(FILE *f)
{
    fprintf(f, "usage: refrender [--step S] [--threads N] [-o OUT.png] "
               "[--float OUT.pfm|OUT.raw] SCENE\n"
               "  --step S      sample spacing in voxel lengths (default "
               "0.25, 1e-4..16)\n"
               "  --threads N   worker threads (default: one per CPU)\n"
               "  -o OUT.png    PNG path (may hold %%d for the frame)\n"
               "  --float OUT   float image: .pfm (PF colour) or raw RGBA "
               "float32\n");
}

/* Build the output name of frame i from a pattern (printf with i when it
 * holds a '%'). */
static void frame_name(char *out, size_t len, const char *pat, int i)
{
    if (strchr(pat, '%')) {
        /* the pattern is the user's own command-line argument */
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wformat-nonliteral"
        snprintf(out, len, pat, i);
#pragma GCC diagnostic pop
    } else {
        snprintf(out, len, "%s", pat);
    }
}

static int write_float(const char *path, const double *img, int w, int h)
{
    FILE *f = fopen(path, "wb");
    size_t len = strlen(path);
    int pfm = len >= 4 && strcmp(path + len - 4, ".pfm") == 0, x, y, c;

    if (!f) {
        fprintf(stderr, "refrender: error: cannot open '%s': %s\n", path,
                strerror(errno));
        return -1;
    }
    if (pfm)
        fprintf(f, "PF\n%d %d\n-1.0\n", w, h);
    for (y = 0; y < h; y++) {
        int row = pfm ? h - 1 - y : y;
        for (x = 0; x < w; x++)
            for (c = 0; c < (pfm ? 3 : 4); c++) {
                float v = (float)img[((size_t)row * w + x) * 4 + c];
                unsigned char b[4];
                uint32_t u;
                memcpy(&u, &v, 4);
                b[0] = (unsigned char)u;
                b[1] = (unsigned char)(u >> 8);
                b[2] = (unsigned char)(u >> 16);
                b[3] = (unsigned char)(u >> 24);
                fwrite(b, 1, 4, f);
            }
    }
    if (ferror(f) | fclose(f)) {
        fprintf(stderr, "refrender: error: cannot write '%s'\n", path);
        return -1;
    }
    return 0;
}

/* Load the scene's volume unless it is the one already loaded. */
static int load_volume(struct loaded *ld, const scene_volume *sv)
{
    vp_volfile vf;
    char err[1024];
    size_t lo[3] = {0, 0, 0}, n, esz;
    int rc;

    if (ld->ok && memcmp(&ld->desc, sv, sizeof *sv) == 0)
        return 0;
    free(ld->vox);
    ld->vox = NULL;
    ld->ok = 0;
    rc = scene_volume_open(sv, &vf, err, sizeof err);
    if (rc < 0) {
        fprintf(stderr, "refrender: error: %s\n", err);
        return -1;
    }
    esz = vp_type_size(vf.type);
    n = vf.dim[0] * vf.dim[1] * vf.dim[2];
    if (!esz || !(ld->vox = malloc(n * esz))) {
        fprintf(stderr, "refrender: error: cannot allocate %zu voxels of "
                "'%s'\n", n, sv->path);
        return -1;
    }
    if (vp_volfile_read(&vf, lo, vf.dim, ld->vox, err, sizeof err) < 0) {
        fprintf(stderr, "refrender: error: %s\n", err);
        free(ld->vox);
        ld->vox = NULL;
        return -1;
    }
    memcpy(ld->dim, vf.dim, sizeof ld->dim);
    ld->type = vf.type;
    vp_volfile_xform(&vf, ld->xform);
    ld->desc = *sv;
    ld->ok = 1;
    return 0;
}

static int render_frame(const scene *s, struct loaded *ld, const ref_opts *o,
                        const char *png_pat, const char *float_pat)
{
    const vp_params *p = &s->p;
    size_t npx = (size_t)p->width * p->height, i;
    double *img = malloc(npx * 4 * sizeof *img), t0;
    float *f = malloc(npx * 4 * sizeof *f);
    char name[1100], fname[1100], err[512];
    int rc = -1, frame = s->frames - 1;

    if (!img || !f) {
        fprintf(stderr, "refrender: error: cannot allocate a %dx%d image\n",
                p->width, p->height);
        goto out_free;
    }
    if (load_volume(ld, &s->vol) < 0)
        goto out_free;
    t0 = clk_mono_ms() / 1e3;
    {
        ref_opts ox = *o;   /* the volume's index-to-world transform */
        memcpy(ox.xform, ld->xform, sizeof ox.xform);
        rc = ref_render_opts(img, p, ld->vox, ld->type, ld->dim, &ox, err,
                             sizeof err);
    }
    if (rc < 0) {
        rc = -1;
        fprintf(stderr, "refrender: error: frame %d: %s\n", frame, err);
        goto out_free;
    }
    rc = -1;            /* until the frame is written */
    t0 = clk_mono_ms() / 1e3 - t0;
    if (png_pat)
        frame_name(name, sizeof name, png_pat, frame);
    else if (s->render_file[0])
        snprintf(name, sizeof name, "%s", s->render_file);
    else
        snprintf(name, sizeof name, "ref%04d.png", frame);
    for (i = 0; i < npx * 4; i++)
        f[i] = (float)img[i];
    if (png_out_write(NULL, name, p->width, p->height, f, p->background, 0, err,
                      sizeof err) < 0) {
        fprintf(stderr, "refrender: error: %s\n", err);
        goto out_free;
    }
    if (float_pat) {
        frame_name(fname, sizeof fname, float_pat, frame);
        if (write_float(fname, img, p->width, p->height) < 0)
            goto out_free;
    }
    printf("refrender: frame %d: %s %dx%d step %g %.3f s\n", frame, name,
           p->width, p->height, o->step, t0);
    fflush(stdout);
    rc = 0;
out_free:
    free(img);
    free(f);
    return rc;
}

int main(int argc, char **argv)
{
    const char *png_pat = NULL, *float_pat = NULL, *path = NULL;
    struct loaded ld;
    ref_opts o;
    scene *s;
    FILE *in;
    char *line = NULL;
    size_t cap = 0;
    int i, lineno = 0, rc = 0;

    ref_opts_default(&o);
    for (i = 1; i < argc; i++) {
        char *end;
        if (strcmp(argv[i], "--step") == 0 && i + 1 < argc) {
            o.step = strtod(argv[++i], &end);
            if (*end || !(o.step >= 1e-4 && o.step <= 16)) {
                fprintf(stderr, "refrender: error: bad value for '--step': "
                        "'%s' (expected 1e-4..16)\n", argv[i]);
                return 1;
            }
        } else if (strcmp(argv[i], "--threads") == 0 && i + 1 < argc) {
            long t = strtol(argv[++i], &end, 10);
            if (*end || t < 1 || t > 8) {
                fprintf(stderr, "refrender: error: bad value for "
                        "'--threads': '%s' (expected 1..8)\n", argv[i]);
                return 1;
            }
            o.threads = (int)t;
        } else if (strcmp(argv[i], "-o") == 0 && i + 1 < argc) {
            png_pat = argv[++i];
        } else if (strcmp(argv[i], "--float") == 0 && i + 1 < argc) {
            float_pat = argv[++i];
        } else if (strcmp(argv[i], "-h") == 0 ||
                   strcmp(argv[i], "--help") == 0) {
            usage(stdout);
            return 0;
        } else if (strcmp(argv[i], "--version") == 0) {
            char v[128];
            opt_version_line("refrender", v, sizeof v);
            printf("%s\n", v);
            return 0;
        } else if (argv[i][0] == '-' && argv[i][1]) {
            fprintf(stderr, "refrender: error: unknown option '%s'\n",
                    argv[i]);
            usage(stderr);
            return 1;
        } else if (!path) {
            path = argv[i];
        } else {
            fprintf(stderr, "refrender: error: more than one scene ('%s', "
                    "'%s')\n", path, argv[i]);
            return 1;
        }
    }
    if (!path) {
        usage(stderr);
        return 1;
    }
    if (strcmp(path, "-") == 0) {
        in = stdin;
    } else if (!(in = fopen(path, "r"))) {
        fprintf(stderr, "refrender: error: cannot open scene '%s': %s\n",
                path, strerror(errno));
        return 1;
    }
    if (!(s = malloc(sizeof *s))) {
        fprintf(stderr, "refrender: error: out of memory\n");
        return 1;
    }
    scene_init(s);
    if (in != stdin) {
        char *dup = strdup(path);
        scene_set_dir(s, dup ? dirname(dup) : NULL);
        free(dup);
    }
    memset(&ld, 0, sizeof ld);
    while (getline(&line, &cap, in) >= 0) {
        int r = scene_feed(s, in == stdin ? "-" : path, ++lineno, line);
        if (r < 0) {
            fprintf(stderr, "refrender: error: %s\n", s->err);
            rc = 1;
            break;
        }
        if (r == SCENE_QUIT)
            break;
        if (r == SCENE_RENDER) {
            if (render_frame(s, &ld, &o, png_pat, float_pat) < 0) {
                rc = 1;
                break;
            }
            scene_rendered(s);
        }
    }
    free(line);
    free(ld.vox);
    free(s);
    if (in != stdin)
        fclose(in);
    return rc;
}
