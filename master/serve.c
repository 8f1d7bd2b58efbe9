/*
 * serve.c: the frame loop of bin/master --serve (see web.h).
 *
 * The scene file gives the starting state.  The HTTP threads (web.c)
 * check each command from the page with the scene parser against a copy
 * of the newest state and, when every line is valid, make the copy the
 * newest state (serve_command).  This loop, on the main thread, renders
 * whatever state is newest when it is free, so views posted while a
 * frame renders replace each other and only the last one is drawn.  A
 * frame asked for by a drag renders at one slice per voxel; when the drag
 * ends (the page says so, or no new view came for REFINE_MS) the same
 * state renders again at the scene's quality.  Every frame goes to PE 0
 * through pvmrun_frame, as a scene file's frames do.
 */
#include <errno.h>
#include <limits.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "outfile.h"
#include "png_out.h"
#include "web.h"

#define REFINE_MS 300   /* no new view for this long: refine */

/* ---- colour presets ---- */

typedef struct preset {
    const char *name;
    int n;
    float pt[8][4];     /* t in 0..1 over the volume's range, R G B */
} preset;

static const preset presets[] = {
    { "grey", 2, {{0, 0, 0, 0}, {1, 1, 1, 1}} },
    { "bone", 4, {{0, 0, 0, 0}, {0.375f, 0.32f, 0.32f, 0.45f},
                  {0.75f, 0.65f, 0.78f, 0.78f}, {1, 1, 1, 1}} },
    { "hot", 4, {{0, 0, 0, 0}, {0.4f, 1, 0, 0}, {0.8f, 1, 1, 0},
                 {1, 1, 1, 1}} },
    { "cool-warm", 3, {{0, 0.23f, 0.3f, 0.75f}, {0.5f, 0.87f, 0.87f, 0.87f},
                       {1, 0.71f, 0.02f, 0.15f}} },
    { "rainbow", 5, {{0, 0, 0, 1}, {0.25f, 0, 1, 1}, {0.5f, 0, 1, 0},
                     {0.75f, 1, 1, 0}, {1, 1, 0, 0}} },
};
#define NPRESETS (sizeof presets / sizeof presets[0])

const char *serve_preset_names(void)
{
    return "grey bone hot cool-warm rainbow";
}

/* 'preset NAME' as a 'color' line over the volume's value range. */
static int preset_line(const web_shared *sh, const char *name, char *out,
                       size_t len, char *err, size_t errlen)
{
    const preset *p = NULL;
    size_t i, k;
    double lo = sh->vmin, hi = sh->vmax > sh->vmin ? sh->vmax : sh->vmin + 1;
    int n;

    for (i = 0; i < NPRESETS; i++)
        if (strcmp(presets[i].name, name) == 0)
            p = &presets[i];
    if (p == NULL) {
        snprintf(err, errlen, "unknown preset '%s' (expected one of %s)",
                 name, serve_preset_names());
        return -1;
    }
    n = snprintf(out, len, "color");
    for (k = 0; k < (size_t)p->n && n > 0 && (size_t)n < len; k++)
        n += snprintf(out + n, len - (size_t)n, " %.9g %.9g %.9g %.9g",
                      lo + (hi - lo) * p->pt[k][0], (double)p->pt[k][1],
                      (double)p->pt[k][2], (double)p->pt[k][3]);
    return 0;
}

/* ---- commands from the page ---- */

/* Scene commands the page may send: no 'volume' (a path), no 'render'
 * (a file name), no 'image' and no 'quit' (its own route). */
static int page_command_ok(const char *cmd)
{
    static const char *ok[] = {
        "background", "opacity", "color", "min-opacity", "max-ray-opacity",
        "shading", "light", "depthcue", "quality", "mode", "view", "rotate",
        "scale", "translate", "preset", "max-anisotropy"};
    size_t i;

    for (i = 0; i < sizeof ok / sizeof ok[0]; i++)
        if (strcmp(cmd, ok[i]) == 0)
            return 1;
    return 0;
}

int serve_command(web_shared *sh, const char *body, int interactive,
                  char *err, size_t errlen)
{
    scene *tmp = malloc(sizeof *tmp);
    char line[8192], cmd[32], arg[64], pline[600];
    const char *p = body, *nl;
    int lineno = 0, rc = -1, any = 0;

    if (tmp == NULL) {
        snprintf(err, errlen, "out of memory");
        return -1;
    }
    *tmp = *sh->want;
    while (*p) {
        size_t n;
        nl = strchr(p, '\n');
        n = nl ? (size_t)(nl - p) : strlen(p);
        lineno++;
        if (n >= sizeof line) {
            snprintf(err, errlen, "line %d: too long (expected at most %zu "
                     "characters)", lineno, sizeof line - 1);
            goto out_free;
        }
        memcpy(line, p, n);
        line[n] = '\0';
        p += n + (nl ? 1 : 0);
        cmd[0] = arg[0] = '\0';
        if (sscanf(line, " %31s %63s", cmd, arg) < 1 || cmd[0] == '#')
            continue;
        if (!page_command_ok(cmd)) {
            snprintf(err, errlen, "line %d: '%s' is not allowed from the "
                     "page (expected a setting or view command)", lineno,
                     cmd);
            goto out_free;
        }
        if (strcmp(cmd, "preset") == 0) {
            if (preset_line(sh, arg, pline, sizeof pline, err, errlen))
                goto out_free;
            if (scene_feed(tmp, "page", lineno, pline) < 0)
                goto out_scene_err;
        } else if (scene_feed(tmp, "page", lineno, line) < 0) {
            goto out_scene_err;
        }
        any = 1;
    }
    if (!any) {
        snprintf(err, errlen, "no command (expected scene lines such as "
                 "'opacity scalar 0 0 255 1')");
        goto out_free;
    }
    *sh->want = *tmp;
    sh->want_seq++;
    sh->want_interactive = interactive;
    sh->state_seq++;
    pthread_cond_signal(&sh->wake);
    rc = 0;
    goto out_free;
out_scene_err:
    snprintf(err, errlen, "%s", tmp->err);
out_free:
    free(tmp);
    return rc;
}

/* ---- the volume's histogram ---- */

static double voxel_value(const void *buf, size_t i, int type)
{
    switch (type) {
    case VP_TYPE_UINT8: return ((const uint8_t *)buf)[i];
    case VP_TYPE_UINT16: return ((const uint16_t *)buf)[i];
    default: return ((const float *)buf)[i];
    }
}

/* Two passes over the file, slab by slab: the range, then the counts. */
static int histogram(web_shared *sh, const scene *s, char *err,
                     size_t errlen)
{
    vp_volfile vf;
    size_t ts, plane, nz, z, i, lo[3] = {0, 0, 0}, hi[3];
    void *buf;
    int pass;

    if (setup_volfile(s, &vf, err, errlen))
        return -1;
    ts = vp_type_size(vf.type);
    plane = vf.dim[0] * vf.dim[1];
    nz = plane * ts > 0 ? (8u << 20) / (plane * ts) : 1;
    nz = nz < 1 ? 1 : nz;
    buf = malloc(nz * plane * ts);
    if (buf == NULL) {
        snprintf(err, errlen, "out of memory for the histogram");
        return -1;
    }
    sh->vmin = INFINITY;
    sh->vmax = -INFINITY;
    memset(sh->hist, 0, sizeof sh->hist);
    for (pass = 0; pass < 2; pass++) {
        double w = sh->vmax > sh->vmin ? sh->vmax - sh->vmin : 1;
        for (z = 0; z < vf.dim[2]; z += nz) {
            size_t z1 = z + nz < vf.dim[2] ? z + nz : vf.dim[2], nv;
            lo[2] = z;
            hi[0] = vf.dim[0];
            hi[1] = vf.dim[1];
            hi[2] = z1;
            if (vp_volfile_read(&vf, lo, hi, buf, err, errlen) < 0) {
                free(buf);
                return -1;
            }
            nv = plane * (z1 - z);
            for (i = 0; i < nv; i++) {
                double v = voxel_value(buf, i, vf.type);
                if (!isfinite(v))
                    continue;
                if (pass == 0) {
                    sh->vmin = v < sh->vmin ? v : sh->vmin;
                    sh->vmax = v > sh->vmax ? v : sh->vmax;
                } else {
                    long b = (long)((v - sh->vmin) / w * WEB_HIST_BINS);
                    b = b < 0 ? 0 : b >= WEB_HIST_BINS ? WEB_HIST_BINS - 1 : b;
                    sh->hist[b]++;
                }
            }
        }
        if (!(sh->vmax >= sh->vmin))
            sh->vmin = sh->vmax = 0;
    }
    free(buf);
    return 0;
}

/* ---- saving ---- */

/* The directory of the -o pattern (under the master's output base). */
static void out_dir(const master *m, const scene *s, char *dir, size_t len)
{
    char name[2100], *slash;

    if (frameloop_name(&m->fl, s, 0, name, sizeof name))
        name[0] = '\0';       /* too long: the working directory */
    slash = strrchr(name, '/');
    if (slash == NULL)
        snprintf(dir, len, ".");
    else if (slash == name)
        snprintf(dir, len, "/");
    else
        snprintf(dir, len, "%.*s", (int)(slash - name), name);
}

/* The first dir/saved-NNNN.EXT that does not exist. */
static int next_name(const char *dir, const char *ext, char *out,
                     size_t len, char *err, size_t errlen)
{
    int i;

    for (i = 1; i < 10000; i++) {
        snprintf(out, len, "%s/saved-%04d.%s", dir, i, ext);
        if (access(out, F_OK) != 0)
            return 0;
    }
    snprintf(err, errlen, "no free name for saved-NNNN.%s in '%s' "
             "(expected fewer than 10000 saved files)", ext, dir);
    return -1;
}

/* The whole state as scene lines that reproduce it exactly (the one
 * writer, scene_write), with the volume's absolute path, ending with
 * 'render'.  0 or -1 with err. */
static int scene_text(const scene *s, char *b, size_t len, char *err,
                      size_t errlen)
{
    char *abs = realpath(s->vol.path, NULL);
    int n, rc;

    if (abs == NULL) {
        snprintf(err, errlen, "cannot resolve volume '%s': %s", s->vol.path,
                 strerror(errno));
        return -1;
    }
    n = snprintf(b, len, "# saved by 'master --serve'; renders the frame "
                 "the page showed\n");
    rc = n < 0 || (size_t)n >= len ||
         scene_write(s, abs, b + n, len - (size_t)n) != 0;
    free(abs);
    n = (int)strlen(b);
    if (rc || (size_t)snprintf(b + n, len - (size_t)n, "render\n") >=
                   len - (size_t)n) {
        snprintf(err, errlen, "scene text too long");
        return -1;
    }
    return 0;
}

/* Write text to path as every output is written (outfile.h: exclusive
 * temporary file in the same directory, renamed when complete). */
static int write_text(const char *path, const char *text, char *err,
                      size_t errlen)
{
    outfile of;
    FILE *f;

    if (outfile_open(&of, &f, path, err, errlen) != 0)
        return -1;
    if (fputs(text, f) < 0) {
        snprintf(err, errlen, "cannot write '%.900s': %s", path,
                 strerror(errno));
        outfile_abort(&of, f);
        return -1;
    }
    return outfile_commit(&of, f, err, errlen);
}

/* ---- the loop ---- */

typedef struct frame_keep {
    float *rgba;            /* owned: the newest frame, premultiplied */
    int w, h;
    float bg[3];
} frame_keep;

static int save(master *m, web_shared *sh, const scene *s,
                const frame_keep *fk, int what)
{
    char dir[1100], path[1200], err[1200];
    static char text[64 * 1024];

    out_dir(m, s, dir, sizeof dir);
    if (next_name(dir, what == WEB_REQ_SAVE_SCENE ? "scene" : "png", path,
                  sizeof path, err, sizeof err))
        goto out_err;
    if (what == WEB_REQ_SAVE_SCENE) {
        if (scene_text(s, text, sizeof text, err, sizeof err)
            || write_text(path, text, err, sizeof err))
            goto out_err;
    } else {
        if (fk->rgba == NULL) {
            snprintf(err, sizeof err, "no frame yet");
            goto out_err;
        }
        if (png_out_write(NULL, path, fk->w, fk->h, fk->rgba, fk->bg, m->o.alpha,
                          err, sizeof err) < 0)
            goto out_err;
    }
    snprintf(sh->req_msg, sizeof sh->req_msg, "%s", path);
    if (!m->o.quiet)
        fprintf(stderr, "master: saved '%s'\n", path);
    return 0;
out_err:
    snprintf(sh->req_msg, sizeof sh->req_msg, "%s", err);
    fprintf(stderr, "master: warning: %s\n", err);
    return -1;
}

/* Render r; keep the frame for saving and publish it to the page. */
static void render(master *m, web_shared *sh, const scene *r,
                   uint64_t applied, int refined, frame_keep *fk)
{
    msg_image img;
    double t0 = clk_mono_ms(), now;
    size_t npix, i;
    unsigned char *rgb;
    static double times[64];
    static int ntimes;

    static vp_ramp last_op;
    static float last_min = -1;
    char err[2400];
    int redo = 0;

    /* --rebalance: a new opacity ramp may call for new bricks (counted
     * from the file: not for the drafts of a drag) */
    if (m->o.rebalance > 0 && refined && (r->p.min_opacity != last_min
        || memcmp(&r->p.opacity_scalar, &last_op, sizeof last_op) != 0)) {
        if (last_min >= 0 && setup_rebalance(m, r, &redo, err, sizeof err))
            master_die(m, "rebalancing for the page's transfer function: "
                       "%s", err);
        if (redo)
            pvmrun_volume(m);
        last_op = r->p.opacity_scalar;
        last_min = r->p.min_opacity;
    }
    /* the PEs compare what they get with what they hold (vp_params_set
     * rebuilds only what changed), so send everything every frame */
    pvmrun_frame(m, r, MSG_FR_VIEW | MSG_FR_TF, &img);
    now = clk_mono_ms();
    {
        master_cost c = { 0, 0, now - t0, 0 };
        frames_record(m, &img, &c);
    }
    npix = (size_t)img.width * img.height;
    if (fk->w != img.width || fk->h != img.height) {
        float *q = realloc(fk->rgba, npix * 4 * sizeof *q);
        if (q == NULL)
            master_die(m, "out of memory for a %dx%d frame", img.width,
                       img.height);
        fk->rgba = q;
        fk->w = img.width;
        fk->h = img.height;
    }
    memcpy(fk->rgba, img.rgba, npix * 4 * sizeof *fk->rgba);
    memcpy(fk->bg, r->p.background, sizeof fk->bg);
    rgb = malloc(npix * 4);
    if (rgb == NULL)
        master_die(m, "out of memory for a %dx%d frame", img.width,
                   img.height);
    /* the same 8-bit values the PNG writer produces, then opaque RGBA */
    png_out_to_rgb8(rgb, img.rgba, npix, r->p.background);
    for (i = npix; i-- > 0;) {
        rgb[4 * i + 3] = 255;
        rgb[4 * i + 2] = rgb[3 * i + 2];
        rgb[4 * i + 1] = rgb[3 * i + 1];
        rgb[4 * i + 0] = rgb[3 * i + 0];
    }
    times[ntimes++ % 64] = now;
    pthread_mutex_lock(&sh->mu);
    free(sh->rgba);
    sh->rgba = rgb;
    sh->w = img.width;
    sh->h = img.height;
    sh->frame_seq++;
    sh->frame_applied = applied;
    sh->frame_refined = refined;
    sh->t_setup = img.tmax.setup_ms;
    sh->t_render = img.tmax.render_ms;
    sh->t_composite = img.tmax.composite_ms;
    sh->t_collect = img.tmax.collect_ms;
    sh->t_total = now - t0;
    {
        int k, n = ntimes < 64 ? ntimes : 64, c = 0;
        for (k = 0; k < n; k++)
            c += times[k] > now - 1000;
        sh->fps = c;
    }
    pthread_cond_broadcast(&sh->frame_cv);
    pthread_mutex_unlock(&sh->mu);
}

void serve_run(master *m, scene *s)
{
    web_shared *sh = calloc(1, sizeof *sh);
    web_server *w;
    frame_keep fk = {NULL, 0, 0, {0, 0, 0}};
    scene *r = malloc(sizeof *r);
    char host[256], err[2400];
    int port, refine = 0;
    uint64_t done = 0;
    double refine_at = 0;

    if (sh == NULL || r == NULL)
        master_die(m, "out of memory");
    if (m->scene_path == NULL)
        master_die(m, "'--serve' needs a SCENE file (the starting state), "
                   "not standard input");
    if (web_parse_addr(m->o.serve, m->o.serve_remote, host, sizeof host,
                       &port, err, sizeof err))
        master_die(m, "%s", err);
    /* the scene file's last state is the start; its renders write no
     * frames (main has checked every line and volume already) */
    if (frameloop_check_file(&m->fl, s, m->scene_path) < 0)
        master_die(m, "%s", m->fl.err);
    if (!s->have_volume)
        master_die(m, "%s: no 'volume' line (expected the volume to view)",
                   m->scene_path);
    if (histogram(sh, s, err, sizeof err))
        master_die(m, "%s: %s", m->scene_path, err);
    sh->want = malloc(sizeof *sh->want);
    if (sh->want == NULL)
        master_die(m, "out of memory");
    *sh->want = *s;
    pthread_mutex_init(&sh->mu, NULL);
    pthread_cond_init(&sh->wake, NULL);
    pthread_cond_init(&sh->frame_cv, NULL);
    if (pvmrun_volume_for(m, s, err, sizeof err) < 0)
        master_die(m, "%s: %s", m->scene_path, err);
    render(m, sh, s, 0, 1, &fk);
    w = web_start(sh, host, port, err, sizeof err);
    if (w == NULL)
        master_die(m, "%s", err);
    if (m->o.serve_remote)
        fprintf(stderr, "master: warning: serving on '%s', not only this "
                "machine: whoever reaches it with the token below can "
                "drive this master and write into its output directory\n",
                host);
    printf("master: viewer at %s\n", web_url(w));
    fflush(stdout);

    pthread_mutex_lock(&sh->mu);
    for (;;) {
        struct timespec ts;
        int inter, req;
        uint64_t seq;

        if (master_signal() || sh->quit)
            break;
        if (sh->req != WEB_REQ_NONE) {
            req = sh->req;
            *r = *sh->want;
            pthread_mutex_unlock(&sh->mu);
            req = save(m, sh, r, &fk, req);
            pthread_mutex_lock(&sh->mu);
            sh->req_rc = req;
            sh->req = WEB_REQ_NONE;
            sh->req_done = sh->req_seq;
            pthread_cond_broadcast(&sh->frame_cv);
            continue;
        }
        if (sh->want_seq != done || (refine && (!sh->want_interactive
                                      || clk_mono_ms() >= refine_at))) {
            seq = sh->want_seq;
            inter = seq != done && sh->want_interactive;
            *r = *sh->want;
            pthread_mutex_unlock(&sh->mu);
            /* a drag: one slice per voxel until the user stops */
            if (inter && r->p.slices_per_voxel > 1) {
                r->p.slices_per_voxel = 1;
                refine = 1;
                refine_at = clk_mono_ms() + REFINE_MS;
            } else {
                refine = 0;
            }
            render(m, sh, r, seq, !refine, &fk);
            done = seq;
            pthread_mutex_lock(&sh->mu);
            continue;
        }
        clk_deadline(&ts, 100);         /* look at the signal flag */
        pthread_cond_timedwait(&sh->wake, &sh->mu, &ts);
    }
    sh->stopping = 1;
    pthread_cond_broadcast(&sh->frame_cv);
    pthread_mutex_unlock(&sh->mu);
    web_stop(w);
    if (master_signal())
        master_die(m, "interrupted by signal %d after %d frames",
                   master_signal(), m->frame);
    free(fk.rgba);
    free(sh->rgba);
    free(sh->want);
    free(sh);
    free(r);
}
